//! Records every service's traffic of a cycle to MCAP (JSON messages), in the supervisor —
//! never in motion's loop. A write failure (full disk) stops the recording and is reported;
//! the cycle carries on.

use std::fmt::Debug;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use cell_shared::config::CellConfig;
use cell_shared::services::{self, Topic};
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use serde::Serialize;

use crate::mcap::McapWriter;

type Writer = McapWriter<BufWriter<File>>;

trait Tap {
    fn drain(&self, writer: &mut Writer, log_time_ns: u64) -> Result<u64, String>;
}

struct TopicTap<T: Debug + ZeroCopySend + 'static> {
    channel: u16,
    sub: Subscriber<ipc::Service, T, ()>,
}

impl<T: Debug + ZeroCopySend + Serialize + 'static> Tap for TopicTap<T> {
    fn drain(&self, writer: &mut Writer, log_time_ns: u64) -> Result<u64, String> {
        let mut n = 0;
        while let Some(sample) = self.sub.receive().map_err(|e| format!("{e:?}"))? {
            let json = serde_json::to_vec(&*sample).map_err(|e| e.to_string())?;
            writer.message(self.channel, log_time_ns, &json).map_err(|e| e.to_string())?;
            n += 1;
        }
        Ok(n)
    }
}

pub struct TrafficRecorder {
    _node: Node<ipc::Service>,
    taps: Vec<Box<dyn Tap>>,
    writer: Option<Writer>,
    pub messages: u64,
    pub error: Option<String>,
}

fn unix_ns() -> u64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos() as u64)
}

impl TrafficRecorder {
    /// Opens a subscriber on every service of the cell and starts `path`.
    pub fn start(config: &CellConfig, path: &Path) -> Result<Self, String> {
        let prefix = &config.cell.prefix;
        let node = services::create_node(prefix, "recorder").map_err(|e| e.to_string())?;
        let file = File::create(path).map_err(|e| format!("cannot create {}: {e}", path.display()))?;
        let mut writer = McapWriter::new(BufWriter::new(file)).map_err(|e| e.to_string())?;
        let mut taps: Vec<Box<dyn Tap>> = Vec::new();
        fn tap<T: Debug + ZeroCopySend + Serialize + 'static>(
            node: &Node<ipc::Service>,
            prefix: &str,
            topic: &Topic<T>,
            channel: u16,
            writer: &mut Writer,
            taps: &mut Vec<Box<dyn Tap>>,
        ) -> Result<(), String> {
            let sub = topic
                .open(node, prefix)
                .map_err(|e| e.to_string())?
                .subscriber_builder()
                .create()
                .map_err(|e| format!("{e:?}"))?;
            // SAFETY: reading the type name the payload was registered with.
            let type_name = unsafe { <T as ZeroCopySend>::type_name() };
            writer
                .channel(channel, &services::service_name(prefix, topic.suffix), type_name)
                .map_err(|e| e.to_string())?;
            taps.push(Box::new(TopicTap { channel, sub }));
            Ok(())
        }
        tap(&node, prefix, &services::SENSOR, 1, &mut writer, &mut taps)?;
        tap(&node, prefix, &services::DRIVE, 2, &mut writer, &mut taps)?;
        tap(&node, prefix, &services::IMPULSE, 3, &mut writer, &mut taps)?;
        tap(&node, prefix, &services::IMPULSE_REPORT, 4, &mut writer, &mut taps)?;
        tap(&node, prefix, &services::CONTROL, 5, &mut writer, &mut taps)?;
        tap(&node, prefix, &services::CYCLE_EVENTS, 6, &mut writer, &mut taps)?;
        tap(&node, prefix, &services::MOTION_STATUS, 7, &mut writer, &mut taps)?;
        tap(&node, prefix, &services::PLANNER_STATUS, 8, &mut writer, &mut taps)?;
        tap(&node, prefix, &services::PLANT_STATUS, 9, &mut writer, &mut taps)?;
        tap(&node, prefix, &services::GROUND_TRUTH, 10, &mut writer, &mut taps)?;
        Ok(Self { _node: node, taps, writer: Some(writer), messages: 0, error: None })
    }

    /// Drains every service into the file (call often: subscriber buffers are finite).
    pub fn poll(&mut self) {
        let Some(writer) = self.writer.as_mut() else { return };
        let now = unix_ns();
        for tap in &self.taps {
            match tap.drain(writer, now) {
                Ok(n) => self.messages += n,
                Err(e) => {
                    self.error = Some(format!("recording stopped: {e}"));
                    self.writer = None;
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
        let writer = self.writer.take().expect("writer");
        writer.finish().map_err(|e| format!("recording not finished: {e}"))?;
        Ok(self.messages)
    }
}
