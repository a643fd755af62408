//! What the supervisor prints: one line per event, as text or as one JSON object per line.
//! Numbers are shown in the units operators read (µm, mm/min, mm/s); the JSON keys say so.

use cell_shared::messages::*;
use serde_json::{json, Value};

/// How a cycle ended, as `run` and `start` report it.
#[derive(Debug, Clone)]
pub struct CycleSummary {
    pub cycle_id: u64,
    pub converged: bool,
    pub strikes: u32,
    pub final_offset_m: f64,
    pub true_offset_m: Option<f64>,
    pub strategy: Strategy,
    pub end: CycleEnd,
    pub motion_reason: Option<Reason>,
    pub tolerance_m: f64,
    /// Simulated (plant) time and wall time the cycle took.
    pub plant_time_s: f64,
    pub wall_time_s: f64,
}

fn um(m: f64) -> Value {
    if m.is_finite() {
        json!((m * 1e9).round() / 1e3)
    } else {
        Value::Null
    }
}

fn strategy_name(code: u32) -> &'static str {
    Strategy::from_code(code).map_or("unknown", Strategy::describe)
}

pub fn mode_name(code: u32) -> &'static str {
    ImpulseMode::from_code(code).map_or("unknown", ImpulseMode::describe)
}

pub fn strike_json(e: &CycleEvent) -> Value {
    json!({
        "event": "strike",
        "cycle_id": e.cycle_id,
        "strike": e.strike_number,
        "max_strikes": e.max_strikes,
        "mode": mode_name(e.mode),
        "offset_before_um": um(e.offset_before_m),
        "offset_after_um": um(e.offset_after_m),
        "commanded_velocity_mm_per_min": e.commanded_velocity_m_per_s * 60_000.0,
        "velocity_before_contact_mm_per_s": e.velocity_before_contact_m_per_s * 1e3,
        "velocity_after_contact_mm_per_s": e.velocity_after_contact_m_per_s * 1e3,
        "strategy": strategy_name(e.strategy),
    })
}

pub fn strike_text(e: &CycleEvent) -> String {
    if ImpulseMode::from_code(e.mode) == Some(ImpulseMode::Push) {
        return format!(
            "push   {:>2}/{}  offset {:>10.3} µm -> {:>10.3} µm  at {:>7.1} mm/min (slow push: the slowest strike would overshoot)",
            e.strike_number,
            e.max_strikes,
            e.offset_before_m * 1e6,
            e.offset_after_m * 1e6,
            e.commanded_velocity_m_per_s * 60_000.0,
        );
    }
    format!(
        "strike {:>2}/{}  offset {:>10.3} µm -> {:>10.3} µm  at {:>7.1} mm/min  slide {:.2} -> {:.2} mm/s",
        e.strike_number,
        e.max_strikes,
        e.offset_before_m * 1e6,
        e.offset_after_m * 1e6,
        e.commanded_velocity_m_per_s * 60_000.0,
        e.velocity_before_contact_m_per_s * 1e3,
        e.velocity_after_contact_m_per_s * 1e3,
    )
}

pub fn done_json(s: &CycleSummary) -> Value {
    json!({
        "event": "cycle_done",
        "cycle_id": s.cycle_id,
        "converged": s.converged,
        "strikes": s.strikes,
        "final_offset_um": um(s.final_offset_m),
        "true_offset_um": s.true_offset_m.map_or(Value::Null, um),
        "tolerance_um": um(s.tolerance_m),
        "strategy": s.strategy.describe(),
        "end": s.end.describe(),
        "motion_reason": s.motion_reason.map(Reason::describe),
        "plant_time_s": s.plant_time_s,
        "wall_time_s": s.wall_time_s,
    })
}

pub fn done_text(s: &CycleSummary) -> String {
    let truth = s.true_offset_m.map_or(String::new(), |t| format!(", true {:.3} µm", t * 1e6));
    let reason = s.motion_reason.map_or(String::new(), |r| format!(" (motion: {r})"));
    let verdict = if s.converged { "centred" } else { "NOT centred" };
    format!(
        "{verdict}: {}{reason} after {} strike{} — measured {:.3} µm{truth} (tolerance {:.3} µm, {})",
        s.end,
        s.strikes,
        if s.strikes == 1 { "" } else { "s" },
        s.final_offset_m * 1e6,
        s.tolerance_m * 1e6,
        s.strategy
    )
}

/// Prints a line in the chosen format.
pub struct Printer {
    pub json: bool,
}

impl Printer {
    pub fn emit(&self, value: Value, text: impl FnOnce() -> String) {
        if self.json {
            println!("{value}");
        } else {
            println!("{}", text());
        }
    }

    pub fn info(&self, event: &str, text: &str) {
        self.emit(json!({"event": event, "message": text}), || text.to_string());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strike_json_reports_operator_units() {
        let e = CycleEvent {
            strike_number: 2,
            offset_before_m: 20e-3,
            offset_after_m: 13.5e-3,
            commanded_velocity_m_per_s: 5.0 / 60.0,
            ..Default::default()
        };
        let v = strike_json(&e);
        assert_eq!(v["strike"], 2);
        assert_eq!(v["offset_before_um"], 20000.0);
        assert!((v["commanded_velocity_mm_per_min"].as_f64().unwrap() - 5000.0).abs() < 1e-9);
    }

    #[test]
    fn done_json_has_the_contract_keys() {
        let s = CycleSummary {
            cycle_id: 1,
            converged: true,
            strikes: 5,
            final_offset_m: 1e-6,
            true_offset_m: Some(1.2e-6),
            strategy: Strategy::EnergyEq13,
            end: CycleEnd::Converged,
            motion_reason: None,
            tolerance_m: 2.5e-6,
            plant_time_s: 20.0,
            wall_time_s: 1.0,
        };
        let v = done_json(&s);
        for key in ["converged", "strikes", "final_offset_um", "true_offset_um", "strategy"] {
            assert!(!v[key].is_null(), "{key} missing");
        }
        assert_eq!(v["strategy"], "energy-eq13");
        assert_eq!(v["true_offset_um"], 1.2);
    }
}
