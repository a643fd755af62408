//! `experiment envelope`: the envelope's draws of truth and belief, each one cycle, in
//! process or through the four daemons, judged by the truth.

use std::path::Path;

use cell_client::output::Printer;
use cell_client::{CliError, CliResult};
use cell_shared::config::CellConfig;
use cell_shared::exit;
use serde_json::json;

use crate::batch::{check_runs, parallel_map, run_folder, write, MAX_PERIODS};
use crate::envelope::{self, Envelope, EnvelopeRun};
use crate::informed::{informed_planner_strikes, INFORMED_ESTIMATE_METHOD};
use crate::sim::run_cycle;

/// `experiment envelope`: `runs` draws of truth and belief from the envelope, each run one
/// cycle on the in-process cell, judged by the truth.
pub fn envelope(
    config: &CellConfig,
    (runs, seed): (u32, u64),
    daemons: bool,
    without: &[envelope::Effect],
    out: &Path,
    printer: &Printer,
) -> CliResult {
    check_runs(runs)?;
    let e = Envelope { without: envelope::EffectsOff::of(without), ..Envelope::default() };
    let cell = e.cell(config);
    cell.validate().map_err(|err| {
        CliError::new(exit::USAGE, format!("the envelope's axes do not fit this configuration: {err}"))
    })?;
    let seeds: Vec<u64> = (0..runs as u64).map(|k| seed.wrapping_add(k)).collect();
    let dir = run_folder(out, "envelope")?;
    let results = if daemons {
        envelope_on_daemons(&e, &cell, &seeds, &dir, printer)?
    } else {
        parallel_map(&seeds, |&s| {
            let c = e.draw(&cell, s);
            let (result, estimate) = (run_cycle(&c, MAX_PERIODS), informed_planner_strikes(&c, s));
            EnvelopeRun::in_process(s, c, &result, estimate)
        })
    };
    let (table, summary) = envelope::report(&results);
    write(&dir, "runs.csv", &envelope::runs_csv(&results))?;
    let text = format!(
        "# Envelope: parts the cell was not tuned for\n\n{runs} runs from seed {seed} {}, tolerance {} µm, \
         strategy {}.\n\nEnvelope: {}\n\n{table}\n{INFORMED_ESTIMATE_METHOD}\n",
        if daemons { "through the four daemons (lockstep)" } else { "on the in-process cell" },
        config.tolerance_m() * 1e6,
        config.planner.strategy.describe(),
        e.describe(&cell)
    );
    write(&dir, "summary.md", &text)?;
    printer.emit(
        json!({"event": "experiment_done", "experiment": "envelope", "folder": dir, "summary": summary}),
        || format!("{text}\nwritten to {}", dir.display()),
    );
    Ok(exit::OK)
}

/// The envelope's draws run one after another through the four daemons, each on a cell of
/// its own (its own prefix, the lockstep clock). The records of the runs that failed are
/// kept in `dir/records/seed-<seed>` (tens of MB each: the centred ones are removed).
fn envelope_on_daemons(
    e: &Envelope,
    cell: &CellConfig,
    seeds: &[u64],
    dir: &Path,
    printer: &Printer,
) -> CliResult<Vec<EnvelopeRun>> {
    let quiet = Printer::silent();
    let mut runs = Vec::with_capacity(seeds.len());
    for (k, &seed) in seeds.iter().enumerate() {
        let mut c = e.draw(cell, seed);
        c.cell.prefix = format!("env{seed}-{}", cell.cell.prefix);
        c.cell.prefix.truncate(32);
        c.cell.clock = cell_shared::config::ClockMode::Lockstep;
        let records = dir.join("records").join(format!("seed-{seed}"));
        c.supervisor.runs_dir = records.display().to_string();
        let summary = supervisor::commands::cycle_on_new_daemons(&c, &quiet)?;
        let estimate = informed_planner_strikes(&c, seed);
        let run = EnvelopeRun::on_daemons(seed, c, &summary, estimate);
        if run.verdict == envelope::Verdict::Centred {
            let _ = std::fs::remove_dir_all(&records);
            let _ = std::fs::remove_dir_all(cell_runtime::daemon::state_dir(&run.config.cell.prefix));
        }
        printer.progress(|| {
            format!("run {} of {}: seed {seed}: {}", k + 1, seeds.len(), run.verdict.describe())
        });
        runs.push(run);
    }
    Ok(runs)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_strike_motion_took_a_false_contact_for_does_not_put_the_pushes_short() {
        // Envelope draw 75 on the fly (a 0.11 kg part): motion reports a contact 0.5 mm short
        // of the part at 330 µm; taken for the contact's position it put both final pushes
        // short of the part, and the cycle ended "part stuck" 5.5 µm off.
        let e = Envelope::default();
        let c = e.draw(&e.cell(&CellConfig::default()), 75);
        let r = run_cycle(&c, MAX_PERIODS);
        assert_eq!(
            r.end,
            cell_shared::messages::CycleEnd::Converged,
            "{:.2} µm",
            r.final_true_offset_m * 1e6
        );
        assert!(r.final_true_offset_m < c.tolerance_m());
    }
}
