//! The configuration's keys as one table: each key's name, unit, one-line doc and allowed
//! range, declared beside its field and default (see `section!` in the parent module).
//! Validation, `supervisor config default` and the README's key table all read it.

use super::{CellConfig, ConfigError};

/// One configuration key.
pub struct Key {
    /// `section.field`, as in `--set`.
    pub name: &'static str,
    /// SI unit of the value ("" when dimensionless).
    pub unit: &'static str,
    pub doc: &'static str,
    pub range: Range,
    /// The key's value in a configuration, for checking.
    pub value: fn(&CellConfig) -> Value<'_>,
    /// The key's value as TOML (`None`: not set).
    pub toml: fn(&CellConfig) -> Option<toml::Value>,
}

/// A key's value as range checks see it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Value<'a> {
    Real(f64),
    Integer(i128),
    Text(&'a str),
    /// A name the parser already checked against the key's choices.
    Choice,
    /// An optional key left out.
    Unset,
}

/// What a key allows.
pub enum Range {
    /// A finite number in `[min, max]`.
    Real(Bound, Bound),
    /// An integer in `[min, max]`.
    Integer(i128, i128),
    /// One of these names (refused by the TOML parser otherwise).
    Choice(&'static [&'static str]),
    /// Text that passes `valid`, described by `allowed`.
    Text { valid: fn(&str) -> bool, allowed: &'static str },
    /// Every value of the key's type.
    Any,
}

/// One end of a [`Range::Real`]: a number, another key's value, or a value derived from
/// the configuration (ranges that depend on the machine).
pub enum Bound {
    Num(f64),
    Key(&'static str),
    Derived(&'static str, fn(&CellConfig) -> f64),
}

impl Bound {
    fn resolve(&self, c: &CellConfig) -> f64 {
        match self {
            Bound::Num(v) => *v,
            Bound::Key(name) => match (key(name).value)(c) {
                Value::Real(v) => v,
                Value::Integer(v) => v as f64,
                other => unreachable!("bound {name} is not a number: {other:?}"),
            },
            Bound::Derived(_, value) => value(c),
        }
    }
}

impl core::fmt::Display for Bound {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Bound::Num(v) if *v != 0.0 && !(1e-3..1e5).contains(&v.abs()) => write!(f, "{v:e}"),
            Bound::Num(v) => write!(f, "{v}"),
            Bound::Key(name) | Bound::Derived(name, _) => f.write_str(name),
        }
    }
}

/// A number as a person reads it: at most 12 significant digits, so a bound computed in
/// floating point shows as `0.05`, not `0.049999999999999996`.
pub fn readable(v: f64) -> String {
    if !v.is_finite() || v == 0.0 {
        return v.to_string();
    }
    let rounded: f64 = format!("{v:.11e}").parse().unwrap_or(v);
    rounded.to_string()
}

impl core::fmt::Display for Range {
    /// The range as the docs show it (bounds that depend on other keys by name).
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Range::Real(min, max) => write!(f, "[{min}, {max}]"),
            Range::Integer(min, max) => write!(f, "integer in [{min}, {max}]"),
            Range::Choice(names) => write!(f, "one of {}", names.join(", ")),
            Range::Text { allowed, .. } => f.write_str(allowed),
            Range::Any => f.write_str("any"),
        }
    }
}

impl Key {
    /// `[min, max]` of a numeric key in this configuration (its other keys' values).
    pub fn bounds(&self, c: &CellConfig) -> Option<(f64, f64)> {
        match &self.range {
            Range::Real(min, max) => Some((min.resolve(c), max.resolve(c))),
            Range::Integer(min, max) => Some((*min as f64, *max as f64)),
            _ => None,
        }
    }

    /// Whether a number lies in this key's range in configuration `c`.
    pub fn admits(&self, c: &CellConfig, value: f64) -> bool {
        self.bounds(c).is_some_and(|(min, max)| value.is_finite() && value >= min && value <= max)
    }

