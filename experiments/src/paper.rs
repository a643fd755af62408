//! `experiment paper`: the paper's comparison (Mears & Kurfess 2007, Figs. 2–9) on the
//! in-process cell. Its baseline is "position planning actuation at constant velocity":
//! the slide drives at one velocity through the contact to where the part would be centred
//! and stops there, the part sliding on (`position-constant`). Beside it the cell's own
//! constant-velocity strike, which brakes on contact (`constant`), and the energy balance
//! (eq. 15, eq. 13, adaptive), all from the same start on the same cell: the paper's, whose
//! servo "allows the slider to act as a very large free impact mass".
//!
//! The baseline is judged with the paper's own measure: the off-centre distance over 80
//! actuations, and the band its limit cycle holds once the part has first been driven past
//! the axis, beside the sizes the paper reports.

use std::fmt::Write as _;
use std::path::Path;

use cell_client::output::Printer;
use cell_client::plot::{self as svg, Mark, Point, Series};
use cell_client::CliResult;
use cell_shared::config::CellConfig;
use cell_shared::exit;
use cell_shared::messages::Strategy;
use serde_json::json;

use crate::batch::{parallel_map, run_folder, with, write, MAX_PERIODS};
use crate::sim::{run_cycle, CycleResult};

/// The paper's constant velocities and the limit-cycle sizes it reports for them ("oscillates
/// near 70 µm", "around 110 µm", "around 1 mm").
pub const PAPER_VELOCITIES_MM_PER_MIN: [f64; 3] = [500.0, 1000.0, 2000.0];
pub const PAPER_LIMIT_CYCLE_UM: [f64; 3] = [70.0, 110.0, 1000.0];
/// The paper's figures run to 80 actuations, against a 2.5 µm tolerance.
pub const ACTUATIONS: u32 = 80;
pub const PAPER_TOLERANCE_M: f64 = 2.5e-6;
/// The paper's servo "allows the slider to act as a very large free impact mass": the
/// drive's velocity loop as stiff as a real drive's is (its loop acts on its encoder's
/// velocity at its 16 kHz cycle, through its current loop: `plant.drive_cycle_s`), about
/// 1e4 N·s/m, a 0.5 ms time constant on the 5.07 kg slide, 7.3 kg in a 0.8 kg part's
/// contact. An ideal loop could be ten times stiffer; a real one at 1e5 would put 80 N of
/// its encoder's quantisation into the force and ring. Used when the configuration leaves
/// `axes.slide_servo_gain_n_s_per_m` at 0.
pub const PAPER_SERVO_GAIN_N_S_PER_M: f64 = 1.0e4;
/// How a run moves the part.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Protocol {
    /// The paper's baseline (`position-constant`).
    PositionPlanning,
    /// The cell's strike at a constant velocity, braking on contact (`constant`).
    StrikeAndBrake,
    /// Velocity from the energy balance.
    EnergyBalance,
}

pub struct PaperRun {
    pub label: String,
    pub protocol: Protocol,
    pub velocity_mm_per_min: Option<f64>,
    pub result: CycleResult,
}

/// The cell the comparison runs on: the configuration (its drive a real one unless it says
/// otherwise), with the paper's stiff servo unless it sets one, and the start offset.
pub fn paper_cell(config: &CellConfig, offset_mm: f64) -> CellConfig {
    let mut c = config.clone();
    c.plant.initial_offset_m = offset_mm * 1e-3;
    if c.axes.slide_servo_gain_n_s_per_m == 0.0 {
        c.axes.slide_servo_gain_n_s_per_m = PAPER_SERVO_GAIN_N_S_PER_M;
    }
    c
}

