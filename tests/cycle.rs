//! Whole positioning cycles through all four real processes over iceoryx2.

use std::time::Duration;

use cell_shared::messages::GroundTruth;
use cell_tests::processes::{error_stop_by_a_stall, StallCounters};
use cell_tests::{cycle_done, describe, json_lines, Cell};

/// `supervisor run --fast --json` from the default 20 mm: centred, checked against the
/// simulator's truth, within the strike budget.
#[test]
fn lockstep_run_centres_the_part() {
    let cell = Cell::new("");
    let out = cell.supervisor(&["run", "--fast", "--json"]);
    assert_eq!(out.status.code(), Some(0), "{}", describe(&out));
    let lines = json_lines(&out);
    let done = cycle_done(&lines);
    assert_eq!(done["converged"], true, "{done}");
    assert_eq!(done["strategy"], "adaptive");
    let strikes = done["strikes"].as_u64().unwrap();
    assert!((4..=8).contains(&strikes), "{strikes} strikes");
    let truth_um = done["true_offset_um"].as_f64().unwrap();
    assert!(truth_um < 2.5, "true offset {truth_um} µm");
    let measured_um = done["final_offset_um"].as_f64().unwrap();
    assert!((measured_um - truth_um).abs() < 0.5, "measured {measured_um} vs true {truth_um}");
    // One strike line per strike, numbered 1..n, each starting where the last ended.
    let strike_lines: Vec<_> = lines.iter().filter(|v| v["event"] == "strike").collect();
    assert_eq!(strike_lines.len() as u64, strikes);
    // The probe's line passes 20 µm off the axis, unknown to the cell
    // (`plant.probe_line_offset_m`): a quarter turn at 20 mm reads about 0.5 % long.
    assert!((strike_lines[0]["offset_before_um"].as_f64().unwrap() - 20_000.0).abs() < 150.0);
    for (k, pair) in strike_lines.windows(2).enumerate() {
        assert_eq!(pair[0]["strike"].as_u64(), Some(k as u64 + 1));
        assert_eq!(pair[0]["offset_after_um"], pair[1]["offset_before_um"]);
    }
}

/// A residual below what the slowest strike (120 mm/min) would move: `adaptive` pushes it
/// instead, through the four processes, and lands inside a 1 µm tolerance by the truth.
#[test]
fn a_small_residual_is_pushed_not_struck() {
    let cell = Cell::new("[plant]\ninitial_offset_m = 3e-6\n");
    let out = cell.supervisor(&["run", "--fast", "--json", "--set", "planner.tolerance_um=1.0"]);
    assert_eq!(out.status.code(), Some(0), "{}", describe(&out));
    let lines = json_lines(&out);
    let done = cycle_done(&lines);
    assert_eq!(done["converged"], true, "{done}");
    let impulses: Vec<_> = lines.iter().filter(|v| v["event"] == "strike").collect();
    assert_eq!(impulses.len(), 1, "one push: {impulses:?}");
    assert_eq!(impulses[0]["mode"], "push");
    let truth_um = done["true_offset_um"].as_f64().unwrap();
    assert!(truth_um < 1.0, "true offset {truth_um} µm");
}

/// A ±2 mm probe through the four processes: a part 4 mm out (two thirds of the turn at the
/// end stops) is measured from the rest and centred; one put down 20 mm out ends the next
/// cycle naming the probe's range and where the part would be measured, nothing struck.
#[test]
fn a_narrow_probe_measures_the_arc_it_reads_and_names_its_range_beyond() {
    let cell = Cell::new(
        "[axes]\nprobe_range_min_m = -0.002\nprobe_range_max_m = 0.002\n[plant]\ninitial_offset_m = 0.004\n",
    );
    let up = cell.supervisor(&["up", "--detach", "--fast"]);
    assert_eq!(up.status.code(), Some(0), "{}", describe(&up));
    let out = cell.supervisor(&["start", "--json"]);
    assert_eq!(out.status.code(), Some(0), "{}", describe(&out));
    let lines = json_lines(&out);
    let first = lines.iter().find(|v| v["event"] == "strike").expect("a strike");
    let before_um = first["offset_before_um"].as_f64().unwrap();
    assert!((before_um - 4000.0).abs() < 5.0, "first measurement {before_um} µm of 4000 µm");
    assert!(cycle_done(&lines)["true_offset_um"].as_f64().unwrap() < 2.5, "{}", describe(&out));
    let place = cell.supervisor(&["place", "--offset-mm", "20"]);
    assert_eq!(place.status.code(), Some(0), "{}", describe(&place));
    let out = cell.supervisor(&["start"]);
    assert_eq!(out.status.code(), Some(1), "{}", describe(&out));
    let text = String::from_utf8_lossy(&out.stdout);
    for needed in
        ["beyond what the probe can measure", "[-2.000, +2.000] mm", "within 5.00", "nothing measured"]
    {
        assert!(text.contains(needed), "{needed}: {}", describe(&out));
    }
    assert!(!text.contains("strike ") && !text.contains("NaN"), "{}", describe(&out));
    let down = cell.supervisor(&["down"]);
    assert_eq!(down.status.code(), Some(0), "{}", describe(&down));
}

