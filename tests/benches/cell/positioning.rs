//! Section 4, positioning: strikes to tolerance per strategy from `supervisor experiment
//! montecarlo` (seeded scatter, the daemons' libraries stepped together in one process),
//! beside the lower bound a perfectly informed planner needs for the same scatter.

use std::time::Instant;

use cell_tests::Cell;

use crate::report::Report;
use crate::Options;

pub fn run(opts: &Options, report: &mut Report) {
    let runs = opts.pick(100, 4);
    report.section(
        "4. Positioning",
        &format!(
            "`supervisor experiment montecarlo --runs {runs}`: from the default 20 mm start to the default \
             2.5 µm tolerance, default friction and restitution scatter, seeds 1..{runs} (start angles \
             spread with the seed). The last row is the experiment's lower bound for the same scatter \
             (capped strikes + the final one + the corrections the scatter forces, perfect knowledge)."
        ),
    );
    let cell = Cell::new("");
    let t = Instant::now();
    let out = cell.supervisor(&["experiment", "montecarlo", "--runs", &runs.to_string()]);
    assert_eq!(out.status.code(), Some(0), "{}", cell_tests::describe(&out));
    let table: Vec<&str> = std::str::from_utf8(&out.stdout)
        .expect("UTF-8 output")
        .lines()
        .filter(|l| l.starts_with('|'))
        .collect();
    report.say(&format!(
        "{}\n\n({runs} runs per strategy in {:.0} s)\n",
        table.join("\n"),
        t.elapsed().as_secs_f64()
    ));
}