/// Every run of the comparison, in the order the tables list them. The constant-velocity
/// protocols keep actuating for [`ACTUATIONS`] (the paper's cycle never converges, and the
/// measure is where it goes); the energy balance stops at the configured tolerance.
pub fn paper_runs(cell: &CellConfig) -> Vec<PaperRun> {
    let mut plans: Vec<(String, Protocol, Option<f64>, CellConfig)> = Vec::new();
    for (protocol, strategy) in [
        (Protocol::PositionPlanning, Strategy::PositionConstant),
        (Protocol::StrikeAndBrake, Strategy::Constant),
    ] {
        for mm_per_min in PAPER_VELOCITIES_MM_PER_MIN {
            let c = constant_velocity_cell(cell, strategy, mm_per_min);
            plans.push((
                format!("{} {mm_per_min} mm/min", strategy.describe()),
                protocol,
                Some(mm_per_min),
                c,
            ));
        }
    }
    for strategy in [Strategy::EnergyEq15, Strategy::EnergyEq13, Strategy::Adaptive] {
        let c = with(cell, strategy, |_| {});
        plans.push((strategy.describe().to_string(), Protocol::EnergyBalance, None, c));
    }
    let results = parallel_map(&plans, |(_, _, _, c)| run_cycle(c, MAX_PERIODS));
    plans
        .into_iter()
        .zip(results)
        .map(|((label, protocol, velocity_mm_per_min, _), result)| PaperRun {
            label,
            protocol,
            velocity_mm_per_min,
            result,
        })
        .collect()
}

/// A constant-velocity protocol's cell: [`ACTUATIONS`] of them, and a tolerance at the
/// encoder's resolution, which the probe does not resolve, so the planner never stops early.
fn constant_velocity_cell(cell: &CellConfig, strategy: Strategy, mm_per_min: f64) -> CellConfig {
    with(cell, strategy, |c| {
        c.planner.constant_velocity_m_per_s = mm_per_min / 60_000.0;
        c.planner.max_strikes = ACTUATIONS;
        c.planner.tolerance_um = None;
        c.planner.tolerance_m = c.axes.slide_encoder_resolution_m;
    })
}

/// The limit cycle by the truth: the off-centre distances after each actuation from the one
/// that first drove the part past the axis (the offset grew from one actuation to the next).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Band {
    pub first_actuation: usize,
    pub min_um: f64,
    pub median_um: f64,
    pub max_um: f64,
}

pub fn limit_cycle_band(r: &CycleResult) -> Option<Band> {
    let offsets: Vec<f64> = r.strikes.iter().map(|s| s.true_offset_m() * 1e6).collect();
    let first = (1..offsets.len()).find(|&i| offsets[i] > offsets[i - 1])?;
    let mut cycle = offsets[first..].to_vec();
    cycle.sort_by(f64::total_cmp);
    Some(Band {
        first_actuation: first + 1,
        min_um: cycle[0],
        median_um: cycle[cycle.len() / 2],
        max_um: cycle[cycle.len() - 1],
    })
}

/// Actuations that left the part within `tolerance_m` of the axis, by the truth.
pub fn entries_within(r: &CycleResult, tolerance_m: f64) -> usize {
    r.strikes.iter().filter(|s| s.true_offset_m() < tolerance_m).count()
}

fn strikes_csv(runs: &[PaperRun]) -> String {
    let mut csv = String::from(
        "run,strategy,strike,commanded_velocity_mm_per_min,measured_offset_before_um,measured_offset_after_um,true_offset_after_um,friction_estimate,restitution_estimate,slide_mass_estimate_kg,part_mass_estimate_kg\n",
    );
    for run in runs {
        let r = &run.result;
        for s in &r.strikes {
            let _ = writeln!(
                csv,
                "{},{},{},{:.3},{:.4},{:.4},{:.4},{:.5},{:.5},{:.4},{:.4}",
                run.label,
                r.strategy.describe(),
                s.number,
                s.commanded_velocity_m_per_s * 60_000.0,
                s.measured_offset_before_m * 1e6,
                s.measured_offset_after_m * 1e6,
                s.true_offset_m() * 1e6,
                s.friction_estimate,
                s.restitution_estimate,
                s.slide_mass_estimate_kg,
                s.part_mass_estimate_kg
            );
        }
    }
    csv
}

