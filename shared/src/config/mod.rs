//! The cell's one configuration file (TOML). Every key is declared once, with its default,
//! unit, allowed range and doc (`table.rs`, read through [`keys`]); `supervisor config
//! default` prints them all.
//! Unknown keys are refused, and every value is range-checked by [`CellConfig::validate`]
//! before anything starts.

mod belief;
mod docs;
mod file;
mod keys;
mod reach;
mod tip_contact;

use serde::{Deserialize, Serialize};

pub use belief::{BeliefUncertainty, BOUND_SIGMAS};
pub use docs::{documented_toml, readme_key_table};
pub use file::{cap_text, read_regular_file, read_regular_text, CONFIG_MAX_BYTES};
pub use keys::{key, keys, Bound, Key, Range, Value};
pub use tip_contact::{hertz_stiffness_n_per_m1_5, TrueTip, TrueTipContact, HERTZ_DURATION_FACTOR};

/// Declares a section: its struct (every field a key), its `Default` and its [`Key`]
/// table, so a key's field, default, unit, range and doc are written in one place.
macro_rules! section {
    ($(#[$meta:meta])* pub struct $name:ident in $section:ident {
        $($(#[doc = $doc:literal])+ $(#[serde $serde:tt])?
          $field:ident: $ty:ty = $default:expr, $unit:literal, $range:expr;)+
    }) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
        #[serde(deny_unknown_fields, default)]
        pub struct $name {
            $($(#[doc = $doc])+ $(#[serde $serde])? pub $field: $ty,)+
        }

        impl Default for $name {
            fn default() -> Self {
                Self { $($field: $default,)+ }
            }
        }

        impl $name {
            pub const KEYS: &'static [Key] = &[$(Key {
                name: concat!(stringify!($section), ".", stringify!($field)),
                unit: $unit,
                doc: concat!($($doc),+),
                range: $range,
                value: |c| KeyValue::value(&c.$section.$field),
                toml: |c| toml::Value::try_from(&c.$section.$field).ok(),
            },)+];
        }
    };
}

/// Declares an enumeration written by name in the file, with the names listed for the docs.
macro_rules! choice {
    ($(#[$meta:meta])* pub enum $name:ident { $($(#[doc = $doc:literal])* $variant:ident = $text:literal,)+ }) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
        pub enum $name { $($(#[doc = $doc])* #[serde(rename = $text)] $variant,)+ }

        impl $name {
            pub const NAMES: &'static [&'static str] = &[$($text,)+];

            /// Its name in the file.
            pub fn name(self) -> &'static str {
                match self { $($name::$variant => $text,)+ }
            }
        }
    };
}

mod table;
pub use table::*;

#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct CellConfig {
    pub cell: CellSection,
    pub axes: AxesSection,
    pub part: PartSection,
    pub plant: PlantSection,
    pub motion: MotionSection,
    pub planner: PlannerSection,
    pub supervisor: SupervisorSection,
}

/// A configuration that cannot be used. Names the key, the value and what is allowed.
#[derive(Debug, Clone, PartialEq)]
pub enum ConfigError {
    Read { path: String, detail: String },
    Parse { detail: String },
    BadOverride { text: String, detail: String },
    OutOfRange { key: &'static str, value: String, allowed: String },
}

impl core::fmt::Display for ConfigError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ConfigError::Read { path, detail } => write!(f, "cannot read config file '{path}': {detail}"),
            ConfigError::Parse { detail } => write!(f, "invalid configuration: {detail}"),
            ConfigError::BadOverride { text, detail } => {
                write!(f, "invalid --set '{text}': {detail} (expected section.key=value)")
            }
            ConfigError::OutOfRange { key, value, allowed } => {
                write!(f, "config key '{key}' = {value} is not allowed: must be {allowed}")
            }
        }
    }
}

impl std::error::Error for ConfigError {}

