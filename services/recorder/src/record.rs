//! Run records: every cycle the supervisor follows leaves a folder
//! `<supervisor.runs_dir>/<cycle id>/` with `summary.json` (configuration, result, per-strike
//! table), `strikes.csv`, `offset.svg`, `polar.svg` and `recording.mcap` (every service's
//! traffic, for Foxglove). The files are written into
//! `<cycle id>.incomplete/` and the folder is renamed when all are in place, so a crash
//! leaves either a complete record or one clearly marked incomplete, never a torn file.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use cell_client::output::{self, CycleSummary};
use cell_client::plot::{self as svg, Mark, Point, Series};
use cell_client::records::{Origin, RECORDING_MAX_BYTES};
use cell_client::run_id::INCOMPLETE;
use cell_shared::config::CellConfig;
use cell_shared::messages::*;
use serde_json::{json, Value};

use crate::recording::{RecordingError, Traffic};

/// One cycle's record in the making: its folder, and the events the summary and plots are
/// drawn from. The recording itself is [`Traffic`]'s, begun here.
pub struct CycleRecorder {
    pub cycle_id: u64,
    partial: PathBuf,
    origin: Origin,
    /// Why there is no recording (the folder or file could not be made).
    traffic_error: Option<RecordingError>,
    /// Which daemon stated which part of the configuration (`running_config`).
    config_sources: Value,
    /// Every measurement: (magnitude, table-frame angle).
    measurements: Vec<(f64, f64)>,
    strikes: Vec<CycleEvent>,
    /// The cycle's end, once it came: a record written as lost after it (the cell brought
    /// down before the slide was home) still says how the cycle ended.
    end: Option<RecordedEnd>,
    /// Whether motion measured both axes at rest when the record ended (None: a record that
    /// ended otherwise, lost or cut short); after the cap the record ends moving.
    pub axes_at_rest_at_end: Option<bool>,
}

/// A run record that could not be written: its folder, the step that failed and the cause.
#[derive(Debug)]
pub struct RecordError {
    pub folder: PathBuf,
    pub what: &'static str,
    pub source: std::io::Error,
}

impl std::fmt::Display for RecordError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "run record {}: {}: {}", self.folder.display(), self.what, self.source)
    }
}

impl std::error::Error for RecordError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        Some(&self.source)
    }
}

/// A record written: its folder, and whether its recording is in it (a recording stopped
/// by a full disk is dropped, and the summary says why).
#[derive(Debug)]
pub struct Written {
    pub folder: PathBuf,
    pub with_recording: bool,
}

/// How a cycle ended, as far as its record saw: from its `Done` event.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedEnd {
    pub end: Option<CycleEnd>,
    pub strikes: u32,
    pub final_offset_m: f64,
}

impl RecordedEnd {
    /// From the `Done` event itself.
    pub fn of(done: &CycleEvent) -> Self {
        Self {
            end: CycleEnd::from_code(done.end),
            strikes: done.strike_number,
            final_offset_m: done.offset_after_m,
        }
    }

    /// From a `Done` event as the recording holds it (`recorder::typed`: codes by name).
    fn of_recorded(done: &Value) -> Self {
        let end = done["end"]
            .as_str()
            .and_then(|name| CycleEnd::ALL.iter().copied().find(|e| e.describe() == name));
        Self {
            end,
            strikes: done["strike_number"].as_u64().unwrap_or(0) as u32,
            final_offset_m: done["offset_after_m"].as_f64().unwrap_or(f64::NAN),
        }
    }

    fn converged(&self) -> bool {
        self.end == Some(CycleEnd::Converged)
    }
}

/// The result of a record written as lost (`why`). Whether the cycle centred the part is
/// taken from its end when the record saw it (`converged` true or false), and is `null`
/// with `"converged_known": false` when it did not: never a `false` nobody measured. Null
/// rather than a word such as "unknown", so that a reader's truth test stays right (`jq
/// 'select(.result.converged)'`, Python's `if result["converged"]:` take only centred
/// cycles; a string would be truthy), and `converged_known` says which null is which.
pub fn lost_result_json(why: &str, strikes: usize, end: Option<&RecordedEnd>) -> Value {
    match end {
        Some(e) => json!({
            "lost": why,
            "converged": e.converged(),
            "converged_known": true,
            "end": e.end.map(CycleEnd::describe),
            "strikes": e.strikes,
            "final_offset_um": output::um(e.final_offset_m),
        }),
        None => json!({"lost": why, "converged": null, "converged_known": false, "strikes": strikes}),
    }
}

