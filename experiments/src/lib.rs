//! `supervisor experiment`: the paper's comparisons and Monte Carlo statistics, run on the
//! in-process lockstep cell ([`sim`]), written to a run folder with tables and plots. A
//! crate of its own, above the lab, so the operator's `supervisor` links none of the
//! services: it hands `experiment` over to this crate's binary.
//!
//! - [`paper`], [`montecarlo`], [`envelope_run`]: one module per experiment; [`envelope`]
//!   the envelope's draws and report; [`informed`] the informed planner's estimate;
//! - [`batch`]: cycles in parallel, run folders and their files.

pub mod batch;
pub mod cli;
pub mod envelope;
pub mod envelope_run;
pub mod informed;
pub mod montecarlo;
pub mod paper;
mod random;
pub mod sim;

use std::path::PathBuf;

use cell_client::output::Printer;
use cell_client::CliResult;
use supervisor::commands::{load_config, OptionOverride};

use cli::{Cli, ExperimentKind};

/// Runs the experiment `cli` names. Its run folder goes to `--out`, else to
/// `supervisor.runs_dir` with the run records (`runs list` names it an experiment).
pub fn run(cli: &Cli) -> CliResult {
    let printer = Printer::new(cli.cell.json);
    let options = match cli.which {
        ExperimentKind::Paper { offset_mm } => {
            vec![OptionOverride::new("--offset-mm", offset_mm, "plant.initial_offset_m", offset_mm * 1e-3)]
        }
        _ => vec![],
    };
    let config = load_config(&cli.cell, &options)?;
    let runs_dir = PathBuf::from(&config.supervisor.runs_dir);
    let out = cli.out.as_deref().unwrap_or(&runs_dir);
    match cli.which {
        ExperimentKind::Paper { offset_mm } => paper::paper(&config, offset_mm, out, &printer),
        ExperimentKind::Montecarlo { runs, friction_bias } => {
            montecarlo::montecarlo(&config, runs, friction_bias, out, &printer)
        }
        ExperimentKind::Envelope { runs, seed, daemons, ref without } => {
            envelope_run::envelope(&config, (runs, seed), daemons, without, out, &printer)
        }
    }
}
