//! `abort`, `reset` and `place`: requests a daemon answers in its status.

use std::time::{Duration, Instant};

use cell_client::client::{place_request, CellClient, ANSWER_TIMEOUT};
use cell_client::output::Printer;
use cell_shared::config::CellConfig;
use cell_shared::exit;
use cell_shared::messages::*;
use serde_json::json;

use super::options::load_config;
use super::running::require_up;
use crate::cli::CellArgs;
use crate::{CliError, CliResult};

/// `abort` and `reset`: a control request that motion must acknowledge (an abort, the
/// planner too).
pub fn control(cell: &CellArgs, kind: ControlKind) -> CliResult {
    // Taken when the operator asks: it orders this abort against the starts
    // (`cell_shared::request_order`), whatever the set-up below costs.
    let request = cell_client::client::request(kind);
    let config = load_config(cell, &[])?;
    let printer = Printer::new(cell.json);
    require_up(&config.cell.prefix)?;
    let mut client = CellClient::open(&config)?;
    let id = client.send(request)?;
    if kind == ControlKind::Abort {
        return abort_answer(&mut client, id, &printer);
    }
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

/// Waits until abort `id` has taken effect: motion has handled it and moves the slide
/// toward nothing (standing still, going home, stopped, out of the turning part's way:
/// `MotionStatus::moves_toward_nothing`), and the planner has handled it,
/// so no cycle asked for before it can run (`cell_shared::request_order`). Says which
/// cycle it stopped, or that none was running; or, after [`ANSWER_TIMEOUT`], what is not
/// known to have happened.
fn abort_answer(client: &mut CellClient, id: u64, printer: &Printer) -> CliResult {
    let deadline = Instant::now() + ANSWER_TIMEOUT;
    loop {
        let status = client.poll_status()?;
        let motion = status.motion.filter(|m| m.aborts_through_request_id >= id);
        let motion_state = motion.and_then(|m| AxisState::from_code(m.state));
        let motion_stopped = motion.is_some_and(|m| m.moves_toward_nothing());
        let planner = status.planner.filter(|p| p.aborts_through_request_id >= id);
        if let (true, Some(planner)) = (motion_stopped, planner) {
            let state = motion_state.map_or("?", AxisState::describe);
            let cycle = (planner.aborts_through_request_id == id && planner.aborted_cycle_id != 0)
                .then_some(planner.aborted_cycle_id);
            let plant_time_ns = motion.map_or(0, |m| m.last_sample_time_ns);
            let event = json!({"event": "abort", "request_id": id, "motion_state": state,
                "aborted_cycle_id": cycle, "plant_time_ns": plant_time_ns});
            printer.emit(event, || match cycle {
                Some(c) => format!("abort: done: cycle {c} aborted, motion is {state}"),
                None => format!("abort: done: no cycle asked for before it was running, motion is {state}"),
            });
            return Ok(exit::OK);
        }
        if Instant::now() > deadline {
            return Err(abort_not_known_done(motion, planner.is_some()));
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// What an abort that did not complete within [`ANSWER_TIMEOUT`] did, as far as is known.
fn abort_not_known_done(motion: Option<MotionStatus>, planner_handled: bool) -> CliError {
    let motion = match motion {
        None => "motion did not acknowledge it (is it running? `supervisor status`)".to_string(),
        Some(m) => {
            let state = AxisState::from_code(m.state);
            let name = state.map_or("?", AxisState::describe);
            match state {
                Some(AxisState::Standstill | AxisState::Retract | AxisState::Disabled)
                    if m.out_of_the_parts_way == 0 =>
                {
                    format!("motion stopped ({name}) but the turning part may still meet the tip")
                }
                Some(AxisState::Standstill | AxisState::Retract | AxisState::Disabled) => {
                    format!("motion stopped ({name}) and follows no cycle asked for before it")
                }
                _ => format!("motion acknowledged it but is still {name}"),
            }
        }
    };
    let planner = if planner_handled {
        "the planner acknowledged it"
    } else {
        "the planner did not acknowledge it (a cycle it has accepted may still be running there)"
    };
    CliError::new(exit::TIMEOUT, format!("abort not confirmed within 5 s: {motion}; {planner}"))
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
                "--offset-mm {} is not allowed: must be in [0, {}] (the slide's reach for a part of \
                 radius {} mm)",
                compact(offset_mm),
                compact(max_mm),
                compact((radius_m * 1e6).round() / 1e3)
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
                        m.map_or("as before".into(), |kg| format!("{} kg", compact(kg))),
                        r.map_or("as before".into(), |mm| format!("{} mm", compact(mm)))
                    ),
                };
                format!("part placed {} mm off-centre at {}°{body}", compact(offset_mm), compact(angle_deg))
            });
            Ok(exit::OK)
        }
        refusal => {
            let why = refusal.map_or("an unknown result code", PlaceResult::describe);
            Err(CliError::new(
                exit::USAGE,
                format!(
                    "plant-sim refused the part ({} mm at {}°): {why}",
                    compact(offset_mm),
                    compact(angle_deg)
                ),
            ))
        }
    }
}

/// A number as a message shows it: as typed for everyday magnitudes, with an exponent
/// beyond them. `{}` of an f64 never uses an exponent, so `--offset-mm 1e308` was echoed
/// as 309 digits.
fn compact(x: f64) -> String {
    if x == 0.0 || !x.is_finite() || (1e-4..1e15).contains(&x.abs()) {
        format!("{x}")
    } else {
        format!("{x:e}")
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
                "{flag} {} is not allowed: must be in [{}, {}] ({key}'s range)",
                compact(value),
                compact(min / to_si),
                compact(max / to_si)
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

#[cfg(test)]
mod tests {
    use super::compact;

    #[test]
    fn numbers_in_messages_are_compact() {
        let shown: Vec<String> =
            [1e308, -1e-30, 70.0, 0.065, -3.0, 0.0, 2.5e-5, f64::NAN].map(compact).into();
        assert_eq!(shown, ["1e308", "-1e-30", "70", "0.065", "-3", "0", "2.5e-5", "NaN"]);
    }
}
