//! Whether the cell's daemons are up, for the commands that need them.

use std::time::Duration;

use cell_shared::exit;

use crate::daemons;
use crate::{CliError, CliResult};

pub(super) const READY_TIMEOUT: Duration = Duration::from_secs(20);

/// The cell's daemons the node registry does not list as alive.
pub(super) fn missing_daemons(prefix: &str) -> Vec<&'static str> {
    let alive = daemons::alive_nodes(prefix);
    daemons::CELL_DAEMONS.iter().copied().filter(|r| !alive.iter().any(|n| n.role == *r)).collect()
}

/// Fails with NOT_RUNNING unless all three daemons are alive on the prefix. A cell another
/// user runs is invisible to this one (iceoryx2 0.10 keeps a cell's shared memory and node
/// files owner-only); its state folder, owned by that user, tells it apart from a cell that
/// is not running.
pub(super) fn require_up(prefix: &str) -> CliResult<()> {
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
