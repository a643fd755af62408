//! `supervisor experiment`: the paper's comparisons and Monte Carlo statistics, run on the
//! in-process lockstep cell ([`sim`]), written to a run folder with tables and plots.

pub mod envelope;
pub mod paper;
mod random;
pub mod sim;
pub mod svg;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use cell_shared::config::CellConfig;
use cell_shared::exit;
use cell_shared::messages::Strategy;
use cell_models::contact_travel::capped_strike_travel_m;
use cell_models::strike_model::StrikeModel;
use serde_json::json;

use crate::output::Printer;
use crate::{CliError, CliResult};
use envelope::{Envelope, EnvelopeRun};
pub use paper::paper;
use random::Lcg;
use sim::{run_cycle, CycleResult};

const MAX_PERIODS: u64 = 2_000_000;

/// The experiments' run folders are named `KIND-<unix seconds>`.
pub const KINDS: [&str; 3] = ["paper", "montecarlo", "envelope"];

/// The experiment a run folder holds, by its name.
pub fn kind_of_folder(name: &str) -> Option<&'static str> {
    KINDS.iter().copied().find(|k| {
        name.strip_prefix(k)
            .and_then(|rest| rest.strip_prefix('-'))
            .is_some_and(|stamp| !stamp.is_empty() && stamp.chars().all(|c| c.is_ascii_digit()))
    })
}

fn run_folder(base: &Path, name: &str) -> CliResult<PathBuf> {
    let stamp =
        std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0);
    let dir = base.join(format!("{name}-{stamp}"));
    std::fs::create_dir_all(&dir).map_err(|e| {
        CliError::new(exit::INTERNAL, format!("cannot create run folder {}: {e}", dir.display()))
    })?;
    Ok(dir)
}

fn write(dir: &Path, file: &str, text: &str) -> CliResult<()> {
    cell_runtime::daemon::write_atomically(&dir.join(file), text).map_err(|e| {
        CliError::new(
            exit::INTERNAL,
            format!("cannot write {}: {e} (is the disk full?)", dir.join(file).display()),
        )
    })
}

fn with(config: &CellConfig, strategy: Strategy, edit: impl FnOnce(&mut CellConfig)) -> CellConfig {
    let mut c = config.clone();
    c.planner.strategy = strategy;
    edit(&mut c);
    c
}

/// How [`informed_planner_strikes`] counts, for the tables that show it.
pub const INFORMED_ESTIMATE_METHOD: &str = "Informed-planner estimate: an estimate, not a bound. The capped \
     strikes at the truth's mean reach (Coulomb, Stribeck and viscous friction and the travel during the \
     contact, head-on), the final strike, and one correction per strike while the residual, each strike off by \
     the friction and restitution scatter (drawn from the experiment's own seeded source, not the plant's), \
     exceeds the tolerance; a residual below the slowest strike's travel takes one push. A run may need fewer: \
     its own draws differ, and on the fly a strike meets the part turning toward the tip and moves it further \
     than head-on.";

/// Strikes a perfectly informed planner is expected to need for this start and scatter (see
/// [`INFORMED_ESTIMATE_METHOD`]). Not a bound: the scatter it draws is not the run's, and a
/// strike on the fly can move the part further than the head-on reach it counts with; no
/// bound is to be had from Gaussian scatter anyway (a strike on a low draw of friction goes
/// arbitrarily far). The reach is the truth's whole friction law and contact
/// ([`capped_strike_travel_m`]): eq. 7 alone says 6.45 mm for the default part where it
/// moves 6.27 mm, and counts one capped strike too few from 18.9 mm.
fn informed_planner_strikes(config: &CellConfig, seed: u64) -> usize {
    let p = &config.plant;
    let smallest_strike_m = cell_lab::smallest_strike_distance_m(config);
    let capped_distance = capped_strike_travel_m(&StrikeModel::plant_truth(config));
    let capped = (p.initial_offset_m / capped_distance).floor() as usize;
    let mut residual = p.initial_offset_m - capped as f64 * capped_distance;
    // A strike's travel goes with v_p²/μ: the friction's scatter, and twice the part
    // speed's (v_p ∝ 1 + ε).
    let sigma = (p.friction_scatter.powi(2)
        + (2.0 * p.restitution_scatter * p.restitution / (1.0 + p.restitution)).powi(2))
    .sqrt();
    let mut rng = Lcg::new(seed);
    let mut strikes = capped + 1;
    loop {
        residual *= sigma * rng.normal().abs();
        if residual < config.tolerance_m() || strikes > 50 {
            return strikes;
        }
        strikes += 1;
        if residual < smallest_strike_m {
            return strikes;
        }
    }
}

