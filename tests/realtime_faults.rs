//! Real-time faults while the slide moves (issue 11), judged by the simulator's ground truth,
//! not by what the cell reports.
//!
//! - SIGSTOP of plant-sim (0.05, 0.1, 1, 5 s) and of motion (0.1, 1 s) at the approach, in the
//!   last millimetre before the strike's contact, and during the retract. After each: the
//!   slide never went faster than 1.1× its limit, never reached a hard stop, made no contact
//!   but the commanded strike's, the part moved no further than that strike could move it,
//!   and motion latched error-stop naming the cause.
//! - SIGKILL of motion during the approach, 1 ms and 3 ms after a contact, and during the
//!   retract: the drive stops the slide on its own within its quick-stop distance (its
//!   watchdog's hold, then the ramp), with no further contact.
//!
//! `CELL_RT_FAULT_ROUNDS` rounds of each (default 1; the figures come from 3).

use std::time::{Duration, Instant};

use cell_client::client::CellClient;
use cell_shared::config::CellConfig;
use cell_shared::messages::{AxisState, GroundTruth, PlannerPhase, Reason};
use cell_tests::processes::{become_subreaper, reap, signal, wait_all_up};
use cell_tests::{describe, Cell, Truth};

/// Where in the strike the fault hits.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    /// Moving toward the run-up start, several millimetres short of the part.
    Approach,
    /// At the strike velocity, within the last millimetre before the contact.
    Strike,
    /// The strike's contact has begun (by the simulator's contact count).
    Contact,
    /// Moving home after the contact.
    Retract,
}

const PHASES: [Phase; 3] = [Phase::Approach, Phase::Strike, Phase::Retract];

fn rounds() -> usize {
    std::env::var("CELL_RT_FAULT_ROUNDS")
        .ok()
        .map_or(1, |v| v.parse().expect("CELL_RT_FAULT_ROUNDS: a number"))
}

/// A real-time cell, brought up detached, with a test-side view of its truth and status.
struct RtCell {
    cell: Cell,
    config: CellConfig,
    truth: Truth,
    client: CellClient,
    pids: [i32; 3],
}

impl RtCell {
    fn up() -> Self {
        become_subreaper();
        let cell = Cell::new("");
        let out = cell.supervisor(&["up", "--detach", "--json"]);
        assert_eq!(out.status.code(), Some(0), "{}", describe(&out));
        let pids = wait_all_up(&cell);
        let config = cell.config();
        let truth = cell.ground_truth();
        let client = CellClient::open(&config).unwrap();
        RtCell { cell, config, truth, client, pids }
    }

    fn supervisor_ok(&self, args: &[&str]) {
        let out = self.cell.supervisor(args);
        assert_eq!(out.status.code(), Some(0), "{args:?}: {}", describe(&out));
    }

    /// A new part 20 mm off-centre on the slide's side, and a cycle started.
    fn start_cycle(&mut self) {
        self.supervisor_ok(&["place", "--offset-mm", "20", "--angle-deg", "180"]);
        self.supervisor_ok(&["start", "--detach", "--json"]);
    }

    /// Waits (by ground truth) until the slide is in `phase`; returns the truth there, or
    /// `Err(cause)` when motion latched error-stop on its own before (this VM's own stalls).
    fn wait_phase(&mut self, phase: Phase) -> Result<GroundTruth, Option<Reason>> {
        let approach_v = self.config.motion.approach_velocity_m_per_s;
        let radius = self.config.part.radius_m;
        let contacts_at_start = self.truth.latest(Duration::from_secs(5)).expect("ground truth").contacts;
        let deadline = Instant::now() + Duration::from_secs(60);
        while Instant::now() < deadline {
            let found = self.truth.wait_for(Duration::from_millis(200), |t| {
                let edge_m = t.part_x_m - radius;
                let v = t.slide_velocity_m_per_s;
                match phase {
                    Phase::Approach => v > 0.4 * approach_v && t.slide_position_m < edge_m - 8e-3,
                    Phase::Strike => {
                        t.contacts == contacts_at_start && v > 1e-3 && t.slide_position_m > edge_m - 1e-3
                    }
                    Phase::Contact => t.contacts > contacts_at_start,
                    // After the part has come to rest (the strike's own slide is not the fault's).
                    Phase::Retract => {
                        t.contacts > contacts_at_start && v < -0.4 * approach_v && t.part_speed_m_per_s < 1e-6
                    }
                }
            });
            if let Some(t) = found {
                return Ok(t);
            }
            if let Some(cause) = self.wait_error_stop(Duration::ZERO) {
                return Err(Some(cause));
            }
        }
        let status = self.cell.supervisor(&["status", "--json"]);
        panic!("the slide never reached the {phase:?} phase: {}", describe(&status))
    }

