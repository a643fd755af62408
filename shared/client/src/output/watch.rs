//! `supervisor watch`: one line per change the cell reports, each stamped with the wall
//! clock (UTC) and, once the plant has reported, its plant time.

use std::time::{SystemTime, UNIX_EPOCH};

use cell_shared::messages::*;
use serde_json::{json, Value};

use super::{strike_json, strike_text, Printer};

/// When a line is printed: the wall clock, and the plant's time as last reported.
#[derive(Debug, Clone, Copy)]
pub struct Stamp {
    pub unix_s: f64,
    pub plant_time_s: Option<f64>,
}

impl Stamp {
    pub fn now(plant_time_s: Option<f64>) -> Self {
        let unix_s = SystemTime::now().duration_since(UNIX_EPOCH).map_or(0.0, |d| d.as_secs_f64());
        Self { unix_s, plant_time_s }
    }

    /// `HH:MM:SS.mmm` (UTC), and the plant time when known.
    pub fn text(&self) -> String {
        let ms = (self.unix_s * 1e3) as u64;
        let (h, m, s) = (ms / 3_600_000 % 24, ms / 60_000 % 60, ms / 1000 % 60);
        let wall = format!("{h:02}:{m:02}:{s:02}.{:03}", ms % 1000);
        match self.plant_time_s {
            Some(t) => format!("{wall} t={t:.3}s"),
            None => wall,
        }
    }
}

/// Emits `value` / `text` with the stamp in front (JSON: `time_unix_s`, `plant_time_s`).
fn stamped(printer: &Printer, stamp: Stamp, mut value: Value, text: impl FnOnce() -> String) {
    value["time_unix_s"] = json!(stamp.unix_s);
    value["plant_time_s"] = json!(stamp.plant_time_s);
    printer.emit(value, || format!("{}  {}", stamp.text(), text()));
}

/// "1 strike", "2 strikes".
fn strikes(n: u32) -> String {
    format!("{n} strike{}", if n == 1 { "" } else { "s" })
}

/// Motion's state and the planner's phase changed (either may be unknown yet).
pub fn states(printer: &Printer, stamp: Stamp, motion: Option<u32>, planner: Option<u32>) {
    let motion = motion.and_then(AxisState::from_code).map_or("not reporting", AxisState::describe);
    let planner = planner.and_then(PlannerPhase::from_code).map_or("not reporting", PlannerPhase::describe);
    stamped(printer, stamp, json!({"event": "state", "motion": motion, "planner": planner}), || {
        format!("state: motion {motion}, planner {planner}")
    });
}

/// The cycle the planner is in when `watch` starts, if any.
pub fn running(printer: &Printer, stamp: Stamp, p: &PlannerStatus) {
    if PlannerPhase::from_code(p.phase).is_none_or(|phase| phase == PlannerPhase::Idle) {
        return;
    }
    let offset_um = p.last_offset_m * 1e6;
    stamped(
        printer,
        stamp,
        json!({"event": "cycle_running", "cycle_id": p.cycle_id, "strikes": p.strikes, "offset_um": offset_um}),
        || format!("cycle {} running: {} so far, offset {offset_um:.3} µm", p.cycle_id, strikes(p.strikes)),
    );
}

/// The cell went away (`down`, or its daemons died): the last line.
pub fn gone(printer: &Printer, stamp: Stamp, missing: &[&str]) {
    stamped(printer, stamp, json!({"event": "cell_gone", "missing": missing}), || {
        format!("the cell went away ({} not running)", missing.join(", "))
    });
}

/// A cycle event worth a line: a start, a measurement, a strike, a cycle's end.
pub fn event(printer: &Printer, stamp: Stamp, e: &CycleEvent) {
    match e.event_kind() {
        Some(CycleEventKind::Accepted) => {
            let strategy = Strategy::from_code(e.strategy).map_or("?", Strategy::describe);
            stamped(
                printer,
                stamp,
                json!({"event": "cycle_started", "cycle_id": e.cycle_id, "strategy": strategy}),
                || format!("cycle {} started: {strategy}", e.cycle_id),
            )
        }
        Some(CycleEventKind::Measured) => stamped(
            printer,
            stamp,
            json!({"event": "measured", "cycle_id": e.cycle_id, "after_strikes": e.strike_number, "offset_um": e.offset_before_m * 1e6}),
            || format!("measured {:.3} µm after {}", e.offset_before_m * 1e6, strikes(e.strike_number)),
        ),
        Some(CycleEventKind::Strike) => stamped(printer, stamp, strike_json(e), || strike_text(e)),
        Some(CycleEventKind::Done) => {
            let end = CycleEnd::from_code(e.end).unwrap_or(CycleEnd::None);
            stamped(
                printer,
                stamp,
                json!({"event": "cycle_end", "cycle_id": e.cycle_id, "end": end.describe()}),
                || format!("cycle {} ended: {end}", e.cycle_id),
            );
        }
        _ => {}
    }
}

/// Motion's timing so far.
pub fn timing(printer: &Printer, stamp: Stamp, m: &MotionStatus) {
    let (wake_p99_us, latency_p99_us) = (m.wake_p99_ns as f64 / 1e3, m.latency_p99_ns as f64 / 1e3);
    stamped(
        printer,
        stamp,
        json!({"event": "timing", "missed_periods": m.missed_periods, "wake_p99_us": wake_p99_us, "latency_p99_us": latency_p99_us}),
        || {
            format!(
                "timing: missed {} periods, wake-up p99 {wake_p99_us:.0} µs, latency p99 {latency_p99_us:.0} µs",
                m.missed_periods
            )
        },
    );
}