impl CycleRecorder {
    /// Opens `<runs_dir>/<cycle id>.incomplete/` and starts `recording.mcap` there with the
    /// start request. Failing to record (full disk, no permission) is reported in the
    /// record, never fatal.
    pub fn begin(
        config: &CellConfig,
        start: &ControlRequest,
        origin: Origin,
        config_sources: Value,
        traffic: &mut Traffic,
    ) -> Self {
        let cycle_id = start.request_id;
        let partial = Path::new(&config.supervisor.runs_dir).join(format!("{cycle_id}{INCOMPLETE}"));
        let begun = std::fs::create_dir_all(&partial)
            .map_err(|source| RecordingError::Create { path: partial.clone(), source })
            .and_then(|_| {
                traffic.begin(&partial.join("recording.mcap"), metadata(config, cycle_id, origin), start)
            });
        Self {
            cycle_id,
            partial,
            origin,
            traffic_error: begun.err(),
            config_sources,
            measurements: Vec::new(),
            strikes: Vec::new(),
            end: None,
            axes_at_rest_at_end: None,
        }
    }

    pub fn on_event(&mut self, event: &CycleEvent) {
        match event.event_kind() {
            Some(CycleEventKind::Measured) => {
                self.measurements.push((event.offset_before_m, event.offset_phase_rad))
            }
            Some(CycleEventKind::Strike) => self.strikes.push(*event),
            Some(CycleEventKind::Done) => self.end = Some(RecordedEnd::of(event)),
            _ => {}
        }
    }

    /// A cycle that never ran (the planner refused it): no record.
    pub fn discard(self, traffic: &mut Traffic) {
        traffic.discard();
        let _ = std::fs::remove_dir_all(&self.partial);
    }

    /// Finishes the recording and writes the record of a cycle that ended (`Ok`) or was
    /// lost (`Err(why)`), from the configuration the daemons run; returns its folder and
    /// whether the recording is in it.
    pub fn write(
        self,
        config: &CellConfig,
        outcome: Result<&CycleSummary, &str>,
        traffic: &mut Traffic,
    ) -> Result<Written, RecordError> {
        let base = Path::new(&config.supervisor.runs_dir);
        let final_dir = base.join(self.cycle_id.to_string());
        let partial = self.partial.clone();
        let mut recording = match (&self.traffic_error, traffic.finish()) {
            (Some(e), _) => json!({"error": e.to_string()}),
            (None, Ok(messages)) => json!({"file": "recording.mcap", "messages": messages}),
            (None, Err(e)) => json!({"file": "recording.mcap", "error": e.to_string()}),
        };
        let with_recording = recording.get("error").is_none();
        // What the recorder lost of each channel (a stall past a subscriber's buffer).
        recording["sequence_gaps"] = traffic.sequence_gaps();
        let fail = |what: &'static str, source| RecordError { folder: final_dir.clone(), what, source };
        std::fs::create_dir_all(&partial).map_err(|e| fail("cannot create the folder", e))?;
        let mut summary_json = self.summary_json(config, outcome);
        summary_json["recording"] = recording;
        let tolerance_m = outcome.map_or(config.tolerance_m(), |s| s.tolerance_m);
        let files = [
            ("summary.json", serde_json::to_string_pretty(&summary_json).expect("json")),
            ("strikes.csv", self.strikes_csv()),
            ("offset.svg", self.offset_svg(outcome, config.planner.strategy, tolerance_m)),
            ("polar.svg", self.polar_svg(config, outcome, tolerance_m)),
            ("form.svg", self.form_svg(config, outcome)),
        ];
        for (name, text) in files {
            cell_runtime::daemon::write_atomically(&partial.join(name), &text).map_err(|e| fail(name, e))?;
        }
        std::fs::rename(&partial, &final_dir).map_err(|e| fail("cannot complete the folder", e))?;
        Ok(Written { folder: final_dir, with_recording })
    }

