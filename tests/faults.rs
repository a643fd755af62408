//! Fault matrix (issue 7): SIGKILL and SIGSTOP/SIGCONT of each process of the cell in turn —
//! plant-sim, motion, planner and the foreground supervisor (`up --fast`) — at a seeded random
//! point of a lockstep cycle. After each fault the survivors must reach their defined safe
//! state and the supervisor must say which process failed and why; after the recovery (a new
//! `up` on the same prefix, or `reset`) a new cycle must converge. A stopped plant, motion or
//! planner pauses the lockstep clock (the barrier waits for it): nothing may latch, and the
//! cycle must go on to converge after SIGCONT.
//!
//! `CELL_FAULT_ROUNDS` rounds per (process, fault), default 2; `CELL_FAULT_SEED` replaces each
//! test's base seed. Every round prints its seed first (shown when a test fails); round 0 uses
//! the base seed itself, so `CELL_FAULT_SEED=<seed> CELL_FAULT_ROUNDS=1` replays one round.
//! Each test prints a tally (faults per phase, outcomes) at its end.

use std::collections::BTreeMap;
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use cell_client::client::CellClient;
use cell_shared::messages::{
    AxisState, CycleEnd, CycleEventKind, GroundTruth, PlannerPhase, Reason, TRUTH_WATCHDOG_TRIPPED,
};
use cell_tests::processes::{become_subreaper, reap, running, signal, status, wait_all_up};
use cell_tests::{cycle_done, describe, json_lines, Cell, Truth};
use serde_json::Value;

/// A small LCG (Knuth's MMIX constants); the high bits are the draw.
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        self.0 >> 33
    }

    /// Uniform in `lo..=hi`.
    fn between(&mut self, lo: Duration, hi: Duration) -> Duration {
        let span = (hi - lo).as_micros() as u64;
        lo + Duration::from_micros(self.next() % (span + 1))
    }
}

fn rounds() -> usize {
    std::env::var("CELL_FAULT_ROUNDS").ok().map_or(2, |v| v.parse().expect("CELL_FAULT_ROUNDS: a number"))
}

/// The seeds of this test's rounds: the base seed, then the LCG's successive states.
fn round_seeds(base: u64) -> Vec<u64> {
    let mut lcg = Lcg(std::env::var("CELL_FAULT_SEED").ok().map_or(base, |v| v.parse().expect("a seed")));
    let mut seeds = vec![lcg.0];
    while seeds.len() < rounds() {
        lcg.next();
        seeds.push(lcg.0);
    }
    seeds
}

/// Wall time of one undisturbed lockstep cycle on this machine (measured once per test
/// binary, its cell alone on the machine; every matrix asks before its first cell): faults
/// are injected within it.
fn cycle_wall_time() -> Duration {
    static WALL: OnceLock<Duration> = OnceLock::new();
    *WALL.get_or_init(|| {
        let cell = Cell::alone("");
        let out = cell.supervisor(&["run", "--fast", "--json"]);
        assert_eq!(out.status.code(), Some(0), "{}", describe(&out));
        let wall = cycle_done(&json_lines(&out))["wall_time_s"].as_f64().unwrap();
        eprintln!("undisturbed lockstep cycle: {wall:.2} s of wall time");
        Duration::from_secs_f64(wall)
    })
}

/// A followed cycle that must converge: converged, true offset inside 2.5 µm.
fn assert_cycle_converges(cell: &Cell) {
    let out = cell.supervisor(&["start", "--json"]);
    assert_eq!(out.status.code(), Some(0), "recovery cycle: {}", describe(&out));
    let lines = json_lines(&out);
    let done = cycle_done(&lines);
    assert_eq!(done["converged"], true, "{done}");
    assert!(done["true_offset_um"].as_f64().unwrap() < 2.5, "{done}");
}

/// A foreground `up` on the cell, once all its daemons are up: its index and their pids.
fn up_foreground(cell: &mut Cell) -> (usize, [i32; 3]) {
    let up = cell.spawn_up(UP);
    (up, wait_all_up(cell))
}

/// The end of a round: a cycle converges, then Ctrl-C brings the cell down.
fn converge_and_interrupt(cell: &mut Cell, up: usize) -> Vec<Value> {
    assert_cycle_converges(cell);
    interrupt_up(cell, up)
}

