//! The reason the cell is split into processes: a stalled, dead or CPU-hungry planner must
//! not disturb motion's servo loop. Real processes, real-time clock, during a cycle.

use std::time::{Duration, Instant};

use cell_tests::processes::signal;
use cell_tests::{describe, json_lines, Cell};
use serde_json::Value;

/// Motion's (periods, missed periods) and the status object, from `supervisor status --json`.
fn motion_counters(cell: &Cell) -> (u64, u64, Value) {
    let out = cell.supervisor(&["status", "--json"]);
    let status = json_lines(&out).remove(0);
    let motion = status["motion"].clone();
    (motion["periods"].as_u64().expect("motion reports"), motion["missed_periods"].as_u64().unwrap(), status)
}

/// Fraction of periods missed while `disturb` runs for `window`.
fn missed_fraction(cell: &Cell, window: Duration, disturb: impl FnOnce()) -> f64 {
    let (p0, m0, _) = motion_counters(cell);
    disturb();
    std::thread::sleep(window);
    let (p1, m1, _) = motion_counters(cell);
    assert!(p1 > p0 + 500, "motion stopped counting periods ({p0} -> {p1})");
    (m1 - m0) as f64 / (p1 - p0) as f64
}

/// Allowed missed-period fraction under a disturbance: twice the undisturbed fraction plus
/// five percent of periods. A servo that waited on the planner would miss ~100 % during the
/// stall; this VM misses ~1 % undisturbed because of its own scheduling noise, and one of its
/// occasional 40–100 ms stalls alone is 1–2.5 % of the 4 s windows (5.2 % of a 2 s window was
/// seen once with the planner stopped, 0 % baseline).
fn margin(baseline: f64) -> f64 {
    2.0 * baseline + 0.05
}

#[test]
fn planner_stall_kill_and_cpu_hog_leave_the_servo_alone() {
    // Alone: its baseline is the servo's timing with nothing else on the machine.
    let mut cell = Cell::alone("");
    let up = cell.supervisor(&["up", "--detach"]);
    assert_eq!(up.status.code(), Some(0), "{}", describe(&up));
    let start = cell.supervisor(&["start", "--detach"]);
    assert_eq!(start.status.code(), Some(0), "{}", describe(&start));
    let (_, _, status) = motion_counters(&cell);
    let planner_pid = status["planner"]["pid"].as_i64().expect("planner pid") as i32;

    let baseline = missed_fraction(&cell, Duration::from_secs(3), || {});
    let stalled = missed_fraction(&cell, Duration::from_secs(4), || signal(planner_pid, libc::SIGSTOP));
    signal(planner_pid, libc::SIGCONT);
    let hog = cell.spawn_daemon("burn-core");
    let hogged = missed_fraction(&cell, Duration::from_secs(3), || {});
    signal(hog as i32, libc::SIGKILL);
    let killed = missed_fraction(&cell, Duration::from_secs(4), || signal(planner_pid, libc::SIGKILL));
    eprintln!(
        "missed fraction: baseline {baseline:.4}, planner stopped {stalled:.4}, core burnt {hogged:.4}, planner killed {killed:.4}"
    );
    for (what, fraction) in [("stopped", stalled), ("core burnt", hogged), ("killed", killed)] {
        assert!(
            fraction <= margin(baseline),
            "planner {what}: {fraction:.4} of periods missed vs baseline {baseline:.4}"
        );
    }

    // Safe state: motion finishes whatever strike was under way and holds at standstill,
    // the slide at home and at rest, the part resting on the table.
    let deadline = Instant::now() + Duration::from_secs(25);
    let mut truth = cell.ground_truth();
    loop {
        let (_, _, status) = motion_counters(&cell);
        let state = status["motion"]["state"].as_str().unwrap().to_string();
        assert_ne!(state, "error-stop", "{status}");
        // A slide parked beside the part (on the fly) goes home once no impulse comes.
        let home = (status["motion"]["slide_position_mm"].as_f64().unwrap()
            - cell.config().axes.slide_home_m * 1e3)
            .abs()
            < 0.02;
        if state == "standstill" && home {
            assert!(status["planner"].is_null(), "the planner is dead: {status}");
            break;
        }
        assert!(Instant::now() < deadline, "motion never came to standstill: {status}");
        std::thread::sleep(Duration::from_millis(200));
    }
    let config = cell.config();
    let before = truth.latest(Duration::from_secs(1)).expect("truth");
    std::thread::sleep(Duration::from_millis(500));
    let after = truth.poll().unwrap();
    assert!(after.slide_velocity_m_per_s.abs() < 1e-6, "slide moving at {}", after.slide_velocity_m_per_s);
    assert!(
        (after.slide_position_m - config.axes.slide_home_m).abs() < 20e-6,
        "slide at {}",
        after.slide_position_m
    );
    assert!((after.offset_m() - before.offset_m()).abs() < 1e-9, "the part moved on the table");
}

fn wait_for_motion_state(cell: &Cell, wanted: &str, timeout: Duration) -> Value {
    let deadline = Instant::now() + timeout;
    loop {
        let (_, _, status) = motion_counters(cell);
        if status["motion"]["state"] == wanted {
            return status;
        }
        assert!(Instant::now() < deadline, "motion never reached {wanted}: {status}");
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// Resets until motion stands still. With a 3-period sensor watchdog this VM's own
/// multi-millisecond stalls can trip it again during the retract; each retry is a fresh
/// reset, and the test only needs the reset to work at all.
fn reset_until_standstill(cell: &Cell) -> Value {
    for _ in 0..5 {
        let reset = cell.supervisor(&["reset"]);
        assert_eq!(reset.status.code(), Some(0), "{}", describe(&reset));
        let deadline = Instant::now() + Duration::from_secs(5);
        while Instant::now() < deadline {
            let (_, _, status) = motion_counters(cell);
            match status["motion"]["state"].as_str() {
                Some("standstill") => return status,
                Some("error-stop") => break,
                _ => std::thread::sleep(Duration::from_millis(100)),
            }
        }
    }
    panic!("reset never brought motion to standstill");
}

/// Samples stop (the plant frozen with SIGSTOP): motion latches error-stop with the reason,
/// stays there when samples resume, and leaves it only on an explicit reset.
#[test]
fn sensor_loss_latches_error_stop_until_reset() {
    let cell = Cell::new("[motion]\nsensor_timeout_periods = 3\n");
    let up = cell.supervisor(&["up", "--detach"]);
    assert_eq!(up.status.code(), Some(0), "{}", describe(&up));
    // This VM can stall a few ms now and then; start from a clean standstill.
    let status = reset_until_standstill(&cell);
    let plant_pid = status["plant_sim"]["pid"].as_i64().unwrap() as i32;

    signal(plant_pid, libc::SIGSTOP);
    let status = wait_for_motion_state(&cell, "error-stop", Duration::from_secs(2));
    assert_eq!(status["motion"]["last_fault"], "sensor samples stopped");
    signal(plant_pid, libc::SIGCONT);
    std::thread::sleep(Duration::from_millis(500));
    let (_, _, status) = motion_counters(&cell);
    assert_eq!(status["motion"]["state"], "error-stop", "error-stop must latch: {status}");
    reset_until_standstill(&cell);
}