/// Daemons up, a cycle started by the CLI, and the result compared with ground truth read
/// by the test itself.
#[test]
fn daemon_cycle_agrees_with_ground_truth() {
    let cell = Cell::new("");
    let up = cell.supervisor(&["up", "--detach", "--fast"]);
    assert_eq!(up.status.code(), Some(0), "{}", describe(&up));
    let mut truth = cell.ground_truth();
    let out = cell.supervisor(&["start", "--json"]);
    assert_eq!(out.status.code(), Some(0), "{}", describe(&out));
    let lines = json_lines(&out);
    let done = cycle_done(&lines);
    let observed = truth.latest(Duration::from_secs(2)).expect("ground truth flows");
    let observed_um = observed.offset_m() * 1e6;
    assert!(observed_um < 2.5, "truth says {observed_um} µm");
    assert!((done["true_offset_um"].as_f64().unwrap() - observed_um).abs() < 0.01, "{done} vs {observed_um}");
    assert!((done["final_offset_um"].as_f64().unwrap() - observed_um).abs() < 0.5);
    assert!(observed.contacts >= 4, "{} contacts", observed.contacts);
    let down = cell.supervisor(&["down"]);
    assert_eq!(down.status.code(), Some(0), "{}", describe(&down));
}

/// The paper's baseline at 2000 mm/min limit-cycles: no convergence within the strike
/// limit, the offset swinging in the hundreds of micrometres. Scatter off: with it, the
/// cycle is a random walk that now and then lands inside the tolerance by chance (3 of 60
/// strikes in `supervisor experiment paper`), which would make this test a lottery.
#[test]
fn constant_velocity_limit_cycles() {
    let cell = Cell::new("");
    let out = cell.supervisor(&[
        "run",
        "--fast",
        "--json",
        "--set",
        "planner.strategy=constant",
        "--set",
        "planner.constant_velocity_m_per_s=0.03333333333333333",
    ]);
    assert_eq!(out.status.code(), Some(1), "{}", describe(&out));
    let lines = json_lines(&out);
    let done = cycle_done(&lines);
    assert_eq!(done["converged"], false);
    assert_eq!(done["end"], "strike limit reached", "{done}");
    let strikes: Vec<f64> = lines
        .iter()
        .filter(|v| v["event"] == "strike")
        .map(|v| v["offset_after_um"].as_f64().unwrap())
        .collect();
    assert_eq!(strikes.len() as u64, done["strikes"].as_u64().unwrap());
    // The last six strikes: nowhere near the tolerance, swinging with a limit cycle's size.
    // (Which orbit it settles on depends on the measurement noise, so only its scale is fixed.)
    let tail = &strikes[strikes.len() - 6..];
    let (low, high) = tail.iter().fold((f64::MAX, 0.0f64), |(l, h), &o| (l.min(o), h.max(o)));
    assert!(low > 25.0, "limit cycle offsets {tail:?} come near the tolerance");
    assert!((100.0..1500.0).contains(&high), "limit cycle offsets {tail:?}");
}

