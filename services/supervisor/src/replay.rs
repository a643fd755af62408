//! Replaying a recorded lockstep cycle: two recordings of the same cycle (the record's and
//! the replay's `recording.mcap`) compared message by message. Under the lockstep barrier
//! the same configuration gives the same messages bit for bit, so the first difference is
//! where two runs part.
//!
//! Compared: the cycle's story (cycle events, impulse commands, impulse reports) in the
//! order they were published, and the per-period streams (sensor samples, drive commands,
//! ground truth) matched by sample sequence wherever both recordings hold that sample (a
//! recorder that fell behind may drop some). Left out: the fields that name a run or stamp
//! the wall clock (ids, process ids, publish times), and the status topics (they carry
//! wall-clock timing).

use std::collections::BTreeMap;
use std::path::Path;

use serde_json::Value;

/// How a topic's messages are paired across the two recordings.
#[derive(Debug, Clone, Copy)]
enum Pairing {
    /// The n-th with the n-th.
    InOrder,
    /// By the value of this field (a sample sequence).
    ByField(&'static str),
}

/// Service suffixes compared (see `cell_shared::services`), in the order they are reported.
const COMPARED: [(&str, Pairing); 6] = [
    ("cycle-events", Pairing::InOrder),
    ("impulse", Pairing::InOrder),
    ("impulse-report", Pairing::InOrder),
    ("sensor", Pairing::ByField("sequence")),
    ("drive", Pairing::ByField("answers_sequence")),
    ("ground-truth", Pairing::ByField("sequence")),
];

/// Fields that name a run, stamp the wall clock or count a publisher's messages (a process
/// publishes statuses in wall time too), not what happened in it.
const IGNORED_FIELDS: [&str; 6] =
    ["cycle_id", "request_id", "last_released_request_id", "process_id", "published_ns", "published"];

/// The compared topics' messages of one recording, as JSON objects without the ignored fields.
#[derive(Debug, Default)]
pub struct Recording {
    topics: BTreeMap<&'static str, Vec<Value>>,
}

/// Reads `path` (an MCAP file the supervisor's recorder wrote).
pub fn read_recording(path: &Path) -> Result<Recording, String> {
    let bytes = cell_shared::config::read_regular_file(
        path,
        cell_client::records::RECORDING_MAX_BYTES,
        "a recording",
    )
    .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let stream =
        mcap::MessageStream::new(&bytes).map_err(|e| format!("{}: not an MCAP file: {e}", path.display()))?;
    let mut recording = Recording::default();
    for message in stream {
        let message = message.map_err(|e| format!("{}: damaged recording: {e}", path.display()))?;
        let Some((suffix, _)) =
            COMPARED.iter().find(|(suffix, _)| message.channel.topic.ends_with(&format!("/{suffix}")))
        else {
            continue;
        };
        let value: Value = serde_json::from_slice(&message.data)
            .map_err(|e| format!("{}: a {suffix} message is not JSON: {e}", path.display()))?;
        recording.push(suffix, value);
    }
    Ok(recording)
}

impl Recording {
    /// Adds one message of `suffix` (a compared topic), without the ignored fields.
    pub fn push(&mut self, suffix: &'static str, mut value: Value) {
        if let Some(object) = value.as_object_mut() {
            for field in IGNORED_FIELDS {
                object.remove(field);
            }
        }
        self.topics.entry(suffix).or_default().push(value);
    }

    /// Drops every topic but `topics` (to compare with a source that has only those).
    pub fn keep_only(&mut self, topics: &[&str]) {
        self.topics.retain(|t, _| topics.contains(t));
    }