/// Ends a foreground `up` with Ctrl-C: it must bring the cell down cleanly.
fn interrupt_up(cell: &mut Cell, up: usize) -> Vec<Value> {
    signal(cell.child_pid(up), libc::SIGINT);
    let out = cell.wait_supervisor(up, Duration::from_secs(30));
    assert_eq!(out.status.code(), Some(0), "up after Ctrl-C: {}", describe(&out));
    let lines = json_lines(&out);
    assert_eq!(lines.last().unwrap()["event"], "down", "{lines:?}");
    lines
}

/// The foreground `up` exited 6 naming the daemon that died and how.
fn assert_up_failed_naming(out: &std::process::Output, daemon: &str) {
    assert_eq!(out.status.code(), Some(6), "{}", describe(out));
    let last = json_lines(out).pop().unwrap();
    let message = last["message"].as_str().unwrap_or("");
    assert!(
        last["event"] == "error" && message.contains(&format!("{daemon} exited (signal: 9 (SIGKILL))")),
        "up must name {daemon} and why: {last}"
    );
}

/// Where the cell was when the fault hit, from the newest status samples: motion's state
/// while it moves, else the planner's phase.
fn phase(client: &mut CellClient, cycle_done: bool) -> String {
    let s = client.poll_status().unwrap();
    let motion = s.motion.and_then(|m| AxisState::from_code(m.state)).expect("motion status");
    let planner = s.planner.and_then(|p| PlannerPhase::from_code(p.phase));
    match (motion, planner) {
        _ if cycle_done => "after the cycle".into(),
        (AxisState::Standstill, Some(PlannerPhase::Measuring)) => "measuring".into(),
        (AxisState::Standstill, Some(PlannerPhase::Striking)) => "planning".into(),
        (AxisState::Standstill, p) => {
            format!("standstill (planner {})", p.map_or("silent", |p| p.describe()))
        }
        (m, _) => m.describe().into(),
    }
}

/// A running cycle, watched from the test through the cell's status and event services.
struct Watch {
    client: CellClient,
    cycle_id: u64,
    end: Option<CycleEnd>,
}

impl Watch {
    /// Starts a cycle detached and watches it.
    fn start(cell: &Cell) -> Self {
        let mut watch = Watch::new(cell);
        let out = cell.supervisor(&["start", "--detach", "--json"]);
        assert_eq!(out.status.code(), Some(0), "{}", describe(&out));
        watch.cycle_id = json_lines(&out)[0]["cycle_id"].as_u64().unwrap();
        watch
    }

    /// Starts a cycle and follows it to a seeded fault point: the watch and the phase there.
    fn start_and_run(cell: &Cell, lcg: &mut Lcg) -> (Self, String) {
        let mut watch = Watch::start(cell);
        let phase = watch.run_for(fault_delay(lcg));
        (watch, phase)
    }

    /// Watches the cell, no cycle yet.
    fn new(cell: &Cell) -> Self {
        Watch { client: CellClient::open(&cell.config()).unwrap(), cycle_id: 0, end: None }
    }

    fn poll(&mut self) -> Option<AxisState> {
        while let Some(e) = self.client.next_event().unwrap() {
            if e.cycle_id == self.cycle_id && e.event_kind() == Some(CycleEventKind::Done) {
                self.end = CycleEnd::from_code(e.end);
            }
        }
        self.client.poll_status().unwrap().motion.and_then(|m| AxisState::from_code(m.state))
    }

    /// Polls for `delay`; returns the phase at its end.
    fn run_for(&mut self, delay: Duration) -> String {
        let until = Instant::now() + delay;
        while Instant::now() < until {
            self.poll();
            std::thread::sleep(Duration::from_micros(500));
        }
        self.poll();
        phase(&mut self.client, self.end.is_some())
    }

    /// Waits for the cycle's end, asserting `check` on motion's state all the while.
    fn wait_end(&mut self, timeout: Duration, mut check: impl FnMut(Option<AxisState>)) -> CycleEnd {
        let deadline = Instant::now() + timeout;
        loop {
            check(self.poll());
            if let Some(end) = self.end {
                return end;
            }
            assert!(Instant::now() < deadline, "cycle {} did not end within {timeout:?}", self.cycle_id);
            std::thread::sleep(Duration::from_millis(2));
        }
    }

