//! Records every service's traffic of a cycle to MCAP, in the recorder daemon — never in
//! motion's loop. Its subscribers stay open for its life; a file is open only while a cycle
//! is recorded (in between, what arrives is drained and dropped). Messages are JSON with a typed JSON Schema per channel (`typed`), in
//! LZ4-compressed chunks with message and chunk indexes and statistics, so Foxglove can
//! seek. `log_time` is the plant's clock (the simulation's time line, in lockstep too);
//! `publish_time` is the wall clock when the message was recorded. A metadata record
//! `cell` holds the cycle and the configuration. A write failure (full disk) stops the
//! recording and is reported; the cycle carries on.

mod error;
pub mod typed;

pub use error::RecordingError;

use std::collections::BTreeMap;
use std::fmt::Debug;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use cell_shared::config::CellConfig;
use cell_shared::messages::{ControlRequest, SensorSample};
use cell_shared::services::{self, Topic};
use iceoryx2::prelude::*;
use typed::{PlantClock, Recorded};

type Writer = mcap::Writer<BufWriter<File>>;

/// Uncompressed chunk size: small enough that a killed recorder loses little.
const CHUNK_BYTES: u64 = 1 << 20;

/// Writes one message on `channel`, on the plant's time line.
fn write<T: Recorded>(
    writer: &mut Writer,
    channel: u16,
    sequence: &mut u32,
    message: &T,
    clock: &mut PlantClock,
    wall_ns: u64,
) -> Result<(), RecordingError> {
    let log_time = message.plant_time_ns(clock).unwrap_or(clock.latest_ns);
    clock.observe(log_time);
    let json = serde_json::to_vec(&typed::to_json(message))?;
    let header = mcap::records::MessageHeader {
        channel_id: channel,
        sequence: *sequence,
        log_time,
        publish_time: wall_ns,
    };
    writer.write_to_known_channel(&header, &json)?;
    *sequence = sequence.wrapping_add(1);
    Ok(())
}

/// Adds `T`'s schema and the channel of service `topic` to a new file.
fn register<T: ZeroCopySend + Recorded>(writer: &mut Writer, topic: &str) -> Result<u16, RecordingError> {
    // SAFETY: reading the type name the payload was registered with.
    let type_name = unsafe { <T as ZeroCopySend>::type_name() };
    let schema_json = serde_json::to_vec(&typed::schema::<T>(type_name))?;
    let schema = writer.add_schema(type_name, "jsonschema", &schema_json)?;
    Ok(writer.add_channel(schema, topic, "json", &Default::default())?)
}

/// Messages missing from a recorded channel, from the gaps in its sequence numbers.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct SequenceGaps {
    last: Option<u64>,
    pub missing: u64,
}

impl SequenceGaps {
    /// Notes the next message's sequence number. A repeat (a held lockstep plant sends its
    /// truth again) is no gap; a smaller number is a restarted publisher counting afresh.
    pub fn observe(&mut self, sequence: u64) {
        if let Some(last) = self.last.filter(|&last| sequence > last + 1) {
            self.missing += sequence - last - 1;
        }
        if self.last.is_none_or(|last| sequence != last) {
            self.last = Some(sequence);
        }
    }
}

trait Tap {
    fn register(&mut self, writer: &mut Writer) -> Result<(), RecordingError>;
    /// The channel's service suffix and the messages missing from it since `register`
    /// (None: its messages carry no sequence number).
    fn gaps(&self) -> (&str, Option<u64>);
    /// Drains the subscriber into `writer`, or drops what arrived when there is none.
    fn drain(
        &mut self,
        writer: Option<&mut Writer>,
        clock: &mut PlantClock,
        wall_ns: u64,
    ) -> Result<u64, RecordingError>;
}

struct TopicTap<T: Debug + ZeroCopySend + 'static> {
    topic: String,
    channel: u16,
    sequence: u32,
    gaps: SequenceGaps,
    suffix: &'static str,
    sub: services::Subscriber<T>,
    /// Sensor samples set the clock the others are placed on.
    observe: fn(&mut PlantClock, &T),
}

impl<T: services::Payload + Recorded> TopicTap<T> {
    fn open(
        node: &Node<ipc::Service>,
        prefix: &str,
        topic: &Topic<T>,
        observe: fn(&mut PlantClock, &T),
    ) -> Result<Self, RecordingError> {
        let sub = topic.subscriber(node, prefix).map_err(RecordingError::Subscribe)?;
        Ok(Self {
            topic: services::service_name(prefix, topic.suffix),
            channel: 0,
            sequence: 0,
            gaps: SequenceGaps::default(),
            suffix: topic.suffix,
            sub,
            observe,
        })
    }
}