    fn messages(&self, suffix: &str) -> &[Value] {
        self.topics.get(suffix).map_or(&[], Vec::as_slice)
    }
}

/// Where two recordings first part.
#[derive(Debug, Clone, PartialEq)]
pub struct Difference {
    pub topic: &'static str,
    /// Which message: "#3" (in order) or "sequence 12345".
    pub message: String,
    /// The first field that differs (or "message" when one side has none).
    pub field: String,
    pub recorded: String,
    pub replayed: String,
    /// Simulated time of the message, where it says (for ordering the topics' differences).
    pub plant_time_s: Option<f64>,
}

/// What a comparison found: messages compared per topic, and the earliest difference.
#[derive(Debug, Default)]
pub struct Comparison {
    pub compared: Vec<(&'static str, usize)>,
    pub first_difference: Option<Difference>,
}

impl Comparison {
    pub fn total(&self) -> usize {
        self.compared.iter().map(|(_, n)| n).sum()
    }
}

/// Compares `recorded` with `replayed` (servo period `period_s`: a drive command's time is
/// its sample's). Each topic's first difference is found; the one earliest in simulated
/// time is reported (the cycle's story first at equal times).
pub fn compare(recorded: &Recording, replayed: &Recording, period_s: f64) -> Comparison {
    let mut comparison = Comparison::default();
    let mut differences = Vec::new();
    for (suffix, pairing) in COMPARED {
        let (a, b) = (recorded.messages(suffix), replayed.messages(suffix));
        let (compared, difference) = match pairing {
            Pairing::InOrder => compare_in_order(suffix, a, b),
            Pairing::ByField(field) => compare_by_field(suffix, field, a, b, period_s),
        };
        comparison.compared.push((suffix, compared));
        differences.extend(difference);
    }
    comparison.first_difference = differences.into_iter().min_by(|x, y| {
        let t = |d: &Difference| d.plant_time_s.unwrap_or(f64::INFINITY);
        t(x).total_cmp(&t(y))
    });
    comparison
}

fn compare_in_order(topic: &'static str, a: &[Value], b: &[Value]) -> (usize, Option<Difference>) {
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        if let Some(d) = first_field_difference(topic, format!("#{}", i + 1), x, y) {
            return (i + 1, Some(d));
        }
    }
    let n = a.len().min(b.len());
    if a.len() == b.len() {
        return (n, None);
    }
    let missing = |v: Option<&Value>| v.map_or("(none)".to_string(), |v| v.to_string());
    let difference = Difference {
        topic,
        message: format!("#{}", n + 1),
        field: "message".into(),
        recorded: missing(a.get(n)),
        replayed: missing(b.get(n)),
        plant_time_s: a.get(n).or(b.get(n)).and_then(plant_time_s),
    };
    (n, Some(difference))
}

fn compare_by_field(
    topic: &'static str,
    field: &str,
    a: &[Value],
    b: &[Value],
    period_s: f64,
) -> (usize, Option<Difference>) {
    let key = |v: &Value| v.get(field).and_then(Value::as_u64);
    // A held lockstep plant re-publishes its last sample now and then: a sample counts once,
    // as first published (how many refreshes a recording holds depends on wall time).
    let mut replayed: BTreeMap<u64, &Value> = BTreeMap::new();
    for v in b {
        if let Some(k) = key(v) {
            replayed.entry(k).or_insert(v);
        }
    }
    let mut seen = std::collections::BTreeSet::new();
    let mut compared = 0;
    for x in a {
        let Some(k) = key(x).filter(|k| seen.insert(*k)) else { continue };
        let Some(y) = replayed.get(&k) else { continue };
        compared += 1;
        if let Some(mut d) = first_field_difference(topic, format!("sequence {k}"), x, y) {
            d.plant_time_s = d.plant_time_s.or(Some(k as f64 * period_s));
            return (compared, Some(d));
        }
    }
    (compared, None)
}

/// The first field (in name order) where `x` and `y` differ, if any.
fn first_field_difference(topic: &'static str, message: String, x: &Value, y: &Value) -> Option<Difference> {
    if x == y {
        return None;
    }
    let empty = serde_json::Map::new();
    let (xs, ys) = (x.as_object().unwrap_or(&empty), y.as_object().unwrap_or(&empty));
    let field = xs.keys().chain(ys.keys()).find(|k| xs.get(*k) != ys.get(*k)).cloned().unwrap_or_default();
    let shown =
        |o: &serde_json::Map<String, Value>| o.get(&field).map_or("(absent)".into(), Value::to_string);
    Some(Difference {
        topic,
        message,
        recorded: shown(xs),
        replayed: shown(ys),
        field,
        plant_time_s: plant_time_s(x),
    })
}

/// The simulated time a message states: cycle events' `plant_time_ns`, samples' and the
/// truth's `time_ns`, impulses' `measured_at_ns`.
fn plant_time_s(v: &Value) -> Option<f64> {
    ["plant_time_ns", "time_ns", "measured_at_ns"]
        .iter()
        .find_map(|f| v.get(*f).and_then(Value::as_u64))
        .map(|ns| ns as f64 * 1e-9)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn recording(events: &[Value], samples: &[Value]) -> Recording {
        let mut r = Recording::default();
        for e in events {
            r.push("cycle-events", e.clone());
        }
        for s in samples {
            r.push("sensor", s.clone());
        }
        r
    }

    #[test]
    fn identical_recordings_compare_every_message_and_ignore_ids() {
        let a =
            recording(&[json!({"cycle_id": 1, "kind": 2, "plant_time_ns": 5})], &[json!({"sequence": 1})]);
        let b =
            recording(&[json!({"cycle_id": 9, "kind": 2, "plant_time_ns": 5})], &[json!({"sequence": 1})]);
        let c = compare(&a, &b, 1e-3);
        assert_eq!(c.first_difference, None);
        assert_eq!(c.total(), 2);
    }

    #[test]
    fn the_earliest_difference_is_named_with_its_field_and_values() {
        let a = recording(
            &[json!({"kind": 2, "plant_time_ns": 9_000_000_000u64, "offset_after_m": 0.001})],
            &[json!({"sequence": 7, "time_ns": 7_000_000, "probe_runout_m": 0.25}), json!({"sequence": 8})],
        );
        let b = recording(
            &[json!({"kind": 2, "plant_time_ns": 9_000_000_000u64, "offset_after_m": 0.0011})],
            // Sample 8 is missing from the replay's recording: not a difference.
            &[json!({"sequence": 7, "time_ns": 7_000_000, "probe_runout_m": 0.5})],
        );
        let d = compare(&a, &b, 1e-3).first_difference.expect("a difference");
        assert_eq!(
            (d.topic, d.message.as_str(), d.field.as_str()),
            ("sensor", "sequence 7", "probe_runout_m")
        );
        assert_eq!((d.recorded.as_str(), d.replayed.as_str()), ("0.25", "0.5"));
    }

    #[test]
    fn a_message_one_side_lacks_is_a_difference() {
        let a = recording(&[json!({"kind": 1}), json!({"kind": 3})], &[]);
        let b = recording(&[json!({"kind": 1})], &[]);
        let d = compare(&a, &b, 1e-3).first_difference.expect("a difference");
        assert_eq!((d.message.as_str(), d.field.as_str(), d.replayed.as_str()), ("#2", "message", "(none)"));
    }
}
