//! `runs` and `config`: the run records and the configuration, no cell needed.

use cell_shared::config::CellConfig;
use cell_shared::exit;
use serde_json::json;

use super::options::{load_config, usage};
use crate::cli::CellArgs;
use crate::output::Printer;
use crate::record;
use crate::{CliError, CliResult};

/// `runs list`: the run records, newest first.
pub fn runs_list(cell: &CellArgs) -> CliResult {
    let config = load_config(cell, &[])?;
    let printer = Printer::new(cell.json);
    let dir = std::path::Path::new(&config.supervisor.runs_dir);
    let rows = record::list(dir)
        .map_err(|e| CliError::new(exit::INTERNAL, format!("cannot read {}: {e}", dir.display())))?;
    for (name, summary) in rows {
        match summary {
            Some(v) => {
                let r = &v["result"];
                printer.emit(json!({"event": "run", "id": name, "result": r}), || {
                    format!(
                        "{name}  {:<12} {:<11} {:>2} strikes  final {:>9.3} µm",
                        r["strategy"].as_str().unwrap_or("?"),
                        if r["converged"] == true { "centred" } else { "not centred" },
                        r["strikes"],
                        r["final_offset_um"].as_f64().unwrap_or(f64::NAN)
                    )
                });
            }
            None => printer.emit(json!({"event": "run", "id": name, "incomplete": true}), || {
                format!("{name}  (incomplete)")
            }),
        }
    }
    Ok(exit::OK)
}

/// `runs show ID`: one record's summary.
pub fn runs_show(cell: &CellArgs, id: &str) -> CliResult {
    let config = load_config(cell, &[])?;
    let path = std::path::Path::new(&config.supervisor.runs_dir).join(id).join("summary.json");
    let text = std::fs::read_to_string(&path).map_err(|e| {
        CliError::new(
            exit::USAGE,
            format!("no run record '{id}' ({}: {e}); see `supervisor runs list`", path.display()),
        )
    })?;
    if cell.json {
        let v: serde_json::Value = serde_json::from_str(&text)?;
        crate::stdout::line(&v.to_string());
    } else {
        crate::stdout::line(&text);
    }
    Ok(exit::OK)
}

/// `config default` and `config check`.
pub fn config_default() -> CliResult {
    crate::stdout::write(&cell_shared::config::documented_toml(&CellConfig::default()));
    Ok(exit::OK)
}

pub fn config_check(cell: &CellArgs, file: &std::path::Path) -> CliResult {
    CellConfig::load(Some(file), &cell.overrides).map_err(usage)?;
    Printer::new(cell.json).info("config_ok", &format!("{}: valid", file.display()));
    Ok(exit::OK)
}