/// Offset-over-actuations series (measured, as the paper plots it) or polar ones (the true
/// path in the table frame).
fn series(runs: &[&PaperRun], offset_mm: f64, polar: bool) -> Vec<Series> {
    runs.iter()
        .map(|run| {
            let r = &run.result;
            let start = if polar { (r.start_m.0 * 1e6, r.start_m.1 * 1e6) } else { (0.0, offset_mm * 1e3) };
            let after = r.strikes.iter().map(|s| match polar {
                true => (s.true_x_m * 1e6, s.true_y_m * 1e6, Mark::after(s.pushed)),
                false => (s.number as f64, s.measured_offset_after_m * 1e6, Mark::after(s.pushed)),
            });
            let points = std::iter::once((start.0, start.1, Mark::Start))
                .chain(after)
                .map(|(x, y, mark)| Point { x, y, mark })
                .collect();
            Series { label: run.label.clone(), points }
        })
        .collect()
}

/// One protocol's pair of figures: `offset-<name>.svg` and `polar-<name>.svg`.
fn figures(
    dir: &Path,
    runs: &[PaperRun],
    figure: &Figure,
    cell: &CellConfig,
    offset_mm: f64,
) -> CliResult<()> {
    let chosen: Vec<&PaperRun> = runs.iter().filter(|r| r.protocol == figure.protocol).collect();
    let from = format!("from {offset_mm} mm, the same simulated cell and start for every run");
    let tolerance_um = PAPER_TOLERANCE_M * 1e6;
    write(
        dir,
        &format!("offset-{}.svg", figure.name),
        &svg::offset_chart(
            &format!(
                "{}: off-centre distance after each actuation (paper {})",
                figure.title, figure.offset_figs
            ),
            &format!("measured, {from}"),
            &series(&chosen, offset_mm, false),
            tolerance_um,
        ),
    )?;
    write(
        dir,
        &format!("polar-{}.svg", figure.name),
        &svg::polar_chart(
            &format!("{}: part path in the table frame (paper {})", figure.title, figure.polar_figs),
            &format!("true position after each actuation, {from}; one panel per run"),
            &series(&chosen, offset_mm, true),
            tolerance_um,
            cell.axes.probe_angle_rad,
        ),
    )
}

struct Figure {
    protocol: Protocol,
    name: &'static str,
    title: &'static str,
    offset_figs: &'static str,
    polar_figs: &'static str,
}

const FIGURES: [Figure; 3] = [
    Figure {
        protocol: Protocol::PositionPlanning,
        name: "position-constant",
        title: "Position planning at constant velocity",
        offset_figs: "Figs. 3, 6, 7",
        polar_figs: "Figs. 2, 4, 5",
    },
    Figure {
        protocol: Protocol::StrikeAndBrake,
        name: "constant",
        title: "Strike at constant velocity, braking on contact",
        offset_figs: "cf. Figs. 3, 6, 7",
        polar_figs: "cf. Figs. 2, 4, 5",
    },
    Figure {
        protocol: Protocol::EnergyBalance,
        name: "energy",
        title: "Energy balance",
        offset_figs: "Fig. 9",
        polar_figs: "Fig. 8",
    },
];