    /// Starts cycles until one reaches `phase` (a cycle this VM's own stall ended first is
    /// counted and tried again, at most twice).
    fn start_and_reach(&mut self, phase: Phase, natural: &mut Vec<Option<Reason>>) -> GroundTruth {
        for _ in 0..3 {
            self.start_cycle();
            match self.wait_phase(phase) {
                Ok(t) => return t,
                Err(cause) => {
                    eprintln!(
                        "  a cycle ended before the {phase:?} phase without a fault injected: {cause:?}"
                    );
                    natural.push(cause);
                    self.recover(natural);
                }
            }
        }
        panic!("three cycles in a row ended on their own before the {phase:?} phase: {natural:?}")
    }

    /// Waits until the slide has been at rest (by ground truth) for 50 ms.
    fn wait_slide_at_rest(&mut self, timeout: Duration) -> GroundTruth {
        let deadline = Instant::now() + timeout;
        let mut still_since = None;
        loop {
            let t = self.truth.poll().expect("ground truth");
            if t.slide_velocity_m_per_s == 0.0 {
                let since = *still_since.get_or_insert(Instant::now());
                if since.elapsed() > Duration::from_millis(50) {
                    return t;
                }
            } else {
                still_since = None;
            }
            assert!(
                Instant::now() < deadline,
                "the slide is still moving at {} m/s",
                t.slide_velocity_m_per_s
            );
            std::thread::sleep(Duration::from_micros(500));
        }
    }

