//! What the supervisor prints: one line per event, as text or as one JSON object per line.
//! Numbers are shown in the units operators read (µm, mm/min, mm/s); the JSON keys say so.

use cell_models::cycle_time::CycleTimeBound;
use cell_shared::config::PlannerMode;
use cell_shared::form::DOMINANT_LOBES;
use cell_shared::messages::*;
use serde_json::{json, Value};
use std::cell::Cell;
use std::io::{IsTerminal, Write};
use std::time::{Duration, Instant};

pub mod status;
pub mod watch;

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
    /// What the cell's configuration adds to the end's reason (for a part beyond the probe's
    /// range: the range, and where the part would be measured).
    pub end_detail: Option<String>,
    /// Simulated (plant) time and wall time the cycle took.
    pub plant_time_s: f64,
    pub wall_time_s: f64,
    /// How the cell struck (None: the planner named no mode it knows).
    pub planner_mode: Option<PlannerMode>,
    /// The planner's plant time from the acceptance to the end, and where it went.
    pub cycle_time_s: f64,
    pub phase_times: CyclePhaseTimes,
    /// The fastest the cycle could have been (`cell_models::cycle_time::lower_bound`), and the
    /// start offset it was computed for.
    pub lower_bound: CycleTimeBound,
    pub lower_bound_start_offset_m: f64,
    /// The part's form, from the cycle's last whole turn (not measured: NaN roundness), and
    /// the simulator's truth of it.
    pub form: MeasuredForm,
    pub true_roundness_m: Option<f64>,
}

/// `form_lobes` of the JSON outputs: the dominant lobes, largest first.
pub fn form_lobes_json(form: &MeasuredForm) -> Value {
    if !form.measured() {
        return Value::Null;
    }
    let lobes = form.dominant_lobes(DOMINANT_LOBES);
    Value::Array(lobes.iter().map(|&(k, a)| json!({"lobes": k, "amplitude_um": um(a)})).collect())
}

/// `form 1.02 µm peak-to-valley, lobes 2 (0.41), 3 (0.22), 5 (0.10 µm)`, or None when no
/// whole turn measured it.
pub fn form_text(form: &MeasuredForm) -> Option<String> {
    form.measured().then(|| {
        let lobes: Vec<String> = form
            .dominant_lobes(DOMINANT_LOBES)
            .iter()
            .map(|(k, a)| format!("{k} ({:.2})", a * 1e6))
            .collect();
        format!("form {:.2} µm peak-to-valley, lobes {} µm", form.peak_to_valley_m * 1e6, lobes.join(", "))
    })
}

/// The planner mode a code names, as the outputs write it (`null` / `?` when unknown).
pub fn planner_mode_name(code: u32) -> Option<&'static str> {
    PlannerMode::from_code(code).map(PlannerMode::name)
}

/// `phase_times_s` of the JSON outputs.
pub fn phase_times_json(t: &CyclePhaseTimes) -> Value {
    json!({
        "measuring": t.measuring_s,
        "settling": t.settling_s,
        "awaiting_angle": t.awaiting_angle_s,
        "approach": t.approach_s,
        "striking": t.striking_s,
    })
}

/// `measuring 1.10, settling 0.80, awaiting angle 2.40, approach 0.60, striking 1.22` (s).
pub fn phase_times_text(t: &CyclePhaseTimes) -> String {
    format!(
        "measuring {:.2}, settling {:.2}, awaiting angle {:.2}, approach {:.2}, striking {:.2}",
        t.measuring_s, t.settling_s, t.awaiting_angle_s, t.approach_s, t.striking_s
    )
}

/// The bound's parts, for the run record.
pub fn lower_bound_json(bound: &CycleTimeBound, start_offset_m: f64) -> Value {
    json!({
        "total_s": bound.total_s,
        "start_offset_um": um(start_offset_m),
        "strikes": bound.strikes,
        "first_strike_s": bound.first_strike_s,
        "between_strikes_s": bound.between_strikes_s,
        "final_measurement_s": bound.final_measurement_s,
    })
}

