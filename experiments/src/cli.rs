//! Command line of `experiment` (run as `supervisor experiment`, which hands over to it).

use std::path::PathBuf;

use clap::{Parser, Subcommand};
use supervisor::cli::{finite, float_in, CellArgs};

#[derive(Parser)]
#[command(
    version,
    about = "Experiments on the in-process lockstep cell, written to a run folder",
    after_help = "Exit codes: 0 done, the run folder written · 2 bad usage or value · 6 internal error; \
                  with `envelope --daemons` also those of `supervisor run`"
)]
pub struct Cli {
    #[command(flatten)]
    pub cell: CellArgs,
    #[command(subcommand)]
    pub which: ExperimentKind,
    /// Folder the run folder is created in (default: `supervisor.runs_dir`).
    #[arg(long, global = true)]
    pub out: Option<PathBuf>,
}

#[derive(Subcommand)]
pub enum ExperimentKind {
    /// The paper's baseline (position planning at constant velocity) and the strike at
    /// constant velocity, at 500/1000/2000 mm/min, beside energy balance (paper Figs. 2–9).
    Paper {
        /// Initial offset for every run, in mm (plant.initial_offset_m's range).
        #[arg(long, default_value_t = 2.0, allow_negative_numbers = true, value_parser = finite)]
        offset_mm: f64,
    },
    /// Strikes to tolerance per strategy over seeded scatter, beside an informed planner's
    /// estimate (not a bound).
    Montecarlo {
        #[arg(long, default_value_t = 200, allow_negative_numbers = true)]
        runs: u32,
        /// Relative error of the planner's initial friction guess (0.3: 30 % too high).
        #[arg(long, default_value_t = 0.0, allow_negative_numbers = true, value_parser = float_in(-0.9, 5.0))]
        friction_bias: f64,
    },
    /// Parts the cell was not tuned for: each run's truth (part, friction, restitution,
    /// start, calibration) drawn from an envelope, the cell's priors apart from it.
    Envelope {
        #[arg(long, default_value_t = 200, allow_negative_numbers = true)]
        runs: u32,
        /// First run's seed (run k uses seed + k).
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Run the same draws through the four daemons (lockstep), one after another.
        #[arg(long)]
        daemons: bool,
        /// Leave these effects of a real cell out of the truth (comma-separated): the same
        /// seeds on a plant that lacks them, to see what each costs.
        #[arg(long, value_enum, value_delimiter = ',')]
        without: Vec<crate::envelope::Effect>,
    },
}
