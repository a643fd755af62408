//! What every experiment does with its runs: cycles in parallel, run folders, files.

use std::path::{Path, PathBuf};

use cell_client::{CliError, CliResult};
use cell_shared::config::CellConfig;
use cell_shared::exit;
use cell_shared::messages::Strategy;

/// The most periods one experiment cycle may take.
pub const MAX_PERIODS: u64 = 2_000_000;

pub fn run_folder(base: &Path, kind: &str) -> CliResult<PathBuf> {
    cell_client::run_id::create_experiment_folder(base, kind).map_err(|e| {
        CliError::new(exit::INTERNAL, format!("cannot create a run folder in {}: {e}", base.display()))
    })
}

pub fn write(dir: &Path, file: &str, text: &str) -> CliResult<()> {
    cell_runtime::daemon::write_atomically(&dir.join(file), text).map_err(|e| {
        CliError::new(
            exit::INTERNAL,
            format!("cannot write {}: {e} (is the disk full?)", dir.join(file).display()),
        )
    })
}

/// `config` with another strategy and whatever else `edit` changes.
pub fn with(config: &CellConfig, strategy: Strategy, edit: impl FnOnce(&mut CellConfig)) -> CellConfig {
    let mut c = config.clone();
    c.planner.strategy = strategy;
    edit(&mut c);
    c
}

pub fn percentile<T: Copy>(sorted: &[T], q: f64) -> T {
    sorted[((q * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len()) - 1]
}

/// `--runs` of an experiment: 1 to 100 000.
pub fn check_runs(runs: u32) -> CliResult<()> {
    match (1..=100_000).contains(&runs) {
        true => Ok(()),
        false => {
            Err(CliError::new(exit::USAGE, format!("--runs {runs} is not allowed: must be in 1..=100000")))
        }
    }
}

/// Maps over the items on every core (cycles are independent and deterministic).
pub fn parallel_map<T: Sync, R: Send>(items: &[T], f: impl Fn(&T) -> R + Sync) -> Vec<R> {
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
