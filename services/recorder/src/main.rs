//! `recorder`: the daemon that records every cycle of the cell (`recorder::keeper`).
//! Started by `supervisor up` and `run` with the other daemons, or by its own systemd unit.

use cell_runtime::process;
use cell_shared::config::CellConfig;
use recorder::keeper::RecorderError;

fn main() {
    cell_runtime::daemon::run_daemon(
        "recorder",
        "Records every cycle of the positioning cell to its runs folder",
        run,
    )
}

fn run(config: &CellConfig) -> Result<(), RecorderError> {
    let mut keeper = recorder::keeper::Keeper::open(config)?;
    process::notify_systemd("READY=1");
    tracing::info!(prefix = %config.cell.prefix, runs_dir = %config.supervisor.runs_dir, "recorder running");
    keeper.run()?;
    tracing::info!("recorder stopped");
    Ok(())
}
