//! `supervisor watch`: one line per change the cell reports.

use cell_shared::messages::*;
use serde_json::json;

use super::{strike_json, strike_text, Printer};

/// Motion's state and the planner's phase changed (either may be unknown yet).
pub fn states(printer: &Printer, motion: Option<u32>, planner: Option<u32>) {
    let motion = motion.and_then(AxisState::from_code).map_or("?", AxisState::describe);
    let planner = planner.and_then(PlannerPhase::from_code).map_or("?", PlannerPhase::describe);
    printer.emit(json!({"event": "state", "motion": motion, "planner": planner}), || {
        format!("state: motion {motion}, planner {planner}")
    });
}

/// A cycle event worth a line: a measurement, a strike, a cycle's end.
pub fn event(printer: &Printer, e: &CycleEvent) {
    match e.event_kind() {
        Some(CycleEventKind::Measured) => printer.emit(
            json!({"event": "measured", "cycle_id": e.cycle_id, "after_strikes": e.strike_number, "offset_um": e.offset_before_m * 1e6}),
            || format!("measured {:.3} µm after {} strikes", e.offset_before_m * 1e6, e.strike_number),
        ),
        Some(CycleEventKind::Strike) => printer.emit(strike_json(e), || strike_text(e)),
        Some(CycleEventKind::Done) => {
            let end = CycleEnd::from_code(e.end).unwrap_or(CycleEnd::None);
            printer.emit(json!({"event": "cycle_end", "cycle_id": e.cycle_id, "end": end.describe()}), || {
                format!("cycle {} ended: {end}", e.cycle_id)
            });
        }
        _ => {}
    }
}

/// Motion's timing so far.
pub fn timing(printer: &Printer, m: &MotionStatus) {
    let (wake_p99_us, latency_p99_us) = (m.wake_p99_ns as f64 / 1e3, m.latency_p99_ns as f64 / 1e3);
    printer.emit(
        json!({"event": "timing", "missed_periods": m.missed_periods, "wake_p99_us": wake_p99_us, "latency_p99_us": latency_p99_us}),
        || {
            format!(
                "timing: missed {} periods, wake-up p99 {wake_p99_us:.0} µs, latency p99 {latency_p99_us:.0} µs",
                m.missed_periods
            )
        },
    );
}
