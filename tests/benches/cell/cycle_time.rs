//! Section 6, cycle time: real-time cycles from the default 20 mm start through the four
//! processes (`supervisor run --json`: its `cycle_done`'s `plant_time_s`, phase times and
//! computed lower bound), on the fly (the default) beside the stopped mode, and the same
//! seeds in lockstep (`run --fast`), whose simulated time should agree.

use cell_tests::{cycle_done, json_lines, Cell};
use serde_json::Value;

use crate::report::Report;
use crate::Options;

/// One cycle's `cycle_done`.
fn cycle(mode: &str, seed: u64, fast: bool) -> Value {
    let cell = Cell::new("");
    let set_mode = format!("planner.mode={mode}");
    let set_seed = format!("plant.seed={seed}");
    let mut args = vec!["--set", &set_mode, "--set", &set_seed, "run", "--json"];
    if fast {
        args.push("--fast");
    }
    let out = cell.supervisor(&args);
    cycle_done(&json_lines(&out)).clone()
}

fn median(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
    }
}

fn seconds(v: &Value, key: &str) -> f64 {
    v[key].as_f64().unwrap_or(f64::NAN)
}

fn phases(v: &Value) -> String {
    let p = &v["phase_times_s"];
    let s = |k: &str| p[k].as_f64().unwrap_or(f64::NAN);
    format!(
        "{:.2} / {:.2} / {:.2} / {:.2} / {:.2}",
        s("measuring"),
        s("settling"),
        s("awaiting_angle"),
        s("approach"),
        s("striking")
    )
}

pub fn run(opts: &Options, report: &mut Report) {
    // Quick mode keeps one cycle of each clock alive; a stopped cycle would add 30 s of CI.
    let fly_runs = opts.pick(10, 1);
    let stopped_runs = opts.pick(3, 0);
    let stopped = match stopped_runs {
        0 => "none stopped (quick mode)".to_string(),
        n => format!("1..{n} stopped"),
    };
    report.section(
        "6. Cycle time",
        &format!(
            "`supervisor --set planner.mode=MODE --set plant.seed=N run --json` from the default 20 mm \
             start, real time (1 kHz, the four processes), seeds 1..{fly_runs} on the fly and \
             {stopped}; each run's `cycle_done`: `plant_time_s` (from the cycle's acceptance to its end), \
             the phase times (measuring / settling / awaiting the angle / approach / striking), and the \
             computed lower bound (`cycle_time_lower_bound_s`: the first strike's measurement or \
             approach, whichever is longer, a revolution at the strike table speed between strikes, \
             and a final whole-turn measurement (the one that tells form from offset), for the capped strikes plus one). The lockstep \
             column runs the same seed with `--fast`: the same cycle in simulated time, so it should \
             agree with the real-time one to the few periods real-time scheduling adds."
        ),
    );
    let mut rows = Vec::new();
    let mut medians = Vec::new();
    for (mode, runs) in [("on-the-fly", fly_runs), ("stopped", stopped_runs)] {
        if runs == 0 {
            continue;
        }
        let mut times = Vec::new();
        for seed in 1..=runs {
            let live = cycle(mode, seed, false);
            let lockstep = cycle(mode, seed, true);
            let t = seconds(&live, "plant_time_s");
            times.push(t);
            rows.push(vec![
                format!("{mode}, seed {seed}"),
                format!("{} strikes, {}", live["strikes"], live["end"].as_str().unwrap_or("?")),
                format!("{t:.2}"),
                format!("{:.2}", seconds(&live, "cycle_time_lower_bound_s")),
                phases(&live),
                format!("{:.2} ({} strikes)", seconds(&lockstep, "plant_time_s"), lockstep["strikes"]),
            ]);
        }
        medians.push(format!("{mode}: median {:.2} s over {runs} run(s)", median(&mut times)));
    }
    report.table(
        &[
            "run",
            "result",
            "cycle s (real time)",
            "lower bound s",
            "measuring / settling / awaiting angle / approach / striking s",
            "lockstep, same seed: s",
        ],
        &rows,
    );
    report.say(&format!("{}.\n", medians.join("; ")));
}
