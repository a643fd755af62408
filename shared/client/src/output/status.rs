//! `supervisor status`: every daemon's block, as text or as one JSON object, and the exit
//! code the report earns.

use std::time::Duration;

use cell_shared::exit;
use cell_shared::messages::*;
use serde_json::{json, Value};

use crate::output::{phase_times_json, phase_times_text, planner_mode_name};
use crate::presence::Presence;

/// One daemon as `status` found it: its pid on the node registry, its last status (only
/// while it is alive) and how it looks from outside.
#[derive(Debug, Clone, Copy)]
pub struct Daemon<T> {
    pub pid: Option<i32>,
    pub status: Option<T>,
    pub presence: Presence,
}

impl<T> Daemon<T> {
    /// `role` as found: its pid on the registry (None: not running) and the last status it
    /// published, which counts only while it is alive.
    pub fn found(prefix: &str, role: &str, pid: Option<i32>, status: Option<T>) -> Self {
        let status = status.filter(|_| pid.is_some());
        Daemon { pid, presence: Presence::of(prefix, role, pid, status.is_some()), status }
    }
}

/// What `status` found on a prefix.
#[derive(Debug, Clone)]
pub struct StatusReport {
    pub prefix: String,
    /// How long `status` waited for the daemons to report.
    pub waited: Duration,
    pub motion: Daemon<MotionStatus>,
    pub planner: Daemon<PlannerStatus>,
    pub plant: Daemon<PlantStatus>,
    /// Shown, but not counted in the exit code: the cell runs without it (its cycles then
    /// leave no record).
    pub recorder: Daemon<RecorderStatus>,
}