/// A key out of range only through another key the overrides set (its bound): the error
/// says which one was set, and that the two go together.
fn name_what_was_set(e: ConfigError, overrides: &[String]) -> ConfigError {
    let ConfigError::OutOfRange { key: name, value, allowed } = e else { return e };
    let set = |k: &str| overrides.iter().find(|o| o.split('=').next().map(str::trim) == Some(k));
    if set(name).is_some() {
        return ConfigError::OutOfRange { key: name, value, allowed };
    }
    let by = keys::key(name).bounded_by().into_iter().find_map(set);
    let allowed = match by {
        Some(o) => format!("{allowed} (you set {o}: set {name} with it)"),
        None => allowed,
    };
    ConfigError::OutOfRange { key: name, value, allowed }
}

impl CellConfig {
    /// Loads an optional file (a regular file of at most [`CONFIG_MAX_BYTES`]: a FIFO would
    /// block the reader for good), applies `section.key=value` overrides, and validates.
    pub fn load(path: Option<&std::path::Path>, overrides: &[String]) -> Result<Self, ConfigError> {
        let text = match path {
            Some(p) => read_regular_text(p, CONFIG_MAX_BYTES, "a configuration file")
                .map_err(|detail| ConfigError::Read { path: p.display().to_string(), detail })?,
            None => String::new(),
        };
        Self::from_toml_with_overrides(&text, overrides)
    }

    pub fn from_toml_with_overrides(text: &str, overrides: &[String]) -> Result<Self, ConfigError> {
        let mut table: toml::Table =
            toml::from_str(text).map_err(|e| ConfigError::Parse { detail: e.to_string() })?;
        refuse_both_tolerances(&table)?;
        for item in overrides {
            apply_override(&mut table, item)?;
        }
        let mut config: CellConfig = toml::Value::Table(table)
            .try_into()
            .map_err(|e: toml::de::Error| ConfigError::Parse { detail: e.to_string() })?;
        config.validate().map_err(|e| name_what_was_set(e, overrides))?;
        // One spelling from here on (what is written back, recorded and sent): metres.
        if let Some(um) = config.planner.tolerance_um.take() {
            config.planner.tolerance_m = um * 1e-6;
        }
        Ok(config)
    }

    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).expect("configuration always serialises")
    }

    /// The tolerance in force: `planner.tolerance_um` when given, else `planner.tolerance_m`.
    pub fn tolerance_m(&self) -> f64 {
        self.planner.tolerance_um.map_or(self.planner.tolerance_m, |um| um * 1e-6)
    }

    /// The most `axes.probe_spindle_uncertainty_m` may be for a tolerance: half of it (of at
    /// least 0, so a bad tolerance is the tolerance's error, not this key's). Checked on the
    /// configuration's tolerance and on each start request's.
    pub fn max_spindle_uncertainty_m(tolerance_m: f64) -> f64 {
        0.5 * tolerance_m.max(0.0)
    }

    /// Largest offset of a part's centre from the table axis that the slide can still reach:
    /// the part's near edge, turned toward the slide, stays ahead of the tip at home.
    pub fn max_part_offset_m(&self) -> f64 {
        -self.axes.slide_home_m - self.part.radius_m
    }

    /// The simulated part's true mass (`plant.part_mass_kg`, else the believed one).
    pub fn true_part_mass_kg(&self) -> f64 {
        self.plant.part_mass_kg.unwrap_or(self.part.mass_kg)
    }

    /// The simulated part's true radius (`plant.part_radius_m`, else the believed one).
    pub fn true_part_radius_m(&self) -> f64 {
        self.plant.part_radius_m.unwrap_or(self.part.radius_m)
    }

    /// The simulated slide's true free mass (`plant.slide_mass_kg`, else the believed one).
    pub fn true_slide_mass_kg(&self) -> f64 {
        self.plant.slide_mass_kg.unwrap_or(self.axes.slide_mass_kg)
    }

    pub fn servo_period_s(&self) -> f64 {
        1.0 / self.cell.servo_rate_hz
    }

    /// Checks every key against its range, then the relations between keys; the first
    /// violation is returned.
    pub fn validate(&self) -> Result<(), ConfigError> {
        keys().try_for_each(|key| key.check(self))?;
        check_relations(self)
    }
}

