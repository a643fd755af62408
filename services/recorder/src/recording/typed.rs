//! How each payload is written to the recording: JSON a viewer can read without the cell's
//! source. Enumerations and flag bits by name, booleans as booleans, no padding, every
//! field typed in its channel's JSON Schema with the unit its name carries. The schema is
//! derived from the same conversion (a default payload's shape plus the field table), so
//! the two cannot drift apart.

use cell_shared::config::PlannerMode;
use cell_shared::messages::*;
use serde::Serialize;
use serde_json::{json, Map, Value};

/// How a `u32` field is recorded, where a plain number would not say what it means.
#[derive(Clone, Copy)]
pub enum Field {
    /// A coded enumeration: its name (an unknown code as "unknown code N", which its schema
    /// refuses).
    Coded(fn(u32) -> Option<&'static str>),
    /// 0 or 1.
    Bool,
    /// Bits, as the names of those set.
    Flags(&'static [(u32, &'static str)]),
}

/// A payload the recorder writes.
pub trait Recorded: Serialize + Default {
    /// The fields recorded otherwise than as numbers.
    const FIELDS: &'static [(&'static str, Field)];

    /// The plant time the message describes, if it says (the recorder stamps the others
    /// with the latest plant time it has seen).
    fn plant_time_ns(&self, _clock: &PlantClock) -> Option<u64> {
        None
    }

    /// The number that counts this channel's messages one by one, if it has one (its gaps
    /// are messages the recorder lost).
    fn sequence(&self) -> Option<u64> {
        None
    }
}

/// The plant's time line as the sensor stream shows it: sequence → plant time.
#[derive(Debug, Default, Clone, Copy)]
pub struct PlantClock {
    last: Option<(u64, u64)>,
    period_ns: u64,
    /// The latest plant time seen on any message that carries one.
    pub latest_ns: u64,
}

impl PlantClock {
    pub fn new(period_s: f64) -> Self {
        Self { last: None, period_ns: (period_s * 1e9).round() as u64, latest_ns: 0 }
    }

    pub fn observe_sample(&mut self, sample: &SensorSample) {
        self.last = Some((sample.sequence, sample.time_ns));
    }

    pub fn observe(&mut self, time_ns: u64) {
        self.latest_ns = self.latest_ns.max(time_ns);
    }

    /// The plant time of sample `sequence`, from the last sample seen.
    pub fn time_of(&self, sequence: u64) -> Option<u64> {
        let (seq, time_ns) = self.last?;
        let back = seq.checked_sub(sequence)?;
        time_ns.checked_sub(back.checked_mul(self.period_ns)?)
    }
}

fn coded<E: Copy>(
    from_code: fn(u32) -> Option<E>,
    describe: fn(E) -> &'static str,
    code: u32,
) -> Option<&'static str> {
    from_code(code).map(describe)
}

macro_rules! coded {
    ($enum:ident) => {
        Field::Coded(|c| coded($enum::from_code, $enum::describe, c))
    };
}

const REASON: Field = coded!(Reason);
const STRATEGY: Field = coded!(Strategy);
const IMPULSE_MODE: Field = coded!(ImpulseMode);
/// `planner.mode` as messages carry it: 0 before any cycle.
const PLANNER_MODE: Field =
    Field::Coded(|c| if c == 0 { Some("none") } else { PlannerMode::from_code(c).map(PlannerMode::name) });
const DRIVE_FLAGS: Field = Field::Flags(&[
    (DRIVE_ENABLED, "enabled"),
    (DRIVE_QUICK_STOP, "quick stop"),
    (DRIVE_FAULT, "fault"),
    (DRIVE_HOLD, "hold"),
    (DRIVE_FORCE_REPORTED, "force reported"),
]);
const TRUTH_FLAGS: Field = Field::Flags(&[
    (TRUTH_WATCHDOG_TRIPPED, "watchdog tripped"),
    (TRUTH_HARD_STOP, "hard stop"),
    (TRUTH_PART_SLIPPING_UNPUSHED, "part slipping unpushed"),
    (TRUTH_PART_LOST, "part lost"),
]);

impl Recorded for SensorSample {
    const FIELDS: &'static [(&'static str, Field)] = &[("drive_flags", DRIVE_FLAGS)];
    fn plant_time_ns(&self, _: &PlantClock) -> Option<u64> {
        Some(self.time_ns)
    }
    fn sequence(&self) -> Option<u64> {
        Some(self.sequence)
    }
}

