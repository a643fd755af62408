//! Run records: every cycle the supervisor follows leaves a folder
//! `<supervisor.runs_dir>/<cycle id>/` with `summary.json` (configuration, result, per-strike
//! table), `strikes.csv`, `offset.svg`, `polar.svg` and `recording.mcap` (every service's
//! traffic, for Foxglove). The files are written into
//! `<cycle id>.incomplete/` and the folder is renamed when all are in place, so a crash
//! leaves either a complete record or one clearly marked incomplete, never a torn file.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use cell_shared::config::CellConfig;
use cell_shared::messages::*;
use serde_json::{json, Value};

use crate::experiment::svg::{self, Mark, Point, Series};
use crate::output::{self, CycleSummary};
use crate::recorder::Traffic;

const INCOMPLETE: &str = ".incomplete";

/// The most a record's `summary.json` may hold when read back (a 1000-strike cycle's is
/// under 1 MiB).
pub const SUMMARY_MAX_BYTES: u64 = 16 << 20;
/// The most a record's `recording.mcap` may hold when read back (a lockstep cycle's is a
/// few MB).
pub const RECORDING_MAX_BYTES: u64 = 1 << 30;

/// A run id is the name of a folder the recorder or an experiment writes in the runs
/// folder, and nothing else: `<cycle id>` (decimal digits), `<cycle id>.incomplete`, or an
/// experiment's `KIND-<unix seconds>`. Anything else (`..`, a `/`, an empty id) would name
/// a path outside the runs folder.
pub fn check_run_id(id: &str) -> Result<(), String> {
    let digits = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
    let cycle = id.strip_suffix(INCOMPLETE).unwrap_or(id);
    if digits(cycle) || crate::experiment::kind_of_folder(id).is_some() {
        return Ok(());
    }
    Err(format!(
        "run id '{id}' is not allowed: a run id is a record's folder name, a cycle id (decimal \
         digits, e.g. 1797326109684723558, or with {INCOMPLETE}) or an experiment's {}-<unix \
         seconds>; see `supervisor runs list`",
        crate::experiment::KINDS.join("|")
    ))
}

/// The folder of run `id` in `runs_dir`, once `id` is known to be a run id ([`check_run_id`]).
pub fn run_folder(runs_dir: &Path, id: &str) -> Result<PathBuf, String> {
    check_run_id(id).map(|()| runs_dir.join(id))
}

/// Where the recorded cycle ran: only a cycle on daemons started for it (`run`) starts from
/// a state its record describes (configuration, seed, placement), so only it can be replayed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Origin {
    /// `run`: new daemons, one cycle.
    NewCell,
    /// `start`: a cell that was already up (its past is not in the record).
    RunningCell,
}

impl Origin {
    pub fn name(self) -> &'static str {
        match self {
            Origin::NewCell => "new cell",
            Origin::RunningCell => "running cell",
        }
    }
}

