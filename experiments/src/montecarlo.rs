//! `experiment montecarlo`: strikes to tolerance per strategy over seeded scatter.

use std::fmt::Write as _;
use std::path::Path;

use cell_client::output::Printer;
use cell_client::CliResult;
use cell_shared::config::CellConfig;
use cell_shared::exit;
use cell_shared::messages::Strategy;
use serde_json::json;

use crate::batch::{check_runs, parallel_map, percentile, run_folder, with, write, MAX_PERIODS};
use crate::informed::{informed_planner_strikes, INFORMED_ESTIMATE_METHOD};
use crate::sim::{run_cycle, CycleResult};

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