    /// Checks the key's value in `c`; the error names the key, the value and the range.
    pub fn check(&self, c: &CellConfig) -> Result<(), ConfigError> {
        let refuse =
            |value: String, allowed: String| ConfigError::OutOfRange { key: self.name, value, allowed };
        match ((self.value)(c), &self.range) {
            (Value::Real(v), Range::Real(min_bound, max_bound)) => {
                let (min, max) = self.bounds(c).expect("a real range");
                // A bound another key sets is named, so the pair can be changed together.
                let from = [min_bound, max_bound]
                    .iter()
                    .filter_map(|b| match b {
                        Bound::Key(name) | Bound::Derived(name, _) => {
                            Some(format!("{} is {name}", readable(b.resolve(c))))
                        }
                        Bound::Num(_) => None,
                    })
                    .collect::<Vec<_>>();
                let from =
                    if from.is_empty() { String::new() } else { format!(", where {}", from.join(" and ")) };
                match self.admits(c, v) {
                    true => Ok(()),
                    false => Err(refuse(
                        readable(v),
                        format!("a finite number in [{}, {}]{from}", readable(min), readable(max)),
                    )),
                }
            }
            (Value::Integer(v), Range::Integer(min, max)) => match (*min..=*max).contains(&v) {
                true => Ok(()),
                false => Err(refuse(v.to_string(), format!("an integer in [{min}, {max}]"))),
            },
            (Value::Text(text), Range::Text { valid, allowed }) => match valid(text) {
                true => Ok(()),
                false => Err(refuse(format!("{text:?}"), allowed.to_string())),
            },
            (Value::Unset, _) | (_, Range::Any) | (Value::Choice, Range::Choice(_)) => Ok(()),
            (value, range) => unreachable!("{}: a {value:?} checked against {range}", self.name),
        }
    }
}

impl Key {
    /// The other keys this key's range is bounded by (`Of(key)` bounds).
    pub fn bounded_by(&self) -> Vec<&'static str> {
        match &self.range {
            Range::Real(min, max) => [min, max]
                .iter()
                .filter_map(|b| if let Bound::Key(name) = b { Some(*name) } else { None })
                .collect(),
            _ => Vec::new(),
        }
    }
}

/// Every key, section by section, in the order the file lists them.
pub fn keys() -> impl Iterator<Item = &'static Key> {
    use super::*;
    [
        CellSection::KEYS,
        AxesSection::KEYS,
        PartSection::KEYS,
        PlantSection::KEYS,
        MotionSection::KEYS,
        PlannerSection::KEYS,
        SupervisorSection::KEYS,
    ]
    .into_iter()
    .flatten()
}

/// The key of this name. Panics on a name the table lacks: names are fixed in code.
pub fn key(name: &str) -> &'static Key {
    keys().find(|k| k.name == name).unwrap_or_else(|| panic!("no configuration key '{name}'"))
}

/// How a field's value is range-checked.
pub trait KeyValue {
    fn value(&self) -> Value<'_>;
}

impl KeyValue for f64 {
    fn value(&self) -> Value<'_> {
        Value::Real(*self)
    }
}

impl KeyValue for Option<f64> {
    fn value(&self) -> Value<'_> {
        self.map_or(Value::Unset, Value::Real)
    }
}

impl KeyValue for String {
    fn value(&self) -> Value<'_> {
        Value::Text(self)
    }
}

macro_rules! integer_keys {
    ($($ty:ty),+) => {
        $(impl KeyValue for $ty {
            fn value(&self) -> Value<'_> {
                Value::Integer(*self as i128)
            }
        })+
    };
}
integer_keys!(u32, u64, i32);

macro_rules! choice_keys {
    ($($ty:ty),+) => {
        $(impl KeyValue for $ty {
            fn value(&self) -> Value<'_> {
                Value::Choice
            }
        })+
    };
}
choice_keys!(
    super::ClockMode,
    super::PlannerMode,
    super::ProbeTip,
    super::StreamFault,
    crate::messages::Strategy
);
