//! Records every service's traffic of a cycle to MCAP, in the supervisor — never in
//! motion's loop. Messages are JSON with a typed JSON Schema per channel (`typed`), in
//! zstd-compressed chunks with message and chunk indexes and statistics, so Foxglove can
//! seek. `log_time` is the plant's clock (the simulation's time line, in lockstep too);
//! `publish_time` is the wall clock when the message was recorded. A metadata record
//! `cell` holds the cycle and the configuration. A write failure (full disk) stops the
//! recording and is reported; the cycle carries on.

pub mod typed;

use std::collections::BTreeMap;
use std::fmt::Debug;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use cell_shared::config::CellConfig;
use cell_shared::messages::SensorSample;
use cell_shared::services::{self, Topic};
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use typed::{PlantClock, Recorded};

type Writer = mcap::Writer<BufWriter<File>>;

/// Uncompressed chunk size: small enough that a killed supervisor loses little.
const CHUNK_BYTES: u64 = 1 << 20;

trait Tap {
    fn drain(&mut self, writer: &mut Writer, clock: &mut PlantClock, wall_ns: u64) -> Result<u64, String>;
}

struct TopicTap<T: Debug + ZeroCopySend + 'static> {
    channel: u16,
    sequence: u32,
    sub: Subscriber<ipc::Service, T, ()>,
    /// Sensor samples set the clock the others are placed on.
    observe: fn(&mut PlantClock, &T),
}

impl<T: Debug + ZeroCopySend + Recorded + 'static> Tap for TopicTap<T> {
    fn drain(&mut self, writer: &mut Writer, clock: &mut PlantClock, wall_ns: u64) -> Result<u64, String> {
        let mut n = 0;
        while let Some(sample) = self.sub.receive().map_err(|e| format!("{e:?}"))? {
            (self.observe)(clock, &sample);
            let log_time = sample.plant_time_ns(clock).unwrap_or(clock.latest_ns);
            clock.observe(log_time);
            let json = serde_json::to_vec(&typed::to_json(&*sample)).map_err(|e| e.to_string())?;
            let header = mcap::records::MessageHeader {
                channel_id: self.channel,
                sequence: self.sequence,
                log_time,
                publish_time: wall_ns,
            };
            writer.write_to_known_channel(&header, &json).map_err(|e| with_causes(&e))?;
            self.sequence = self.sequence.wrapping_add(1);
            n += 1;
        }
        Ok(n)
    }
}

pub struct TrafficRecorder {
    _node: Node<ipc::Service>,
    path: PathBuf,
    taps: Vec<Box<dyn Tap>>,
    writer: Option<Writer>,
    clock: PlantClock,
    pub messages: u64,
    pub error: Option<String>,
}

/// An error and its causes ("I/O error …: No space left on device").
fn with_causes(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        text.push_str(": ");
        text.push_str(&c.to_string());
        cause = c.source();
    }
    text
}

fn unix_ns() -> u64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos() as u64)
}