fn percentile<T: Copy>(sorted: &[T], q: f64) -> T {
    sorted[((q * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len()) - 1]
}

/// `--runs` of an experiment: 1 to 100 000.
fn check_runs(runs: u32) -> CliResult<()> {
    match (1..=100_000).contains(&runs) {
        true => Ok(()),
        false => {
            Err(CliError::new(exit::USAGE, format!("--runs {runs} is not allowed: must be in 1..=100000")))
        }
    }
}

/// N lockstep cycles per strategy over seeded scatter (and start angles).
pub fn montecarlo(
    config: &CellConfig,
    runs: u32,
    friction_bias: f64,
    out: &Path,
    printer: &Printer,
) -> CliResult {
    check_runs(runs)?;
    let strategies = [Strategy::Adaptive, Strategy::EnergyEq13, Strategy::EnergyEq15];
    let configs: Vec<CellConfig> = (1..=runs as u64)
        .map(|seed| {
            let mut c = config.clone();
            c.plant.seed = seed;
            c.plant.initial_angle_rad = (seed as f64 * 2.399963).rem_euclid(core::f64::consts::TAU);
            c.planner.friction_kinetic *= 1.0 + friction_bias;
            c.planner.friction_static *= 1.0 + friction_bias;
            c
        })
        .collect();
    let mut table = String::from("| strategy | runs | reached tolerance | median strikes | p90 | max | mean |\n|---|---|---|---|---|---|---|\n");
    let mut csv = String::from("strategy,seed,strikes_to_tolerance,end,final_true_offset_um\n");
    let mut summary = Vec::new();
    let mut notes = String::new();
    for strategy in strategies {
        let results: Vec<CycleResult> =
            parallel_map(&configs, |c| run_cycle(&with(c, strategy, |_| {}), MAX_PERIODS));
        let mut counts = Vec::new();
        for (c, r) in configs.iter().zip(&results) {
            let n = r.strikes_to_tolerance();
            let _ = writeln!(
                csv,
                "{},{},{},{},{:.4}",
                strategy.describe(),
                c.plant.seed,
                n.map_or("".into(), |n| n.to_string()),
                r.end.describe(),
                r.final_true_offset_m * 1e6
            );
            if let Some(n) = n {
                counts.push(n);
            }
        }
        counts.sort_unstable();
        let pushes: usize = results.iter().map(|r| r.strikes.iter().filter(|s| s.pushed).count()).sum();
        if pushes > 0 {
            let runs_pushing = results.iter().filter(|r| r.strikes.iter().any(|s| s.pushed)).count();
            let _ = writeln!(
                notes,
                "{}: {pushes} slow pushes (residual below the slowest strike's reach) in {runs_pushing} of {runs} runs.",
                strategy.describe()
            );
        }
        let row = stats_row(strategy.describe(), runs as usize, &counts);
        table.push_str(&row.0);
        summary.push(
            json!({"strategy": strategy.describe(), "reached": counts.len(), "median": row.1, "p90": row.2}),
        );
    }
    let mut estimates: Vec<usize> =
        configs.iter().map(|c| informed_planner_strikes(c, c.plant.seed)).collect();
    estimates.sort_unstable();
    table.push_str(&stats_row("informed-planner estimate (perfect knowledge)", runs as usize, &estimates).0);
    table.push('\n');
    table.push_str(&notes);
    let _ = writeln!(table, "{INFORMED_ESTIMATE_METHOD}");
    let dir = run_folder(out, "montecarlo")?;
    write(&dir, "runs.csv", &csv)?;
    let bias = if friction_bias != 0.0 {
        format!(" Planner's initial friction guess off by {:+.0} %.", friction_bias * 100.0)
    } else {
        String::new()
    };
    write(
        &dir,
        "summary.md",
        &format!("# Monte Carlo: strikes to tolerance\n\n{runs} seeded runs per strategy, default scatter (σμ {} %, σε {} %), start {} mm, tolerance {} µm.{bias}\n\n{table}",
            config.plant.friction_scatter * 100.0, config.plant.restitution_scatter * 100.0,
            config.plant.initial_offset_m * 1e3, config.tolerance_m() * 1e6),
    )?;
    printer.emit(
        json!({"event": "experiment_done", "experiment": "montecarlo", "folder": dir, "strategies": summary}),
        || format!("{table}\nwritten to {}", dir.display()),
    );
    Ok(exit::OK)
}

fn stats_row(name: &str, runs: usize, sorted: &[usize]) -> (String, usize, usize) {
    if sorted.is_empty() {
        return (format!("| {name} | {runs} | 0 | – | – | – | – |\n"), 0, 0);
    }
    let median = percentile(sorted, 0.5);
    let p90 = percentile(sorted, 0.9);
    let mean = sorted.iter().sum::<usize>() as f64 / sorted.len() as f64;
    (
        format!(
            "| {name} | {runs} | {} | {median} | {p90} | {} | {mean:.2} |\n",
            sorted.len(),
            sorted[sorted.len() - 1]
        ),
        median,
        p90,
    )
}

/// Maps over the items on every core (cycles are independent and deterministic).
fn parallel_map<T: Sync, R: Send>(items: &[T], f: impl Fn(&T) -> R + Sync) -> Vec<R> {
    let workers = std::thread::available_parallelism().map_or(1, |n| n.get()).min(items.len().max(1));
    let chunk = items.len().div_ceil(workers);
    std::thread::scope(|scope| {
        let handles: Vec<_> = items
            .chunks(chunk.max(1))
            .map(|part| scope.spawn(|| part.iter().map(&f).collect::<Vec<R>>()))
            .collect();
        handles.into_iter().flat_map(|h| h.join().expect("experiment worker")).collect()
    })
}

/// `experiment envelope`: `runs` draws of truth and belief from the envelope, each run one
/// cycle on the in-process cell, judged by the truth.
pub fn envelope(
    config: &CellConfig,
    runs: u32,
    seed: u64,
    daemons: bool,
    out: &Path,
    printer: &Printer,
) -> CliResult {
    check_runs(runs)?;
    let e = Envelope::default();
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
        let summary = crate::commands::cycle_on_new_daemons(&c, &quiet)?;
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

    fn without_scatter(offset_m: f64) -> CellConfig {
        let set = [
            format!("plant.initial_offset_m={offset_m}"),
            "plant.friction_scatter=0".into(),
            "plant.restitution_scatter=0".into(),
        ];
        CellConfig::from_toml_with_overrides("", &set).unwrap()
    }

    #[test]
    fn the_informed_estimate_counts_capped_strikes_at_the_truths_reach() {
        // The default part's capped strike moves it 6.27 mm: 20 mm and 18.9 mm both take
        // three capped strikes and a final one (eq. 7's 6.45 mm would count two for 18.9).
        assert_eq!(informed_planner_strikes(&without_scatter(20e-3), 1), 4);
        assert_eq!(informed_planner_strikes(&without_scatter(18.9e-3), 1), 4);
        assert_eq!(informed_planner_strikes(&without_scatter(18.7e-3), 1), 3);
    }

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
