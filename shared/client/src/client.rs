//! The ports a supervisor CLI opens on a running cell.

use std::time::{Duration, Instant};

use cell_shared::messages::*;
use cell_shared::services::{self, *};
use cell_shared::{config::CellConfig, exit};
use iceoryx2::prelude::*;

use crate::{CliError, CliResult};

/// How long a daemon has to answer a request (the messages say "within 5 s").
pub const ANSWER_TIMEOUT: Duration = Duration::from_secs(5);

/// Latest status of each daemon.
#[derive(Debug, Default, Clone, Copy)]
pub struct CellStatus {
    pub motion: Option<MotionStatus>,
    pub planner: Option<PlannerStatus>,
    pub plant: Option<PlantStatus>,
    pub truth: Option<GroundTruth>,
    pub recorder: Option<RecorderStatus>,
}

pub struct CellClient {
    _node: Node<ipc::Service>,
    control: Publisher<ControlRequest>,
    events: Subscriber<CycleEvent>,
    motion: Subscriber<MotionStatus>,
    planner: Subscriber<PlannerStatus>,
    plant: Subscriber<PlantStatus>,
    recorder: Subscriber<RecorderStatus>,
    /// Only for commands that report the simulator's truth (`run`, `start`): every new
    /// subscriber makes the plant's publisher set up a connection in its loop.
    truth: Option<Subscriber<GroundTruth>>,
    pub status: CellStatus,
    period_s: f64,
}

impl CellClient {
    /// Ports for control and status (no ground truth).
    pub fn open(config: &CellConfig) -> CliResult<Self> {
        Self::open_with(config, false, "supervisor")
    }

    /// Ports including the simulator's ground truth.
    pub fn open_with_truth(config: &CellConfig) -> CliResult<Self> {
        Self::open_with(config, true, "supervisor")
    }

    /// Ports including the ground truth, on a node named `node_name` (the recorder's).
    pub fn open_as(config: &CellConfig, node_name: &str) -> CliResult<Self> {
        Self::open_with(config, true, node_name)
    }

    /// The node the ports are on, for a caller's own ports.
    pub fn node(&self) -> &Node<ipc::Service> {
        &self._node
    }

    fn open_with(config: &CellConfig, with_truth: bool, node_name: &str) -> CliResult<Self> {
        let prefix = &config.cell.prefix;
        let node = services::create_node(prefix, node_name)?;
        Ok(Self {
            control: CONTROL.publisher(&node, prefix)?,
            events: CYCLE_EVENTS.subscriber(&node, prefix)?,
            motion: MOTION_STATUS.subscriber(&node, prefix)?,
            planner: PLANNER_STATUS.subscriber(&node, prefix)?,
            plant: PLANT_STATUS.subscriber(&node, prefix)?,
            recorder: RECORDER_STATUS.subscriber(&node, prefix)?,
            truth: if with_truth { Some(GROUND_TRUTH.subscriber(&node, prefix)?) } else { None },
            _node: node,
            status: CellStatus::default(),
            period_s: config.servo_period_s(),
        })
    }

    /// Sends a request built with [`request`] (or one of its kin); returns its id.
    pub fn send(&self, request: ControlRequest) -> CliResult<u64> {
        self.control.send_copy(request)?;
        Ok(request.request_id)
    }

    /// Sends a request of a kind that carries nothing but itself (abort, reset, shutdown);
    /// returns its id.
    pub fn send_control(&self, kind: ControlKind) -> CliResult<u64> {
        self.send(request(kind))
    }

    /// Drains the status services, keeping the newest of each.
    pub fn poll_status(&mut self) -> CliResult<CellStatus> {
        fn newest<T: Copy + core::fmt::Debug + ZeroCopySend>(
            sub: &Subscriber<T>,
            slot: &mut Option<T>,
        ) -> CliResult<()> {
            while let Some(s) = sub.receive()? {
                *slot = Some(*s);
            }
            Ok(())
        }
        newest(&self.motion, &mut self.status.motion)?;
        newest(&self.planner, &mut self.status.planner)?;
        newest(&self.plant, &mut self.status.plant)?;
        newest(&self.recorder, &mut self.status.recorder)?;
        if let Some(truth) = &self.truth {
            newest(truth, &mut self.status.truth)?;
        }
        Ok(self.status)
    }

    /// The next cycle event (of any cycle), if one is waiting.
    pub fn next_event(&self) -> CliResult<Option<CycleEvent>> {
        Ok(self.events.receive()?.map(|s| *s))
    }

    /// Drops queued events (history of earlier cycles).
    pub fn discard_events(&self) -> CliResult<()> {
        while self.events.receive()?.is_some() {}
        Ok(())
    }

