//! `abort`, `reset` and `place`: requests a daemon answers in its status.

use std::time::{Duration, Instant};

use cell_shared::exit;
use cell_shared::messages::*;
use serde_json::json;

use super::options::load_config;
use super::require_up;
use crate::cli::CellArgs;
use crate::client::{place_request, CellClient, ANSWER_TIMEOUT};
use crate::output::Printer;
use crate::{CliError, CliResult};

/// `abort` and `reset`: a control request that motion must acknowledge.
pub fn control(cell: &CellArgs, kind: ControlKind) -> CliResult {
    let config = load_config(cell, &[])?;
    let printer = Printer::new(cell.json);
    require_up(&config.cell.prefix)?;
    let mut client = CellClient::open(&config)?;
    let id = client.send_control(kind)?;
    let deadline = Instant::now() + ANSWER_TIMEOUT;
    while Instant::now() < deadline {
        if let Some(m) = client.poll_status()?.motion {
            if m.last_handled_request_id == id {
                let state = AxisState::from_code(m.state).map_or("?", AxisState::describe);
                printer
                    .emit(json!({"event": kind.describe(), "request_id": id, "motion_state": state}), || {
                        format!("{kind}: done, motion is {state}")
                    });
                return Ok(exit::OK);
            }
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    Err(CliError::new(exit::TIMEOUT, format!("motion did not acknowledge the {kind} request within 5 s")))
}

/// `place`: the simulated operator puts a new part down. Plant-sim checks it against the
/// slide's reach and the tip where it is now, and answers in its status at once.
pub fn place(cell: &CellArgs, offset_mm: f64, angle_deg: f64) -> CliResult {
    let config = load_config(cell, &[])?;
    let printer = Printer::new(cell.json);
    let max_mm = config.max_part_offset_m() * 1e3;
    if !(0.0..=max_mm).contains(&offset_mm) {
        return Err(CliError::new(
            exit::USAGE,
            format!("--offset-mm {offset_mm} is not allowed: must be in [0, {max_mm}] (the slide's reach)"),
        ));
    }
    require_up(&config.cell.prefix)?;
    let mut client = CellClient::open(&config)?;
    let deadline = Instant::now() + ANSWER_TIMEOUT;
    refuse_while_cycling(&mut client, deadline)?;
    let id = client.send(place_request(offset_mm * 1e-3, angle_deg.to_radians()))?;
    match place_answer(&mut client, id, deadline)? {
        Some(PlaceResult::Placed) => {
            printer.emit(json!({"event": "placed", "offset_mm": offset_mm, "angle_deg": angle_deg}), || {
                format!("part placed {offset_mm} mm off-centre at {angle_deg}°")
            });
            Ok(exit::OK)
        }
        refusal => {
            let why = refusal.map_or("an unknown result code", PlaceResult::describe);
            Err(CliError::new(
                exit::USAGE,
                format!("plant-sim refused the part ({offset_mm} mm at {angle_deg}°): {why}"),
            ))
        }
    }
}

/// A part is placed only on an idle cell. Waits up to `deadline` for the planner's and the
/// plant's status first.
fn refuse_while_cycling(client: &mut CellClient, deadline: Instant) -> CliResult<()> {
    let status = loop {
        let s = client.poll_status()?;
        if s.planner.is_some() && s.plant.is_some() || Instant::now() > deadline {
            break s;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    if status.planner.is_some_and(|p| PlannerPhase::from_code(p.phase) != Some(PlannerPhase::Idle)) {
        return Err(CliError::new(exit::BUSY, "a cycle is running: abort it before placing a part"));
    }
    Ok(())
}

/// Plant-sim's answer to place request `id` (None: a result code unknown here).
fn place_answer(client: &mut CellClient, id: u64, deadline: Instant) -> CliResult<Option<PlaceResult>> {
    while Instant::now() < deadline {
        if let Some(p) = client.poll_status()?.plant.filter(|p| p.last_place_request_id == id) {
            return Ok(PlaceResult::from_code(p.last_place_result));
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    Err(CliError::new(exit::TIMEOUT, "plant-sim did not answer the place request within 5 s"))
}