impl Recorded for DriveCommand {
    const FIELDS: &'static [(&'static str, Field)] =
        &[("flags", DRIVE_FLAGS), ("motion_flags", Field::Flags(&[(MOTION_AT_REST, "at rest")]))];
    fn plant_time_ns(&self, clock: &PlantClock) -> Option<u64> {
        clock.time_of(self.answers_sequence)
    }
    fn sequence(&self) -> Option<u64> {
        Some(self.answers_sequence)
    }
}

impl Recorded for ImpulseCommand {
    const FIELDS: &'static [(&'static str, Field)] = &[("mode", IMPULSE_MODE)];
}

impl Recorded for ImpulseReport {
    const FIELDS: &'static [(&'static str, Field)] =
        &[("outcome", coded!(ImpulseOutcome)), ("reason", REASON), ("part_touched", Field::Bool)];
}

impl Recorded for ControlRequest {
    const FIELDS: &'static [(&'static str, Field)] = &[("kind", coded!(ControlKind)), ("strategy", STRATEGY)];
}

impl Recorded for MotionStatus {
    const FIELDS: &'static [(&'static str, Field)] = &[
        ("state", coded!(AxisState)),
        ("last_reason", REASON),
        ("last_request_result", REASON),
        ("realtime", Field::Bool),
        ("axes_settled", Field::Bool),
        ("out_of_the_parts_way", Field::Bool),
        (
            "realtime_missing",
            Field::Flags(&[
                (RT_NO_FIFO, "no SCHED_FIFO"),
                (RT_NO_MEMLOCK, "no memory lock"),
                (RT_NO_PIN, "no CPU pin"),
            ]),
        ),
    ];
    fn plant_time_ns(&self, _: &PlantClock) -> Option<u64> {
        (self.last_sample_time_ns > 0).then_some(self.last_sample_time_ns)
    }
    fn sequence(&self) -> Option<u64> {
        Some(self.published)
    }
}

impl Recorded for PlannerStatus {
    const FIELDS: &'static [(&'static str, Field)] =
        &[("phase", coded!(PlannerPhase)), ("strategy", STRATEGY), ("mode", PLANNER_MODE)];
    fn sequence(&self) -> Option<u64> {
        Some(self.published)
    }
}

impl Recorded for PlantStatus {
    const FIELDS: &'static [(&'static str, Field)] =
        &[("lockstep", Field::Bool), ("flags", TRUTH_FLAGS), ("last_place_result", coded!(PlaceResult))];
    fn plant_time_ns(&self, _: &PlantClock) -> Option<u64> {
        Some(self.time_ns)
    }
    fn sequence(&self) -> Option<u64> {
        Some(self.published)
    }
}

impl Recorded for GroundTruth {
    const FIELDS: &'static [(&'static str, Field)] = &[("flags", TRUTH_FLAGS)];
    fn plant_time_ns(&self, _: &PlantClock) -> Option<u64> {
        Some(self.time_ns)
    }
    fn sequence(&self) -> Option<u64> {
        Some(self.sequence)
    }
}

impl Recorded for CycleEvent {
    const FIELDS: &'static [(&'static str, Field)] = &[
        ("kind", coded!(CycleEventKind)),
        ("strategy", STRATEGY),
        ("end", coded!(CycleEnd)),
        ("motion_reason", REASON),
        ("mode", IMPULSE_MODE),
        ("planner_mode", PLANNER_MODE),
    ];
    fn plant_time_ns(&self, _: &PlantClock) -> Option<u64> {
        Some(self.plant_time_ns)
    }
    fn sequence(&self) -> Option<u64> {
        Some(self.published)
    }
}

/// Padding kept for the payload's layout, not for readers.
fn is_padding(key: &str) -> bool {
    key.starts_with("_reserved")
}

fn code_of(value: &Value) -> u32 {
    value.as_u64().map_or(u32::MAX, |c| c as u32)
}

fn convert(field: Field, value: &Value) -> Value {
    let code = code_of(value);
    match field {
        Field::Coded(name) => name(code).map_or_else(|| json!(format!("unknown code {code}")), |n| json!(n)),
        Field::Bool => json!(code != 0),
        Field::Flags(bits) => {
            let mut names: Vec<Value> =
                bits.iter().filter(|(b, _)| code & b != 0).map(|(_, n)| json!(n)).collect();
            let known = bits.iter().fold(0, |all, (b, _)| all | b);
            if code & !known != 0 {
                names.push(json!(format!("unknown bits {:#x}", code & !known)));
            }
            Value::Array(names)
        }
    }
}