/// Metres in µm to the nanometre, or null when not measured (NaN).
pub fn um(m: f64) -> Value {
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

/// The strategy a cycle event names (an unknown code reads as adaptive, the default).
pub fn strategy_of(e: &CycleEvent) -> Strategy {
    Strategy::from_code(e.strategy).unwrap_or(Strategy::Adaptive)
}

/// The planner accepted the cycle `accepted` names.
pub fn cycle_started_json(accepted: &CycleEvent) -> Value {
    json!({
        "event": "cycle_started",
        "cycle_id": accepted.cycle_id,
        "strategy": strategy_of(accepted).describe(),
        "max_strikes": accepted.max_strikes,
        "tolerance_um": accepted.tolerance_m * 1e6,
    })
}

pub fn cycle_started_text(accepted: &CycleEvent) -> String {
    format!(
        "cycle {} started: {}, tolerance {:.3} µm, at most {} strikes",
        accepted.cycle_id,
        strategy_of(accepted),
        accepted.tolerance_m * 1e6,
        accepted.max_strikes
    )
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
        "planner_mode": planner_mode_name(e.planner_mode),
        "table_velocity_rad_per_s": e.table_velocity_rad_per_s,
        "cycle_time_s": e.cycle_time_s,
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
    let contact = if e.velocity_before_contact_m_per_s.is_nan() {
        // The planner's mark of a contact motion did not feel (samples missed through it).
        "contact not felt".to_string()
    } else {
        format!(
            "slide {:.2} -> {:.2} mm/s",
            e.velocity_before_contact_m_per_s * 1e3,
            e.velocity_after_contact_m_per_s * 1e3
        )
    };
    format!(
        "strike {:>2}/{}  offset {:>10.3} µm -> {:>10.3} µm  at {:>7.1} mm/min  {contact}",
        e.strike_number,
        e.max_strikes,
        e.offset_before_m * 1e6,
        e.offset_after_m * 1e6,
        e.commanded_velocity_m_per_s * 60_000.0,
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
        "end_detail": s.end_detail,
        "plant_time_s": s.plant_time_s,
        "wall_time_s": s.wall_time_s,
        "planner_mode": s.planner_mode.map(PlannerMode::name),
        "cycle_time_s": s.cycle_time_s,
        "cycle_time_lower_bound_s": s.lower_bound.total_s,
        "phase_times_s": phase_times_json(&s.phase_times),
        "roundness_um": if s.form.measured() { um(s.form.peak_to_valley_m) } else { Value::Null },
        "form_lobes": form_lobes_json(&s.form),
        "true_roundness_um": s.true_roundness_m.map_or(Value::Null, um),
    })
}

pub fn done_text(s: &CycleSummary) -> String {
    let truth = s.true_offset_m.map_or(String::new(), |t| format!(", true {:.3} µm", t * 1e6));
    let reason = s.motion_reason.map_or(String::new(), |r| format!(" (motion: {r})"))
        + &s.end_detail.as_ref().map_or(String::new(), |d| format!(" ({d})"));
    let verdict = if s.converged { "centred" } else { "NOT centred" };
    // A cycle that ended before its first measurement (a frozen probe, a part beyond its
    // range) has no offset to print.
    let measured = if s.final_offset_m.is_finite() {
        format!("measured {:.3} µm", s.final_offset_m * 1e6)
    } else {
        "nothing measured".to_string()
    };
    let mode = s.planner_mode.map_or("?", PlannerMode::name);
    let form = form_text(&s.form).map_or(String::new(), |f| {
        let truth = s.true_roundness_m.map_or(String::new(), |t| format!(", true {:.2} µm", t * 1e6));
        format!("\n{f}{truth}")
    });
    format!(
        "{verdict}: {}{reason} after {} strike{} — {measured}{truth} (tolerance {:.3} µm, {})\n\
         cycle {:.2} s (lower bound {:.2} s, {mode}): {}{form}",
        s.end,
        s.strikes,
        if s.strikes == 1 { "" } else { "s" },
        s.tolerance_m * 1e6,
        s.strategy,
        s.cycle_time_s,
        s.lower_bound.total_s,
        phase_times_text(&s.phase_times),
    )
}