impl<T: Debug + ZeroCopySend + Recorded + 'static> Tap for TopicTap<T> {
    fn register(&mut self, writer: &mut Writer) -> Result<(), RecordingError> {
        self.channel = register::<T>(writer, &self.topic)?;
        self.sequence = 0;
        // What was lost before the recording began is not its loss; the last number seen
        // stays, so a loss right after its start is counted.
        self.gaps.missing = 0;
        Ok(())
    }

    fn gaps(&self) -> (&str, Option<u64>) {
        (self.suffix, T::default().sequence().map(|_| self.gaps.missing))
    }

    fn drain(
        &mut self,
        mut writer: Option<&mut Writer>,
        clock: &mut PlantClock,
        wall_ns: u64,
    ) -> Result<u64, RecordingError> {
        let mut n = 0;
        while let Some(sample) = self.sub.receive().map_err(RecordingError::Receive)? {
            (self.observe)(clock, &sample);
            if let Some(sequence) = sample.sequence() {
                self.gaps.observe(sequence);
            }
            if let Some(w) = writer.as_deref_mut() {
                write(w, self.channel, &mut self.sequence, &*sample, clock, wall_ns)?;
                n += 1;
            }
        }
        Ok(n)
    }
}

/// An open recording file.
struct OpenFile {
    path: PathBuf,
    writer: Writer,
    messages: u64,
}

/// Every service of the cell, subscribed for the recorder's life.
pub struct Traffic {
    /// Control requests come first: a start request opens a recording that holds it.
    control: TopicTap<ControlRequest>,
    streams: Vec<Box<dyn Tap>>,
    clock: PlantClock,
    file: Option<OpenFile>,
    /// Why the current recording stopped early (a full disk), if it did.
    error: Option<RecordingError>,
}

fn unix_ns() -> u64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos() as u64)
}

impl Traffic {
    /// Opens a subscriber on every service of the cell, on `node`.
    pub fn open(node: &Node<ipc::Service>, config: &CellConfig) -> Result<Self, RecordingError> {
        let prefix = &config.cell.prefix;
        fn nothing<T>(_: &mut PlantClock, _: &T) {}
        fn boxed<T: services::Payload + Recorded>(
            node: &Node<ipc::Service>,
            prefix: &str,
            topic: &Topic<T>,
        ) -> Result<Box<dyn Tap>, RecordingError> {
            Ok(Box::new(TopicTap::open(node, prefix, topic, nothing)?))
        }
        let control = TopicTap::open(node, prefix, &services::CONTROL, nothing)?;
        let streams = vec![
            // The sensor first: each poll places the others on the samples it has just drained.
            Box::new(TopicTap::open(node, prefix, &services::SENSOR, |clock, s: &SensorSample| {
                clock.observe_sample(s)
            })?) as Box<dyn Tap>,
            boxed(node, prefix, &services::DRIVE)?,
            boxed(node, prefix, &services::IMPULSE)?,
            boxed(node, prefix, &services::IMPULSE_REPORT)?,
            boxed(node, prefix, &services::CYCLE_EVENTS)?,
            boxed(node, prefix, &services::MOTION_STATUS)?,
            boxed(node, prefix, &services::PLANNER_STATUS)?,
            boxed(node, prefix, &services::PLANT_STATUS)?,
            boxed(node, prefix, &services::GROUND_TRUTH)?,
        ];
        Ok(Self {
            control,
            streams,
            clock: PlantClock::new(config.servo_period_s()),
            file: None,
            error: None,
        })
    }

    pub fn recording(&self) -> bool {
        self.file.is_some()
    }