/// The summary's table: the constant-velocity protocols' bands beside the paper's sizes,
/// then the energy balance's cycles.
fn table(runs: &[PaperRun], tolerance_m: f64) -> String {
    let mut t = format!(
        "| run | actuations | ended | limit cycle from | band min–max (µm) | median (µm) | paper (µm) | within {:.1} µm |\n|---|---|---|---|---|---|---|---|\n",
        PAPER_TOLERANCE_M * 1e6
    );
    for run in runs.iter().filter(|r| r.protocol != Protocol::EnergyBalance) {
        let paper = run
            .velocity_mm_per_min
            .and_then(|v| PAPER_VELOCITIES_MM_PER_MIN.iter().position(|p| *p == v))
            .map_or("–".to_string(), |i| format!("≈ {}", PAPER_LIMIT_CYCLE_UM[i]));
        let r = &run.result;
        let (from, band, median) = match limit_cycle_band(r) {
            Some(b) => (
                b.first_actuation.to_string(),
                format!("{:.1}–{:.1}", b.min_um, b.max_um),
                format!("{:.1}", b.median_um),
            ),
            None => ("never crossed".to_string(), "–".to_string(), "–".to_string()),
        };
        let within = entries_within(r, PAPER_TOLERANCE_M);
        let ended = match r.motion_reason {
            Some(reason) => format!("{}: {}", r.end.describe(), reason.describe()),
            None => r.end.describe().to_string(),
        };
        let _ = writeln!(
            t,
            "| {} | {} | {ended} | {from} | {band} | {median} | {paper} | {within} |",
            run.label,
            r.strikes.len()
        );
    }
    let _ = writeln!(
        t,
        "\n| run | impulses | result | final true offset (µm) | effective slide mass, part mass the identifier believes (kg) |\n|---|---|---|---|---|"
    );
    for run in runs.iter().filter(|r| r.protocol == Protocol::EnergyBalance) {
        let r = &run.result;
        let mass = r.strikes.last().map_or("–".to_string(), |s| {
            format!("{:.1}, {:.3}", s.slide_mass_estimate_kg, s.part_mass_estimate_kg)
        });
        let _ = writeln!(
            t,
            "| {} | {} | {} | {:.3} | {mass} |",
            run.label,
            r.strikes.len(),
            r.end.describe(),
            r.final_true_offset_m * 1e6
        );
    }
    let _ =
        writeln!(t, "\nThe energy balance stops at the configured tolerance ({:.1} µm).", tolerance_m * 1e6);
    t
}