/// Prints a line in the chosen format.
/// Writes results to stdout: JSON lines or text, and on a terminal a progress line (on
/// stderr, redrawn in place) that each result line clears first. Piped or `--json`, the
/// output stays line-oriented with no progress line at all.
pub struct Printer {
    pub json: bool,
    /// Nothing is printed (a cycle run as one of an experiment's many).
    silent: bool,
    progress: bool,
    progress_shown: Cell<bool>,
    progress_drawn_at: Cell<Option<Instant>>,
}

/// Redraw the progress line at most this often.
const PROGRESS_REDRAW: Duration = Duration::from_millis(100);

impl Printer {
    pub fn new(json: bool) -> Self {
        let terminal = std::io::stdout().is_terminal() && std::io::stderr().is_terminal();
        Self {
            json,
            silent: false,
            progress: terminal && !json,
            progress_shown: Cell::new(false),
            progress_drawn_at: Cell::new(None),
        }
    }

    /// A printer that prints nothing.
    pub fn silent() -> Self {
        Self {
            json: true,
            silent: true,
            progress: false,
            progress_shown: Cell::new(false),
            progress_drawn_at: Cell::new(None),
        }
    }

    pub fn emit(&self, value: Value, text: impl FnOnce() -> String) {
        self.clear_progress();
        if self.silent {
        } else if self.json {
            crate::stdout::line(&value.to_string());
        } else {
            crate::stdout::line(&text());
        }
    }

    pub fn info(&self, event: &str, text: &str) {
        self.emit(json!({"event": event, "message": text}), || text.to_string());
    }

    /// Redraws the progress line (terminal only; rate-limited).
    pub fn progress(&self, text: impl FnOnce() -> String) {
        if !self.progress || self.progress_drawn_at.get().is_some_and(|t| t.elapsed() < PROGRESS_REDRAW) {
            return;
        }
        let mut err = std::io::stderr().lock();
        let _ = write!(err, "\r\x1b[2K{}", fit_width(&text(), terminal_columns()));
        let _ = err.flush();
        self.progress_shown.set(true);
        self.progress_drawn_at.set(Some(Instant::now()));
    }

    fn clear_progress(&self) {
        if self.progress_shown.replace(false) {
            let mut err = std::io::stderr().lock();
            let _ = write!(err, "\r\x1b[2K");
            let _ = err.flush();
            self.progress_drawn_at.set(None);
        }
    }
}

/// The terminal's width on standard error (80 when it cannot be read).
fn terminal_columns() -> usize {
    let mut size = libc::winsize { ws_row: 0, ws_col: 0, ws_xpixel: 0, ws_ypixel: 0 };
    // SAFETY: TIOCGWINSZ only writes the winsize it is given.
    let read = unsafe { libc::ioctl(libc::STDERR_FILENO, libc::TIOCGWINSZ, &mut size) } == 0;
    if read && size.ws_col > 0 {
        size.ws_col as usize
    } else {
        80
    }
}

/// `line` cut to fit `columns` (one column spare, so the cursor never wraps it): a
/// redrawn line that wraps leaves a copy behind on every redraw.
pub fn fit_width(line: &str, columns: usize) -> String {
    let room = columns.saturating_sub(1);
    match line.char_indices().nth(room) {
        Some((cut, _)) => format!("{}…", &line[..line[..cut].char_indices().last().map_or(0, |(i, _)| i)]),
        None => line.to_string(),
    }
}

impl Drop for Printer {
    fn drop(&mut self) {
        self.clear_progress();
    }
}

