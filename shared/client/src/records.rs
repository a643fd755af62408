//! The runs folder as its readers see it: each record's summary, the record list, the
//! recorder's last error, and the limits on what is read back. The recorder (crate
//! `recorder`) writes these; the supervisor, the experiments and any other reader read
//! them through here.

use std::path::Path;

use serde_json::Value;

use crate::run_id::INCOMPLETE;

/// The most a record's `summary.json` may hold when read back (a 1000-strike cycle's is
/// under 1 MiB).
pub const SUMMARY_MAX_BYTES: u64 = 16 << 20;
/// The most a record's `recording.mcap` may hold when read back (a lockstep cycle's is a
/// few MB).
pub const RECORDING_MAX_BYTES: u64 = 1 << 30;

/// Where the recorded cycle ran: only a cycle on daemons started for it (`run`) starts from
/// a state its record describes (configuration, seed, placement), so only it can be replayed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Origin {
    /// `run`: new daemons, one cycle.
    NewCell,
    /// `start`: a cell that was already up (its past is not in the record).
    RunningCell,
}

impl Origin {
    pub fn name(self) -> &'static str {
        match self {
            Origin::NewCell => "new cell",
            Origin::RunningCell => "running cell",
        }
    }
}

/// A record's `summary.json`, read back (a regular file of at most [`SUMMARY_MAX_BYTES`]).
pub fn read_summary(path: &Path) -> Result<Value, String> {
    let text = cell_shared::config::read_regular_text(path, SUMMARY_MAX_BYTES, "a run summary")?;
    serde_json::from_str(&text).map_err(|e| format!("not a run summary: {e}"))
}

/// One line per record in the runs folder, newest first: (folder name, summary or None if
/// incomplete).
pub fn list(runs_dir: &Path) -> std::io::Result<Vec<(String, Option<Value>)>> {
    let mut rows = Vec::new();
    if !runs_dir.exists() {
        return Ok(rows);
    }
    for entry in std::fs::read_dir(runs_dir)? {
        let entry = entry?;
        if !entry.file_type()?.is_dir() {
            continue;
        }
        let name = entry.file_name().to_string_lossy().to_string();
        let summary = if name.ends_with(INCOMPLETE) {
            None
        } else {
            read_summary(&entry.path().join("summary.json")).ok()
        };
        rows.push((name, summary));
    }
    rows.sort_by(|a, b| b.0.cmp(&a.0));
    Ok(rows)
}

/// Where the recorder leaves why it could not write its last record: `<cycle id>\n<why>`.
pub fn last_error_path(prefix: &str) -> std::path::PathBuf {
    cell_runtime::daemon::state_dir(prefix).join("recorder.last-error")
}

/// Why the recorder could not write cycle `id`'s record, if it said.
pub fn last_error(prefix: &str, id: u64) -> Option<String> {
    let text = std::fs::read_to_string(last_error_path(prefix)).ok()?;
    let (of, why) = text.split_once('\n')?;
    (of == id.to_string()).then(|| why.to_string())
}