pub fn paper(config: &CellConfig, offset_mm: f64, out: &Path, printer: &Printer) -> CliResult {
    let cell = paper_cell(config, offset_mm);
    let runs = paper_runs(&cell);
    let dir = run_folder(out, "paper")?;
    for figure in &FIGURES {
        figures(&dir, &runs, figure, &cell, offset_mm)?;
    }
    write(&dir, "strikes.csv", &strikes_csv(&runs))?;
    let table = table(&runs, config.tolerance_m());
    let servo = cell.axes.slide_servo_gain_n_s_per_m;
    write(
        &dir,
        "summary.md",
        &format!(
            "# Paper experiment\n\nStart {offset_mm} mm off-centre. Limit cycles by the simulator's truth, \
             from the first actuation that drove the part past the axis; the paper's sizes are where its \
             cycle \"oscillates\". The slide's drive has a velocity-loop gain of {servo} N·s/m \
             (axes.slide_servo_gain_n_s_per_m; {} kg slide).\n\n{table}",
            cell.true_slide_mass_kg()
        ),
    )?;
    let baseline: Vec<_> = runs
        .iter()
        .filter(|r| r.protocol == Protocol::PositionPlanning)
        .map(|r| {
            let band = limit_cycle_band(&r.result);
            json!({
                "velocity_mm_per_min": r.velocity_mm_per_min,
                "actuations": r.result.strikes.len(),
                "band_min_um": band.map(|b| b.min_um),
                "band_median_um": band.map(|b| b.median_um),
                "band_max_um": band.map(|b| b.max_um),
                "within_tolerance": entries_within(&r.result, PAPER_TOLERANCE_M),
            })
        })
        .collect();
    printer.emit(
        json!({"event": "experiment_done", "experiment": "paper", "folder": dir, "position_constant": baseline}),
        || format!("{table}\nwritten to {}", dir.display()),
    );
    Ok(exit::OK)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::StrikeRecord;
    use cell_shared::messages::CycleEnd;

    /// The paper's baseline on the paper's cell, from three seeds of the scatter: 80
    /// actuations, a limit cycle across the axis, and never within 2.5 µm of it by the truth.
    #[test]
    fn position_planning_never_enters_the_tolerance_in_80_actuations() {
        for seed in [1, 2, 3] {
            let mut config = CellConfig::default();
            config.plant.seed = seed;
            let cell = paper_cell(&config, 2.0);
            let plans: Vec<CellConfig> = PAPER_VELOCITIES_MM_PER_MIN
                .iter()
                .map(|&v| constant_velocity_cell(&cell, Strategy::PositionConstant, v))
                .collect();
            let results = parallel_map(&plans, |c| run_cycle(c, MAX_PERIODS));
            for (r, v) in results.iter().zip(PAPER_VELOCITIES_MM_PER_MIN) {
                assert_eq!(r.strikes.len(), ACTUATIONS as usize, "seed {seed}, {v} mm/min: {:?}", r.end);
                let band = limit_cycle_band(r).expect("the part was driven past the axis");
                assert_eq!(entries_within(r, PAPER_TOLERANCE_M), 0, "seed {seed}, {v} mm/min: {band:?}");
                assert!(band.min_um > PAPER_TOLERANCE_M * 1e6);
            }
            // The cycle grows with the velocity, as the paper's does.
            let medians: Vec<f64> = results.iter().map(|r| limit_cycle_band(r).unwrap().median_um).collect();
            assert!(medians[0] < medians[1] && medians[1] < medians[2], "seed {seed}: {medians:?}");
        }
    }

    /// On the paper's held slide `adaptive` learns from its strikes how heavy the slide acts
    /// in the contact, from a belief of the part 25 % light and its restitution 12 % low
    /// (a free slide's law would have it 5.07 kg, whatever the strikes said).
    #[test]
    fn adaptive_identifies_the_held_slides_effective_mass() {
        let mut config = CellConfig::default();
        config.plant.part_mass_kg = Some(config.part.mass_kg);
        config.part.mass_kg *= 0.75;
        config.planner.restitution = 0.75;
        let cell = paper_cell(&config, 2.0);
        let truth_kg =
            cell_models::strike_model::StrikeModel::plant_truth(&cell).impact().effective_slide_mass_kg();
        let prior_kg =
            cell_models::strike_model::StrikeModel::prior(&cell).impact().effective_slide_mass_kg();
        let r = run_cycle(&with(&cell, Strategy::Adaptive, |_| {}), MAX_PERIODS);
        assert_eq!(r.end, CycleEnd::Converged, "{:?}", r.end);
        let learnt_kg = r.strikes.last().expect("a strike").slide_mass_estimate_kg;
        println!(
            "effective slide mass: prior {prior_kg:.1} kg, learnt {learnt_kg:.1} kg, truth {truth_kg:.1} kg"
        );
        assert!((learnt_kg / truth_kg - 1.0).abs() < 0.25, "learnt {learnt_kg} kg, truth {truth_kg} kg");
        assert!(
            (learnt_kg - truth_kg).abs() < (prior_kg - truth_kg).abs(),
            "no closer than the prior {prior_kg}"
        );
    }

    #[test]
    fn the_band_starts_where_the_part_first_crossed_the_axis() {
        let strike = |number: u32, x_um: f64| StrikeRecord {
            number,
            pushed: false,
            commanded_velocity_m_per_s: 0.01,
            measured_offset_before_m: 0.0,
            measured_offset_after_m: x_um * 1e-6,
            true_x_m: x_um * 1e-6,
            true_y_m: 0.0,
            friction_estimate: 0.14,
            restitution_estimate: 0.85,
            slide_mass_estimate_kg: 5.07,
            part_mass_estimate_kg: 0.8,
        };
        let r = CycleResult {
            strategy: Strategy::PositionConstant,
            end: CycleEnd::StrikeLimit,
            motion_reason: None,
            strikes: [900.0, 100.0, 150.0, 60.0, 2.0].iter().zip(1..).map(|(&x, n)| strike(n, x)).collect(),
            start_m: (2e-3, 0.0),
            final_true_offset_m: 2e-6,
            tolerance_m: 2.5e-6,
            measured_roundness_m: f64::NAN,
            true_roundness_m: 0.0,
        };
        let band = limit_cycle_band(&r).unwrap();
        assert_eq!(band.first_actuation, 3);
        let close = |a: f64, b: f64| (a - b).abs() < 1e-9;
        assert!(
            close(band.min_um, 2.0) && close(band.median_um, 60.0) && close(band.max_um, 150.0),
            "{band:?}"
        );
        assert_eq!(entries_within(&r, 2.5e-6), 1);
    }
}