impl TrafficRecorder {
    /// Opens a subscriber on every service of the cell and starts `path`; `metadata` goes
    /// into its `cell` metadata record.
    pub fn start(
        config: &CellConfig,
        path: &Path,
        metadata: BTreeMap<String, String>,
    ) -> Result<Self, String> {
        let prefix = &config.cell.prefix;
        let node = services::create_node(prefix, "recorder").map_err(|e| e.to_string())?;
        let file = File::create(path).map_err(|e| format!("cannot create {}: {e}", path.display()))?;
        let mut writer = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .profile("")
            .library("impulsive-actuation cell supervisor")
            .chunk_size(Some(CHUNK_BYTES))
            .create(BufWriter::new(file))
            .map_err(|e| format!("cannot start {}: {e}", path.display()))?;
        let mut taps: Vec<Box<dyn Tap>> = Vec::new();
        writer
            .write_metadata(&mcap::records::Metadata { name: "cell".into(), metadata })
            .map_err(|e| format!("cannot start {}: {}", path.display(), with_causes(&e)))?;
        fn tap<T: Debug + ZeroCopySend + Recorded + 'static>(
            node: &Node<ipc::Service>,
            prefix: &str,
            topic: &Topic<T>,
            writer: &mut Writer,
            taps: &mut Vec<Box<dyn Tap>>,
            observe: fn(&mut PlantClock, &T),
        ) -> Result<(), String> {
            let sub = topic
                .open(node, prefix)
                .map_err(|e| e.to_string())?
                .subscriber_builder()
                .create()
                .map_err(|e| format!("{e:?}"))?;
            // SAFETY: reading the type name the payload was registered with.
            let type_name = unsafe { <T as ZeroCopySend>::type_name() };
            let schema_json =
                serde_json::to_vec(&typed::schema::<T>(type_name)).map_err(|e| e.to_string())?;
            let schema =
                writer.add_schema(type_name, "jsonschema", &schema_json).map_err(|e| e.to_string())?;
            let channel = writer
                .add_channel(
                    schema,
                    &services::service_name(prefix, topic.suffix),
                    "json",
                    &Default::default(),
                )
                .map_err(|e| e.to_string())?;
            taps.push(Box::new(TopicTap { channel, sequence: 0, sub, observe }));
            Ok(())
        }
        fn nothing<T>(_: &mut PlantClock, _: &T) {}
        // The sensor first: each poll places the others on the samples it has just drained.
        tap(&node, prefix, &services::SENSOR, &mut writer, &mut taps, |clock, s: &SensorSample| {
            clock.observe_sample(s)
        })?;
        tap(&node, prefix, &services::DRIVE, &mut writer, &mut taps, nothing)?;
        tap(&node, prefix, &services::IMPULSE, &mut writer, &mut taps, nothing)?;
        tap(&node, prefix, &services::IMPULSE_REPORT, &mut writer, &mut taps, nothing)?;
        tap(&node, prefix, &services::CONTROL, &mut writer, &mut taps, nothing)?;
        tap(&node, prefix, &services::CYCLE_EVENTS, &mut writer, &mut taps, nothing)?;
        tap(&node, prefix, &services::MOTION_STATUS, &mut writer, &mut taps, nothing)?;
        tap(&node, prefix, &services::PLANNER_STATUS, &mut writer, &mut taps, nothing)?;
        tap(&node, prefix, &services::PLANT_STATUS, &mut writer, &mut taps, nothing)?;
        tap(&node, prefix, &services::GROUND_TRUTH, &mut writer, &mut taps, nothing)?;
        Ok(Self {
            _node: node,
            path: path.to_path_buf(),
            taps,
            writer: Some(writer),
            clock: PlantClock::new(config.servo_period_s()),
            messages: 0,
            error: None,
        })
    }

    /// Drains every service into the file (call often: subscriber buffers are finite).
    pub fn poll(&mut self) {
        let Some(writer) = self.writer.as_mut() else { return };
        let now = unix_ns();
        for tap in &mut self.taps {
            match tap.drain(writer, &mut self.clock, now) {
                Ok(n) => self.messages += n,
                Err(e) => {
                    // A torn recording is worth less than the space it holds (the disk is
                    // likely full): drop it, so the summary and plots still fit.
                    self.writer = None;
                    let removed = std::fs::remove_file(&self.path).is_ok();
                    self.error = Some(format!(
                        "recording stopped: {e}{}",
                        if removed { " (the partial recording was removed)" } else { "" }
                    ));
                    return;
                }
            }
        }
    }

    /// Final drain and footer. Returns an error text if the recording is incomplete.
    pub fn finish(mut self) -> Result<u64, String> {
        self.poll();
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        let mut writer = self.writer.take().expect("writer");
        writer.finish().map_err(|e| format!("recording not finished: {}", with_causes(&e)))?;
        Ok(self.messages)
    }
}