    fn summary_json(&self, config: &CellConfig, outcome: Result<&CycleSummary, &str>) -> Value {
        let (result, bound) = match outcome {
            Ok(summary) => {
                let mut result = output::done_json(summary);
                result.as_object_mut().expect("object").remove("event");
                let bound =
                    output::lower_bound_json(&summary.lower_bound, summary.lower_bound_start_offset_m);
                (result, bound)
            }
            Err(why) => (lost_result_json(why, self.strikes.len(), self.end.as_ref()), Value::Null),
        };
        json!({
            "cycle_id": self.cycle_id,
            "ran_on": self.origin.name(),
            "recorded_unix_s": std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs()),
            "result": result,
            "cycle_time_lower_bound": bound,
            "strikes": self.strikes.iter().map(output::strike_json).collect::<Vec<_>>(),
            "measurements_um": self.measurements.iter().map(|(m, a)| json!({"offset_um": m * 1e6, "angle_rad": a})).collect::<Vec<_>>(),
            "config": config,
            "config_stated_by": self.config_sources,
            "axes_at_rest_at_end": self.axes_at_rest_at_end,
        })
    }

    fn strikes_csv(&self) -> String {
        let mut csv = String::from(
            "strike,mode,offset_before_um,offset_after_um,commanded_velocity_mm_per_min,velocity_before_contact_mm_per_s,velocity_after_contact_mm_per_s,friction_estimate,restitution_estimate,slide_mass_estimate_kg,part_mass_estimate_kg,roundness_um\n",
        );
        for e in &self.strikes {
            // Empty where the measurement after the strike was shorter than a whole turn.
            let roundness = if e.form.measured() {
                format!("{:.4}", e.form.peak_to_valley_m * 1e6)
            } else {
                String::new()
            };
            let _ = writeln!(
                csv,
                "{},{},{:.4},{:.4},{:.3},{:.4},{:.4},{:.5},{:.5},{:.4},{:.4},{roundness}",
                e.strike_number,
                cell_client::output::mode_name(e.mode),
                e.offset_before_m * 1e6,
                e.offset_after_m * 1e6,
                e.commanded_velocity_m_per_s * 60_000.0,
                e.velocity_before_contact_m_per_s * 1e3,
                e.velocity_after_contact_m_per_s * 1e3,
                e.friction_estimate,
                e.restitution_estimate,
                e.slide_mass_estimate_kg,
                e.part_mass_estimate_kg
            );
        }
        csv
    }

    fn offset_svg(
        &self,
        outcome: Result<&CycleSummary, &str>,
        strategy: Strategy,
        tolerance_m: f64,
    ) -> String {
        let start = self.measurements.first().map_or(f64::NAN, |m| m.0 * 1e6);
        let points = std::iter::once(Point { x: 0.0, y: start, mark: Mark::Start })
            .chain(self.strikes.iter().map(|e| Point {
                x: e.strike_number as f64,
                y: e.offset_after_m * 1e6,
                mark: mark_of(e),
            }))
            .collect();
        let label = outcome.map_or(strategy, |s| s.strategy).describe().into();
        let series = [Series { label, points }];
        svg::offset_chart(
            "Off-centre distance after each impulse (measured)",
            &self.subtitle(outcome, strategy),
            &series,
            tolerance_m * 1e6,
        )
    }

    /// The plots' second line: which cycle (its long id kept out of the title) and how it
    /// ended (or that it was lost).
    fn subtitle(&self, outcome: Result<&CycleSummary, &str>, strategy: Strategy) -> String {
        let (strategy, verdict) = match outcome {
            Ok(s) if s.converged => (s.strategy, "centred".to_string()),
            Ok(s) => (s.strategy, format!("NOT centred: {}", s.end)),
            Err(why) => match self.end.as_ref().map(RecordedEnd::converged) {
                Some(true) => (strategy, format!("centred; its record was cut short ({why})")),
                Some(false) => (strategy, format!("NOT centred; its record was cut short ({why})")),
                None => (strategy, format!("lost before its end, result unknown ({why})")),
            },
        };
        format!("cycle {} · {} · {verdict}", self.cycle_id, strategy.describe())
    }

    /// The form the cycle's last whole turn measured (a lost record: its last strike's).
    fn form_svg(&self, config: &CellConfig, outcome: Result<&CycleSummary, &str>) -> String {
        let last_strikes = self.strikes.iter().rev().map(|e| e.form).find(MeasuredForm::measured);
        let form =
            outcome.map(|s| s.form).ok().filter(MeasuredForm::measured).or(last_strikes).unwrap_or_default();
        svg::form_chart(
            "Part form (measured, least-squares reference)",
            &self.subtitle(outcome, config.planner.strategy),
            &form,
            config.axes.probe_angle_rad,
        )
    }

    /// Measurement k (from 1) follows strike k: the planner measures after every impulse.
    fn polar_svg(
        &self,
        config: &CellConfig,
        outcome: Result<&CycleSummary, &str>,
        tolerance_m: f64,
    ) -> String {
        let points = self
            .measurements
            .iter()
            .enumerate()
            .map(|(k, (m, a))| Point {
                x: m * a.cos() * 1e6,
                y: m * a.sin() * 1e6,
                mark: k.checked_sub(1).and_then(|s| self.strikes.get(s)).map_or(Mark::Start, mark_of),
            })
            .collect();
        let series = [Series { label: "measured (probe)".into(), points }];
        svg::polar_chart(
            "Part path in the table frame (measured)",
            &self.subtitle(outcome, config.planner.strategy),
            &series,
            tolerance_m * 1e6,
            config.axes.probe_angle_rad,
        )
    }
}

