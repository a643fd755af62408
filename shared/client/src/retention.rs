//! How many cycle records stay in `supervisor.runs_dir`: the newest `keep_runs` of
//! converged cycles and the newest `keep_failed_runs` of failed or lost ones, and no more
//! than `keep_runs_max_bytes` in all (the oldest go first, converged before failed; the
//! newest record always stays). The recorder applies it after each record; experiments and
//! `.incomplete` folders are not its business.

use std::path::{Path, PathBuf};

use cell_shared::config::SupervisorSection;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Rule {
    pub keep_runs: usize,
    pub keep_failed_runs: usize,
    pub max_bytes: u64,
}

impl Rule {
    pub fn of(s: &SupervisorSection) -> Self {
        Self {
            keep_runs: s.keep_runs as usize,
            keep_failed_runs: s.keep_failed_runs as usize,
            max_bytes: s.keep_runs_max_bytes,
        }
    }

    /// The rule in words, for `runs list`.
    pub fn describe(&self) -> String {
        format!(
            "the newest {} converged and {} failed cycle records, at most {}",
            self.keep_runs,
            self.keep_failed_runs,
            human_bytes(self.max_bytes)
        )
    }
}

pub fn human_bytes(bytes: u64) -> String {
    match bytes {
        b if b >= 1_000_000_000 => format!("{:.1} GB", b as f64 / 1e9),
        b if b >= 1_000_000 => format!("{:.1} MB", b as f64 / 1e6),
        b => format!("{:.0} kB", b as f64 / 1e3),
    }
}

/// One cycle record as the rule sees it.
#[derive(Debug, Clone, PartialEq)]
pub struct Record {
    pub folder: PathBuf,
    pub converged: bool,
    pub bytes: u64,
}

/// What is left after the rule ran.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Kept {
    pub records: usize,
    pub bytes: u64,
    pub removed: usize,
}

/// Which of `records` (newest first) the rule removes.
pub fn choose(records: &[Record], rule: &Rule) -> Vec<usize> {
    let mut remove = Vec::new();
    let (mut converged, mut failed) = (0, 0);
    for (i, r) in records.iter().enumerate() {
        let count = if r.converged { &mut converged } else { &mut failed };
        *count += 1;
        let limit = if r.converged { rule.keep_runs } else { rule.keep_failed_runs };
        if *count > limit && i > 0 {
            remove.push(i);
        }
    }
    let mut bytes: u64 =
        records.iter().enumerate().filter(|(i, _)| !remove.contains(i)).map(|(_, r)| r.bytes).sum();
    // Over the size: the oldest converged records first, then the oldest failed ones.
    for converged_pass in [true, false] {
        for i in (1..records.len()).rev() {
            if bytes <= rule.max_bytes {
                break;
            }
            if records[i].converged == converged_pass && !remove.contains(&i) {
                remove.push(i);
                bytes -= records[i].bytes;
            }
        }
    }
    remove.sort_unstable();
    remove
}

fn folder_bytes(folder: &Path) -> u64 {
    std::fs::read_dir(folder)
        .map(|entries| entries.filter_map(|e| e.ok()?.metadata().ok()).map(|m| m.len()).sum())
        .unwrap_or(0)
}

/// The cycle records among `rows` (`record::list` of `runs_dir`: newest first, with their
/// summaries), in the same order.
pub fn records(runs_dir: &Path, rows: &[(String, Option<serde_json::Value>)]) -> Vec<Record> {
    rows.iter()
        .filter_map(|(name, summary)| {
            let folder = runs_dir.join(name);
            let converged = summary.as_ref()?["result"]["converged"] == true;
            Some(Record { converged, bytes: folder_bytes(&folder), folder })
        })
        .collect()
}

/// Applies the rule to `runs_dir`.
pub fn apply(runs_dir: &Path, rule: &Rule) -> std::io::Result<Kept> {
    let records = records(runs_dir, &crate::records::list(runs_dir)?);
    let remove = choose(&records, rule);
    for &i in &remove {
        if let Err(e) = std::fs::remove_dir_all(&records[i].folder) {
            tracing::warn!("retention: cannot remove {}: {e}", records[i].folder.display());
        }
    }
    let kept: Vec<&Record> =
        records.iter().enumerate().filter(|(i, _)| !remove.contains(i)).map(|(_, r)| r).collect();
    Ok(Kept { records: kept.len(), bytes: kept.iter().map(|r| r.bytes).sum(), removed: remove.len() })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn records(pattern: &str, bytes: u64) -> Vec<Record> {
        pattern
            .chars()
            .enumerate()
            .map(|(i, c)| Record { folder: PathBuf::from(format!("{i}")), converged: c == 'c', bytes })
            .collect()
    }

    #[test]
    fn failed_records_are_kept_longer_than_converged_ones() {
        let rule = Rule { keep_runs: 2, keep_failed_runs: 3, max_bytes: u64::MAX };
        // Newest first: c c f c f f f c
        assert_eq!(choose(&records("ccfcfffc", 1), &rule), vec![3, 6, 7]);
    }

    #[test]
    fn over_the_size_the_oldest_converged_go_first_and_the_newest_always_stays() {
        let rule = Rule { keep_runs: 100, keep_failed_runs: 100, max_bytes: 35 };
        // Ten records of 10 bytes: keep three.
        // Ten records of 10 bytes, newest first: the converged 8, 6, 4, 2 go, then the failed
        // 9, 7, 5; the newest converged (0) and failed (1, 3) stay.
        assert_eq!(choose(&records("cfcfcfcfcf", 10), &rule), vec![2, 4, 5, 6, 7, 8, 9]);
        let rule = Rule { keep_runs: 100, keep_failed_runs: 100, max_bytes: 1 };
        assert_eq!(choose(&records("cc", 10), &rule), vec![1], "the newest stays even over the size");
    }
}