    /// Waits until all three daemons report and motion stands still with its sensor
    /// stream flowing.
    pub fn wait_ready(
        &mut self,
        timeout: Duration,
        mut abort_check: impl FnMut() -> Option<String>,
    ) -> CliResult<()> {
        let deadline = Instant::now() + timeout;
        loop {
            let s = self.poll_status()?;
            let motion_ready =
                s.motion.is_some_and(|m| AxisState::from_code(m.state) == Some(AxisState::Standstill));
            // A lockstep plant runs its settling periods, then holds its clock until a request
            // comes: a start sent once it holds begins at the same simulated instant always.
            let settled_ns = services::SETTLE_PERIODS * (self.period_s * 1e9).round() as u64;
            let plant_ready = s.plant.is_some_and(|p| p.lockstep == 0 || p.time_ns >= settled_ns);
            if motion_ready && s.planner.is_some() && plant_ready && s.recorder.is_some() {
                return Ok(());
            }
            if let Some(why) = abort_check() {
                return Err(CliError::new(exit::INTERNAL, format!("cell failed to come up: {why}")));
            }
            if Instant::now() > deadline {
                return Err(CliError::new(
                    exit::TIMEOUT,
                    format!(
                        "cell not ready after {timeout:?} (motion: {}, planner: {}, plant-sim: {}, recorder: {})",
                        s.motion.map_or("silent".to_string(), |m| AxisState::from_code(m.state)
                            .map_or("?".into(), |a| a.to_string())),
                        if s.planner.is_some() { "ok" } else { "silent" },
                        if s.plant.is_some() { "ok" } else { "silent" },
                        if s.recorder.is_some() { "ok" } else { "silent" },
                    ),
                ));
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }
}

/// A control request of `kind` under a new id, every other field zero: what the kinds
/// that carry nothing else send, and the base the others build on.
pub fn request(kind: ControlKind) -> ControlRequest {
    ControlRequest { request_id: new_request_id(), kind: kind.code(), ..Default::default() }
}

/// The start of a cycle as the configuration describes it; its id is the cycle's id.
pub fn start_request(config: &CellConfig) -> ControlRequest {
    let p = &config.planner;
    ControlRequest {
        strategy: p.strategy.code(),
        tolerance_m: config.tolerance_m(),
        constant_velocity_m_per_s: p.constant_velocity_m_per_s,
        max_strikes: p.max_strikes,
        ..request(ControlKind::StartCycle)
    }
}

/// The simulated operator's new part: `offset_m` from the table axis, at `angle_rad` in the
/// table's frame; with its own mass and radius if given (else those of the part it replaces).
pub fn place_request(
    offset_m: f64,
    angle_rad: f64,
    mass_kg: Option<f64>,
    radius_m: Option<f64>,
) -> ControlRequest {
    ControlRequest {
        part_offset_m: offset_m,
        part_angle_rad: angle_rad,
        part_mass_kg: mass_kg.unwrap_or(0.0),
        part_radius_m: radius_m.unwrap_or(0.0),
        ..request(ControlKind::PlacePart)
    }
}

/// Longest a finished cycle waits for the slide to be home (the CLI, and the recorder before
/// it writes the record).
pub const HOME_TIMEOUT: Duration = Duration::from_secs(10);

/// Whether the cell has finished moving after a cycle, by motion's own measurement: both
/// axes at rest (the slide still, the table steady), the slide at home when it stands
/// still, or stopped where it is for good (error-stop, torque off). Being in error-stop is
/// not rest: a slide braking and a table running down are still moving.
pub fn axes_at_rest(motion: &MotionStatus, config: &CellConfig) -> bool {
    let home = (motion.slide_position_m - config.axes.slide_home_m).abs() < 1e-4;
    let settled = motion.axes_settled != 0;
    match AxisState::from_code(motion.state) {
        Some(AxisState::Standstill) => home && settled,
        Some(AxisState::ErrorStop | AxisState::Disabled) => settled,
        _ => false,
    }
}

pub use crate::request_id::new_request_id;

/// The keys a start request carries to a running cell; any other `--set` cannot reach
/// daemons that are already running.
pub const START_KEYS: [&str; 5] = [
    "planner.strategy",
    "planner.tolerance_m",
    "planner.tolerance_um",
    "planner.constant_velocity_m_per_s",
    "planner.max_strikes",
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn requests_carry_their_kind_a_fresh_id_and_only_their_own_fields() {
        let abort = request(ControlKind::Abort);
        assert_eq!(abort.kind, ControlKind::Abort.code());
        assert!(abort.request_id > 0);
        assert_eq!((abort.strategy, abort.max_strikes, abort.part_offset_m), (0, 0, 0.0));
        let place = place_request(2e-3, 0.5, None, Some(0.02));
        assert_eq!(place.kind, ControlKind::PlacePart.code());
        assert_eq!((place.part_offset_m, place.part_angle_rad), (2e-3, 0.5));
        assert_eq!((place.part_mass_kg, place.part_radius_m), (0.0, 0.02), "0: the same mass");
        let config = CellConfig::default();
        let start = start_request(&config);
        assert_eq!(start.kind, ControlKind::StartCycle.code());
        assert_eq!(start.max_strikes, config.planner.max_strikes);
        assert_eq!(start.tolerance_m, config.tolerance_m());
        assert_eq!(start.strategy, config.planner.strategy.code());
    }
}
