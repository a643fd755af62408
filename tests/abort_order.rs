//! An abort is never lost (issue 24): `start` and `abort` run as two CLIs, the abort sent
//! 0, 6, 12, … 294 ms after the start was asked for on a real-time cell, and on a lockstep
//! one at 50 steps over the plant time of one whole cycle there (however fast or loaded the
//! machine: a step in wall time measured on one start would stretch every pair when that
//! start ran slow, as beside CI's clippy, 40 s → 110 s for the binary). Whenever
//! `abort` says done, the simulator's ground truth shows no contact of the tip
//! with the part after it, and the start that was asked for before it ends aborted
//! (refused before it began, or stopped). The verdict is the truth's contact count at the
//! plant time of the motion status `abort` was answered by, and again once the start's CLI
//! has exited and the cell is idle: no wall-clock race decides it (each pair waits for its
//! own ends, and the instants compared are plant time). An abort at every state change of
//! a cycle, period by period, is `lab/tests/abort_anywhere.rs`'s: these pairs are the
//! processes' side of it, the two CLIs' requests crossing on the real services.

use std::process::Output;
use std::time::{Duration, Instant};

use cell_shared::messages::{AxisState, GroundTruth, PlannerPhase};

use cell_client::client::CellClient;
use cell_tests::processes::wait_all_up;
use cell_tests::{describe, json_lines, Cell, Truth};
use serde_json::Value;

/// The pairs: in real time an abort every 6 ms from 0 to 294 ms after the start.
const PAIRS: u64 = 50;
const REALTIME_STEP: Duration = Duration::from_millis(6);

/// When each pair's abort is sent after its start was asked for.
#[derive(Debug, Clone, Copy)]
enum Spread {
    /// `pair` times this much wall time.
    Wall(Duration),
    /// Once the plant's clock is `pair` times this much past where it stood at the start
    /// (lockstep: it stands still between cycles), or the cycle is over.
    Plant(Duration),
}

/// What one start/abort pair did.
#[derive(Debug, Default)]
struct Tally {
    refused_before_start: u32,
    stopped_running: u32,
    ended_before_abort: u32,
    contacts_before_abort: u64,
}

/// The start's last JSON line: an error (refused, aborted) or the cycle's end.
fn start_outcome(out: &Output) -> Value {
    let lines = json_lines(out);
    lines.last().cloned().unwrap_or_else(|| panic!("start printed nothing: {}", describe(out)))
}

fn run_pairs(cell: &mut Cell, truth: &mut Truth, spread: Spread) -> Tally {
    let mut tally = Tally::default();
    let mut client = CellClient::open(&cell.config()).unwrap();
    place(cell);
    for pair in 0..PAIRS {
        let at_start = truth.latest(Duration::from_secs(5)).expect("ground truth");
        let contacts_at_start = at_start.contacts;
        truth.keep();
        let start = cell.spawn_supervisor(&["start", "--json"]);
        let delay = match spread {
            Spread::Wall(step) => {
                std::thread::sleep(step * pair as u32);
                format!("{:?}", step * pair as u32)
            }
            Spread::Plant(step) => {
                let after = step * pair as u32;
                wait_for_plant_time(&mut client, truth, at_start.time_ns, after);
                format!("{after:?} of plant time")
            }
        };
        let abort = cell.supervisor(&["abort", "--json"]);
        assert_eq!(abort.status.code(), Some(0), "pair {pair} ({delay}): {}", describe(&abort));
        let said = json_lines(&abort).remove(0);
        assert_eq!(said["event"], "abort", "{said}");
        // The truth at the plant time of the motion status that let `abort` say done: a
        // contact counted after it began after the done.
        let done_ns = said["plant_time_ns"].as_u64().expect("abort names its plant time");
        let contacts_at_done = truth
            .wait_for(Duration::from_secs(10), |t| t.time_ns >= done_ns)
            .unwrap_or_else(|| panic!("pair {pair}: no ground truth at the abort's plant time {done_ns} ns"))
            .contacts;
        let started = cell.wait_supervisor(start, Duration::from_secs(60));
        let outcome = start_outcome(&started);
        let context = || format!("pair {pair} ({delay}): abort said {said}; start: {}", describe(&started));
        let stopped = said["aborted_cycle_id"].as_u64();
        match (outcome["event"].as_str(), outcome["end"].as_str()) {
            // Stopped while it ran: the abort names it, the start says aborted.
            (Some("cycle_done"), Some("aborted")) => {
                assert_eq!(stopped, outcome["cycle_id"].as_u64(), "{}", context());
                tally.stopped_running += 1;
            }
            // Over before the abort came (lockstep runs a cycle in a few hundred ms).
            (Some("cycle_done"), _) => {
                assert_eq!(stopped, None, "{}", context());
                tally.ended_before_abort += 1;
            }
            // Refused when it reached the planner after the abort.
            _ => {
                let message = outcome["message"].as_str().unwrap_or_default();
                assert!(message.contains("aborted before it began"), "{}", context());
                assert_eq!(started.status.code(), Some(1), "{}", context());
                tally.refused_before_start += 1;
            }
        }
        // The slide is home (start waits for it after a cycle's end; a refused start never
        // moved it): any contact from now on would be one after the abort said done.
        let motion_states = wait_planner_idle(&mut client, truth);
        let contacts_after = truth.poll().expect("ground truth").contacts;
        assert_eq!(
            contacts_after,
            contacts_at_done,
            "pair {pair} ({delay}): {} contact(s) after abort said done ({said}); motion after \
             the abort: {motion_states}; the truth before and after the first of them:\n{}",
            contacts_after - contacts_at_done,
            truth_around_contact(truth.kept(), contacts_at_done)
        );
        tally.contacts_before_abort += contacts_at_done - contacts_at_start;
        if contacts_after > contacts_at_start {
            place(cell); // the part was struck before the abort: a new one, as an operator would
        }
    }
    tally
}