impl StatusReport {
    fn presence(&self) -> [(&'static str, Presence); 3] {
        [
            ("motion", self.motion.presence),
            ("planner", self.planner.presence),
            ("plant-sim", self.plant.presence),
        ]
    }

    /// 3 when a daemon is not running, 5 when one is alive but silent, else 0.
    pub fn exit_code(&self) -> i32 {
        let presence = self.presence().map(|(_, p)| p);
        if presence.iter().any(|p| matches!(p, Presence::NotRunning { .. })) {
            exit::NOT_RUNNING
        } else if presence.iter().any(|p| matches!(p, Presence::Silent { .. })) {
            exit::TIMEOUT
        } else {
            exit::OK
        }
    }

    pub fn json(&self) -> Value {
        let presence = self.presence();
        let (motion, planner, plant) = (self.motion.status, self.planner.status, self.plant.status);
        json!({
            "event": "status",
            "prefix": self.prefix,
            "daemons": presence.iter().map(|(role, p)| (role.to_string(), p.json())).collect::<serde_json::Map<_, _>>(),
            "motion": motion.map(|m| json!({
                "pid": self.motion.pid,
                "state": AxisState::from_code(m.state).map(AxisState::describe),
                "last_fault": Reason::from_code(m.last_reason).map(Reason::describe),
                "realtime": m.realtime != 0,
                "realtime_missing": realtime_missing(m.realtime_missing),
                "periods": m.periods,
                "missed_periods": m.missed_periods,
                "overruns": m.overruns,
                "rejected_samples": m.rejected_samples,
                "wake_lateness_us": percentiles_us(m.wake_p50_ns, m.wake_p99_ns, m.wake_p999_ns, m.wake_max_ns),
                "latency_us": percentiles_us(m.latency_p50_ns, m.latency_p99_ns, m.latency_p999_ns, m.latency_max_ns),
                "last_request_result": Reason::from_code(m.last_request_result).map(Reason::describe),
                "active_cycle_id": m.active_cycle_id,
                "slide_position_mm": m.slide_position_m * 1e3,
            })),
            "planner": planner.map(|p| json!({
                "pid": self.planner.pid,
                "phase": PlannerPhase::from_code(p.phase).map(PlannerPhase::describe),
                "cycle_id": p.cycle_id,
                "strikes": p.strikes,
                "last_offset_um": if p.last_offset_m.is_finite() { json!(p.last_offset_m * 1e6) } else { json!(null) },
                "planner_mode": planner_mode_name(p.mode),
                "cycle_time_s": p.cycle_time_s,
                "phase_times_s": phase_times_json(&p.phase_times),
            })),
            "plant_sim": plant.map(|p| json!({
                "pid": self.plant.pid,
                "lockstep": p.lockstep != 0,
                "time_s": p.time_ns as f64 * 1e-9,
                "late_commands": p.late_commands,
                "stalls": p.stalls,
                "stalled_periods": p.stalled_periods,
                "contacts": p.strikes,
                "drive_watchdog_tripped": p.flags & TRUTH_WATCHDOG_TRIPPED != 0,
                "slide_at_hard_stop": p.flags & TRUTH_HARD_STOP != 0,
                "part_slipping_unpushed": p.flags & TRUTH_PART_SLIPPING_UNPUSHED != 0,
            })),
            "recorder": self.recorder.status.map(|r| json!({
                "pid": self.recorder.pid,
                "recording_cycle_id": (r.recording != 0).then_some(r.recording_cycle_id),
                "last_record_cycle_id": (r.last_record_cycle_id != 0).then_some(r.last_record_cycle_id),
                "last_record": RecordResult::from_code(r.last_record_result).map(RecordResult::describe),
                "records_kept": r.records_kept,
                "records_bytes": r.records_bytes,
                "records_removed": r.records_removed,
            })),
            "recorder_running": self.recorder.pid.is_some(),
        })
    }

    pub fn text(&self) -> String {
        let waited = self.waited;
        [
            format!("cell '{}'", self.prefix),
            block("motion", &self.motion, waited, motion_lines),
            block("planner", &self.planner, waited, planner_lines),
            block("plant-sim", &self.plant, waited, plant_lines),
            match self.recorder.pid {
                Some(_) => block("recorder", &self.recorder, waited, recorder_lines),
                None => format!("  {:<ROLE_WIDTH$} not running: cycles leave no run record", "recorder"),
            },
        ]
        .join("\n")
    }
}

/// Width of the role column the blocks' lines are aligned after.
const ROLE_WIDTH: usize = 10;

/// A daemon's block of text: its role in a column of its own, then its lines (from its
/// status, after its pid; or what its presence says), each aligned under the first.
fn block<T>(role: &str, daemon: &Daemon<T>, waited: Duration, lines: fn(&str, &T) -> Vec<String>) -> String {
    let lines = match &daemon.status {
        Some(status) => lines(&format!("pid {:<7}", daemon.pid.unwrap_or(0)), status),
        None => vec![daemon.presence.text(waited).unwrap_or_default()],
    };
    let indent = format!("\n{:width$}", "", width = ROLE_WIDTH + 3);
    format!("  {role:<ROLE_WIDTH$} {}", lines.join(&indent))
}

fn motion_lines(pid: &str, m: &MotionStatus) -> Vec<String> {
    let state = AxisState::from_code(m.state).map_or("?", AxisState::describe);
    let fault = Reason::from_code(m.last_reason).map_or("?", Reason::describe);
    let missing = match m.realtime_missing {
        0 => String::new(),
        bits => format!(" (missing: {})", realtime_missing(bits).join(", ")),
    };
    let counts = [
        ("periods", m.periods),
        ("missed", m.missed_periods),
        ("overruns", m.overruns),
        ("rejected samples", m.rejected_samples),
    ]
    .map(|(what, n)| format!("{what} {n}"))
    .join(" ");
    let wake = percentiles_text([m.wake_p50_ns, m.wake_p99_ns, m.wake_p999_ns, m.wake_max_ns]);
    let latency = percentiles_text([m.latency_p50_ns, m.latency_p99_ns, m.latency_p999_ns, m.latency_max_ns]);
    vec![
        format!("{pid} {state:<12} fault: {fault}"),
        format!("realtime: {}{missing}  {counts}", m.realtime != 0),
        format!("wake-up lateness p50/p99/p99.9/max {wake} µs  latency {latency} µs"),
    ]
}

fn planner_lines(pid: &str, p: &PlannerStatus) -> Vec<String> {
    let phase = PlannerPhase::from_code(p.phase).map_or("?", PlannerPhase::describe);
    let cycle = match p.cycle_id {
        0 => "no cycle yet".to_string(),
        id => format!("cycle {id} strikes {} offset {:.3} µm", p.strikes, p.last_offset_m * 1e6),
    };
    let mode = planner_mode_name(p.mode).unwrap_or("?");
    let times = match p.cycle_id {
        0 => String::new(),
        _ => format!("  cycle {:.2} s: {}", p.cycle_time_s, phase_times_text(&p.phase_times)),
    };
    vec![format!("{pid} {phase:<12} {cycle}"), format!("mode {mode}{times}")]
}

fn plant_lines(pid: &str, p: &PlantStatus) -> Vec<String> {
    let clock = if p.lockstep != 0 { "lockstep" } else { "realtime" };
    let time_s = p.time_ns as f64 * 1e-9;
    vec![format!(
        "{pid} {clock} t = {time_s:.1} s, late commands {}{}",
        p.late_commands,
        plant_conditions(p.flags)
    )]
}

fn recorder_lines(pid: &str, r: &RecorderStatus) -> Vec<String> {
    let now =
        if r.recording != 0 { format!("recording cycle {}", r.recording_cycle_id) } else { "idle".into() };
    let last = match RecordResult::from_code(r.last_record_result) {
        Some(RecordResult::None) | None => "no record yet".to_string(),
        Some(result) => format!("last record: cycle {} {}", r.last_record_cycle_id, result.describe()),
    };
    vec![format!(
        "{pid} {now}, {last}; {} records kept ({}), {} removed",
        r.records_kept,
        crate::retention::human_bytes(r.records_bytes),
        r.records_removed
    )]
}

/// p50/p99/p99.9/max in whole µs.
fn percentiles_text(ns: [u64; 4]) -> String {
    ns.map(|n| format!("{:.0}", n as f64 / 1e3)).join("/")
}

fn realtime_missing(bits: u32) -> Vec<&'static str> {
    [(RT_NO_FIFO, "SCHED_FIFO"), (RT_NO_MEMLOCK, "memory lock"), (RT_NO_PIN, "CPU pinning")]
        .into_iter()
        .filter(|(bit, _)| bits & bit != 0)
        .map(|(_, what)| what)
        .collect()
}

