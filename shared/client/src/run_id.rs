//! The names in the runs folder (`supervisor.runs_dir`): a cycle's record is named by its
//! cycle id, an experiment's run folder `KIND-<unix seconds>`. Named here once, for the
//! recorder that writes records, the experiments that write run folders and the commands
//! that read both.

use std::path::{Path, PathBuf};

/// The suffix of a record still being written (renamed away once complete).
pub const INCOMPLETE: &str = ".incomplete";

/// The experiments (`supervisor experiment KIND`), whose run folders are `KIND-<unix seconds>`.
pub const EXPERIMENTS: [&str; 3] = ["paper", "montecarlo", "envelope"];

/// The experiment a run folder holds, by its name.
pub fn experiment_of_folder(name: &str) -> Option<&'static str> {
    EXPERIMENTS.iter().copied().find(|k| {
        name.strip_prefix(k)
            .and_then(|rest| rest.strip_prefix('-'))
            .is_some_and(|stamp| !stamp.is_empty() && stamp.chars().all(|c| c.is_ascii_digit()))
    })
}

/// A new run folder for experiment `kind` in `base`, named by the time now.
pub fn create_experiment_folder(base: &Path, kind: &str) -> std::io::Result<PathBuf> {
    debug_assert!(EXPERIMENTS.contains(&kind), "{kind} is not an experiment");
    let stamp =
        std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0);
    let dir = base.join(format!("{kind}-{stamp}"));
    std::fs::create_dir_all(&dir)?;
    Ok(dir)
}

/// A run id is the name of a folder the recorder or an experiment writes in the runs
/// folder, and nothing else: `<cycle id>` (decimal digits), `<cycle id>.incomplete`, or an
/// experiment's `KIND-<unix seconds>`. Anything else (`..`, a `/`, an empty id) would name
/// a path outside the runs folder.
pub fn check_run_id(id: &str) -> Result<(), String> {
    let digits = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
    let cycle = id.strip_suffix(INCOMPLETE).unwrap_or(id);
    if digits(cycle) || experiment_of_folder(id).is_some() {
        return Ok(());
    }
    Err(format!(
        "run id '{id}' is not allowed: a run id is a record's folder name, a cycle id (decimal \
         digits, e.g. 1797326109684723558, or with {INCOMPLETE}) or an experiment's {}-<unix \
         seconds>; see `supervisor runs list`",
        EXPERIMENTS.join("|")
    ))
}

/// The folder of run `id` in `runs_dir`, once `id` is known to be a run id ([`check_run_id`]).
pub fn run_folder(runs_dir: &Path, id: &str) -> Result<PathBuf, String> {
    check_run_id(id).map(|()| runs_dir.join(id))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn run_ids_are_record_folder_names_only() {
        for id in ["1797326109684723558", "7", "1797000000000000001.incomplete", "montecarlo-1797000000"] {
            assert_eq!(check_run_id(id), Ok(()), "{id}");
        }
        for id in [
            "",
            "..",
            "../evil",
            "/etc",
            "12/34",
            ".incomplete",
            "12.incomplete/..",
            "+12",
            " 12",
            "paper-",
            "x-12",
        ] {
            let err = check_run_id(id).unwrap_err();
            assert!(err.starts_with(&format!("run id '{id}' is not allowed: ")), "{err}");
            assert!(
                err.contains("cycle id (decimal digits") && err.contains("paper|montecarlo|envelope-"),
                "{err}"
            );
        }
        assert_eq!(run_folder(Path::new("runs"), "42"), Ok(PathBuf::from("runs/42")));
    }
}
