//! `replay ID`: a recorded lockstep cycle run again on new daemons from its record, and the
//! two recordings compared ([`crate::replay`]).

use std::path::Path;

use cell_client::output::Printer;
use cell_client::records::Origin;
use cell_shared::config::{CellConfig, ClockMode};
use cell_shared::exit;
use serde_json::json;

use super::cycle::cycle_on_new_daemons;
use super::options::{load_config, usage};
use crate::cli::CellArgs;
use crate::replay::{compare, read_recording, Comparison};
use crate::{CliError, CliResult};

pub fn replay(cell: &CellArgs, id: &str) -> CliResult {
    let printer = Printer::new(cell.json);
    let runs_dir = load_config(cell, &[])?.supervisor.runs_dir;
    let folder = cell_client::run_id::run_folder(Path::new(&runs_dir), id)
        .map_err(|e| CliError::new(exit::USAGE, e))?;
    let config = recorded_config(&folder, id, &cell.overrides)?;
    let recorded =
        read_recording(&folder.join("recording.mcap")).map_err(|e| CliError::new(exit::USAGE, e))?;

    let summary = cycle_on_new_daemons(&config, &Printer::silent())?;
    let replay_id = summary.cycle_id.to_string();
    let replayed_file = Path::new(&config.supervisor.runs_dir).join(&replay_id).join("recording.mcap");
    let replayed = read_recording(&replayed_file).map_err(|e| CliError::new(exit::INTERNAL, e))?;
    let comparison = compare(&recorded, &replayed, config.servo_period_s());
    report(&printer, id, &replay_id, &comparison);
    Ok(if comparison.first_difference.is_none() { exit::OK } else { exit::CYCLE_FAILED })
}

/// The configuration `folder`'s record ran with, `overrides` applied on top; refuses a
/// record that cannot be replayed exactly.
fn recorded_config(folder: &Path, id: &str, overrides: &[String]) -> CliResult<CellConfig> {
    let path = folder.join("summary.json");
    let summary = cell_client::records::read_summary(&path).map_err(|e| {
        CliError::new(
            exit::USAGE,
            format!("no run record '{id}' ({}: {e}); see `supervisor runs list`", path.display()),
        )
    })?;
    let recorded: CellConfig = serde_json::from_value(summary["config"].clone()).map_err(|e| {
        CliError::new(exit::USAGE, format!("{}: its configuration cannot be read back: {e}", path.display()))
    })?;
    if recorded.cell.clock != ClockMode::Lockstep {
        return Err(CliError::new(
            exit::USAGE,
            format!(
                "run '{id}' ran on the real-time clock: only a lockstep cycle (`run --fast`) replays exactly"
            ),
        ));
    }
    if summary["ran_on"] != Origin::NewCell.name() {
        return Err(CliError::new(
            exit::USAGE,
            format!(
                "run '{id}' was started on a cell that was already up (`start`): what the cell did \
                 before is not in its record; only a `run --fast` record replays exactly"
            ),
        ));
    }
    CellConfig::from_toml_with_overrides(&recorded.to_toml(), overrides).map_err(usage)
}

fn report(printer: &Printer, id: &str, replay_id: &str, c: &Comparison) {
    let compared: serde_json::Map<String, serde_json::Value> =
        c.compared.iter().map(|(topic, n)| (topic.to_string(), json!(n))).collect();
    // The story's topics on one line, the per-period streams on the next (80 columns).
    let counts = c
        .compared
        .chunks(3)
        .map(|topics| {
            let line = topics.iter().map(|(t, n)| format!("{t} {n}")).collect::<Vec<_>>().join(" · ");
            format!("\n  {line}")
        })
        .collect::<String>();
    match &c.first_difference {
        None => printer.emit(
            json!({"event": "replay", "recorded": id, "replayed": replay_id, "identical": true, "compared": compared}),
            || {
                format!(
                    "replay of {id}: identical\n  {} messages compared:{counts}\n  replayed as {replay_id}",
                    c.total()
                )
            },
        ),
        Some(d) => printer.emit(
            json!({
                "event": "replay", "recorded": id, "replayed": replay_id, "identical": false,
                "compared": compared,
                "first_difference": {
                    "topic": d.topic, "message": d.message, "field": d.field,
                    "recorded": d.recorded, "replayed": d.replayed, "plant_time_s": d.plant_time_s,
                },
            }),
            || {
                let at = d.plant_time_s.map_or(String::new(), |t| format!(", plant time {t:.3} s"));
                format!(
                    "replay of {id} differs\n  first at {} {}{at}\n  {}: recorded {}\n  {:width$}  replayed {}\n  \
                     {} messages compared up to there:{counts}\n  replayed as {replay_id}",
                    d.topic,
                    d.message,
                    d.field,
                    d.recorded,
                    "",
                    d.replayed,
                    c.total(),
                    width = d.field.len(),
                )
            },
        ),
    }
}
