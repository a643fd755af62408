//! `abort`, `reset` and `place`: requests a daemon answers in its status.

use std::time::{Duration, Instant};

use cell_shared::config::CellConfig;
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
pub fn place(
    cell: &CellArgs,
    offset_mm: f64,
    angle_deg: f64,
    mass_kg: Option<f64>,
    radius_mm: Option<f64>,
) -> CliResult {
    let config = load_config(cell, &[])?;
    let printer = Printer::new(cell.json);
    check_body("--mass-kg", mass_kg, "plant.part_mass_kg", 1.0, &config)?;
    check_body("--radius-mm", radius_mm, "plant.part_radius_m", 1e-3, &config)?;
    let radius_m = radius_mm.map_or(config.true_part_radius_m(), |mm| mm * 1e-3);
    // Rounded to the micrometre: no float noise in the message.
    let max_mm = ((-config.axes.slide_home_m - radius_m) * 1e6).round() / 1e3;
    if !(0.0..=max_mm).contains(&offset_mm) {
        return Err(CliError::new(
            exit::USAGE,
            format!(
                "--offset-mm {offset_mm} is not allowed: must be in [0, {max_mm}] (the slide's reach \
                 for a part of radius {} mm)",
                (radius_m * 1e6).round() / 1e3
            ),
        ));
    }
    require_up(&config.cell.prefix)?;
    let mut client = CellClient::open(&config)?;
    let deadline = Instant::now() + ANSWER_TIMEOUT;
    refuse_while_cycling(&mut client, deadline)?;
    let request =
        place_request(offset_mm * 1e-3, angle_deg.to_radians(), mass_kg, radius_mm.map(|mm| mm * 1e-3));
    let id = client.send(request)?;
    match place_answer(&mut client, id, deadline)? {
        Some(PlaceResult::Placed) => {
            let event = json!({"event": "placed", "offset_mm": offset_mm, "angle_deg": angle_deg,
                "mass_kg": mass_kg, "radius_mm": radius_mm});
            printer.emit(event, || {
                let body = match (mass_kg, radius_mm) {
                    (None, None) => String::new(),
                    (m, r) => format!(
                        " (mass {}, radius {})",
                        m.map_or("as before".into(), |kg| format!("{kg} kg")),
                        r.map_or("as before".into(), |mm| format!("{mm} mm"))
                    ),
                };
                format!("part placed {offset_mm} mm off-centre at {angle_deg}°{body}")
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

/// `--mass-kg` / `--radius-mm` (× `to_si` in SI) within the range of the truth's key.
fn check_body(flag: &str, value: Option<f64>, key: &str, to_si: f64, config: &CellConfig) -> CliResult<()> {
    let Some(value) = value else { return Ok(()) };
    let (min, max) = cell_shared::config::key(key).bounds(config).expect("a numeric key");
    match (min..=max).contains(&(value * to_si)) {
        true => Ok(()),
        false => Err(CliError::new(
            exit::USAGE,
            format!(
                "{flag} {value} is not allowed: must be in [{}, {}] ({key}'s range)",
                min / to_si,
                max / to_si
            ),
        )),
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