/// Applies one `section.key=value` override to a TOML table. The value is parsed as a TOML
/// value when it is one (numbers, booleans), else taken as a string.
fn apply_override(table: &mut toml::Table, item: &str) -> Result<(), ConfigError> {
    let bad = |detail: &str| ConfigError::BadOverride { text: item.to_string(), detail: detail.to_string() };
    let (path, raw) = item.split_once('=').ok_or_else(|| bad("missing '='"))?;
    let (section, key) = path.trim().split_once('.').ok_or_else(|| bad("key must be section.key"))?;
    if section.is_empty() || key.is_empty() || key.contains('.') {
        return Err(bad("key must be section.key"));
    }
    let raw = raw.trim();
    let value = toml::from_str::<toml::Table>(&format!("v = {raw}"))
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(raw.to_string()));
    let entry = table.entry(section.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
    let section_table = entry.as_table_mut().ok_or_else(|| bad("section is not a table"))?;
    // One tolerance in two units: the one set last replaces the other.
    if section == "planner" {
        let other = match key {
            "tolerance_m" => Some("tolerance_um"),
            "tolerance_um" => Some("tolerance_m"),
            _ => None,
        };
        if let Some(other) = other {
            section_table.remove(other);
        }
    }
    section_table.insert(key.to_string(), value);
    Ok(())
}