/// One cycle's record in the making: its folder, and the events the summary and plots are
/// drawn from. The recording itself is [`Traffic`]'s, begun here.
pub struct CycleRecorder {
    pub cycle_id: u64,
    partial: PathBuf,
    origin: Origin,
    /// Why there is no recording (the folder or file could not be made).
    traffic_error: Option<String>,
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
            .map_err(|e| format!("cannot create {}: {e}", partial.display()))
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
    ) -> Result<Written, String> {
        let base = Path::new(&config.supervisor.runs_dir);
        let final_dir = base.join(self.cycle_id.to_string());
        let partial = self.partial.clone();
        let mut recording = match (&self.traffic_error, traffic.finish()) {
            (Some(e), _) => json!({"error": e}),
            (None, Ok(messages)) => json!({"file": "recording.mcap", "messages": messages}),
            (None, Err(e)) => json!({"file": "recording.mcap", "error": e}),
        };
        let with_recording = recording.get("error").is_none();
        // What the recorder lost of each channel (a stall past a subscriber's buffer).
        recording["sequence_gaps"] = traffic.sequence_gaps();
        let fail = |what: &str, e: std::io::Error| format!("run record {}: {what}: {e}", final_dir.display());
        std::fs::create_dir_all(&partial).map_err(|e| fail("cannot create the folder", e))?;
        let mut summary_json = self.summary_json(config, outcome);
        summary_json["recording"] = recording;
        let tolerance_m = outcome.map_or(config.tolerance_m(), |s| s.tolerance_m);
        let files = [
            ("summary.json", serde_json::to_string_pretty(&summary_json).expect("json")),
            ("strikes.csv", self.strikes_csv()),
            ("offset.svg", self.offset_svg(outcome, config.planner.strategy, tolerance_m)),
            ("polar.svg", self.polar_svg(config, outcome, tolerance_m)),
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
            "strike,mode,offset_before_um,offset_after_um,commanded_velocity_mm_per_min,velocity_before_contact_mm_per_s,velocity_after_contact_mm_per_s,friction_estimate,restitution_estimate,slide_mass_estimate_kg,part_mass_estimate_kg\n",
        );
        for e in &self.strikes {
            let _ = writeln!(
                csv,
                "{},{},{:.4},{:.4},{:.3},{:.4},{:.4},{:.5},{:.5},{:.4},{:.4}",
                e.strike_number,
                crate::output::mode_name(e.mode),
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

/// A record's `summary.json`, read back (a regular file of at most [`SUMMARY_MAX_BYTES`]).
pub fn read_summary(path: &Path) -> Result<Value, String> {
    let text = cell_shared::config::read_regular_text(path, SUMMARY_MAX_BYTES, "a run summary")?;
    serde_json::from_str(&text).map_err(|e| format!("not a run summary: {e}"))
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

/// One line per record in the runs folder, newest first: (folder name, summary or None if
/// incomplete).
pub fn list(runs_dir: &Path) -> std::io::Result<Vec<(String, Option<Value>)>> {
    let mut rows = Vec::new();
    if !runs_dir.exists() {
        return Ok(rows);
    }
    for entry in std::fs::read_dir(runs_dir)? {
        let entry = entry?;
        if !entry.file_type()?.is_dir() {
            continue;
        }
        let name = entry.file_name().to_string_lossy().to_string();
        let summary = if name.ends_with(INCOMPLETE) {
            None
        } else {
            read_summary(&entry.path().join("summary.json")).ok()
        };
        rows.push((name, summary));
    }
    rows.sort_by(|a, b| b.0.cmp(&a.0));
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;
    use cell_shared::config::PlannerMode;
    use cell_models::cycle_time::lower_bound;

    fn summary(config: &CellConfig) -> CycleSummary {
        let phase_times = CyclePhaseTimes {
            measuring_s: 1.1,
            settling_s: 0.8,
            awaiting_angle_s: 2.4,
            approach_s: 0.6,
            striking_s: 1.22,
        };
        CycleSummary {
            cycle_id: 7,
            converged: true,
            strikes: 4,
            final_offset_m: 1e-6,
            true_offset_m: None,
            strategy: Strategy::Adaptive,
            end: CycleEnd::Converged,
            motion_reason: None,
            tolerance_m: 2.5e-6,
            end_detail: None,
            plant_time_s: 6.2,
            wall_time_s: 0.1,
            planner_mode: Some(PlannerMode::OnTheFly),
            cycle_time_s: 6.12,
            phase_times,
            lower_bound: lower_bound(config, 20e-3),
            lower_bound_start_offset_m: 20e-3,
        }
    }

    fn recorder(measurements: Vec<(f64, f64)>, strikes: Vec<CycleEvent>) -> CycleRecorder {
        CycleRecorder {
            cycle_id: 7,
            partial: PathBuf::new(),
            origin: Origin::NewCell,
            traffic_error: None,
            config_sources: Value::Null,
            measurements,
            strikes,
            end: None,
            axes_at_rest_at_end: Some(true),
        }
    }

    #[test]
    fn summary_json_has_the_cycle_time_its_phases_and_the_lower_bound() {
        let config = CellConfig::default();
        let summary = summary(&config);
        let strike = CycleEvent {
            kind: CycleEventKind::Strike.code(),
            strike_number: 1,
            planner_mode: PlannerMode::OnTheFly.code(),
            table_velocity_rad_per_s: 6.0,
            cycle_time_s: 0.7,
            ..Default::default()
        };
        let recorder = recorder(vec![(20e-3, 1.0)], vec![strike]);
        let v = recorder.summary_json(&config, Ok(&summary));
        let result = &v["result"];
        assert_eq!(result["planner_mode"], "on-the-fly");
        assert_eq!(result["cycle_time_s"], 6.12);
        assert!((result["cycle_time_lower_bound_s"].as_f64().unwrap() - 3.850_208).abs() < 1e-6, "{result}");
        assert_eq!(
            result["phase_times_s"],
            json!({"measuring": 1.1, "settling": 0.8, "awaiting_angle": 2.4, "approach": 0.6, "striking": 1.22})
        );
        let bound = &v["cycle_time_lower_bound"];
        assert_eq!(bound["total_s"], result["cycle_time_lower_bound_s"]);
        assert_eq!((bound["strikes"].as_u64(), bound["start_offset_um"].as_f64()), (Some(4), Some(20000.0)));
        assert!((bound["first_strike_s"].as_f64().unwrap() - 0.600_208).abs() < 1e-6, "{bound}");
        assert_eq!(
            (bound["between_strikes_s"].as_f64(), bound["final_measurement_s"].as_f64()),
            (Some(3.0), Some(0.25))
        );
        let strike = &v["strikes"][0];
        assert_eq!(
            (strike["planner_mode"].as_str(), strike["table_velocity_rad_per_s"].as_f64()),
            (Some("on-the-fly"), Some(6.0))
        );
        assert_eq!(strike["cycle_time_s"], 0.7);
    }

    /// A real cycle id is 16 to 19 digits: in the title it would drown what the chart shows.
    #[test]
    fn the_plots_keep_the_cycle_id_in_the_subtitle_and_draw_pushes_as_pushes() {
        let config = CellConfig::default();
        let summary = CycleSummary { cycle_id: 1_797_712_478_279_446_123, ..summary(&config) };
        let impulse = |n: u32, mode: ImpulseMode, after_m: f64| CycleEvent {
            kind: CycleEventKind::Strike.code(),
            strike_number: n,
            mode: mode.code(),
            offset_after_m: after_m,
            ..Default::default()
        };
        let strikes = vec![impulse(1, ImpulseMode::Strike, 40e-6), impulse(2, ImpulseMode::Push, 1e-6)];
        let recorder = CycleRecorder {
            cycle_id: summary.cycle_id,
            ..recorder(vec![(2e-3, 1.0), (40e-6, 4.1), (1e-6, 4.0)], strikes)
        };
        for (name, svg) in [
            ("run-offset", recorder.offset_svg(Ok(&summary), summary.strategy, summary.tolerance_m)),
            ("run-polar", recorder.polar_svg(&config, Ok(&summary), summary.tolerance_m)),
        ] {
            svg::tests::check_readable(&svg, name);
            let texts: Vec<String> = svg::tests::labels(&svg).into_iter().map(|l| l.0).collect();
            assert!(!texts[0].contains("1797712478279446123"), "{name}: title {:?}", texts[0]);
            assert!(
                texts[1].contains("cycle 1797712478279446123") && texts[1].contains("centred"),
                "{name}: {:?}",
                texts[1]
            );
            let marks: Vec<String> = svg::tests::markers(&svg, "mark").into_iter().map(|m| m.0).collect();
            assert_eq!(marks, ["start", "strike", "push"], "{name}");
        }
    }

    #[test]
    fn the_plots_of_a_cycle_that_measured_nothing_say_it_is_not_centred() {
        let config = CellConfig::default();
        let summary = CycleSummary {
            converged: false,
            strikes: 0,
            final_offset_m: f64::NAN,
            end: CycleEnd::ProbeFrozen,
            ..summary(&config)
        };
        let recorder = recorder(Vec::new(), Vec::new());
        for (name, svg) in [
            ("frozen-offset", recorder.offset_svg(Ok(&summary), summary.strategy, summary.tolerance_m)),
            ("frozen-polar", recorder.polar_svg(&config, Ok(&summary), summary.tolerance_m)),
        ] {
            svg::tests::check_readable(&svg, name);
            assert!(svg::tests::markers(&svg, "mark").is_empty(), "{name}: a point drawn");
            let texts: Vec<String> = svg::tests::labels(&svg).into_iter().map(|l| l.0).collect();
            assert!(texts.iter().any(|t| t == svg::NOT_MEASURED), "{name}: {texts:?}");
            assert!(texts[1].contains("NOT centred: the probe reading froze"), "{name}: {:?}", texts[1]);
        }
    }

    #[test]
    fn run_ids_are_record_folder_names_only() {
        for id in ["1797326109684723558", "7", "1797000000000000001.incomplete", "montecarlo-1797000000"] {
            assert_eq!(check_run_id(id), Ok(()), "{id}");
        }
        for id in [
            "",
            "..",
            "../evil",
            "/etc",
            "12/34",
            ".incomplete",
            "12.incomplete/..",
            "+12",
            " 12",
            "paper-",
            "x-12",
        ] {
            let err = check_run_id(id).unwrap_err();
            assert!(err.starts_with(&format!("run id '{id}' is not allowed: ")), "{err}");
            assert!(
                err.contains("cycle id (decimal digits") && err.contains("paper|montecarlo|envelope-"),
                "{err}"
            );
        }
        assert_eq!(run_folder(Path::new("runs"), "42"), Ok(PathBuf::from("runs/42")));
    }

    fn done(end: CycleEnd) -> CycleEvent {
        CycleEvent {
            cycle_id: 7,
            kind: CycleEventKind::Done.code(),
            end: end.code(),
            strike_number: 4,
            offset_after_m: 0.712e-6,
            ..Default::default()
        }
    }

    /// A record written as lost after the cycle's end (the cell brought down before the
    /// slide was home) says how it ended; one lost before its end says that is unknown.
    #[test]
    fn a_lost_record_says_how_the_cycle_ended_or_that_it_is_unknown() {
        let config = CellConfig::default();
        let mut recorder = recorder(vec![(20e-3, 1.0)], Vec::new());
        let unknown = recorder.summary_json(&config, Err("the cell was brought down"));
        assert_eq!(
            unknown["result"],
            json!({"lost": "the cell was brought down", "converged": null, "converged_known": false, "strikes": 0})
        );
        assert!(recorder.subtitle(Err("down"), Strategy::Adaptive).contains("result unknown"));
        recorder.on_event(&done(CycleEnd::Converged));
        let known = recorder.summary_json(&config, Err("the cell was brought down"));
        assert_eq!(
            known["result"],
            json!({"lost": "the cell was brought down", "converged": true, "converged_known": true,
                   "end": "offset inside tolerance", "strikes": 4, "final_offset_um": 0.712})
        );
        assert!(!recorder.subtitle(Err("down"), Strategy::Adaptive).contains("NOT centred"));
        recorder.on_event(&done(CycleEnd::StrikeLimit));
        assert_eq!(recorder.summary_json(&config, Err("x"))["result"]["converged"], false);
    }

    /// A torn recording as a killed recorder leaves it: the chunk written out at the
    /// cycle's end (`Traffic::flush`), then no footer.
    fn torn_recording(path: &Path, events: &[CycleEvent]) {
        let file = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
        let mut writer =
            mcap::WriteOptions::new().compression(Some(mcap::Compression::Zstd)).create(file).unwrap();
        let schema = writer.add_schema("cell.CycleEvent", "jsonschema", b"{}").unwrap();
        let channel = writer.add_channel(schema, "cell/cycle-events", "json", &Default::default()).unwrap();
        for (n, e) in events.iter().enumerate() {
            let header = mcap::records::MessageHeader {
                channel_id: channel,
                sequence: n as u32,
                log_time: n as u64,
                publish_time: 0,
            };
            let json = serde_json::to_vec(&crate::recorder::typed::to_json(e)).unwrap();
            writer.write_to_known_channel(&header, &json).unwrap();
        }
        writer.flush().unwrap();
        // Killed: no footer, no drop (which would finish the file).
        std::mem::forget(writer);
    }

    /// A killed recorder's `.incomplete` folder is finished as lost with the end its
    /// recording holds (another cycle's end is not taken), or as unknown without one.
    #[test]
    fn a_stale_record_takes_its_end_from_its_torn_recording() {
        let runs = std::env::temp_dir().join(format!("stale-records-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&runs);
        let mut config = CellConfig::default();
        config.supervisor.runs_dir = runs.display().to_string();
        let other = CycleEvent { cycle_id: 8, ..done(CycleEnd::StrikeLimit) };
        let strike = CycleEvent { kind: CycleEventKind::Strike.code(), ..done(CycleEnd::None) };
        for (id, events) in [(7, vec![other, strike, done(CycleEnd::Converged)]), (9, vec![other])] {
            let folder = runs.join(format!("{id}{INCOMPLETE}"));
            std::fs::create_dir_all(&folder).unwrap();
            torn_recording(&folder.join("recording.mcap"), &events);
        }
        let mut done = finish_stale(&config);
        done.sort();
        assert_eq!(done.iter().map(|d| d.0).collect::<Vec<_>>(), [7, 9], "{done:?}");
        let result = |id: u64| {
            read_summary(&runs.join(id.to_string()).join("summary.json")).unwrap()["result"].clone()
        };
        let (seven, nine) = (result(7), result(9));
        assert_eq!((&seven["converged"], &seven["converged_known"]), (&json!(true), &json!(true)), "{seven}");
        assert_eq!(
            (&seven["end"], &seven["strikes"]),
            (&json!("offset inside tolerance"), &json!(4)),
            "{seven}"
        );
        assert_eq!((&nine["converged"], &nine["converged_known"]), (&Value::Null, &json!(false)), "{nine}");
        std::fs::remove_dir_all(&runs).unwrap();
    }
}
