//! One function per subcommand. Each returns the process exit code or a [`CliError`].
//!
//! - [`options`]: the configuration a command runs with (`--config`, `--set`, its options);
//! - `cycle`: `run` and `start`, which follow a cycle to its end;
//! - `cell`: `up`, `down`, `status` and `watch`;
//! - `requests`: `abort`, `reset` and `place`, which a daemon answers;
//! - `records`: `runs` and `config`;
//! - `replay`: a recorded lockstep cycle run again and compared.

use std::time::Duration;

use cell_shared::exit;

use crate::cli::{CellArgs, ExperimentKind};
use crate::daemons;
use crate::output::Printer;
use crate::{CliError, CliResult};

mod cell;
mod cycle;
pub mod options;
mod records;
mod replay;
mod requests;

pub use cell::{down, status, up, watch};
pub use cycle::{cycle_on_new_daemons, run, start};
pub use options::{load_config, OptionOverride};
pub use records::{config_check, config_default, runs_list, runs_show};
pub use replay::replay;
pub use requests::{control, place};

const READY_TIMEOUT: Duration = Duration::from_secs(20);

/// The cell's daemons the node registry does not list as alive.
fn missing_daemons(prefix: &str) -> Vec<&'static str> {
    let alive = daemons::alive_nodes(prefix);
    daemons::CELL_DAEMONS.iter().copied().filter(|r| !alive.iter().any(|n| n.role == *r)).collect()
}

/// Fails with NOT_RUNNING unless all three daemons are alive on the prefix. A cell another
/// user runs is invisible to this one (iceoryx2 0.10 keeps a cell's shared memory and node
/// files owner-only); its state folder, owned by that user, tells it apart from a cell that
/// is not running.
fn require_up(prefix: &str) -> CliResult<()> {
    let missing = missing_daemons(prefix);
    if missing.is_empty() {
        return Ok(());
    }
    let message = match state_dir_owner(prefix).filter(|&uid| uid != current_uid()) {
        Some(uid) if missing.len() == daemons::CELL_DAEMONS.len() => format!(
            "cell '{prefix}' is not visible to you: its state folder {} belongs to uid {uid}, and the \
             cell's shared memory is owner-only (iceoryx2 0.10 has no group access). Run the \
             supervisor as that user (for the deployed cell: `sudo -u cell supervisor …`, see \
             deploy/README.md), or choose another `cell.prefix`",
            daemons::state_dir(prefix).display()
        ),
        _ => format!(
            "cell '{prefix}' is not running ({} missing); start it with `supervisor up`",
            missing.join(", ")
        ),
    };
    Err(CliError::new(exit::NOT_RUNNING, message))
}

fn state_dir_owner(prefix: &str) -> Option<u32> {
    use std::os::unix::fs::MetadataExt;
    std::fs::metadata(daemons::state_dir(prefix)).ok().map(|m| m.uid())
}

fn current_uid() -> u32 {
    // SAFETY: getuid cannot fail and touches no memory.
    unsafe { libc::getuid() }
}

/// `experiment paper` / `experiment montecarlo` on the in-process cell.
/// `experiment`: its run folder goes to `--out`, else to `supervisor.runs_dir` with the run
/// records (`runs list` names it an experiment).
pub fn experiment(cell: &CellArgs, which: &ExperimentKind, out: Option<&std::path::Path>) -> CliResult {
    let printer = Printer::new(cell.json);
    let options = match which {
        ExperimentKind::Paper { offset_mm } => {
            vec![OptionOverride::new("--offset-mm", offset_mm, "plant.initial_offset_m", offset_mm * 1e-3)]
        }
        _ => vec![],
    };
    let config = load_config(cell, &options)?;
    let runs_dir = std::path::PathBuf::from(&config.supervisor.runs_dir);
    let out = out.unwrap_or(&runs_dir);
    match which {
        ExperimentKind::Paper { offset_mm } => crate::experiment::paper(&config, *offset_mm, out, &printer),
        ExperimentKind::Montecarlo { runs, friction_bias } => {
            crate::experiment::montecarlo(&config, *runs, *friction_bias, out, &printer)
        }
        ExperimentKind::Envelope { runs, seed, daemons } => {
            crate::experiment::envelope(&config, *runs, *seed, *daemons, out, &printer)
        }
    }
}
