//! The recorder daemon: lives with the cell and records every cycle it runs, whoever
//! started it (`run`, `start`, `start --detach`, a script on another terminal) and however
//! that terminal fares (closed, killed). A cycle is recorded from its start request to both
//! axes at rest after its end (the slide home, or stopped where an error-stop left it); a
//! refused start leaves nothing; a cycle whose end never comes
//! (planner restarted, the cell brought down mid-cycle) is written as a lost cycle, and so
//! is one left `.incomplete` by a recorder that was killed, when the next one starts. After
//! each record the retention rule runs (`retention`). The record holds the configuration
//! the daemons say they run (`running_config`), not what the recorder was started with.

mod error;

use std::path::Path;
use std::time::{Duration, Instant};

use cell_client::client::{axes_at_rest, CellClient, CellStatus, HOME_TIMEOUT};
use cell_client::follow::{CycleFollower, Next};
use cell_client::records::{last_error_path, Origin};
use cell_client::retention;
use cell_runtime::process;
use cell_shared::config::CellConfig;
use cell_shared::messages::*;
use cell_shared::services::{self, NumberedPublisher};

pub use error::{OpenError, RecorderError, RunError};

use crate::record::{self, CycleRecorder, RecordError};
use crate::recording::Traffic;
use crate::running_config;

/// How often the recorder looks at the cell's status and says its own.
const STATUS_EVERY: Duration = Duration::from_millis(100);

/// The cycle being recorded.
struct Active {
    recorder: CycleRecorder,
    follower: CycleFollower,
    config: CellConfig,
    /// Its end, once it came: the summary (taken then) and when.
    ended: Option<(cell_client::output::CycleSummary, Instant)>,
}

pub struct Keeper {
    config: CellConfig,
    traffic: Traffic,
    client: CellClient,
    publisher: NumberedPublisher<RecorderStatus>,
    status: RecorderStatus,
    cell: CellStatus,
    active: Option<Active>,
    /// No request has reached the cell since the recorder started: a first cycle then
    /// starts from the state its configuration describes (a `run`), and can be replayed.
    fresh_cell: bool,
}

impl Keeper {
    pub fn open(config: &CellConfig) -> Result<Self, OpenError> {
        let client = CellClient::open_as(config, "recorder").map_err(OpenError::Client)?;
        let traffic = Traffic::open(client.node(), config).map_err(OpenError::Recording)?;
        let publisher = services::RECORDER_STATUS
            .numbered_publisher(client.node(), &config.cell.prefix)
            .map_err(OpenError::Status)?;
        let mut keeper = Self {
            config: config.clone(),
            traffic,
            client,
            publisher,
            status: RecorderStatus { process_id: std::process::id(), ..Default::default() },
            cell: CellStatus::default(),
            active: None,
            fresh_cell: true,
        };
        for (id, result) in record::finish_stale(config) {
            tracing::warn!(cycle_id = id, "{result}");
        }
        keeper.apply_retention();
        Ok(keeper)
    }

