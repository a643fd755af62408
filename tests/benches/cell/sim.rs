//! Section 3, simulation speed: simulated seconds per wall second of a whole lockstep cycle through
//! all four processes (`supervisor run --fast --json`: `plant_time_s` / `wall_time_s` of its
//! `cycle_done`), of the same cycle on the in-process lab (`cell_lab::Lab`, no IPC; the same
//! strikes and simulated time, checked), and of the plant alone, stepped in this process.

use std::time::Instant;

use cell_lab::{start_request, Lab, Plant, PlantInputs};
use cell_shared::config::CellConfig;
use cell_shared::messages::CycleEventKind;
use cell_tests::{cycle_done, json_lines, Cell};
use nalgebra::Vector2;

use crate::report::Report;
use crate::Options;

/// Periods of `plant` per wall second while it is commanded to hold still (torque on).
fn plant_periods_per_s(mut plant: Plant, periods: u32) -> f64 {
    let hold = PlantInputs::torque_on(0.0, 0.0);
    let t = Instant::now();
    for _ in 0..periods {
        plant.step_period(Some(&hold));
        std::hint::black_box(plant.sample());
    }
    periods as f64 / t.elapsed().as_secs_f64()
}

/// One cycle on the lab from `config`'s start: strikes, how it ended, simulated seconds (from
/// the cycle's acceptance to its end, as `cycle_done` counts them) and wall seconds.
fn lab_cycle(config: &CellConfig) -> (u32, String, f64, f64) {
    let mut lab = Lab::new(config);
    let mut strikes = 0;
    let (mut accepted_ns, mut done_ns) = (0, 0);
    let t = Instant::now();
    let end = lab.run_cycle(&start_request(config), 2_000_000, |event, _| match event.event_kind() {
        Some(CycleEventKind::Strike) => strikes += 1,
        Some(CycleEventKind::Accepted) => accepted_ns = event.plant_time_ns,
        Some(CycleEventKind::Done) => done_ns = event.plant_time_ns,
        _ => {}
    });
    let wall_s = t.elapsed().as_secs_f64();
    let end = end.map_or("still running".to_string(), |e| e.describe().to_string());
    (strikes, end, done_ns.saturating_sub(accepted_ns) as f64 * 1e-9, wall_s)
}

/// The figures this section showed before the lockstep barrier and the plant's reuse of
/// its patch friction (issue 14; BENCHMARKS.md of commit 48c02a6), for comparison.
const BEFORE: &str = "Before (commit 48c02a6): lockstep cycle through the 4 processes 8.9–9.4× \
                      (each period paid two blocking wake-ups); plant alone 136× resting, 5.2× sliding.";

pub fn run(opts: &Options, report: &mut Report) {
    let cycles = opts.pick(3, 1);
    report.section(
        "3. Simulation speed",
        &format!(
            "Simulated seconds per wall second. Lockstep cycle: `supervisor run --fast --json` from the \
             default 20 mm start ({cycles} run(s), seeds 1..), plant-sim, motion, planner and supervisor \
             as separate processes, the plant stepping once motion and the planner have answered each \
             sample (the participants poll, yielding the CPU, instead of blocking). Lab cycle: the same \
             seed on `cell_lab::Lab` (plant, axis and planner stepped together in this process, no \
             IPC): the same cycle, so its strikes and simulated time must equal the daemons'. Plant \
             alone: `plant_sim::Plant` stepped in this process (no IPC), the part resting on the \
             table, and sliding and spinning after a strike (low friction keeps it sliding). {BEFORE}"
        ),
    );
    let mut rows = Vec::new();
    for seed in 1..=cycles {
        let cell = Cell::new("");
        let out = cell.supervisor(&["--set", &format!("plant.seed={seed}"), "run", "--fast", "--json"]);
        let lines = json_lines(&out);
        let done = cycle_done(&lines);
        let plant_s = done["plant_time_s"].as_f64().unwrap_or(f64::NAN);
        let wall_s = done["wall_time_s"].as_f64().unwrap_or(f64::NAN);
        let mut config = cell.config();
        config.plant.seed = seed;
        let (strikes, _, lab_plant_s, lab_wall_s) = lab_cycle(&config);
        let same = done["strikes"] == strikes && (plant_s - lab_plant_s).abs() < 1e-9;
        rows.push(vec![
            format!("seed {seed}: {} strikes, {}", done["strikes"], done["end"].as_str().unwrap_or("?")),
            format!("{plant_s:.3}"),
            format!("{wall_s:.2}"),
            format!("{:.1}", plant_s / wall_s),
            format!("{lab_wall_s:.2}"),
            format!("{:.1}", lab_plant_s / lab_wall_s),
            if same { "yes".into() } else { format!("no: {strikes} strikes, {lab_plant_s:.3} s") },
        ]);
    }
    report.table(
        &[
            "cycle",
            "simulated s",
            "4 processes: wall s",
            "simulated s per wall s",
            "lab: wall s",
            "simulated s per wall s",
            "lab's cycle the same",
        ],
        &rows,
    );

    let config = CellConfig::default();
    let period_s = config.servo_period_s();
    let periods = opts.pick(20_000, 3_000);
    let resting = plant_periods_per_s(Plant::new(&config), periods);
    let mut sliding_config = config.clone();
    sliding_config.plant.friction_kinetic = 0.01;
    sliding_config.plant.friction_static = 0.01;
    let mut sliding = Plant::new(&sliding_config);
    sliding.set_part_motion(Vector2::new(0.1, 0.0), 1.0);
    let sliding = plant_periods_per_s(sliding, periods / 20);
    let mut rows = Vec::new();
    for (what, rate, n) in [
        ("plant alone, part resting", resting, periods),
        ("plant alone, part sliding", sliding, periods / 20),
    ] {
        let simulated = n as f64 * period_s;
        rows.push(vec![
            format!("{what} ({} sub-steps per period)", config.plant.substeps),
            format!("{simulated:.1}"),
            format!("{:.2}", n as f64 / rate),
            format!("{:.1}", rate * period_s),
        ]);
    }
    report.table(&["what", "simulated s", "wall s", "simulated s per wall s"], &rows);
}
