//! One function per subcommand. Each returns the process exit code or a [`CliError`].
//!
//! - [`options`]: the configuration a command runs with (`--config`, `--set`, its options);
//! - `cycle`: `run` and `start`, which follow a cycle to its end;
//! - `cell`: `up`, `down`, `status` and `watch`;
//! - `requests`: `abort`, `reset` and `place`, which a daemon answers;
//! - `records`: `runs` and `config`;
//! - `replay`: a recorded lockstep cycle run again and compared;
//! - [`experiment`]: handed over to the `experiment` binary.

use cell_shared::exit;

use crate::cli::CellArgs;
use crate::daemons;
use crate::{CliError, CliResult};

mod cell;
mod cycle;
pub mod options;
mod records;
mod replay;
mod requests;
mod running;

pub use cell::{down, status, up, watch};
pub use cycle::{cycle_on_new_daemons, run, start};
pub use options::{load_config, OptionOverride};
pub use records::{config_check, config_default, runs_list, runs_show};
pub use replay::replay;
pub use requests::{control, place};

/// `experiment …`: hands over to the `experiment` binary beside this one (crate
/// `cell-experiments`, which links the in-process cell this binary does not), with this
/// command's cell options and the arguments as given. Returns only when it cannot start it.
pub fn experiment(cell: &CellArgs, args: &[std::ffi::OsString]) -> CliResult {
    use std::os::unix::process::CommandExt;
    let binary = daemons::binary_path("experiment")?;
    let error = std::process::Command::new(&binary)
        .arg0("supervisor experiment")
        .args(cell.to_args())
        .args(args)
        .exec();
    Err(CliError::new(exit::INTERNAL, format!("cannot run {}: {error}", binary.display())))
}