    /// Starts `path` (a previous recording still open is finished first) and writes
    /// `first` into it; `metadata` goes into its `cell` metadata record.
    pub fn begin(
        &mut self,
        path: &Path,
        metadata: BTreeMap<String, String>,
        first: &ControlRequest,
    ) -> Result<(), RecordingError> {
        // Only a recording still open is drained here: what is queued now belongs to the
        // cycle that starts (its acceptance may already be waiting).
        if self.file.is_some() {
            let _ = self.finish();
        }
        self.error = None;
        let file = File::create(path)
            .map_err(|source| RecordingError::Create { path: path.to_path_buf(), source })?;
        let mut writer = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Lz4))
            .profile("")
            .library("impulsive-actuation cell recorder")
            .chunk_size(Some(CHUNK_BYTES))
            .create(BufWriter::new(file))?;
        writer.write_metadata(&mcap::records::Metadata { name: "cell".into(), metadata })?;
        self.control.register(&mut writer)?;
        for tap in &mut self.streams {
            tap.register(&mut writer)?;
        }
        write(
            &mut writer,
            self.control.channel,
            &mut self.control.sequence,
            first,
            &mut self.clock,
            unix_ns(),
        )?;
        self.file = Some(OpenFile { path: path.to_path_buf(), writer, messages: 1 });
        Ok(())
    }

    /// The control requests that arrived (written into the recording, if one is open).
    pub fn poll_control(&mut self) -> Vec<ControlRequest> {
        let mut requests = Vec::new();
        while let Ok(Some(sample)) = self.control.sub.receive() {
            requests.push(*sample);
        }
        if let Some(f) = self.file.as_mut() {
            let now = unix_ns();
            for r in &requests {
                let written = write(
                    &mut f.writer,
                    self.control.channel,
                    &mut self.control.sequence,
                    r,
                    &mut self.clock,
                    now,
                );
                match written {
                    Ok(()) => f.messages += 1,
                    Err(e) => {
                        self.stop_on(e);
                        break;
                    }
                }
            }
        }
        requests
    }

    /// Drains every other service into the recording, or drops what arrived (call often:
    /// subscriber buffers are finite).
    pub fn poll_streams(&mut self) {
        let now = unix_ns();
        for tap in &mut self.streams {
            let writer = self.file.as_mut().map(|f| &mut f.writer);
            match tap.drain(writer, &mut self.clock, now) {
                Ok(n) => {
                    if let Some(f) = self.file.as_mut() {
                        f.messages += n;
                    }
                }
                Err(e) => return self.stop_on(e),
            }
        }
    }

    /// A torn recording is worth less than the space it holds (the disk is likely full):
    /// drop it, so the summary and plots still fit.
    fn stop_on(&mut self, cause: RecordingError) {
        if let Some(f) = self.file.take() {
            drop(f.writer);
            let removed = std::fs::remove_file(&f.path).is_ok();
            self.error = Some(RecordingError::Stopped { cause: Box::new(cause), removed });
        }
    }

    /// Drains what arrived and writes out the chunk in the making (flushed to the file), so
    /// a recorder killed from here on leaves it readable: called at a cycle's end, which
    /// the next recorder then finds in the torn recording (`record::recorded_end`).
    pub fn flush(&mut self) {
        self.poll_streams();
        let Some(f) = self.file.as_mut() else { return };
        if let Err(e) = f.writer.flush() {
            self.stop_on(RecordingError::Write(e));
        }
    }

    /// Every channel's messages missing from the recording so far, by service suffix: lost
    /// by the recorder (a stall past its subscriber's buffer), and for the sensor and the
    /// truth also the periods the plant stalled through itself (it publishes none of them),
    /// for the drive also the samples motion left unanswered. Null: the channel's messages
    /// carry no sequence number (impulses and reports, numbered by their strike; control
    /// requests, which come from many senders).
    pub fn sequence_gaps(&self) -> serde_json::Value {
        let mut gaps = serde_json::Map::new();
        gaps.insert(self.control.suffix.into(), serde_json::Value::Null);
        for tap in &self.streams {
            let (suffix, missing) = tap.gaps();
            gaps.insert(suffix.into(), missing.into());
        }
        gaps.into()
    }

    /// Final drain and footer of the open recording: its message count, or why it is
    /// incomplete.
    pub fn finish(&mut self) -> Result<u64, RecordingError> {
        self.poll_streams();
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        let mut f = self.file.take().ok_or(RecordingError::NotOpen)?;
        f.writer.finish()?;
        Ok(f.messages)
    }

    /// Closes the open recording without its footer and removes it (a start refused).
    pub fn discard(&mut self) {
        if let Some(f) = self.file.take() {
            drop(f.writer);
            let _ = std::fs::remove_file(&f.path);
        }
        self.error = None;
    }
}

#[cfg(test)]
mod tests {
    use super::SequenceGaps;

    #[test]
    fn gaps_count_the_numbers_skipped_not_repeats_or_a_restart() {
        let mut g = SequenceGaps::default();
        for n in [7, 8, 9, 9, 12, 13, 1, 2, 5] {
            g.observe(n);
        }
        // 10, 11 skipped; 9 repeated; from 1 again (a restart); 3, 4 skipped.
        assert_eq!(g.missing, 4);
    }
}