/// A file that gives the tolerance twice (`planner.tolerance_m` and `planner.tolerance_um`)
/// says two things: neither may silently win.
fn refuse_both_tolerances(table: &toml::Table) -> Result<(), ConfigError> {
    let planner = table.get("planner").and_then(toml::Value::as_table);
    match planner.map(|p| (p.get("tolerance_m"), p.get("tolerance_um"))) {
        Some((Some(m), Some(um))) => Err(ConfigError::Parse {
            detail: format!(
                "planner.tolerance_m = {m} and planner.tolerance_um = {um} are both set: they are one \
                 tolerance in two units, keep one (`--set` of either replaces the other)"
            ),
        }),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_tolerance_is_set_once_in_one_unit() {
        let both = "[planner]\ntolerance_m = 5e-6\ntolerance_um = 1.0\n";
        let err = CellConfig::from_toml_with_overrides(both, &[]).unwrap_err().to_string();
        assert!(
            err.contains("planner.tolerance_m = 0.000005") && err.contains("planner.tolerance_um = 1.0"),
            "{err}"
        );
        let file_m = "[planner]\ntolerance_m = 5e-6\n";
        let c = CellConfig::from_toml_with_overrides(file_m, &["planner.tolerance_um=1".into()]).unwrap();
        assert_eq!(c.tolerance_m(), 1e-6, "the override in µm replaces the file's metres");
        let file_um = "[planner]\ntolerance_um = 1.0\n";
        let c = CellConfig::from_toml_with_overrides(file_um, &["planner.tolerance_m=4e-6".into()]).unwrap();
        assert_eq!((c.tolerance_m(), c.planner.tolerance_um), (4e-6, None), "and metres replace µm");
    }
    use crate::messages::Strategy;

    #[test]
    fn default_round_trips_through_toml() {
        let text = CellConfig::default().to_toml();
        let parsed = CellConfig::from_toml_with_overrides(&text, &[]).unwrap();
        assert_eq!(parsed, CellConfig::default());
    }

    #[test]
    fn a_key_out_of_range_through_its_pair_names_the_pair_and_which_was_set() {
        let err = CellConfig::from_toml_with_overrides("", &["planner.friction_kinetic=0.3".into()])
            .unwrap_err()
            .to_string();
        assert!(err.contains("'planner.friction_static' = 0.17"), "{err}");
        assert!(err.contains("where 0.3 is planner.friction_kinetic"), "{err}");
        assert!(err.contains("you set planner.friction_kinetic=0.3"), "{err}");
        // Set itself, the key is named as set, its pair still shown.
        let err = CellConfig::from_toml_with_overrides("", &["planner.friction_static=0.1".into()])
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("[0.14, 2], where 0.14 is planner.friction_kinetic") && !err.contains("you set"),
            "{err}"
        );
        // Bounds computed in floating point read as a person writes them.
        assert_eq!(keys::readable(0.1 / 2.0 + 1e-18), "0.05");
        assert_eq!(keys::readable(0.049999999999999996), "0.05");
        assert_eq!(keys::readable(5.0 / 60.0), "0.0833333333333");
        assert_eq!(keys::readable(2.5e-6), "0.0000025");
    }

    #[test]
    fn override_sets_strings_and_numbers() {
        let c = CellConfig::from_toml_with_overrides(
            "",
            &[
                "planner.strategy=constant".into(),
                "planner.max_strikes=20".into(),
                "cell.clock=lockstep".into(),
            ],
        )
        .unwrap();
        assert_eq!(c.planner.strategy, Strategy::Constant);
        assert_eq!(c.planner.max_strikes, 20);
        assert_eq!(c.cell.clock, ClockMode::Lockstep);
    }

    #[test]
    fn unknown_key_is_refused_by_name() {
        let err = CellConfig::from_toml_with_overrides("", &["planner.strikes=3".into()]).unwrap_err();
        assert!(err.to_string().contains("strikes"), "{err}");
    }

    #[test]
    fn out_of_range_names_key_and_range() {
        for (set, key) in [
            ("part.mass_kg=-1.0", "part.mass_kg"),
            ("plant.friction_static=0.1", "plant.friction_static"),
            ("planner.constant_velocity_m_per_s=1.0", "planner.constant_velocity_m_per_s"),
            ("cell.prefix=a/b", "cell.prefix"),
            ("planner.tolerance_m=1e-9", "planner.tolerance_m"),
        ] {
            let err = CellConfig::from_toml_with_overrides("", &[set.into()]).unwrap_err();
            let text = err.to_string();
            assert!(text.contains(key) && text.contains("must be"), "{set}: {text}");
        }
    }

    #[test]
    fn nan_is_refused() {
        let err = CellConfig::from_toml_with_overrides("[part]\nmass_kg = nan\n", &[]).unwrap_err();
        assert!(err.to_string().contains("part.mass_kg"), "{err}");
    }

    #[test]
    fn relations_between_keys_are_checked() {
        let err =
            CellConfig::from_toml_with_overrides("", &["axes.slide_max_force_n=100".into()]).unwrap_err();
        assert!(
            err.to_string().contains("axes.slide_max_force_n")
                && err.to_string().contains(">= slide_mass_kg")
        );
        let err = CellConfig::from_toml_with_overrides("", &["plant.substeps=10".into()]).unwrap_err();
        assert!(
            err.to_string().contains("plant.substeps") && err.to_string().contains("20 sub-steps"),
            "{err}"
        );
    }

    #[test]
    fn bounds_follow_the_keys_they_name() {
        let c = CellConfig::from_toml_with_overrides("", &["axes.slide_max_velocity_m_per_s=0.05".into()])
            .unwrap();
        assert_eq!(key("planner.constant_velocity_m_per_s").bounds(&c), Some((2.0e-3, 0.05)));
        assert!(!key("planner.constant_velocity_m_per_s").admits(&c, 0.06));
        assert!(key("planner.max_strikes").admits(&c, 1000.0));
    }

    #[test]
    fn malformed_override_is_refused() {
        assert!(matches!(
            CellConfig::from_toml_with_overrides("", &["planner".into()]),
            Err(ConfigError::BadOverride { .. })
        ));
    }
}