/// The message as recorded.
pub fn to_json<T: Recorded>(message: &T) -> Value {
    let Ok(Value::Object(raw)) = serde_json::to_value(message) else {
        unreachable!("payloads serialize to objects")
    };
    let object: Map<String, Value> = raw
        .into_iter()
        .filter(|(k, _)| !is_padding(k))
        .map(|(k, v)| match T::FIELDS.iter().find(|(name, _)| *name == k) {
            Some((_, field)) => (k, convert(*field, &v)),
            None => (k, v),
        })
        .collect();
    Value::Object(object)
}

/// The unit a field's name ends in (the project's naming rule), for its description.
fn unit_of(key: &str) -> Option<&'static str> {
    const UNITS: [(&str, &str); 13] = [
        ("_m_per_s2", "m/s²"),
        ("_rad_per_s", "rad/s"),
        ("_m_per_s", "m/s"),
        ("_n_s", "N·s"),
        ("_ns", "ns (plant time, or CLOCK_MONOTONIC where the field says published)"),
        ("_rad", "rad"),
        ("_kg", "kg"),
        ("_hz", "Hz"),
        ("_counts", "encoder counts"),
        ("_periods", "servo periods"),
        ("_m", "m"),
        ("_s", "s"),
        ("_n", "N"),
    ];
    UNITS.iter().find(|(suffix, _)| key.ends_with(suffix)).map(|(_, unit)| *unit)
}

fn names_of(field: Field) -> Vec<Value> {
    match field {
        Field::Coded(name) => (0..=255).filter_map(name).map(|n| json!(n)).collect(),
        Field::Bool => Vec::new(),
        Field::Flags(bits) => bits.iter().map(|(_, n)| json!(n)).collect(),
    }
}

fn field_schema(key: &str, value: &Value, field: Option<Field>) -> Value {
    let mut schema = match (field, value) {
        (Some(f @ Field::Coded(_)), _) => json!({"type": "string", "enum": names_of(f)}),
        (Some(Field::Bool), _) => json!({"type": "boolean"}),
        (Some(f @ Field::Flags(_)), _) => {
            json!({"type": "array", "items": {"type": "string", "enum": names_of(f)}, "uniqueItems": true})
        }
        (None, Value::Object(fields)) => object_schema(fields, &[]),
        // JSON has no NaN: a value not (yet) known is written as null (and a float whose
        // default is NaN shows as null here).
        (None, Value::Number(n)) if n.is_f64() => json!({"type": ["number", "null"]}),
        (None, Value::Null) => json!({"type": ["number", "null"]}),
        (None, Value::Array(items)) => json!({
            "type": "array",
            "items": items.first().map_or(json!({}), |item| field_schema(key, item, None)),
            "minItems": items.len(),
            "maxItems": items.len(),
        }),
        (None, _) => json!({"type": "integer"}),
    };
    if let Some(unit) = unit_of(key) {
        schema["description"] = json!(format!("unit: {unit}"));
    }
    schema
}

fn object_schema(fields: &Map<String, Value>, table: &[(&str, Field)]) -> Value {
    let keys: Vec<&String> = fields.keys().filter(|k| !is_padding(k)).collect();
    let properties: Map<String, Value> = keys
        .iter()
        .map(|k| {
            let field = table.iter().find(|(name, _)| name == k).map(|(_, f)| *f);
            (k.to_string(), field_schema(k, &fields[k.as_str()], field))
        })
        .collect();
    json!({"type": "object", "properties": properties, "required": keys, "additionalProperties": false})
}

/// The JSON Schema of `T` as [`to_json`] writes it.
pub fn schema<T: Recorded>(type_name: &str) -> Value {
    let Ok(Value::Object(shape)) = serde_json::to_value(T::default()) else {
        unreachable!("payloads serialize to objects")
    };
    let mut schema = object_schema(&shape, T::FIELDS);
    schema["$schema"] = json!("https://json-schema.org/draft/2020-12/schema");
    schema["title"] = json!(type_name);
    schema
}

#[cfg(test)]
mod tests {
    use super::*;