fn place(cell: &Cell) {
    let out = cell.supervisor(&["place", "--offset-mm", "15", "--angle-deg", "30"]);
    assert_eq!(out.status.code(), Some(0), "{}", describe(&out));
}

/// The kept truth around the first contact after `contacts` had been counted, a line a
/// sample, for a failing pair to show what met.
fn truth_around_contact(kept: &[GroundTruth], contacts: u64) -> String {
    let Some(at) = kept.iter().position(|t| t.contacts > contacts) else {
        return "(no kept sample counts it)".into();
    };
    let line = |t: &GroundTruth| {
        format!(
            "  t {:.4} s #{} slide {:+.6} m {:+.4} m/s | part ({:+.6}, {:+.6}) m {:.4} m/s | table {:.3} rad/s | force {:.1} N, contacts {}",
            t.time_ns as f64 * 1e-9, t.sequence, t.slide_position_m, t.slide_velocity_m_per_s, t.part_x_m,
            t.part_y_m, t.part_speed_m_per_s, t.table_velocity_rad_per_s, t.contact_force_n, t.contacts
        )
    };
    kept[at.saturating_sub(30)..(at + 10).min(kept.len())].iter().map(line).collect::<Vec<_>>().join("\n")
}

/// Waits until the planner is idle and motion stands still (read in-process: a `status`
/// process a poll would cost more than the pair), reading the truth meanwhile so that its
/// queue keeps every sample. Returns motion's states on the way, each with its plant time.
fn wait_planner_idle(client: &mut CellClient, truth: &mut Truth) -> String {
    let deadline = Instant::now() + Duration::from_secs(30);
    let mut states = Vec::new();
    loop {
        truth.poll();
        let s = client.poll_status().unwrap();
        if let Some(m) = s.motion {
            let state = AxisState::from_code(m.state).map_or("?", AxisState::describe);
            if states.last().is_none_or(|(last, _): &(&str, u64)| *last != state) {
                states.push((state, m.last_sample_time_ns));
            }
        }
        let idle = planner_idle(&s);
        let standstill =
            s.motion.is_some_and(|m| AxisState::from_code(m.state) == Some(AxisState::Standstill));
        if idle && standstill {
            let at = |(state, ns): &(&str, u64)| format!("{state} at {:.4} s", *ns as f64 * 1e-9);
            return states.iter().map(at).collect::<Vec<_>>().join(", ");
        }
        assert!(Instant::now() < deadline, "the cell did not come to idle: {s:?}");
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn planner_idle(s: &cell_client::client::CellStatus) -> bool {
    s.planner.is_some_and(|p| PlannerPhase::from_code(p.phase) == Some(PlannerPhase::Idle))
}

/// Waits until the plant's clock is `after` past `start_ns`, or the cycle is over (the clock
/// moved on and the planner is idle again: a cycle shorter than the one measured). Where
/// the abort lands is all this decides; the verdict is the truth's, in plant time.
fn wait_for_plant_time(client: &mut CellClient, truth: &mut Truth, start_ns: u64, after: Duration) {
    let target_ns = start_ns + after.as_nanos() as u64;
    let deadline = Instant::now() + Duration::from_secs(60);
    loop {
        let now_ns = truth.poll().map_or(0, |t| t.time_ns);
        if now_ns >= target_ns {
            return;
        }
        if now_ns > start_ns && planner_idle(&client.poll_status().unwrap()) {
            return;
        }
        assert!(Instant::now() < deadline, "the plant's clock stayed at {now_ns} ns, short of {target_ns}");
        std::thread::sleep(Duration::from_millis(1));
    }
}

/// The pairs on a new cell whose configuration holds `toml` (its clock), tallied; the aborts
/// `step` apart in wall time, or (None) spread over the plant time of one whole cycle there.
fn pairs_on(toml: &str, clock: &str, step: Option<Duration>) -> Tally {
    let mut cell = Cell::new(toml);
    let out = cell.supervisor(&["up", "--detach", "--json"]);
    assert_eq!(out.status.code(), Some(0), "{}", describe(&out));
    wait_all_up(&cell);
    let mut truth = cell.ground_truth();
    let spread = step.map_or_else(
        || {
            place(&cell);
            let out = cell.supervisor(&["start", "--json"]);
            assert_eq!(out.status.code(), Some(0), "{}", describe(&out));
            let cycle_s = start_outcome(&out)["cycle_time_s"].as_f64().expect("the cycle's plant time");
            Spread::Plant(Duration::from_secs_f64(cycle_s) / PAIRS as u32)
        },
        Spread::Wall,
    );
    let started = Instant::now();
    let tally = run_pairs(&mut cell, &mut truth, spread);
    eprintln!("{clock}, aborts {spread:?} apart: {tally:?}, {:.1} s", started.elapsed().as_secs_f64());
    tally
}

#[test]
fn an_abort_after_a_start_in_real_time_stops_it_before_any_strike_after_it() {
    let tally = pairs_on("", "real time", Some(REALTIME_STEP));
    // Both orders of arrival are exercised: refused before it began, and stopped running.
    assert!(tally.refused_before_start > 0 && tally.stopped_running > 0, "{tally:?}");
}

#[test]
fn an_abort_after_a_start_in_lockstep_stops_it_before_any_strike_after_it() {
    let tally = pairs_on("clock = \"lockstep\"\n", "lockstep", None);
    // The aborts span the whole cycle, whatever the speed: many come after strikes have begun.
    assert!(tally.stopped_running > 0 && tally.contacts_before_abort > 0, "{tally:?}");
}