/// Abort while the slide is cruising into the part: the slide stops short of it, the cycle
/// ends as aborted, and motion returns to standstill.
#[test]
fn abort_mid_strike_stops_the_slide() {
    // A long strike run-up (0.5 s at the strike velocity) so the abort lands mid-strike.
    let mut cell = Cell::new("[motion]\nstrike_settle_s = 0.5\n");
    let up = cell.supervisor(&["up", "--detach"]);
    assert_eq!(up.status.code(), Some(0), "{}", describe(&up));
    let mut truth = cell.ground_truth();
    // The approach moves at ≤ 50 mm/s; above 70 mm/s the slide is in the strike. This VM's
    // own stalls can latch error-stop before the strike (the cycle then ends on its own):
    // such a cycle is reset and started again, at most twice.
    // (Read before the start: a status request between the strike and the abort would delay it.)
    let counters = StallCounters::read(&cell);
    let mut attempts = 0;
    let (start, striking) = loop {
        attempts += 1;
        let start = cell.spawn_supervisor(&["start", "--json"]);
        if let Some(t) = truth.wait_for(Duration::from_secs(20), |t| t.slide_velocity_m_per_s > 0.07) {
            break (start, t);
        }
        let ended = cell.wait_supervisor(start, Duration::from_secs(10));
        assert!(attempts < 3, "the strike never began in three cycles: {}", describe(&ended));
        eprintln!("a cycle ended before its strike on its own: {}", describe(&ended));
        let reset = cell.supervisor(&["reset"]);
        assert_eq!(reset.status.code(), Some(0), "{}", describe(&reset));
        std::thread::sleep(Duration::from_secs(3));
        let place = cell.supervisor(&["place", "--offset-mm", "20", "--angle-deg", "0"]);
        assert_eq!(place.status.code(), Some(0), "{}", describe(&place));
    };
    assert_eq!(striking.contacts, 0);
    let abort = cell.supervisor(&["abort", "--json"]);
    assert_eq!(abort.status.code(), Some(0), "{}", describe(&abort));
    let stopped = truth
        .wait_for(Duration::from_secs(2), |t| t.slide_velocity_m_per_s.abs() < 1e-4)
        .expect("the slide stopped");
    assert_eq!(stopped.contacts, 0, "the aborted strike hit the part");
    // The part's edge is at -50 mm; the slide stopped short of it.
    assert!(stopped.slide_position_m < -0.0501, "slide at {}", stopped.slide_position_m);
    let started = cell.wait_supervisor(start, Duration::from_secs(10));
    assert_eq!(started.status.code(), Some(1), "{}", describe(&started));
    let lines = json_lines(&started);
    assert_eq!(cycle_done(&lines)["end"], "aborted");
    // A stall of this VM after the abort may still latch error-stop (the slide was already
    // judged stopped short of the part above); any other fault is the abort's own doing.
    match error_stop_by_a_stall(&cell, &counters) {
        Ok(Some(stall)) => {
            eprintln!("motion latched error-stop after the abort on this VM's own stall: {stall}")
        }
        Ok(None) => {
            let status = cell.supervisor(&["status", "--json"]);
            let state = json_lines(&status)[0]["motion"]["state"].as_str().unwrap_or("?").to_string();
            assert!(state == "retract" || state == "standstill", "motion is {state}");
        }
        Err(fault) => panic!("{fault}"),
    }
}

