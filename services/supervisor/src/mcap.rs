//! A minimal MCAP writer (https://mcap.dev/spec): header, one JSON schema and channel per
//! topic, message records, data end and footer, no chunks or index. Foxglove and the
//! `mcap` CLI read such files (unindexed files are scanned linearly).

use std::io::{self, Write};

const MAGIC: &[u8] = b"\x89MCAP0\r\n";

pub struct McapWriter<W: Write> {
    out: W,
    sequence: u32,
}

fn string(buf: &mut Vec<u8>, s: &str) {
    buf.extend_from_slice(&(s.len() as u32).to_le_bytes());
    buf.extend_from_slice(s.as_bytes());
}

impl<W: Write> McapWriter<W> {
    pub fn new(mut out: W) -> io::Result<Self> {
        out.write_all(MAGIC)?;
        let mut w = Self { out, sequence: 0 };
        let mut header = Vec::new();
        string(&mut header, "");
        string(&mut header, "impulsive-actuation cell supervisor");
        w.record(0x01, &header)?;
        Ok(w)
    }

    fn record(&mut self, opcode: u8, content: &[u8]) -> io::Result<()> {
        self.out.write_all(&[opcode])?;
        self.out.write_all(&(content.len() as u64).to_le_bytes())?;
        self.out.write_all(content)
    }

    /// Declares a topic (schema and channel share the id); payloads are JSON objects.
    pub fn channel(&mut self, id: u16, topic: &str, type_name: &str) -> io::Result<()> {
        let mut schema = Vec::new();
        schema.extend_from_slice(&id.to_le_bytes());
        string(&mut schema, type_name);
        string(&mut schema, "jsonschema");
        let body = br#"{"type":"object"}"#;
        schema.extend_from_slice(&(body.len() as u32).to_le_bytes());
        schema.extend_from_slice(body);
        self.record(0x03, &schema)?;
        let mut channel = Vec::new();
        channel.extend_from_slice(&id.to_le_bytes());
        channel.extend_from_slice(&id.to_le_bytes());
        string(&mut channel, topic);
        string(&mut channel, "json");
        channel.extend_from_slice(&0u32.to_le_bytes()); // empty metadata map
        self.record(0x04, &channel)
    }

    pub fn message(&mut self, channel: u16, log_time_ns: u64, json: &[u8]) -> io::Result<()> {
        let mut m = Vec::with_capacity(22 + json.len());
        m.extend_from_slice(&channel.to_le_bytes());
        m.extend_from_slice(&self.sequence.to_le_bytes());
        m.extend_from_slice(&log_time_ns.to_le_bytes());
        m.extend_from_slice(&log_time_ns.to_le_bytes());
        m.extend_from_slice(json);
        self.sequence = self.sequence.wrapping_add(1);
        self.record(0x05, &m)
    }

    /// Data end and footer (no summary section), closing magic.
    pub fn finish(mut self) -> io::Result<W> {
        self.record(0x0F, &0u32.to_le_bytes())?;
        let mut footer = Vec::new();
        footer.extend_from_slice(&0u64.to_le_bytes());
        footer.extend_from_slice(&0u64.to_le_bytes());
        footer.extend_from_slice(&0u32.to_le_bytes());
        self.record(0x02, &footer)?;
        self.out.write_all(MAGIC)?;
        self.out.flush()?;
        Ok(self.out)
    }
}

/// Reads back the records of a file written by [`McapWriter`]: (opcode, content). For tests
/// and `runs show`.
pub fn read_records(bytes: &[u8]) -> Result<Vec<(u8, Vec<u8>)>, String> {
    if bytes.len() < 2 * MAGIC.len()
        || &bytes[..MAGIC.len()] != MAGIC
        || &bytes[bytes.len() - MAGIC.len()..] != MAGIC
    {
        return Err("not an MCAP file (magic missing at start or end)".into());
    }
    let mut at = MAGIC.len();
    let end = bytes.len() - MAGIC.len();
    let mut records = Vec::new();
    while at < end {
        let opcode = bytes[at];
        let len =
            u64::from_le_bytes(bytes[at + 1..at + 9].try_into().map_err(|_| "truncated record")?) as usize;
        let start = at + 9;
        if start + len > end {
            return Err(format!("record at byte {at} runs past the end"));
        }
        records.push((opcode, bytes[start..start + len].to_vec()));
        at = start + len;
    }
    Ok(records)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_of_a_small_file() {
        let mut w = McapWriter::new(Vec::new()).unwrap();
        w.channel(1, "cell/sensor", "cell.SensorSample.v2").unwrap();
        w.message(1, 42, br#"{"sequence":1}"#).unwrap();
        let bytes = w.finish().unwrap();
        let records = read_records(&bytes).unwrap();
        let opcodes: Vec<u8> = records.iter().map(|r| r.0).collect();
        assert_eq!(opcodes, vec![0x01, 0x03, 0x04, 0x05, 0x0F, 0x02]);
        let message = &records[3].1;
        assert_eq!(u16::from_le_bytes([message[0], message[1]]), 1);
        assert_eq!(&message[22..], br#"{"sequence":1}"#);
    }
}
