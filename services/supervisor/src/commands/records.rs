//! `runs` and `config`: the run records and the configuration, no cell needed.

use cell_client::output::Printer;
use cell_client::records;
use cell_shared::config::CellConfig;
use cell_shared::exit;
use serde_json::json;

use super::options::{load_config, usage};
use crate::cli::CellArgs;
use crate::{CliError, CliResult};

/// `runs list`: the run records, newest first.
pub fn runs_list(cell: &CellArgs) -> CliResult {
    let config = load_config(cell, &[])?;
    let printer = Printer::new(cell.json);
    let dir = std::path::Path::new(&config.supervisor.runs_dir);
    let rows = records::list(dir)
        .map_err(|e| CliError::new(exit::INTERNAL, format!("cannot read {}: {e}", dir.display())))?;
    let rule = cell_client::retention::Rule::of(&config.supervisor);
    let kept = cell_client::retention::records(dir, &rows);
    let bytes: u64 = kept.iter().map(|r| r.bytes).sum();
    printer.emit(
        json!({"event": "retention", "keep_runs": rule.keep_runs, "keep_failed_runs": rule.keep_failed_runs,
               "keep_runs_max_bytes": rule.max_bytes, "records": kept.len(), "bytes": bytes}),
        || {
            format!(
                "{}: {} cycle records, {} (the recorder keeps {})",
                dir.display(),
                kept.len(),
                cell_client::retention::human_bytes(bytes),
                rule.describe()
            )
        },
    );
    for (name, summary) in rows {
        match summary {
            Some(v) if v["result"]["lost"].is_string() => {
                let why = v["result"]["lost"].as_str().unwrap_or_default();
                let verdict = match v["result"]["converged"].as_bool() {
                    Some(true) => "centred",
                    Some(false) => "not centred",
                    None => "result unknown",
                };
                printer.emit(json!({"event": "run", "id": name, "result": v["result"]}), || {
                    format!("{name}  lost ({verdict}): {why}")
                })
            }
            Some(v) => {
                let r = &v["result"];
                printer.emit(json!({"event": "run", "id": name, "result": r}), || {
                    // Within 80 columns for a 16-digit id: the form only when measured.
                    let form =
                        r["roundness_um"].as_f64().map_or(String::new(), |pv| format!(" form {pv:.2}"));
                    format!(
                        "{name} {:<11} {:<11} {:>2} strikes {:>9.3} µm{form}",
                        r["strategy"].as_str().unwrap_or("?"),
                        if r["converged"] == true { "centred" } else { "not centred" },
                        r["strikes"],
                        r["final_offset_um"].as_f64().unwrap_or(f64::NAN)
                    )
                });
            }
            None => match cell_client::run_id::experiment_of_folder(&name) {
                Some(kind) => printer.emit(json!({"event": "run", "id": name, "experiment": kind}), || {
                    format!("{name}  (experiment {kind})")
                }),
                None => printer.emit(json!({"event": "run", "id": name, "incomplete": true}), || {
                    format!("{name}  (incomplete)")
                }),
            },
        }
    }
    Ok(exit::OK)
}

/// `runs show ID`: one record's summary.
pub fn runs_show(cell: &CellArgs, id: &str) -> CliResult {
    let config = load_config(cell, &[])?;
    let folder = cell_client::run_id::run_folder(std::path::Path::new(&config.supervisor.runs_dir), id)
        .map_err(|e| CliError::new(exit::USAGE, e))?;
    let path = folder.join("summary.json");
    if folder.is_dir() && !path.exists() {
        return show_without_summary(&folder, id);
    }
    let text = cell_shared::config::read_regular_text(&path, records::SUMMARY_MAX_BYTES, "a run summary")
        .map_err(|e| {
            CliError::new(
                exit::USAGE,
                format!("no run record '{id}' ({}: {e}); see `supervisor runs list`", path.display()),
            )
        })?;
    if cell.json {
        let v: serde_json::Value = serde_json::from_str(&text)?;
        cell_client::stdout::line(&v.to_string());
    } else {
        cell_client::stdout::line(&text);
    }
    Ok(exit::OK)
}

/// A run folder with no summary: an experiment's (its report), or a cycle that was lost
/// (what was recorded of it stays in its recording).
fn show_without_summary(folder: &std::path::Path, id: &str) -> CliResult {
    if cell_client::run_id::experiment_of_folder(id).is_some() {
        let report = ["summary.md", "report.md"].iter().map(|f| folder.join(f)).find(|p| p.exists());
        let mut files: Vec<String> = std::fs::read_dir(folder)
            .map_err(|e| CliError::new(exit::INTERNAL, format!("cannot read {}: {e}", folder.display())))?
            .filter_map(|e| e.ok().map(|e| e.file_name().to_string_lossy().into_owned()))
            .collect();
        files.sort();
        let text = report.and_then(|p| std::fs::read_to_string(p).ok());
        cell_client::stdout::line(&text.unwrap_or_else(|| format!("experiment {id}: {}", files.join(", "))));
        return Ok(exit::OK);
    }
    let recording = folder.join("recording.mcap");
    let what = if recording.exists() {
        format!("what was recorded of it is in {}", recording.display())
    } else {
        "nothing was recorded of it".to_string()
    };
    Err(CliError::new(
        exit::CYCLE_FAILED,
        format!("run '{id}' is incomplete: its cycle was lost before it ended (no summary.json); {what}"),
    ))
}

/// `config default` and `config check`.
pub fn config_default() -> CliResult {
    cell_client::stdout::write(&cell_shared::config::documented_toml(&CellConfig::default()));
    Ok(exit::OK)
}

pub fn config_check(cell: &CellArgs, file: &std::path::Path) -> CliResult {
    CellConfig::load(Some(file), &cell.overrides).map_err(usage)?;
    Printer::new(cell.json).info("config_ok", &format!("{}: valid", file.display()));
    Ok(exit::OK)
}
