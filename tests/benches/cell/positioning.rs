//! Section 4, positioning: strikes to tolerance per strategy from `supervisor experiment
//! montecarlo` (seeded scatter, the daemons' libraries stepped together in one process),
//! beside the strikes a perfectly informed planner is estimated to need for the same scatter; and
//! `supervisor experiment envelope`: parts the cell was not tuned for, judged by the truth.

use std::time::Instant;

use cell_tests::Cell;

use crate::report::Report;
use crate::Options;

pub fn run(opts: &Options, report: &mut Report) {
    let runs = opts.pick(100, 2);
    report.section(
        "4. Positioning",
        &format!(
            "`supervisor experiment montecarlo --runs {runs}`: from the default 20 mm start to the default \
             2.5 µm tolerance, default friction and restitution scatter, seeds 1..{runs} (start angles \
             spread with the seed). The last row is the informed-planner estimate for the same scatter \
             (capped strikes at the truth's mean reach + the final one + the corrections the scatter \
             forces, perfect knowledge): an estimate, not a bound."
        ),
    );
    let cell = Cell::new("");
    for mode in MODES {
        let t = Instant::now();
        let table =
            tables(&cell, &mode_args(mode, &["experiment", "montecarlo", "--runs", &runs.to_string()]));
        report.say(&format!(
            "`planner.mode = \"{mode}\"`:\n\n{table}\n\n({runs} runs per strategy in {:.0} s)\n",
            t.elapsed().as_secs_f64()
        ));
    }

    let runs = opts.pick(1000, 4);
    report.say(&format!(
        "**Envelope** — `supervisor experiment envelope --runs {runs}` (seeds 1..{runs}): each run's truth \
         drawn from the envelope the README states under \"Which parts the cell handles\" (part 0.1–5 kg, \
         20–60 mm, μk 0.05–0.35, ε 0.5–0.95, start up to 0.9 R, priors off by ±50 % / ±50 % / ±30 %, \
         radius ±0.2 mm and tip ±0.1 mm calibration errors), judged by the simulator's ground truth; \
         strikes beside each run's own informed-planner estimate (capped strikes at the truth's mean \
         reach, the final one and the corrections its scatter forces, with perfect knowledge: an \
         estimate, not a bound).\n"
    ));
    for mode in MODES {
        let t = Instant::now();
        let table = tables(&cell, &mode_args(mode, &["experiment", "envelope", "--runs", &runs.to_string()]));
        report.say(&format!(
            "`planner.mode = \"{mode}\"`:\n\n{table}\n\n({runs} runs in {:.0} s)\n",
            t.elapsed().as_secs_f64()
        ));
    }
}

/// Both ways of striking, the default first.
const MODES: [&str; 2] = ["on-the-fly", "stopped"];

/// `args` with the planner's mode set.
fn mode_args(mode: &str, args: &[&str]) -> Vec<String> {
    let mut all = vec!["--set".to_string(), format!("planner.mode={mode}")];
    all.extend(args.iter().map(|a| a.to_string()));
    all
}

/// Runs the supervisor and keeps what its report shows in tables (and the line above each).
fn tables(cell: &Cell, args: &[String]) -> String {
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let out = cell.supervisor(&args);
    assert_eq!(out.status.code(), Some(0), "{}", cell_tests::describe(&out));
    let text = String::from_utf8(out.stdout).expect("UTF-8 output");
    text.lines()
        .filter(|l| l.starts_with('|') || l.starts_with("Centred"))
        .map(|l| if l.starts_with("Centred") { format!("{l}\n") } else { l.to_string() })
        .collect::<Vec<_>>()
        .join("\n")
}