/// Abort while the table turns at a strike's speed (on the fly, the slide on its way to the
/// part): both axes stop in a controlled way, by the simulator's truth. The table slows no
/// harder than its acceleration limit to rest and stays there; the slide stops without
/// touching the part and goes home; the cycle ends as aborted.
#[test]
fn abort_while_the_table_turns_stops_both_axes() {
    let mut cell = Cell::new("");
    let limit_rad_per_s2 = cell.config().axes.table_max_acceleration_rad_per_s2;
    let up = cell.supervisor(&["up", "--detach"]);
    assert_eq!(up.status.code(), Some(0), "{}", describe(&up));
    let mut truth = cell.ground_truth();
    let rate = |a: &GroundTruth, b: &GroundTruth| {
        (b.table_angle_rad - a.table_angle_rad) / (b.time_ns.saturating_sub(a.time_ns).max(1) as f64 * 1e-9)
    };
    let counters = StallCounters::read(&cell);
    let start = cell.spawn_supervisor(&["start", "--json"]);
    // From 20 mm the first strike's table turns at 5.9 rad/s (it measured at π).
    let mut last: Option<GroundTruth> = None;
    let fast = truth
        .wait_for(Duration::from_secs(20), |t| {
            let fast = last.is_some_and(|l| rate(&l, t) > 4.5);
            last = Some(*t);
            fast
        })
        .expect("the table came to the strike's speed");
    let abort = cell.supervisor(&["abort", "--json"]);
    assert_eq!(abort.status.code(), Some(0), "{}", describe(&abort));
    // Follow the table to rest: never slowed harder than its limit (5 % for differencing the
    // truth's angle over the periods a reader sees). A rate is the mean over the interval
    // between two samples the reader got, so it is taken at the interval's middle.
    let (mut prev, mut hardest) = (None::<(f64, f64)>, 0.0f64);
    let mut before = fast;
    let rest = truth
        .wait_for(Duration::from_secs(3), |t| {
            let r = rate(&before, t);
            let middle_s = (before.time_ns + t.time_ns) as f64 * 0.5e-9;
            if let Some((prev_middle_s, pr)) = prev {
                let dt = middle_s - prev_middle_s;
                if dt > 0.0 {
                    hardest = hardest.max((pr - r) / dt);
                }
            }
            prev = Some((middle_s, r));
            before = *t;
            r.abs() < 1e-3
        })
        .expect("the table came to rest");
    assert!(hardest <= 1.05 * limit_rad_per_s2, "slowed at {hardest} rad/s² (limit {limit_rad_per_s2})");
    assert!(
        rest.time_ns - fast.time_ns < 1_500_000_000,
        "the table took {} ns to stop",
        rest.time_ns - fast.time_ns
    );
    let home_m = cell.config().axes.slide_home_m;
    let home = truth.wait_for(Duration::from_secs(5), |t| {
        (t.slide_position_m - home_m).abs() < 1e-4 && t.slide_velocity_m_per_s.abs() < 1e-4
    });
    // A stall of this VM may latch error-stop on the way home: the slide then stops where
    // it is (by the truth), still without touching the part.
    let home = match (home, error_stop_by_a_stall(&cell, &counters)) {
        (Some(home), _) => home,
        (None, Ok(Some(stall))) => {
            eprintln!("motion latched error-stop on the way home on this VM's own stall: {stall}");
            truth
                .wait_for(Duration::from_secs(2), |t| t.slide_velocity_m_per_s.abs() < 1e-4)
                .expect("the slide stopped")
        }
        (None, Ok(None)) => panic!("the slide did not go home, and motion is not in error-stop"),
        (None, Err(fault)) => panic!("the slide did not go home: {fault}"),
    };
    assert_eq!(home.contacts, fast.contacts, "the aborted strike touched the part");
    // And the table stays at rest.
    std::thread::sleep(Duration::from_millis(500));
    let later = truth.latest(Duration::from_secs(1)).expect("ground truth");
    assert!((later.table_angle_rad - home.table_angle_rad).abs() < 1e-3, "the table turned again");
    let started = cell.wait_supervisor(start, Duration::from_secs(10));
    assert_eq!(cycle_done(&json_lines(&started))["end"], "aborted", "{}", describe(&started));
}

/// `experiment envelope --daemons`: the same draws (truth apart from belief: other parts,
/// friction laws, priors and calibration) through the four processes as on the in-process
/// cell, and the same result run for run (verdict, end, strikes, final true offset), by the
/// simulator's ground truth.
#[test]
fn the_envelope_through_the_daemons_agrees_with_the_in_process_cell() {
    let cell = Cell::new("");
    let out_dir = std::env::temp_dir().join(format!("{}-envelope", cell.prefix));
    let out_arg = out_dir.display().to_string();
    let verdicts = |daemons: bool| -> Vec<String> {
        let mut args =
            vec!["--json", "experiment", "envelope", "--runs", "2", "--seed", "5", "--out", &out_arg];
        if daemons {
            args.push("--daemons");
        }
        let out = cell.supervisor(&args);
        assert_eq!(out.status.code(), Some(0), "{}", describe(&out));
        let lines = json_lines(&out);
        let done = lines.iter().find(|l| l["event"] == "experiment_done").expect("experiment_done");
        let folder = done["folder"].as_str().expect("folder");
        let csv = std::fs::read_to_string(std::path::Path::new(folder).join("runs.csv")).unwrap();
        csv.lines().skip(1).map(str::to_string).collect()
    };
    let in_process = verdicts(false);
    let on_daemons = verdicts(true);
    let _ = std::fs::remove_dir_all(&out_dir);
    let verdicts: Vec<String> =
        in_process.iter().map(|row| row.split(',').take(2).collect::<Vec<_>>().join(",")).collect();
    assert_eq!(verdicts, ["5,centred", "6,centred"]);
    // The lockstep barrier: the same cycles, strikes and final offsets included.
    assert_eq!(on_daemons, in_process);
}