fn percentiles_us(p50: u64, p99: u64, p999: u64, max: u64) -> Value {
    json!({"p50": p50 as f64 / 1e3, "p99": p99 as f64 / 1e3, "p99_9": p999 as f64 / 1e3, "max": max as f64 / 1e3})
}

fn plant_conditions(flags: u32) -> String {
    let mut text = String::new();
    for (bit, what) in [
        (TRUTH_WATCHDOG_TRIPPED, "drive watchdog tripped (torque off)"),
        (TRUTH_HARD_STOP, "slide at a hard stop"),
        (TRUTH_PART_SLIPPING_UNPUSHED, "part slipping on the table"),
        (TRUTH_PART_LOST, "part beyond the probe"),
    ] {
        if flags & bit != 0 {
            text.push_str(", ");
            text.push_str(what);
        }
    }
    text
}

#[cfg(test)]
mod tests {
    use super::*;
    use cell_shared::config::PlannerMode;

    fn motion() -> MotionStatus {
        MotionStatus {
            state: AxisState::Standstill.code(),
            last_reason: Reason::None.code(),
            realtime: 0,
            realtime_missing: RT_NO_FIFO | RT_NO_PIN,
            periods: 123_456,
            missed_periods: 7,
            overruns: 2,
            rejected_samples: 1,
            wake_p50_ns: 12_400,
            wake_p99_ns: 80_600,
            wake_p999_ns: 1_250_000,
            wake_max_ns: 4_000_499,
            latency_p50_ns: 3_000,
            latency_p99_ns: 9_500,
            latency_p999_ns: 20_000,
            latency_max_ns: 51_000,
            active_cycle_id: 9,
            slide_position_m: -1.5e-3,
            ..Default::default()
        }
    }

    fn report() -> StatusReport {
        let planner = PlannerStatus {
            phase: PlannerPhase::Idle.code(),
            cycle_id: 42,
            strikes: 3,
            last_offset_m: 12.3456e-6,
            mode: PlannerMode::OnTheFly.code(),
            cycle_time_s: 6.12,
            phase_times: CyclePhaseTimes {
                measuring_s: 1.1,
                settling_s: 0.8,
                awaiting_angle_s: 2.4,
                approach_s: 0.6,
                striking_s: 1.22,
            },
            ..Default::default()
        };
        let plant = PlantStatus {
            lockstep: 1,
            flags: TRUTH_HARD_STOP | TRUTH_PART_LOST,
            time_ns: 12_345_000_000,
            late_commands: 4,
            strikes: 5,
            stalls: 2,
            stalled_periods: 9,
            ..Default::default()
        };
        StatusReport {
            prefix: "cell-a".into(),
            waited: Duration::from_millis(300),
            motion: Daemon { pid: Some(101), status: Some(motion()), presence: Presence::Reporting },
            planner: Daemon { pid: Some(102), status: Some(planner), presence: Presence::Reporting },
            plant: Daemon { pid: Some(103), status: Some(plant), presence: Presence::Reporting },
            recorder: Daemon {
                pid: Some(104),
                status: Some(RecorderStatus {
                    last_record_cycle_id: 41,
                    last_record_result: RecordResult::Written.code(),
                    records_kept: 12,
                    records_bytes: 14_200_000,
                    ..Default::default()
                }),
                presence: Presence::Reporting,
            },
        }
    }