fn mark_of(strike: &CycleEvent) -> Mark {
    Mark::after(ImpulseMode::from_code(strike.mode) == Some(ImpulseMode::Push))
}

/// The recording's `cell` metadata record: which cycle, where it ran, and the configuration.
fn metadata(
    config: &CellConfig,
    cycle_id: u64,
    origin: Origin,
) -> std::collections::BTreeMap<String, String> {
    [
        ("cycle_id", cycle_id.to_string()),
        ("ran_on", origin.name().to_string()),
        ("clock", config.cell.clock.name().to_string()),
        ("configuration", serde_json::to_string(config).expect("json")),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect()
}

/// Finishes the `.incomplete` folders a killed recorder left, as records of lost cycles
/// (what was recorded stays; a recording without its footer is said to be torn), each with
/// the cycle's end when its recording holds it ([`recorded_end`]), else as unknown
/// ([`lost_result_json`]). Returns each cycle id and what was done.
pub fn finish_stale(config: &CellConfig) -> Vec<(u64, String)> {
    let base = Path::new(&config.supervisor.runs_dir);
    let Ok(entries) = std::fs::read_dir(base) else { return Vec::new() };
    let mut done = Vec::new();
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        let Some(id) = name.strip_suffix(INCOMPLETE).and_then(|id| id.parse::<u64>().ok()) else { continue };
        let folder = entry.path();
        let recording = folder.join("recording.mcap");
        let bytes = cell_shared::config::read_regular_file(&recording, RECORDING_MAX_BYTES, "a recording")
            .unwrap_or_default();
        let readable = matches!(mcap::Summary::read(&bytes), Ok(Some(_)));
        let why = "the recorder stopped (killed or crashed) while recording this cycle";
        let summary = json!({
            "cycle_id": id,
            "result": lost_result_json(why, 0, recorded_end(&bytes, id).as_ref()),
            "recording": if readable {
                json!({"file": "recording.mcap"})
            } else {
                json!({"file": "recording.mcap", "error": "torn: the recorder stopped before its footer (read it as a stream)"})
            },
            "strikes": [],
            "measurements_um": [],
        });
        let final_dir = base.join(id.to_string());
        let written = cell_runtime::daemon::write_atomically(
            &folder.join("summary.json"),
            &serde_json::to_string_pretty(&summary).expect("json"),
        )
        .and_then(|_| std::fs::rename(&folder, &final_dir));
        done.push((
            id,
            match written {
                Ok(()) => format!("finished {} as the record of a lost cycle", final_dir.display()),
                Err(e) => format!("cannot finish {}: {e}", folder.display()),
            },
        ));
    }
    done
}

/// Cycle `id`'s end as its recording holds it (a torn recording is read as a stream, up to
/// where it tears): the recorder writes the chunk out when it sees the end
/// (`Traffic::flush`), so one killed after it leaves the end readable.
pub fn recorded_end(recording: &[u8], id: u64) -> Option<RecordedEnd> {
    let stream = mcap::MessageStream::new(recording).ok()?;
    stream
        .map_while(Result::ok)
        .filter(|m| m.channel.topic.ends_with(&format!("/{}", cell_shared::services::CYCLE_EVENTS.suffix)))
        .filter_map(|m| serde_json::from_slice::<Value>(&m.data).ok())
        .find(|v| v["kind"] == CycleEventKind::Done.describe() && v["cycle_id"].as_u64() == Some(id))
        .map(|done| RecordedEnd::of_recorded(&done))
}

#[cfg(test)]
mod tests;
