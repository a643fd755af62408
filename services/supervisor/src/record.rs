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
        }
    }

    pub fn on_event(&mut self, event: &CycleEvent) {
        match event.event_kind() {
            Some(CycleEventKind::Measured) => {
                self.measurements.push((event.offset_before_m, event.offset_phase_rad))
            }
            Some(CycleEventKind::Strike) => self.strikes.push(*event),
            _ => {}
        }
    }

    /// A cycle that never ran (the planner refused it): no record.
    pub fn discard(self, traffic: &mut Traffic) {
        traffic.discard();
        let _ = std::fs::remove_dir_all(&self.partial);
    }

    /// Finishes the recording and writes the record of a cycle that ended (`Ok`) or was
    /// lost (`Err(why)`), from the configuration the daemons run; returns its folder.
    pub fn write(
        self,
        config: &CellConfig,
        outcome: Result<&CycleSummary, &str>,
        traffic: &mut Traffic,
    ) -> Result<PathBuf, String> {
        let base = Path::new(&config.supervisor.runs_dir);
        let final_dir = base.join(self.cycle_id.to_string());
        let partial = self.partial.clone();
        let recording = match (&self.traffic_error, traffic.finish()) {
            (Some(e), _) => json!({"error": e}),
            (None, Ok(messages)) => json!({"file": "recording.mcap", "messages": messages}),
            (None, Err(e)) => json!({"file": "recording.mcap", "error": e}),
        };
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
        Ok(final_dir)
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
            Err(why) => {
                (json!({"converged": false, "lost": why, "strikes": self.strikes.len()}), Value::Null)
            }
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
            Err(why) => (strategy, format!("NOT centred: lost ({why})")),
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
/// (what was recorded stays; a recording without its footer is said to be torn). Returns
/// each cycle id and what was done.
pub fn finish_stale(config: &CellConfig) -> Vec<(u64, String)> {
    let base = Path::new(&config.supervisor.runs_dir);
    let Ok(entries) = std::fs::read_dir(base) else { return Vec::new() };
    let mut done = Vec::new();
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        let Some(id) = name.strip_suffix(INCOMPLETE).and_then(|id| id.parse::<u64>().ok()) else { continue };
        let folder = entry.path();
        let recording = folder.join("recording.mcap");
        let readable =
            std::fs::read(&recording).ok().is_some_and(|b| matches!(mcap::Summary::read(&b), Ok(Some(_))));
        let summary = json!({
            "cycle_id": id,
            "result": {"converged": false, "lost": "the recorder stopped (killed or crashed) while recording this cycle"},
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
            std::fs::read_to_string(entry.path().join("summary.json"))
                .ok()
                .and_then(|t| serde_json::from_str(&t).ok())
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
    use planner::cycle_time::lower_bound;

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
}