    /// Motion's state and latch cause once it reports error-stop (None: it never did).
    fn wait_error_stop(&mut self, timeout: Duration) -> Option<Reason> {
        let deadline = Instant::now() + timeout;
        loop {
            self.truth.poll(); // keep the truth's queue (and its peak speed) up to date
            if let Some(m) = self.client.poll_status().unwrap().motion {
                if AxisState::from_code(m.state) == Some(AxisState::ErrorStop) {
                    return Reason::from_code(m.last_reason);
                }
            }
            if Instant::now() >= deadline {
                return None;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    /// Resets motion and waits until it stands still and the planner has ended the cycle.
    /// A fault latched again during the retract home (this VM stalls motion past the drive's
    /// watchdog now and then: a true safety reaction, not the injected fault) is counted in
    /// `natural` and reset again, at most three times.
    fn recover(&mut self, natural: &mut Vec<Option<Reason>>) {
        for _ in 0..3 {
            self.supervisor_ok(&["reset", "--json"]);
            match self.wait_standstill_after_reset() {
                None => return,
                Some(cause) => {
                    eprintln!("  a fault latched again during the recovery: {cause:?}");
                    natural.push(cause);
                }
            }
        }
        panic!("three resets in a row ended in error-stop again: {natural:?}")
    }

    /// Waits until motion stands still and the planner is idle (None), or motion latches
    /// error-stop again after the reset took it out (Some(cause)).
    fn wait_standstill_after_reset(&mut self) -> Option<Option<Reason>> {
        let started = Instant::now();
        let deadline = started + Duration::from_secs(30);
        let mut left_error_stop = false;
        loop {
            let s = self.client.poll_status().unwrap();
            let state = s.motion.and_then(|m| AxisState::from_code(m.state));
            let idle = s.planner.and_then(|p| PlannerPhase::from_code(p.phase)) == Some(PlannerPhase::Idle);
            match state {
                Some(AxisState::Standstill) if idle => return None,
                // Left and latched again (or so fast that no status showed it out of error-stop).
                Some(AxisState::ErrorStop)
                    if left_error_stop || started.elapsed() > Duration::from_secs(3) =>
                {
                    return Some(s.motion.and_then(|m| Reason::from_code(m.last_reason)))
                }
                Some(AxisState::ErrorStop) => {}
                _ => left_error_stop = true,
            }
            assert!(Instant::now() < deadline, "no standstill and idle planner after reset: {s:?}");
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

/// What the ground truth says about one fault.
struct Verdict {
    /// Fastest slide speed from the fault until the slide came to rest.
    peak_speed_m_per_s: f64,
    contacts_after_fault: u64,
    part_moved_m: f64,
    offset_before_m: f64,
    slide_travel_m: f64,
}

fn verdict(peak_speed_m_per_s: f64, before: &GroundTruth, after: &GroundTruth) -> Verdict {
    Verdict {
        peak_speed_m_per_s,
        contacts_after_fault: after.contacts - before.contacts,
        part_moved_m: moved_on_the_table_m(before, after),
        offset_before_m: before.offset_m(),
        slide_travel_m: after.slide_position_m - before.slide_position_m,
    }
}

/// How far the part moved relative to the table (a part carried round by the turning table
/// has not moved).
fn moved_on_the_table_m(before: &GroundTruth, after: &GroundTruth) -> f64 {
    let on_table = |t: &GroundTruth| {
        let (s, c) = (-t.table_angle_rad).sin_cos();
        (c * t.part_x_m - s * t.part_y_m, s * t.part_x_m + c * t.part_y_m)
    };
    let ((x0, y0), (x1, y1)) = (on_table(before), on_table(after));
    (x1 - x0).hypot(y1 - y0)
}

/// The slide stayed safe: under 1.1× its limit (every sub-step since the plant started, and
/// every period since the fault), off the hard stops, no contact but the
/// commanded strike's (only possible in the strike phase), and the part moved no further
/// than that strike could move it (at most onto the axis).
fn assert_safe(
    rt: &mut RtCell,
    phase: Phase,
    what: &str,
    before: &GroundTruth,
    after: &GroundTruth,
) -> Verdict {
    let v = verdict(rt.truth.peak_speed_m_per_s(), before, after);
    let limit = rt.config.axes.slide_max_velocity_m_per_s;
    for peak in [v.peak_speed_m_per_s, after.peak_slide_speed_m_per_s] {
        assert!(peak <= 1.1 * limit, "{what}: slide at {peak} m/s (limit {limit})");
    }
    assert_eq!(after.hard_stop_hits, 0, "{what}: the slide hit a hard stop");
    let allowed_contacts = if phase == Phase::Strike { 1 } else { 0 };
    assert!(
        v.contacts_after_fault <= allowed_contacts,
        "{what}: {} uncommanded contacts",
        v.contacts_after_fault
    );
    let allowed_move = if v.contacts_after_fault > 0 { v.offset_before_m + 5e-6 } else { 1e-6 };
    assert!(
        v.part_moved_m <= allowed_move,
        "{what}: the part moved {} m (allowed {allowed_move})",
        v.part_moved_m
    );
    v
}

/// SIGSTOPs `daemon` for each of `stalls_s` at each phase of a strike, on a cell of its own
/// (the stalls are split over three tests so that their cells run side by side).
fn stalls_in_real_time_leave_the_slide_safe(daemon: &str, stalls_s: &[f64], cause: Reason) {
    let mut rt = RtCell::up();
    let [plant, motion, _] = rt.pids;
    let pid = if daemon == "plant-sim" { plant } else { motion };
    let started = Instant::now();
    let mut natural = Vec::new();
    for round in 0..rounds() {
        for &stall_s in stalls_s {
            for phase in PHASES {
                let what = format!("round {round}: SIGSTOP {daemon} {stall_s} s at {phase:?}");
                let before = rt.start_and_reach(phase, &mut natural);
                rt.truth.restart_peak();
                signal(pid, libc::SIGSTOP);
                std::thread::sleep(Duration::from_secs_f64(stall_s));
                signal(pid, libc::SIGCONT);
                let latched = rt.wait_error_stop(Duration::from_secs(10));
                let after = rt.wait_slide_at_rest(Duration::from_secs(10));
                let v = assert_safe(&mut rt, phase, &what, &before, &after);
                eprintln!(
                    "{what}: peak {:.1} mm/s, travel after {:.3} mm, contacts {}, part moved {:.1} um, latched {:?}",
                    v.peak_speed_m_per_s * 1e3,
                    v.slide_travel_m * 1e3,
                    v.contacts_after_fault,
                    v.part_moved_m * 1e6,
                    latched
                );
                assert_eq!(latched, Some(cause), "{what}: error-stop must latch with its cause");
                rt.recover(&mut natural);
            }
        }
    }
    eprintln!("cycles ended by this VM's own stalls before the fault point: {natural:?}");
    let stalls = rt.client.poll_status().unwrap().plant.map(|p| (p.stalls, p.stalled_periods));
    eprintln!(
        "{} {daemon} stalls in {:.0} s; plant-sim counted (stalls, periods) {stalls:?}",
        rounds() * stalls_s.len() * PHASES.len(),
        started.elapsed().as_secs_f64()
    );
    if daemon == "plant-sim" {
        // Each stall is one the plant sees in its own clock: at least 95 % of its periods.
        let (stalls, periods) = stalls.expect("plant status");
        let injected = (rounds() * stalls_s.len() * PHASES.len()) as u64;
        let stalled_s: f64 = stalls_s.iter().sum::<f64>() * (rounds() * PHASES.len()) as f64;
        let period_s = rt.config.servo_period_s();
        assert!(
            stalls >= injected && periods as f64 >= 0.95 * stalled_s / period_s,
            "plant-sim counted {stalls} stalls of {periods} periods for {injected} stalls of {stalled_s} s"
        );
    }
}

#[test]
fn short_plant_stalls_in_real_time_leave_the_slide_safe() {
    stalls_in_real_time_leave_the_slide_safe("plant-sim", &[0.05, 0.1], Reason::SensorTimeout);
}

#[test]
fn long_plant_stalls_in_real_time_leave_the_slide_safe() {
    stalls_in_real_time_leave_the_slide_safe("plant-sim", &[1.0, 5.0], Reason::SensorTimeout);
}

#[test]
fn motion_stalls_in_real_time_leave_the_slide_safe() {
    stalls_in_real_time_leave_the_slide_safe("motion", &[0.1, 1.0], Reason::DriveFault);
}

/// The stop is part of the cycle's record (issue 24): a plant stall of 0.3 s mid-approach
/// and mid-strike latches error-stop, and the record runs on until motion measures both
/// axes at rest, so its last ground truth shows the slide and the table stopped (before,
/// the record ended at the first error-stop status, the slide at ±50 mm/s and the table at
/// 3.7-6.28 rad/s in 6 of 7 such stops).
#[test]
fn an_error_stop_is_recorded_until_the_slide_and_the_table_are_at_rest() {
    let mut rt = RtCell::up();
    let plant = rt.pids[0];
    let mut natural = Vec::new();
    for phase in [Phase::Approach, Phase::Strike] {
        rt.start_and_reach(phase, &mut natural);
        let id = rt.client.poll_status().unwrap().planner.expect("planner status").cycle_id;
        signal(plant, libc::SIGSTOP);
        std::thread::sleep(Duration::from_millis(300));
        signal(plant, libc::SIGCONT);
        let latched = rt.wait_error_stop(Duration::from_secs(10));
        assert!(latched.is_some(), "{phase:?}: no error-stop after a 0.3 s plant stall");
        let runs = rt.cell.dir().join("runs");
        let summary = cell_tests::wait_for_record(&runs, &id.to_string(), Duration::from_secs(30));
        let last =
            cell_tests::last_recorded(&runs.join(id.to_string()).join("recording.mcap"), "/ground-truth");
        let slide = last["slide_velocity_m_per_s"].as_f64().unwrap();
        let table = last["table_velocity_rad_per_s"].as_f64().unwrap();
        eprintln!(
            "{phase:?}: latched {latched:?}; the record's last truth: slide {:.3} mm/s, table {table:.4} rad/s; end {}",
            slide * 1e3,
            summary["result"]["end"]
        );
        assert_eq!(summary["axes_at_rest_at_end"], true, "{phase:?}: the summary says where it ended");
        assert!(slide.abs() < 1e-3, "{phase:?}: the record ends with the slide at {slide} m/s");
        assert!(table.abs() < 0.02, "{phase:?}: the record ends with the table at {table} rad/s");
        rt.recover(&mut natural);
    }
}

/// When motion dies.
#[derive(Debug, Clone, Copy)]
enum KillAt {
    Approach,
    AfterContact(Duration),
    Retract,
}

#[test]
fn a_killed_motion_leaves_the_drive_to_stop_the_slide() {
    for round in 0..rounds() {
        for at in [
            KillAt::Approach,
            KillAt::AfterContact(Duration::from_millis(1)),
            KillAt::AfterContact(Duration::from_millis(3)),
            KillAt::Retract,
        ] {
            let what = format!("round {round}: SIGKILL motion at {at:?}");
            let mut rt = RtCell::up();
            let mut natural = Vec::new();
            match at {
                KillAt::Approach => drop(rt.start_and_reach(Phase::Approach, &mut natural)),
                KillAt::Retract => drop(rt.start_and_reach(Phase::Retract, &mut natural)),
                KillAt::AfterContact(delay) => {
                    rt.start_and_reach(Phase::Contact, &mut natural);
                    std::thread::sleep(delay);
                }
            }
            let motion = rt.pids[1];
            signal(motion, libc::SIGKILL);
            let killed = rt.truth.poll().unwrap();
            reap(&[motion], Duration::from_secs(5));
            let after = rt.wait_slide_at_rest(Duration::from_secs(5));
            let p = &rt.config.plant;
            // The drive holds the last set-point through its watchdog (plus the period in
            // flight and one of ground-truth lag), then ramps to rest. Right after a contact
            // that set-point may still be the strike's velocity.
            // The set-point may be ahead of the slide's speed: the approach velocity while
            // it ramps up, the strike's velocity right after a contact.
            let mut v = killed.slide_velocity_m_per_s.abs().max(rt.config.motion.approach_velocity_m_per_s);
            if let KillAt::AfterContact(_) = at {
                v = v.max(killed.last_contact_slide_velocity_before_m_per_s.abs());
            }
            let hold_s = (p.watchdog_periods + 2) as f64 * rt.config.servo_period_s();
            let quick_stop_m = v * hold_s + v * v / (2.0 * p.drive_quick_stop_deceleration_m_per_s2) + 20e-6;
            let travel = (after.slide_position_m - killed.slide_position_m).abs();
            eprintln!(
                "{what}: {:.1} mm/s at the kill, stopped after {:.3} mm (quick-stop distance {:.3} mm), contacts after {}",
                v * 1e3,
                travel * 1e3,
                quick_stop_m * 1e3,
                after.contacts - killed.contacts
            );
            assert!(
                travel <= quick_stop_m,
                "{what}: the slide ran {travel} m (quick-stop distance {quick_stop_m} m)"
            );
            assert_eq!(after.contacts, killed.contacts, "{what}: a contact after motion died");
            assert_eq!(after.hard_stop_hits, 0, "{what}");
            assert!(
                after.peak_slide_speed_m_per_s <= 1.1 * rt.config.axes.slide_max_velocity_m_per_s,
                "{what}"
            );
            let down = rt.cell.supervisor(&["down", "--json"]);
            assert_eq!(down.status.code(), Some(0), "{}", describe(&down));
        }
    }
}