    #[test]
    fn text_of_a_reporting_cell_is_pinned() {
        assert_eq!(
            report().text(),
            "cell 'cell-a'\n\
             \x20 motion     pid 101     standstill   fault: no fault\n\
             \x20            realtime: false (missing: SCHED_FIFO, CPU pinning)  periods 123456 missed 7 overruns 2 rejected samples 1\n\
             \x20            wake-up lateness p50/p99/p99.9/max 12/81/1250/4000 µs  latency 3/10/20/51 µs\n\
             \x20 planner    pid 102     idle         cycle 42 strikes 3 offset 12.346 µm\n\
             \x20            mode on-the-fly  cycle 6.12 s: measuring 1.10, settling 0.80, awaiting angle 2.40, approach 0.60, striking 1.22\n\
             \x20 plant-sim  pid 103     lockstep t = 12.3 s, late commands 4, slide at a hard stop, part beyond the probe\n\
             \x20 recorder   pid 104     idle, last record: cycle 41 written; 12 records kept (14.2 MB), 0 removed"
        );
    }

    #[test]
    fn text_of_absent_daemons_and_a_fresh_planner_is_pinned() {
        let mut r = report();
        r.motion = Daemon { pid: None, status: None, presence: Presence::NotRunning { last_heard: None } };
        r.planner.status = Some(PlannerStatus { phase: PlannerPhase::Idle.code(), ..Default::default() });
        r.plant = Daemon { pid: Some(103), status: None, presence: Presence::Running { pid: 103 } };
        r.recorder = Daemon { pid: None, status: None, presence: Presence::NotRunning { last_heard: None } };
        assert_eq!(
            r.text(),
            "cell 'cell-a'\n\
             \x20 motion     not running\n\
             \x20 planner    pid 102     idle         no cycle yet\n\
             \x20            mode ?\n\
             \x20 plant-sim  pid 103     running, but no status within 0.3 s\n\
             \x20 recorder   not running: cycles leave no run record"
        );
        assert_eq!(r.exit_code(), exit::NOT_RUNNING);
        r.motion.presence = Presence::Silent { pid: 101, since: None };
        assert_eq!(r.exit_code(), exit::TIMEOUT);
    }

    #[test]
    fn text_names_no_missing_real_time_step_when_none_failed() {
        let mut r = report();
        r.motion.status = Some(MotionStatus { realtime: 1, realtime_missing: 0, state: 99, ..motion() });
        let text = r.text();
        assert!(text.contains("pid 101     ?            fault: no fault\n"), "{text}");
        assert!(text.contains("\n             realtime: true  periods 123456 missed 7"), "{text}");
    }

    /// A record whose recording was dropped (a full disk) is not reported as "written".
    #[test]
    fn a_record_without_its_recording_says_so() {
        let mut r = report();
        r.recorder.status.as_mut().unwrap().last_record_result = RecordResult::WrittenWithoutRecording.code();
        let said = "written without its recording (the disk filled, or the file could not be made)";
        assert!(r.text().contains(&format!("last record: cycle 41 {said};")), "{}", r.text());
        assert_eq!(r.json()["recorder"]["last_record"], said);
    }

    #[test]
    fn json_is_pinned() {
        let v = report().json();
        assert_eq!(v["daemons"]["plant-sim"], json!({"condition": "reporting"}));
        assert_eq!(
            v["motion"].to_string(),
            r#"{"active_cycle_id":9,"last_fault":"no fault","last_request_result":"no fault","latency_us":{"max":51.0,"p50":3.0,"p99":9.5,"p99_9":20.0},"missed_periods":7,"overruns":2,"periods":123456,"pid":101,"realtime":false,"realtime_missing":["SCHED_FIFO","CPU pinning"],"rejected_samples":1,"slide_position_mm":-1.5,"state":"standstill","wake_lateness_us":{"max":4000.499,"p50":12.4,"p99":80.6,"p99_9":1250.0}}"#
        );
        assert_eq!(
            v["planner"].to_string(),
            r#"{"cycle_id":42,"cycle_time_s":6.12,"last_offset_um":12.3456,"phase":"idle","phase_times_s":{"approach":0.6,"awaiting_angle":2.4,"measuring":1.1,"settling":0.8,"striking":1.22},"pid":102,"planner_mode":"on-the-fly","strikes":3}"#
        );
        let mut stopped = report();
        stopped.planner.status.as_mut().unwrap().mode = PlannerMode::Stopped.code();
        assert_eq!(stopped.json()["planner"]["planner_mode"], "stopped");
        assert!(stopped.text().contains("\n             mode stopped  cycle 6.12 s: measuring 1.10,"));
        stopped.planner.status.as_mut().unwrap().mode = 0;
        assert!(stopped.json()["planner"]["planner_mode"].is_null());
        assert_eq!(
            v["plant_sim"].to_string(),
            r#"{"contacts":5,"drive_watchdog_tripped":false,"late_commands":4,"lockstep":true,"part_slipping_unpushed":false,"pid":103,"slide_at_hard_stop":true,"stalled_periods":9,"stalls":2,"time_s":12.345}"#
        );
        assert_eq!(report().exit_code(), exit::OK);
    }
}
