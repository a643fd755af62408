//! An abort is never lost (issue 24): `start` and `abort` run as two CLIs, the abort sent
//! 0, 3, 6, … 297 ms after the start was asked for on a real-time cell, and on a lockstep
//! one at 100 steps over its own cycle's wall time (however fast it runs here). Whenever `abort` says done, the simulator's ground truth shows no contact of the tip
//! with the part after it, and the start that was asked for before it ends aborted
//! (refused before it began, or stopped). The verdict is the truth's contact count at the
//! plant time of the motion status `abort` was answered by, and again once the start's CLI
//! has exited and the cell is idle: no wall-clock race decides it (each pair waits for its
//! own ends, and the instants compared are plant time).

use std::process::Output;
use std::time::{Duration, Instant};

use cell_shared::messages::{AxisState, PlannerPhase};

use cell_tests::processes::wait_all_up;
use cell_tests::{describe, json_lines, Cell, Truth};
use serde_json::Value;
use supervisor::client::CellClient;

/// The pairs: in real time an abort every 3 ms from 0 to 297 ms after the start.
const PAIRS: u64 = 100;
const REALTIME_STEP: Duration = Duration::from_millis(3);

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

fn run_pairs(cell: &mut Cell, truth: &mut Truth, step: Duration) -> Tally {
    let mut tally = Tally::default();
    let mut client = CellClient::open(&cell.config()).unwrap();
    place(cell);
    for pair in 0..PAIRS {
        let delay = step * pair as u32;
        let contacts_at_start = truth.latest(Duration::from_secs(5)).expect("ground truth").contacts;
        let start = cell.spawn_supervisor(&["start", "--json"]);
        std::thread::sleep(delay);
        let abort = cell.supervisor(&["abort", "--json"]);
        assert_eq!(abort.status.code(), Some(0), "pair {pair} ({delay:?}): {}", describe(&abort));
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
        let context = || format!("pair {pair} ({delay:?}): abort said {said}; start: {}", describe(&started));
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
        wait_planner_idle(&mut client);
        let contacts_after = truth.poll().expect("ground truth").contacts;
        assert_eq!(
            contacts_after,
            contacts_at_done,
            "pair {pair} ({delay:?}): {} contact(s) after abort said done ({said})",
            contacts_after - contacts_at_done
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

/// Waits until the planner is idle and motion stands still (read in-process: a `status`
/// process a poll would cost more than the pair).
fn wait_planner_idle(client: &mut CellClient) {
    let deadline = Instant::now() + Duration::from_secs(30);
    loop {
        let s = client.poll_status().unwrap();
        let idle = s.planner.is_some_and(|p| PlannerPhase::from_code(p.phase) == Some(PlannerPhase::Idle));
        let standstill =
            s.motion.is_some_and(|m| AxisState::from_code(m.state) == Some(AxisState::Standstill));
        if idle && standstill {
            return;
        }
        assert!(Instant::now() < deadline, "the cell did not come to idle: {s:?}");
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// The pairs on a new cell whose configuration holds `toml` (its clock), tallied; the aborts
/// `step` apart, or (None) spread over the wall time of one whole `start` there.
fn pairs_on(toml: &str, clock: &str, step: Option<Duration>) -> Tally {
    let mut cell = Cell::new(toml);
    let out = cell.supervisor(&["up", "--detach", "--json"]);
    assert_eq!(out.status.code(), Some(0), "{}", describe(&out));
    wait_all_up(&cell);
    let mut truth = cell.ground_truth();
    let step = step.unwrap_or_else(|| {
        place(&cell);
        let started = Instant::now();
        let out = cell.supervisor(&["start", "--json"]);
        assert_eq!(out.status.code(), Some(0), "{}", describe(&out));
        started.elapsed() / PAIRS as u32
    });
    let tally = run_pairs(&mut cell, &mut truth, step);
    eprintln!("{clock}, aborts {step:?} apart: {tally:?}");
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
