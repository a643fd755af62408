//! `supervisor status`: every daemon's block, as text or as one JSON object, and the exit
//! code the report earns.

use std::time::Duration;

use cell_shared::exit;
use cell_shared::messages::*;
use serde_json::{json, Value};

use crate::presence::Presence;

/// One daemon as `status` found it: its pid on the node registry, its last status (only
/// while it is alive) and how it looks from outside.
#[derive(Debug, Clone, Copy)]
pub struct Daemon<T> {
    pub pid: Option<i32>,
    pub status: Option<T>,
    pub presence: Presence,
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
            })),
            "plant_sim": plant.map(|p| json!({
                "pid": self.plant.pid,
                "lockstep": p.lockstep != 0,
                "time_s": p.time_ns as f64 * 1e-9,
                "late_commands": p.late_commands,
                "contacts": p.strikes,
                "drive_watchdog_tripped": p.flags & TRUTH_WATCHDOG_TRIPPED != 0,
                "slide_at_hard_stop": p.flags & TRUTH_HARD_STOP != 0,
                "part_slipping_unpushed": p.flags & TRUTH_PART_SLIPPING_UNPUSHED != 0,
            })),
        })
    }

    pub fn text(&self) -> String {
        let prefix = &self.prefix;
        let presence = self.presence();
        let waited = self.waited;
        let (motion, planner, plant) = (self.motion.status, self.planner.status, self.plant.status);
        let alive = |role: &str| match role {
            "motion" => self.motion.pid,
            "planner" => self.planner.pid,
            _ => self.plant.pid,
        };
        let absent = |role: &str| {
            let p = presence.iter().find(|(r, _)| *r == role).map(|(_, p)| p).expect("a daemon role");
            format!("  {role:<10} {}", p.text(waited).unwrap_or_default())
        };
        let mut lines = vec![format!("cell '{prefix}'")];
        lines.push(match motion {
            Some(m) => format!(
                "  motion     pid {:<7} {:<12} fault: {}\n             realtime: {}{}  periods {} missed {} overruns {} rejected samples {}\n             \
                 wake-up lateness p50/p99/p99.9/max {:.0}/{:.0}/{:.0}/{:.0} µs  latency {:.0}/{:.0}/{:.0}/{:.0} µs",
                alive("motion").unwrap_or(0),
                AxisState::from_code(m.state).map_or("?", AxisState::describe),
                Reason::from_code(m.last_reason).map_or("?", Reason::describe),
                m.realtime != 0,
                if m.realtime_missing != 0 { format!(" (missing: {})", realtime_missing(m.realtime_missing).join(", ")) } else { String::new() },
                m.periods,
                m.missed_periods,
                m.overruns,
                m.rejected_samples,
                m.wake_p50_ns as f64 / 1e3,
                m.wake_p99_ns as f64 / 1e3,
                m.wake_p999_ns as f64 / 1e3,
                m.wake_max_ns as f64 / 1e3,
                m.latency_p50_ns as f64 / 1e3,
                m.latency_p99_ns as f64 / 1e3,
                m.latency_p999_ns as f64 / 1e3,
                m.latency_max_ns as f64 / 1e3,
            ),
            None => absent("motion"),
        });
        lines.push(match planner {
            Some(p) if p.cycle_id == 0 => format!(
                "  planner    pid {:<7} {:<12} no cycle yet",
                alive("planner").unwrap_or(0),
                PlannerPhase::from_code(p.phase).map_or("?", PlannerPhase::describe)
            ),
            Some(p) => format!(
                "  planner    pid {:<7} {:<12} cycle {} strikes {} offset {:.3} µm",
                alive("planner").unwrap_or(0),
                PlannerPhase::from_code(p.phase).map_or("?", PlannerPhase::describe),
                p.cycle_id,
                p.strikes,
                p.last_offset_m * 1e6
            ),
            None => absent("planner"),
        });
        lines.push(match plant {
            Some(p) => format!(
                "  plant-sim  pid {:<7} {} t = {:.1} s, late commands {}{}",
                alive("plant-sim").unwrap_or(0),
                if p.lockstep != 0 { "lockstep" } else { "realtime" },
                p.time_ns as f64 * 1e-9,
                p.late_commands,
                plant_conditions(p.flags)
            ),
            None => absent("plant-sim"),
        });
        lines.join("\n")
    }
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
            ..Default::default()
        };
        let plant = PlantStatus {
            lockstep: 1,
            flags: TRUTH_HARD_STOP | TRUTH_PART_LOST,
            time_ns: 12_345_000_000,
            late_commands: 4,
            strikes: 5,
            ..Default::default()
        };
        StatusReport {
            prefix: "cell-a".into(),
            waited: Duration::from_millis(300),
            motion: Daemon { pid: Some(101), status: Some(motion()), presence: Presence::Reporting },
            planner: Daemon { pid: Some(102), status: Some(planner), presence: Presence::Reporting },
            plant: Daemon { pid: Some(103), status: Some(plant), presence: Presence::Reporting },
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
             \x20 plant-sim  pid 103     lockstep t = 12.3 s, late commands 4, slide at a hard stop, part beyond the probe"
        );
    }

    #[test]
    fn text_of_absent_daemons_and_a_fresh_planner_is_pinned() {
        let mut r = report();
        r.motion = Daemon { pid: None, status: None, presence: Presence::NotRunning { last_heard: None } };
        r.planner.status = Some(PlannerStatus { phase: PlannerPhase::Idle.code(), ..Default::default() });
        r.plant = Daemon { pid: Some(103), status: None, presence: Presence::Running { pid: 103 } };
        assert_eq!(
            r.text(),
            "cell 'cell-a'\n\
             \x20 motion     not running\n\
             \x20 planner    pid 102     idle         no cycle yet\n\
             \x20 plant-sim  pid 103     running, but no status within 0.3 s"
        );
        assert_eq!(r.exit_code(), exit::NOT_RUNNING);
        r.motion.presence = Presence::Silent { pid: 101, since: None };
        assert_eq!(r.exit_code(), exit::TIMEOUT);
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
            r#"{"cycle_id":42,"last_offset_um":12.3456,"phase":"idle","pid":102,"strikes":3}"#
        );
        assert_eq!(
            v["plant_sim"].to_string(),
            r#"{"contacts":5,"drive_watchdog_tripped":false,"late_commands":4,"lockstep":true,"part_slipping_unpushed":false,"pid":103,"slide_at_hard_stop":true,"time_s":12.345}"#
        );
        assert_eq!(report().exit_code(), exit::OK);
    }
}