    fn every_table_names_real_fields<T: Recorded>() {
        let Ok(Value::Object(shape)) = serde_json::to_value(T::default()) else { panic!() };
        for (name, _) in T::FIELDS {
            assert!(shape.contains_key(*name), "{name} is not a field");
        }
    }

    #[test]
    fn field_tables_name_fields_that_exist() {
        every_table_names_real_fields::<SensorSample>();
        every_table_names_real_fields::<DriveCommand>();
        every_table_names_real_fields::<ImpulseCommand>();
        every_table_names_real_fields::<ImpulseReport>();
        every_table_names_real_fields::<ControlRequest>();
        every_table_names_real_fields::<MotionStatus>();
        every_table_names_real_fields::<PlannerStatus>();
        every_table_names_real_fields::<PlantStatus>();
        every_table_names_real_fields::<GroundTruth>();
        every_table_names_real_fields::<CycleEvent>();
    }

    #[test]
    fn enums_are_names_booleans_are_booleans_and_padding_is_gone() {
        let status = MotionStatus {
            state: AxisState::ErrorStop.code(),
            last_reason: Reason::Overspeed.code(),
            realtime: 1,
            realtime_missing: RT_NO_MEMLOCK,
            ..Default::default()
        };
        let v = to_json(&status);
        assert_eq!(v["state"], "error-stop");
        assert_eq!(v["last_reason"], Reason::Overspeed.describe());
        assert_eq!(v["realtime"], true);
        assert_eq!(v["realtime_missing"], json!(["no memory lock"]));
        let v = to_json(&PlannerStatus { mode: PlannerMode::Stopped.code(), ..Default::default() });
        assert_eq!((v["mode"].as_str(), v["phase"].as_str()), (Some("stopped"), Some("idle")));
        assert!(v.get("_reserved").is_none(), "{v}");
        let v = to_json(&SensorSample { drive_flags: DRIVE_ENABLED | 64, ..Default::default() });
        assert_eq!(v["drive_flags"], json!(["enabled", "unknown bits 0x40"]));
    }

    #[test]
    fn the_schema_types_every_field_and_gives_units() {
        let s = schema::<CycleEvent>("cell.CycleEvent.v8");
        let p = &s["properties"];
        assert_eq!(p["kind"]["enum"], json!(["accepted", "rejected", "measured", "strike", "done"]));
        assert_eq!(p["planner_mode"]["enum"], json!(["none", "on-the-fly", "stopped"]));
        assert_eq!(p["offset_before_m"], json!({"type": ["number", "null"], "description": "unit: m"}));
        assert_eq!(p["strike_number"]["type"], "integer");
        assert_eq!(p["phase_times"]["properties"]["measuring_s"]["description"], "unit: s");
        assert_eq!(p["table_velocity_rad_per_s"]["description"], "unit: rad/s");
        assert_eq!(s["additionalProperties"], false);
        // The form: its roundness NaN until measured, its lobes fixed-length arrays.
        let form = &p["form"]["properties"];
        assert_eq!(form["peak_to_valley_m"]["type"], json!(["number", "null"]));
        assert_eq!(form["cos_m"]["type"], "array");
        assert_eq!(form["cos_m"]["items"], json!({"type": ["number", "null"], "description": "unit: m"}));
        assert_eq!(
            (form["sin_m"]["minItems"].as_u64(), form["sin_m"]["maxItems"].as_u64()),
            (Some(16), Some(16))
        );
        let s = schema::<SensorSample>("cell.SensorSample.v5");
        let held = &s["properties"]["drive_held_periods"];
        assert_eq!(held, &json!({"type": "integer", "description": "unit: servo periods"}));
        let s = schema::<GroundTruth>("cell.GroundTruth.v5");
        assert!(s["properties"].get("_reserved").is_none());
        assert_eq!(s["required"].as_array().unwrap().len(), s["properties"].as_object().unwrap().len());
    }

    #[test]
    fn drive_commands_are_placed_on_the_plant_time_of_the_sample_they_answer() {
        let mut clock = PlantClock::new(1e-3);
        assert_eq!(clock.time_of(5), None, "no sample seen yet");
        clock.observe_sample(&SensorSample { sequence: 100, time_ns: 100_000_000, ..Default::default() });
        assert_eq!(clock.time_of(98), Some(98_000_000));
        assert_eq!(clock.time_of(101), None, "not yet sampled");
    }
}