/// Where a running cycle stands, for the progress line.
#[derive(Debug, Clone, Copy, Default)]
pub struct CycleProgress {
    pub strikes: u32,
    pub max_strikes: u32,
    pub start_offset_m: f64,
    pub offset_m: f64,
    pub tolerance_m: f64,
    /// Plant time since the cycle was accepted, and the fastest the cycle could be.
    pub cycle_time_s: f64,
    pub lower_bound_s: f64,
}

/// Columns of the progress line's bar (without its brackets).
const PROGRESS_BAR: usize = 10;

impl CycleProgress {
    /// Share of the way from the first measured offset to the tolerance, on a log scale
    /// (each strike removes a roughly constant factor, so this advances evenly).
    pub fn fraction(&self) -> f64 {
        let (d0, d, tol) = (self.start_offset_m, self.offset_m, self.tolerance_m);
        if !(d0 > tol && d.is_finite() && d > 0.0) {
            return if d.is_finite() && d <= tol { 1.0 } else { 0.0 };
        }
        ((d0 / d).ln() / (d0 / tol).ln()).clamp(0.0, 1.0)
    }

    /// `[####------] strike 2/30  offset 223.607 µm  awaiting angle  6.1 s (≥ 3.9 s)`: at
    /// most 80 columns up to 99 strikes, offsets under 100 mm and cycles under 1000 s.
    pub fn line(&self, activity: &str) -> String {
        let filled = (self.fraction() * PROGRESS_BAR as f64).round() as usize;
        let offset = match self.offset_m * 1e6 {
            um if um >= 1000.0 => format!("offset {um:.1} µm"),
            um if um.is_finite() => format!("offset {um:.3} µm"),
            _ => "offset not measured yet".to_string(),
        };
        format!(
            "[{}{}] strike {}/{}  {offset}  {activity}  {:.1} s (≥ {:.1} s)",
            "#".repeat(filled),
            "-".repeat(PROGRESS_BAR - filled),
            self.strikes,
            self.max_strikes,
            self.cycle_time_s,
            self.lower_bound_s,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A strike whose contact motion did not feel says so, in text and as JSON nulls.
    #[test]
    fn a_strike_with_a_contact_not_felt_says_so() {
        let felt = CycleEvent {
            strike_number: 3,
            max_strikes: 30,
            velocity_before_contact_m_per_s: 0.042,
            velocity_after_contact_m_per_s: 0.031,
            ..Default::default()
        };
        assert!(strike_text(&felt).ends_with("slide 42.00 -> 31.00 mm/s"), "{}", strike_text(&felt));
        let unfelt = CycleEvent {
            velocity_before_contact_m_per_s: f64::NAN,
            velocity_after_contact_m_per_s: f64::NAN,
            ..felt
        };
        assert!(strike_text(&unfelt).ends_with("contact not felt"), "{}", strike_text(&unfelt));
        let json = strike_json(&unfelt);
        assert!(json["velocity_before_contact_mm_per_s"].is_null(), "{json}");
    }

    #[test]
    fn a_progress_line_is_cut_to_the_terminal_with_a_column_spare() {
        let line = "[####------] strike 1/30  offset 500.000 µm  awaiting angle  2.5 s (≥ 1.9 s)";
        assert_eq!(fit_width(line, 200), line);
        for columns in [20, 40, 60] {
            let cut = fit_width(line, columns);
            assert_eq!(cut.chars().count(), columns - 1, "{cut}");
            assert!(cut.ends_with('…'), "{cut}");
            assert!(line.starts_with(cut.trim_end_matches('…')), "{cut}");
        }
        assert_eq!(fit_width(line, 0), "…");
    }

    #[test]
    fn progress_advances_on_a_log_scale_toward_the_tolerance() {
        let mut p = CycleProgress {
            strikes: 2,
            max_strikes: 30,
            start_offset_m: 20e-3,
            offset_m: f64::NAN,
            tolerance_m: 2.5e-6,
            cycle_time_s: 1.34,
            lower_bound_s: 3.8502,
        };
        assert_eq!(p.fraction(), 0.0);
        assert!(p.line("measuring").contains("strike 2/30  offset not measured yet  measuring"));
        // 20 mm → 2.5 µm is a factor 8000; halfway on the log scale is √8000 ≈ 223.6 µm.
        p.offset_m = 20e-3 / 8000f64.sqrt();
        assert!((p.fraction() - 0.5).abs() < 1e-12);
        assert_eq!(
            p.line("striking"),
            "[#####-----] strike 2/30  offset 223.607 µm  striking  1.3 s (≥ 3.9 s)"
        );
        p.offset_m = 13.35734e-3;
        assert!(p.line("approach").contains("  offset 13357.3 µm  approach  "), "{}", p.line("approach"));
        p.offset_m = 1e-6;
        assert_eq!(p.fraction(), 1.0);
        // The widest line fits 80 columns.
        let widest = CycleProgress {
            strikes: 99,
            max_strikes: 99,
            offset_m: 99.99994e-3,
            cycle_time_s: 999.94,
            lower_bound_s: 99.94,
            ..p
        };
        let line = widest.line("awaiting angle");
        assert!(line.chars().count() <= 80, "{} columns: {line}", line.chars().count());
    }

    #[test]
    fn strike_json_reports_operator_units() {
        let e = CycleEvent {
            strike_number: 2,
            offset_before_m: 20e-3,
            offset_after_m: 13.5e-3,
            commanded_velocity_m_per_s: 5.0 / 60.0,
            planner_mode: PlannerMode::OnTheFly.code(),
            table_velocity_rad_per_s: 6.25,
            cycle_time_s: 1.5,
            ..Default::default()
        };
        let v = strike_json(&e);
        assert_eq!(v["strike"], 2);
        assert_eq!(v["offset_before_um"], 20000.0);
        assert!((v["commanded_velocity_mm_per_min"].as_f64().unwrap() - 5000.0).abs() < 1e-9);
        assert_eq!(v["planner_mode"], "on-the-fly");
        assert_eq!(
            (v["table_velocity_rad_per_s"].as_f64(), v["cycle_time_s"].as_f64()),
            (Some(6.25), Some(1.5))
        );
        assert!(strike_json(&CycleEvent::default())["planner_mode"].is_null());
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
            end_detail: None,
            plant_time_s: 20.0,
            wall_time_s: 1.0,
            planner_mode: Some(PlannerMode::OnTheFly),
            cycle_time_s: 6.12,
            phase_times: phase_times(),
            lower_bound: CycleTimeBound { total_s: 3.85, strikes: 4, ..Default::default() },
            lower_bound_start_offset_m: 20e-3,
            form: oval(),
            true_roundness_m: Some(1.03e-6),
        };
        let v = done_json(&s);
        assert_eq!(v["roundness_um"], 1.0);
        assert_eq!(v["true_roundness_um"], 1.03);
        assert_eq!(v["form_lobes"][0], json!({"lobes": 2, "amplitude_um": 0.4}));
        assert_eq!(v["form_lobes"].as_array().map(Vec::len), Some(3));
        assert_eq!(
            done_text(&s).lines().nth(2),
            Some("form 1.00 µm peak-to-valley, lobes 2 (0.40), 3 (0.10), 4 (0.00) µm, true 1.03 µm")
        );
        let unmeasured = CycleSummary { form: MeasuredForm::default(), ..s.clone() };
        assert!(
            done_json(&unmeasured)["roundness_um"].is_null()
                && done_json(&unmeasured)["form_lobes"].is_null()
        );
        assert_eq!(done_text(&unmeasured).lines().count(), 2);
        for key in ["converged", "strikes", "final_offset_um", "true_offset_um", "strategy"] {
            assert!(!v[key].is_null(), "{key} missing");
        }
        assert_eq!(v["strategy"], "energy-eq13");
        assert_eq!(v["true_offset_um"], 1.2);
        assert_eq!(v["planner_mode"], "on-the-fly");
        assert_eq!(v["cycle_time_s"], 6.12);
        assert_eq!(v["cycle_time_lower_bound_s"], 3.85);
        assert_eq!(
            v["phase_times_s"],
            json!({"measuring": 1.1, "settling": 0.8, "awaiting_angle": 2.4, "approach": 0.6, "striking": 1.22})
        );
        let stopped = CycleSummary { planner_mode: Some(PlannerMode::Stopped), ..s.clone() };
        assert_eq!(done_json(&stopped)["planner_mode"], "stopped");
        assert!(done_json(&CycleSummary { planner_mode: None, ..s.clone() })["planner_mode"].is_null());
        let text = done_text(&s);
        assert_eq!(
            text.lines().nth(1),
            Some(
                "cycle 6.12 s (lower bound 3.85 s, on-the-fly): measuring 1.10, settling 0.80, \
                 awaiting angle 2.40, approach 0.60, striking 1.22"
            ),
            "{text}"
        );
        assert!(
            text.starts_with("centred: offset inside tolerance after 5 strikes — measured 1.000 µm"),
            "{text}"
        );
        let bound =
            lower_bound_json(&CycleTimeBound { total_s: 3.85, strikes: 4, ..Default::default() }, 20e-3);
        assert_eq!((bound["total_s"].as_f64(), bound["strikes"].as_u64()), (Some(3.85), Some(4)));
        assert_eq!(bound["start_offset_um"], 20000.0);
    }

    /// A measured oval: 0.4 µm in 2 lobes, 0.1 µm in 3, 1.0 µm peak-to-valley (as stated).
    fn oval() -> MeasuredForm {
        let mut form = MeasuredForm { peak_to_valley_m: 1.0e-6, ..Default::default() };
        form.cos_m[2] = 0.4e-6;
        form.sin_m[3] = 0.1e-6;
        form
    }

    fn phase_times() -> CyclePhaseTimes {
        CyclePhaseTimes {
            measuring_s: 1.1,
            settling_s: 0.8,
            awaiting_angle_s: 2.4,
            approach_s: 0.6,
            striking_s: 1.22,
        }
    }

    #[test]
    fn a_part_beyond_the_probes_range_is_told_the_range_and_where_it_would_be_measured() {
        let probe = cell_shared::probe::Probe {
            range_min_m: -2e-3,
            range_max_m: 2e-3,
            resolution_m: 50e-9,
            spindle_error_m: 0.0,
            spindle_phase_rad: 0.0,
            geometry: cell_shared::probe::ProbeGeometry::POINT,
            lag_s: 0.0,
            spindle_lobes: Default::default(),
        };
        let s = CycleSummary {
            cycle_id: 1,
            converged: false,
            strikes: 0,
            final_offset_m: f64::NAN,
            true_offset_m: Some(0.02),
            strategy: Strategy::Adaptive,
            end: CycleEnd::ProbeOutOfRange,
            motion_reason: None,
            tolerance_m: 2.5e-6,
            end_detail: Some(probe.beyond_range_advice(0.03)),
            plant_time_s: 2.0,
            wall_time_s: 0.1,
            planner_mode: None,
            cycle_time_s: 2.0,
            phase_times: CyclePhaseTimes { measuring_s: 2.0, ..Default::default() },
            lower_bound: CycleTimeBound::default(),
            lower_bound_start_offset_m: 0.02,
            form: MeasuredForm::default(),
            true_roundness_m: None,
        };
        let text = done_text(&s);
        for needed in
            ["NOT centred", "beyond what the probe can measure", "[-2.000, +2.000] mm", "within 4.99"]
        {
            assert!(text.contains(needed), "{needed}: {text}");
        }
        assert!(
            text.ends_with(
                "\ncycle 2.00 s (lower bound 0.00 s, ?): measuring 2.00, settling 0.00, \
                                awaiting angle 0.00, approach 0.00, striking 0.00"
            ),
            "{text}"
        );
        assert_eq!(done_json(&s)["end_detail"], s.end_detail.unwrap());
    }
}