    /// Polls until motion is in `wanted`; returns false at the deadline.
    fn wait_motion(&mut self, wanted: AxisState, timeout: Duration) -> bool {
        let deadline = Instant::now() + timeout;
        while Instant::now() < deadline {
            if self.poll() == Some(wanted) {
                return true;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        false
    }
}

/// Faults injected per phase and outcomes, printed at the end of a test.
#[derive(Default)]
struct Tally {
    phases: BTreeMap<String, usize>,
    outcomes: BTreeMap<String, usize>,
}

impl Tally {
    fn add(&mut self, phase: &str, outcome: impl Into<String>) {
        *self.phases.entry(phase.to_string()).or_default() += 1;
        *self.outcomes.entry(outcome.into()).or_default() += 1;
    }

    fn print(&self, name: &str, started: Instant) {
        eprintln!("fault matrix {name}: {:.1} s", started.elapsed().as_secs_f64());
        for (what, map) in [("phase", &self.phases), ("outcome", &self.outcomes)] {
            for (key, n) in map {
                eprintln!("  {what:<8} {key:<58} {n:>3}");
            }
        }
    }
}

/// Runs `round` once per seed, each on a fresh cell, and prints the tally.
fn matrix(name: &str, base_seed: u64, mut round: impl FnMut(&mut Cell, &mut Lcg, &mut Tally)) {
    become_subreaper();
    cycle_wall_time();
    let started = Instant::now();
    let mut tally = Tally::default();
    for (i, seed) in round_seeds(base_seed).into_iter().enumerate() {
        eprintln!("{name} round {i}: seed {seed} (CELL_FAULT_SEED={seed} CELL_FAULT_ROUNDS=1 replays it)");
        let mut cell = Cell::new("");
        round(&mut cell, &mut Lcg(seed), &mut tally);
    }
    tally.print(name, started);
}

/// The foreground supervisor of a round (the "supervisor" process of the matrix).
const UP: &[&str] = &["up", "--fast", "--json"];

/// When the fault hits after the cycle's start: from its first milliseconds to a little
/// past its usual end.
fn fault_delay(lcg: &mut Lcg) -> Duration {
    let delay = lcg.between(Duration::from_millis(3), cycle_wall_time());
    eprintln!("  fault {delay:?} after the cycle's start");
    delay
}

/// A killed plant-sim or motion under the foreground `up`: `up` brings the whole cell down
/// and exits 6 naming the daemon and the signal; a new `up` on the prefix then works.
fn killed_daemon_brings_the_cell_down(name: &str, seed: u64, daemon: &str) {
    matrix(name, seed, |cell, lcg, tally| {
        let (up, [plant, motion, _]) = up_foreground(cell);
        let (watch, phase) = Watch::start_and_run(cell, lcg);
        signal(if daemon == "motion" { motion } else { plant }, libc::SIGKILL);
        let out = cell.wait_supervisor(up, Duration::from_secs(30));
        assert_up_failed_naming(&out, daemon);
        let (code, v) = status(cell);
        assert_eq!(code, Some(3), "the cell must be down: {v}");
        tally.add(&phase, format!("up exit 6 naming {daemon}, cell down"));
        drop(watch);
        recover_with_new_up(cell);
    });
}

#[test]
fn plant_sim_sigkill() {
    killed_daemon_brings_the_cell_down("plant-sim SIGKILL", 0x5EED_0001, "plant-sim");
}

/// Under the foreground `up` the plant is stopped within ~0.1 s of motion's death, before the
/// lockstep plant would step on without it (after a second):
/// [`motion_sigkill_without_a_watcher`] checks the watchdog.
#[test]
fn motion_sigkill() {
    killed_daemon_brings_the_cell_down("motion SIGKILL", 0x5EED_0002, "motion");
}

/// A new foreground `up` on the same prefix comes up (nothing stale in its way) and a
/// cycle converges.
fn recover_with_new_up(cell: &mut Cell) {
    let (up, _) = up_foreground(cell);
    converge_and_interrupt(cell, up);
}

/// Without a watcher (`up --detach`) nobody brings the cell down when motion dies: the
/// lockstep plant steps on without it once the node registry no longer lists it, the drive's
/// watchdog takes torque off, and the survivors stay up until `down`. (Under a foreground
/// `up` the cell is brought down within ~0.1 s of motion's death.)
#[test]
fn motion_sigkill_without_a_watcher() {
    matrix("motion SIGKILL, detached cell", 0x5EED_0003, |cell, lcg, tally| {
        let up = cell.supervisor(&["up", "--detach", "--fast", "--json"]);
        assert_eq!(up.status.code(), Some(0), "{}", describe(&up));
        let [plant, motion, planner] = wait_all_up(cell);
        let mut truth = cell.ground_truth();
        let (watch, phase) = Watch::start_and_run(cell, lcg);
        signal(motion, libc::SIGKILL);
        reap(&[motion], Duration::from_secs(5));
        let tripped = truth.wait_for(Duration::from_secs(30), |t| t.flags & TRUTH_WATCHDOG_TRIPPED != 0);
        assert!(tripped.is_some(), "the drive watchdog never took torque off after motion died");
        // A lockstep plant steps on without motion once the node registry no longer lists it
        // (checked each second of waiting); `status` may need a few tries to hear it.
        let deadline = Instant::now() + Duration::from_secs(40);
        let v = loop {
            let (code, v) = status(cell);
            assert_eq!(code, Some(3), "status exits 3 while motion is dead: {v}");
            if !v["plant_sim"].is_null() || Instant::now() > deadline {
                break v;
            }
        };
        assert!(v["motion"].is_null(), "motion is dead: {v}");
        assert_eq!(v["plant_sim"]["drive_watchdog_tripped"], true, "{v}");
        assert_eq!(v["planner"]["pid"], planner, "{v}");
        tally.add(&phase, "watchdog tripped, status: motion not running, torque off");
        drop((watch, truth));
        let down = cell.supervisor(&["down", "--json"]);
        assert_eq!(down.status.code(), Some(0), "{}", describe(&down));
        reap(&[plant, planner], Duration::from_secs(15));
        assert_eq!(status(cell).0, Some(3));
        recover_with_new_up(cell);
    });
}

/// Waits until the lockstep plant holds its clock (the cell idle: two ground truths 200 ms
/// of wall time apart at the same plant time) and returns the truth there.
fn wait_clock_held(truth: &mut Truth) -> GroundTruth {
    let deadline = Instant::now() + Duration::from_secs(30);
    let mut last = truth.latest(Duration::from_secs(5)).expect("ground truth");
    loop {
        std::thread::sleep(Duration::from_millis(200));
        let now = truth.latest(Duration::from_secs(5)).expect("ground truth");
        if now.time_ns == last.time_ns {
            return now;
        }
        assert!(Instant::now() < deadline, "the cell never came to idle (plant time {} ns)", now.time_ns);
        last = now;
    }
}

/// Resets motion out of error-stop and waits for it to stand still.
fn reset_to_standstill(cell: &Cell, watch: &mut Watch) {
    let reset = cell.supervisor(&["reset", "--json"]);
    assert_eq!(reset.status.code(), Some(0), "{}", describe(&reset));
    assert!(watch.wait_motion(AxisState::Standstill, Duration::from_secs(20)), "reset: no standstill");
}

/// The sequence the lockstep clock stopped at: the first one that stays put over 100 ms of
/// wall time; fails when it never does within `timeout`.
fn clock_stopped(truth: &mut Truth, timeout: Duration) -> Option<u64> {
    let deadline = Instant::now() + timeout;
    let mut last = truth.poll().map(|t| t.sequence);
    loop {
        std::thread::sleep(Duration::from_millis(100));
        let now = truth.poll().map(|t| t.sequence);
        if now.is_some() && now == last {
            return now;
        }
        assert!(now.is_some() || Instant::now() < deadline, "no ground truth from the cycle in {timeout:?}");
        assert!(Instant::now() < deadline, "the clock went on for {timeout:?} without a participant");
        last = now;
    }
}

/// Lockstep: a participant stopped (SIGSTOP) at a seeded point of the cycle pauses simulated
/// time, whichever it is: the plant steps no further while it is stopped, motion latches
/// nothing, and after SIGCONT the cycle goes on and converges as if nothing had happened.
/// (What a stop does to a machine in real time is `realtime_faults.rs`'s and
/// [`motion_sigstop_at_standstill`]'s.)
fn stopped_participant_pauses_the_clock(name: &str, seed: u64, which: usize) {
    matrix(name, seed, |cell, lcg, tally| {
        let (up, pids) = up_foreground(cell);
        let mut truth = cell.ground_truth();
        let (mut watch, phase) = Watch::start_and_run(cell, lcg);
        let hold = lcg.between(Duration::from_millis(300), Duration::from_millis(2500));
        let servo_ok = |s: Option<AxisState>| assert_ne!(s, Some(AxisState::ErrorStop), "motion faulted");
        signal(pids[which], libc::SIGSTOP);
        // The period in flight completes at most: the clock has stopped once it stays put
        // for 100 ms (a lockstep period takes ~50 µs), however long that completion took.
        let stopped_at = clock_stopped(&mut truth, Duration::from_secs(10));
        let until = Instant::now() + hold;
        while Instant::now() < until {
            servo_ok(watch.poll());
            std::thread::sleep(Duration::from_millis(5));
        }
        let still_at = truth.poll().map(|t| t.sequence);
        signal(pids[which], libc::SIGCONT);
        assert_eq!(still_at, stopped_at, "simulated time went on for {hold:?} without a participant");
        let end = watch.wait_end(Duration::from_secs(60), servo_ok);
        assert_eq!(end, CycleEnd::Converged, "after the pause ({phase})");
        assert!(running(cell.child_pid(up)), "the foreground up keeps watching");
        tally.add(&phase, format!("clock paused {:.1} s, nothing latched; cycle: {end}", hold.as_secs_f64()));
        drop((watch, truth));
        converge_and_interrupt(cell, up);
    });
}

#[test]
fn plant_sim_sigstop() {
    stopped_participant_pauses_the_clock("plant-sim SIGSTOP/SIGCONT", 0x5EED_0004, 0);
}

#[test]
fn motion_sigstop() {
    stopped_participant_pauses_the_clock("motion SIGSTOP/SIGCONT", 0x5EED_0005, 1);
}

#[test]
fn planner_sigstop() {
    stopped_participant_pauses_the_clock("planner SIGSTOP/SIGCONT", 0x5EED_0007, 2);
}

/// After SIGCONT: does motion latch error-stop, and for a reason that names the drive's
/// own stop (its watchdog fired), its torque-off or the sensor gap? Returns whether it
/// latched, and the status.
fn motion_latches_after_stall(cell: &Cell, watch: &mut Watch) -> (bool, Value) {
    let latched = watch.wait_motion(AxisState::ErrorStop, Duration::from_secs(5));
    let (code, v) = status(cell);
    assert_eq!(code, Some(0), "{v}");
    if latched {
        let fault = v["motion"]["last_fault"].as_str().unwrap_or("");
        assert!(
            [Reason::DriveFault, Reason::DriveDisabled, Reason::SensorTimeout]
                .iter()
                .any(|r| r.describe() == fault),
            "{v}"
        );
    }
    (latched, v)
}

/// Regression (found by the matrix): motion stopped for longer than the drive watchdog while
/// it stands still, no cycle running, carried on after SIGCONT as if nothing had happened —
/// "no fault" — although its drive had taken torque off (the axis checked the drive's enable
/// flag only while moving). Deterministic: the stall always hits standstill. In real time:
/// under the lockstep clock a stopped motion pauses the plant instead.
#[test]
fn motion_sigstop_at_standstill() {
    become_subreaper();
    let mut cell = Cell::new("");
    let up = cell.spawn_up(&["up", "--json"]);
    let [_, motion, _] = wait_all_up(&cell);
    let mut truth = cell.ground_truth();
    let mut watch = Watch::new(&cell);
    signal(motion, libc::SIGSTOP);
    let tripped = truth.wait_for(Duration::from_secs(30), |t| t.flags & TRUTH_WATCHDOG_TRIPPED != 0);
    signal(motion, libc::SIGCONT);
    assert!(tripped.is_some(), "the drive watchdog never took torque off while motion was stopped");
    let (latched, v) = motion_latches_after_stall(&cell, &mut watch);
    assert!(latched, "after its own stall at standstill motion carried on without error-stop: {v}");
    reset_to_standstill(&cell, &mut watch);
    interrupt_up(&mut cell, up);
}

/// Regression (found by the matrix, a fault drawn after the cycle's end): motion killed
/// while a lockstep cell is idle. The plant held its clock and looked for dead participants
/// only while it waited for an answer, so simulated time stood still: the drive's watchdog
/// never tripped and the slide's drive stayed enabled for good. Deterministic: the kill
/// always hits the held clock.
#[test]
fn motion_sigkill_while_the_lockstep_clock_is_held() {
    become_subreaper();
    let cell = Cell::new("");
    let up = cell.supervisor(&["up", "--detach", "--fast", "--json"]);
    assert_eq!(up.status.code(), Some(0), "{}", describe(&up));
    let [_, motion, _] = wait_all_up(&cell);
    let mut truth = cell.ground_truth();
    let plant_time_ns =
        |truth: &mut cell_tests::Truth| truth.latest(Duration::from_secs(5)).map(|t| t.time_ns);
    let held_at = plant_time_ns(&mut truth).expect("ground truth");
    std::thread::sleep(Duration::from_millis(300));
    assert_eq!(plant_time_ns(&mut truth), Some(held_at), "an idle lockstep cell holds its clock");
    signal(motion, libc::SIGKILL);
    reap(&[motion], Duration::from_secs(5));
    let tripped = truth.wait_for(Duration::from_secs(10), |t| t.flags & TRUTH_WATCHDOG_TRIPPED != 0);
    assert!(
        tripped.is_some(),
        "simulated time stood still after motion died: the drive's watchdog never tripped"
    );
}

#[test]
fn planner_sigkill() {
    matrix("planner SIGKILL", 0x5EED_0006, |cell, lcg, tally| {
        let (up, [_, _, planner]) = up_foreground(cell);
        let mut truth = cell.ground_truth();
        let (mut watch, phase) = Watch::start_and_run(cell, lcg);
        signal(planner, libc::SIGKILL);
        // The cell holds: motion ends what it was doing and stands still, never in error-stop.
        let deadline = Instant::now() + Duration::from_secs(20);
        while watch.poll() != Some(AxisState::Standstill) {
            assert!(Instant::now() < deadline, "motion never came to standstill without its planner");
            std::thread::sleep(Duration::from_millis(2));
        }
        let held = truth.latest(Duration::from_secs(5)).expect("ground truth");
        // The supervisor restarts the planner. Meanwhile the lockstep plant runs on (the cell
        // is not idle while a slide is parked beside the part), ~60× faster than a restart in
        // wall time, so a parked slide may go home on its own after its 10 s of plant time
        // without an impulse: holding and going home are both correct, a strike never is.
        let deadline = Instant::now() + Duration::from_secs(20);
        loop {
            let (_, v) = status(cell);
            // A status without motion's (running, but not heard within the CLI's wall-time
            // window: seen on a loaded machine) says nothing either way; the next one will.
            let state = v["motion"]["state"].as_str();
            assert!(
                matches!(state, None | Some("standstill" | "retract")),
                "motion must hold or go home: {v}"
            );
            if v["planner"]["pid"].as_i64().is_some_and(|p| p != planner as i64) {
                break;
            }
            assert!(Instant::now() < deadline, "the planner was not restarted: {v}");
        }
        // ...and nothing strikes on its own. A slide parked beside the part (on the fly) goes
        // home after its 10 s of plant time without an impulse, and the clock runs until the
        // cell is idle, so there is one end state whatever the wall time did meanwhile: the
        // clock held, the slide at rest at home, motion standing still. A strike the planner
        // had sent just before it died may still run (motion ends what it was doing); no other.
        let rest = wait_clock_held(&mut truth);
        let home_m = cell.config().axes.slide_home_m;
        assert!(
            (rest.slide_position_m - home_m).abs() < 20e-6,
            "slide at {} m, not home",
            rest.slide_position_m
        );
        assert!(rest.slide_velocity_m_per_s.abs() < 1e-6, "slide moving at {}", rest.slide_velocity_m_per_s);
        assert!(
            rest.contacts <= held.contacts + 1,
            "a strike without a planner: {} -> {}",
            held.contacts,
            rest.contacts
        );
        assert_eq!(watch.poll(), Some(AxisState::Standstill));
        tally.add(&phase, "motion held at standstill, planner restarted");
        drop((watch, truth));
        let lines = converge_and_interrupt(cell, up);
        let restart = lines.iter().find(|l| l["event"] == "restart").expect("a restart event");
        assert_eq!(restart["daemon"], "planner", "{restart}");
        assert!(
            restart["why"].as_str().unwrap().contains("planner exited (signal: 9 (SIGKILL))"),
            "{restart}"
        );
    });
}

#[test]
fn supervisor_sigkill() {
    matrix("supervisor SIGKILL", 0x5EED_0008, |cell, lcg, tally| {
        let (up, pids) = up_foreground(cell);
        let (mut watch, phase) = Watch::start_and_run(cell, lcg);
        signal(cell.child_pid(up), libc::SIGKILL);
        let out = cell.wait_supervisor(up, Duration::from_secs(10));
        use std::os::unix::process::ExitStatusExt;
        assert_eq!(out.status.signal(), Some(libc::SIGKILL));
        // The daemons carry on: the running cycle finishes, and they stay controllable.
        let end = watch.wait_end(Duration::from_secs(60), |s| assert_ne!(s, Some(AxisState::ErrorStop)));
        assert_eq!(end, CycleEnd::Converged);
        assert_eq!(wait_all_up(cell), pids, "the same daemons, still up");
        drop(watch);
        let down = cell.supervisor(&["down", "--json"]);
        assert_eq!(down.status.code(), Some(0), "{}", describe(&down));
        let message = json_lines(&down)[0]["message"].as_str().unwrap().to_string();
        assert!(!message.contains("killed"), "down had to kill: {message}");
        reap(&pids, Duration::from_secs(15));
        assert_eq!(status(cell).0, Some(3));
        tally.add(&phase, "daemons carried on, cycle converged, down stopped them");
        recover_with_new_up(cell);
    });
}

#[test]
fn supervisor_sigstop() {
    matrix("supervisor SIGSTOP/SIGCONT", 0x5EED_0009, |cell, lcg, tally| {
        let (up, pids) = up_foreground(cell);
        let (mut watch, phase) = Watch::start_and_run(cell, lcg);
        let hold = lcg.between(Duration::from_millis(300), Duration::from_millis(2000));
        signal(cell.child_pid(up), libc::SIGSTOP);
        std::thread::sleep(hold);
        signal(cell.child_pid(up), libc::SIGCONT);
        let end = watch.wait_end(Duration::from_secs(60), |s| assert_ne!(s, Some(AxisState::ErrorStop)));
        assert_eq!(end, CycleEnd::Converged);
        assert_eq!(wait_all_up(cell), pids, "the same daemons, still up");
        assert!(running(cell.child_pid(up)), "the foreground up goes on watching");
        tally.add(&phase, "nothing broke, cycle converged");
        drop(watch);
        converge_and_interrupt(cell, up);
    });
}

/// Regression (found by the matrix): a followed `start` did not notice that its cycle died
/// with the planner when the foreground `up` restarted the planner between two of its
/// twice-a-second liveness checks, and waited for an end that never came (up to 60 s per
/// allowed strike; Ctrl-C's abort went to a planner with no cycle). It must end, exit 1.
#[test]
fn followed_start_ends_when_its_planner_dies() {
    let mut cell = Cell::new("");
    let up = cell.spawn_up(UP);
    let [_, _, planner] = wait_all_up(&cell);
    let mut watch = Watch::new(&cell);
    let start = cell.spawn_supervisor(&["start", "--json"]);
    let deadline = Instant::now() + Duration::from_secs(10);
    while watch.poll().is_none_or(|s| s == AxisState::Standstill) {
        assert!(Instant::now() < deadline, "the cycle never moved the axis");
    }
    signal(planner, libc::SIGKILL);
    let out = cell.wait_supervisor(start, Duration::from_secs(30));
    assert_eq!(out.status.code(), Some(1), "the cycle is lost: {}", describe(&out));
    interrupt_up(&mut cell, up);
}