    /// Records until asked to stop; a cycle still being recorded then is written as lost.
    pub fn run(&mut self) -> Result<(), RunError> {
        let mut status_at = Instant::now();
        while !process::termination_requested() {
            self.step(Instant::now())?;
            if status_at.elapsed() >= STATUS_EVERY {
                status_at = Instant::now();
                self.cell = self.client.poll_status().map_err(RunError::Client)?;
                self.check_cell(Instant::now());
                self.publish();
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        if self.active.is_some() {
            self.write_lost("the cell was brought down (or the recorder stopped) before the cycle ended");
        }
        Ok(())
    }

    fn step(&mut self, now: Instant) -> Result<(), RunError> {
        for request in self.traffic.poll_control() {
            let start = ControlKind::from_code(request.kind) == Some(ControlKind::StartCycle);
            if start && self.active.is_none() {
                self.begin(&request, now);
            }
            self.fresh_cell = false;
        }
        self.traffic.poll_streams();
        while let Some(event) = self.client.next_event().map_err(RunError::Client)? {
            self.on_event(&event, now);
        }
        if let Some((_, ended_at)) = self.active.as_ref().and_then(|a| a.ended.as_ref()) {
            // The stop is part of the cycle's record: it runs on until motion measures both
            // axes at rest, at most HOME_TIMEOUT after the cycle's end.
            let at_rest = self.cell.motion.is_some_and(|m| axes_at_rest(&m, &self.config));
            if !at_rest && ended_at.elapsed() > HOME_TIMEOUT {
                tracing::warn!(
                    "the axes were not at rest {HOME_TIMEOUT:?} after the cycle's end: its record ends moving"
                );
            }
            if at_rest || ended_at.elapsed() > HOME_TIMEOUT {
                if let Some(active) = self.active.as_mut() {
                    active.recorder.axes_at_rest_at_end = Some(at_rest);
                }
                self.write_ended();
            }
        }
        Ok(())
    }

    fn begin(&mut self, request: &ControlRequest, now: Instant) {
        let (config, sources) = running_config::of_cycle(&self.config, &self.cell, request);
        let origin = if self.fresh_cell { Origin::NewCell } else { Origin::RunningCell };
        let recorder = CycleRecorder::begin(&config, request, origin, sources, &mut self.traffic);
        let follower = CycleFollower::new(request.request_id, &config, now);
        self.active = Some(Active { recorder, follower, config, ended: None });
        self.status.recording = 1;
        self.status.recording_cycle_id = request.request_id;
        self.publish();
    }

    fn on_event(&mut self, event: &CycleEvent, now: Instant) {
        // A start request the recorder did not see (sent before it subscribed): the
        // acceptance still opens a record, from it on.
        if self.active.is_none() && event.event_kind() == Some(CycleEventKind::Accepted) {
            let request = ControlRequest {
                request_id: event.cycle_id,
                kind: ControlKind::StartCycle.code(),
                strategy: event.strategy,
                tolerance_m: event.tolerance_m,
                max_strikes: event.max_strikes,
                ..Default::default()
            };
            self.fresh_cell = false;
            self.begin(&request, now);
        }
        let Some(active) = self.active.as_mut().filter(|a| a.follower.ours(event)) else { return };
        active.recorder.on_event(event);
        match active.follower.on_event(event) {
            Next::Fail { .. } => self.discard(),
            Next::Finish(done) => {
                // The truth and motion's state at the end, not as last polled.
                if let Ok(cell) = self.client.poll_status() {
                    self.cell = cell;
                }
                let summary = active.follower.summary(&done, &self.cell, now);
                active.ended = Some((summary, now));
                // The end on disk now: a recorder killed before the record is written
                // leaves it for the next one to finish the record with.
                self.traffic.flush();
            }
            _ => {}
        }
    }

    /// The cell's status: a cycle the planner forgot, or whose start it never answered.
    fn check_cell(&mut self, now: Instant) {
        let Some(active) = self.active.as_mut().filter(|a| a.ended.is_none()) else { return };
        let next = match active.follower.on_status(&self.cell, now) {
            Next::Fail { error, .. } => Some(error),
            _ => match active.follower.on_tick(now) {
                Next::Fail { error, .. } => Some(error),
                _ => None,
            },
        };
        if let Some(error) = next {
            self.write_lost(&error.message);
        }
    }

    fn discard(&mut self) {
        if let Some(active) = self.active.take() {
            active.recorder.discard(&mut self.traffic);
        }
        self.status.recording = 0;
        self.status.recording_cycle_id = 0;
        self.publish();
    }

    fn write_ended(&mut self) {
        let Some(active) = self.active.take() else { return };
        let (summary, _) = active.ended.expect("ended");
        let result = active.recorder.write(&active.config, Ok(&summary), &mut self.traffic);
        self.finish(summary.cycle_id, result, RecordResult::Written);
    }

    fn write_lost(&mut self, why: &str) {
        let Some(active) = self.active.take() else { return };
        let id = active.recorder.cycle_id;
        let result = active.recorder.write(&active.config, Err(why), &mut self.traffic);
        self.finish(id, result, RecordResult::Lost);
    }

    /// Says how cycle `id`'s record went: `kind` (written, or as a lost cycle), without its
    /// recording when that was dropped (a full disk), or that it failed.
    fn finish(&mut self, id: u64, result: Result<record::Written, RecordError>, kind: RecordResult) {
        let kind = match result {
            Ok(written) => {
                let kind = match kind {
                    RecordResult::Written if !written.with_recording => RecordResult::WrittenWithoutRecording,
                    kind => kind,
                };
                tracing::info!(cycle_id = id, folder = %written.folder.display(), "run record {}", kind.describe());
                kind
            }
            Err(why) => {
                tracing::error!(cycle_id = id, "{why}");
                // For the CLI that followed the cycle (a status message carries no text); the
                // state folder is not on the runs folder's disk, which may be full.
                let path = last_error_path(&self.config.cell.prefix);
                let _ = cell_runtime::daemon::write_atomically(&path, &format!("{id}\n{why}"));
                RecordResult::Failed
            }
        };
        self.status.recording = 0;
        self.status.recording_cycle_id = 0;
        self.status.last_record_cycle_id = id;
        self.status.last_record_result = kind.code();
        self.apply_retention();
        self.publish();
    }

    fn apply_retention(&mut self) {
        let rule = retention::Rule::of(&self.config.supervisor);
        match retention::apply(Path::new(&self.config.supervisor.runs_dir), &rule) {
            Ok(kept) => {
                self.status.records_kept = kept.records as u32;
                self.status.records_bytes = kept.bytes;
                self.status.records_removed += kept.removed as u64;
            }
            Err(e) => tracing::warn!("retention: cannot read {}: {e}", self.config.supervisor.runs_dir),
        }
    }

    fn publish(&self) {
        // A status the next replaces: one that cannot be sent now is not worth an error.
        let _ = self.publisher.send(self.status);
    }
}
