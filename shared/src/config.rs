//! The cell's one configuration file (TOML). Every key has a default; `supervisor config
//! default` prints them all. Unknown keys are refused, and every value is range-checked by
//! [`CellConfig::validate`] before anything starts.

use serde::{Deserialize, Serialize};

use crate::messages::Strategy;

/// A fault the simulated plant injects into its sensor stream (for fault-detection tests:
/// what a broken cable, a stuck gauge or a misbehaving bridge would send).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum StreamFault {
    None,
    /// Both encoders read zero counts (signal lost).
    EncoderDropout,
    /// The probe repeats its last reading.
    FrozenProbe,
    /// Every sample is sent twice.
    Duplicate,
    /// After each sample, the previous one is sent again (an older sample arrives late).
    OutOfOrder,
    /// Time stamps 1 s ahead of the sample's sequence.
    Future,
    /// Time stamps 1 s behind the sample's sequence.
    Past,
}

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

/// The supervisor: where run records go, how daemons are kept.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct SupervisorSection {
    /// Folder of the run records (relative to the working directory).
    pub runs_dir: String,
    /// How often `up` restarts a planner that died (motion is never restarted).
    pub planner_restarts: u32,
}

impl Default for SupervisorSection {
    fn default() -> Self {
        Self { runs_dir: "runs".into(), planner_restarts: 3 }
    }
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum ClockMode {
    /// One sample per servo period of wall-clock time.
    Realtime,
    /// One period per drive command: deterministic, as fast as the processes allow.
    Lockstep,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct CellSection {
    /// Prefix of every service and node name: two cells (or tests) on one machine with
    /// different prefixes never see each other.
    pub prefix: String,
    pub servo_rate_hz: f64,
    pub clock: ClockMode,
}

/// The machine's axes: what motion may command and how the encoders count.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct AxesSection {
    pub slide_encoder_resolution_m: f64,
    pub table_encoder_counts_per_rev: u32,
    /// Effective free mass of the slide (motor, carriage, tip).
    pub slide_mass_kg: f64,
    pub slide_max_velocity_m_per_s: f64,
    /// Slowest strike the slide delivers faithfully: below it encoder quantisation (3 counts
    /// per period = 0.15 mm/s at 1 kHz) is a large share of the velocity, so contact
    /// detection and the before/after measurement lose their precision, and the part's free
    /// slide is dominated by near-static friction. Smaller moves are pushed instead.
    pub slide_min_strike_velocity_m_per_s: f64,
    pub slide_max_acceleration_m_per_s2: f64,
    pub slide_max_force_n: f64,
    /// Soft travel limits of the tip position (world x; the table axis is at 0).
    pub slide_travel_min_m: f64,
    pub slide_travel_max_m: f64,
    pub slide_home_m: f64,
    pub table_max_velocity_rad_per_s: f64,
    pub table_max_acceleration_rad_per_s2: f64,
    /// Angle of the radial probe's line in the world frame (the slide pushes along +x).
    pub probe_angle_rad: f64,
}

/// The nominal part, as the operator knows it.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct PartSection {
    pub mass_kg: f64,
    pub radius_m: f64,
}

/// The simulated world's truth.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct PlantSection {
    pub seed: u64,
    pub initial_offset_m: f64,
    /// Direction of the initial offset in the table frame.
    pub initial_angle_rad: f64,
    pub friction_kinetic: f64,
    pub friction_static: f64,
    /// Stribeck velocity: friction rises from kinetic toward static below about this speed.
    pub stribeck_velocity_m_per_s: f64,
    /// Viscous friction of the part on the table.
    pub friction_viscous_n_s_per_m: f64,
    /// Relative standard deviation of the friction coefficients, drawn anew per strike.
    pub friction_scatter: f64,
    pub restitution: f64,
    /// Relative standard deviation of the restitution, drawn anew per strike.
    pub restitution_scatter: f64,
    /// Contact patch sampling (rings × sectors of equal area).
    pub patch_rings: u32,
    pub patch_sectors: u32,
    /// Tip/part contact stiffness; the damping is derived from `restitution`.
    pub contact_stiffness_n_per_m: f64,
    pub slide_friction_n: f64,
    pub slide_viscous_n_s_per_m: f64,
    pub probe_noise_m: f64,
    /// Once-per-revolution spindle error seen by the probe (amplitude and phase).
    pub probe_spindle_error_m: f64,
    pub probe_spindle_phase_rad: f64,
    /// Hard stops sit this far beyond the soft travel limits.
    pub slide_hard_stop_margin_m: f64,
    /// Integration sub-steps per servo period.
    pub substeps: u32,
    /// Drive watchdog: after this many periods in a row without a drive command the drive
    /// quick-stops the slide and takes torque off (before that it holds the last velocity
    /// set-point up to motion's hold limit, never the last force).
    pub watchdog_periods: u32,
    /// The drive's own quick-stop ramp (watchdog, or motion without feedback).
    pub drive_quick_stop_deceleration_m_per_s2: f64,
    /// Lockstep: how long to wait for a drive command before stepping without one.
    pub lockstep_timeout_ms: u32,
    /// SCHED_FIFO priority of the simulated drives (0: normal scheduling). Below motion's:
    /// the plant stands in for hardware that never waits.
    pub realtime_priority: u32,
    /// Sensor-stream fault to inject, from `stream_fault_after_s` of plant time for
    /// `stream_fault_duration_s`.
    pub stream_fault: StreamFault,
    pub stream_fault_after_s: f64,
    pub stream_fault_duration_s: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct MotionSection {
    pub position_bandwidth_hz: f64,
    pub approach_velocity_m_per_s: f64,
    pub strike_acceleration_m_per_s2: f64,
    /// Time the strike velocity is held before the expected contact.
    pub strike_settle_s: f64,
    /// Extra distance before the expected contact at which the strike starts.
    pub strike_margin_m: f64,
    /// Distance past the expected contact after which "no contact" is declared.
    pub contact_search_m: f64,
    /// Table speed while standing still (the planner measures runout meanwhile).
    pub measure_table_velocity_rad_per_s: f64,
    pub align_tolerance_rad: f64,
    pub align_timeout_s: f64,
    /// Missing sensor periods before error-stop.
    pub sensor_timeout_periods: u32,
    /// Oldest measurement (plant time) an impulse command may have been planned from.
    pub max_command_age_s: f64,
    /// Longest push motion accepts (a push is for residuals, not for travel).
    pub max_push_distance_m: f64,
    /// Overspeed trip: measured slide speed above the velocity limit by this fraction.
    pub overspeed_margin: f64,
    /// Following-error trip: the slide further from its reference than it covers in this
    /// time at its velocity limit (a contact slows the slide for a period or two before
    /// motion brakes; anything longer is a slide not under control).
    pub following_error_time_s: f64,
    /// Deceleration of error-stop's controlled stop (SS1), after which torque goes off.
    pub error_stop_deceleration_m_per_s2: f64,
    /// Slide friction feed-forward (should match the slide's bearings).
    pub slide_friction_n: f64,
    pub slide_viscous_n_s_per_m: f64,
    /// SCHED_FIFO priority of the servo thread (0: normal scheduling).
    pub realtime_priority: u32,
    /// CPU to pin the servo thread to (-1: no pinning).
    pub cpu: i32,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct PlannerSection {
    pub strategy: Strategy,
    pub constant_velocity_m_per_s: f64,
    pub tolerance_m: f64,
    /// Tolerance in micrometres; when given it replaces `tolerance_m`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tolerance_um: Option<f64>,
    pub max_strikes: u32,
    /// The planner's model of the part/table friction and the tip/part restitution (the
    /// starting point of `adaptive`'s identification).
    pub friction_kinetic: f64,
    pub friction_static: f64,
    pub stribeck_velocity_m_per_s: f64,
    pub friction_viscous_n_s_per_m: f64,
    pub restitution: f64,
    /// Largest RMS residual of the runout fit that still counts as a measurement.
    pub max_fit_residual_m: f64,
    /// Time to wait after a strike for the part to come to rest before measuring.
    pub settle_s: f64,
    /// Creep velocity of the slow-push fallback (`adaptive` pushes residuals that the slowest
    /// strike would overshoot). Slow, so the part stops with the tip instead of sliding on.
    pub push_velocity_m_per_s: f64,
}

impl Default for CellSection {
    fn default() -> Self {
        Self { prefix: "cell".into(), servo_rate_hz: 1000.0, clock: ClockMode::Realtime }
    }
}

impl Default for AxesSection {
    fn default() -> Self {
        Self {
            slide_encoder_resolution_m: 50e-9,
            table_encoder_counts_per_rev: 1 << 20,
            slide_mass_kg: 5.07,
            slide_max_velocity_m_per_s: 5.0 / 60.0,    // 5000 mm/min
            slide_min_strike_velocity_m_per_s: 2.0e-3, // 120 mm/min
            slide_max_acceleration_m_per_s2: 200.0,    // 2e5 mm/s²
            slide_max_force_n: 1500.0,
            slide_travel_min_m: -0.120,
            slide_travel_max_m: -0.0285,
            slide_home_m: -0.100,
            table_max_velocity_rad_per_s: 2.0 * core::f64::consts::PI,
            table_max_acceleration_rad_per_s2: 20.0,
            probe_angle_rad: core::f64::consts::FRAC_PI_2,
        }
    }
}

impl Default for PartSection {
    fn default() -> Self {
        Self { mass_kg: 0.8, radius_m: 0.030 }
    }
}

impl Default for PlantSection {
    fn default() -> Self {
        Self {
            seed: 1,
            initial_offset_m: 0.020,
            initial_angle_rad: 1.0,
            friction_kinetic: 0.14,
            friction_static: 0.17,
            stribeck_velocity_m_per_s: 1.0e-3,
            friction_viscous_n_s_per_m: 0.4,
            friction_scatter: 0.03,
            restitution: 0.85,
            restitution_scatter: 0.02,
            patch_rings: 6,
            patch_sectors: 12,
            contact_stiffness_n_per_m: 5.0e7,
            slide_friction_n: 2.0,
            slide_viscous_n_s_per_m: 10.0,
            probe_noise_m: 0.25e-6,
            probe_spindle_error_m: 0.0,
            probe_spindle_phase_rad: 0.0,
            slide_hard_stop_margin_m: 2.0e-3,
            substeps: 200,
            // 50 ms at 1 kHz: longer than this VM's scheduling stalls under SCHED_FIFO (up to
            // 46 ms seen); the hold never carries the slide past motion's hold limit.
            watchdog_periods: 50,
            drive_quick_stop_deceleration_m_per_s2: 100.0,
            lockstep_timeout_ms: 100,
            realtime_priority: 70,
            stream_fault: StreamFault::None,
            stream_fault_after_s: 0.0,
            stream_fault_duration_s: 0.0,
        }
    }
}

impl Default for MotionSection {
    fn default() -> Self {
        Self {
            position_bandwidth_hz: 40.0,
            approach_velocity_m_per_s: 0.05,
            strike_acceleration_m_per_s2: 2.0,
            strike_settle_s: 0.040,
            strike_margin_m: 0.5e-3,
            contact_search_m: 1.0e-3,
            measure_table_velocity_rad_per_s: core::f64::consts::PI, // 30 rpm
            align_tolerance_rad: 2.0e-4,
            align_timeout_s: 5.0,
            // Three periods is the target on a PREEMPT_RT kernel; these VMs still show
            // multi-millisecond wake-up stalls under SCHED_FIFO, so the default allows 25.
            sensor_timeout_periods: 25,
            // Plant time: under the lockstep clock the plant may run far ahead of a busy
            // planner. Measurements older than the last strike are refused regardless.
            max_command_age_s: 60.0,
            max_push_distance_m: 50e-6,
            overspeed_margin: 0.05,
            following_error_time_s: 0.005,
            error_stop_deceleration_m_per_s2: 100.0,
            slide_friction_n: 2.0,
            slide_viscous_n_s_per_m: 10.0,
            realtime_priority: 80,
            cpu: -1,
        }
    }
}

impl Default for PlannerSection {
    fn default() -> Self {
        Self {
            strategy: Strategy::Adaptive,
            constant_velocity_m_per_s: 2.0 / 60.0, // 2000 mm/min
            tolerance_m: 2.5e-6,
            tolerance_um: None,
            max_strikes: 30,
            friction_kinetic: 0.14,
            friction_static: 0.17,
            stribeck_velocity_m_per_s: 1.0e-3,
            friction_viscous_n_s_per_m: 0.4,
            restitution: 0.85,
            max_fit_residual_m: 2.0e-6,
            settle_s: 0.2,
            push_velocity_m_per_s: 0.1e-3, // 6 mm/min
        }
    }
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

impl CellConfig {
    /// Loads an optional file, applies `section.key=value` overrides, and validates.
    pub fn load(path: Option<&std::path::Path>, overrides: &[String]) -> Result<Self, ConfigError> {
        let text = match path {
            Some(p) => std::fs::read_to_string(p)
                .map_err(|e| ConfigError::Read { path: p.display().to_string(), detail: e.to_string() })?,
            None => String::new(),
        };
        Self::from_toml_with_overrides(&text, overrides)
    }

    pub fn from_toml_with_overrides(text: &str, overrides: &[String]) -> Result<Self, ConfigError> {
        let mut table: toml::Table =
            toml::from_str(text).map_err(|e| ConfigError::Parse { detail: e.to_string() })?;
        for item in overrides {
            apply_override(&mut table, item)?;
        }
        let config: CellConfig = toml::Value::Table(table)
            .try_into()
            .map_err(|e: toml::de::Error| ConfigError::Parse { detail: e.to_string() })?;
        config.validate()?;
        Ok(config)
    }

    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).expect("configuration always serialises")
    }

    /// The tolerance in force: `planner.tolerance_um` when given, else `planner.tolerance_m`.
    pub fn tolerance_m(&self) -> f64 {
        self.planner.tolerance_um.map_or(self.planner.tolerance_m, |um| um * 1e-6)
    }

    /// Largest offset of a part's centre from the table axis that the slide can still reach:
    /// the part's near edge, turned toward the slide, stays ahead of the tip at home.
    pub fn max_part_offset_m(&self) -> f64 {
        -self.axes.slide_home_m - self.part.radius_m
    }

    pub fn servo_period_s(&self) -> f64 {
        1.0 / self.cell.servo_rate_hz
    }

    /// Checks every value; the first violation is returned.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let c = self;
        let mut v = Validator::default();
        v.prefix("cell.prefix", &c.cell.prefix);
        v.range("cell.servo_rate_hz", c.cell.servo_rate_hz, 100.0, 10_000.0);

        let a = &c.axes;
        v.range("axes.slide_encoder_resolution_m", a.slide_encoder_resolution_m, 1e-9, 1e-5);
        v.range_u("axes.table_encoder_counts_per_rev", a.table_encoder_counts_per_rev as u64, 360, 1 << 30);
        v.range("axes.slide_mass_kg", a.slide_mass_kg, 0.1, 100.0);
        v.range("axes.slide_max_velocity_m_per_s", a.slide_max_velocity_m_per_s, 1e-4, 1.0);
        v.range(
            "axes.slide_min_strike_velocity_m_per_s",
            a.slide_min_strike_velocity_m_per_s,
            1e-5,
            a.slide_max_velocity_m_per_s,
        );
        v.range("axes.slide_max_acceleration_m_per_s2", a.slide_max_acceleration_m_per_s2, 0.1, 1000.0);
        v.range("axes.slide_max_force_n", a.slide_max_force_n, 1.0, 1e5);
        v.range("axes.slide_travel_min_m", a.slide_travel_min_m, -1.0, 0.0);
        v.range("axes.slide_travel_max_m", a.slide_travel_max_m, a.slide_travel_min_m + 1e-3, 0.0);
        v.range("axes.slide_home_m", a.slide_home_m, a.slide_travel_min_m, a.slide_travel_max_m);
        v.range("axes.table_max_velocity_rad_per_s", a.table_max_velocity_rad_per_s, 0.01, 100.0);
        v.range("axes.table_max_acceleration_rad_per_s2", a.table_max_acceleration_rad_per_s2, 0.01, 1000.0);
        v.range("axes.probe_angle_rad", a.probe_angle_rad, -10.0, 10.0);
        if v.ok() && a.slide_max_force_n < a.slide_mass_kg * a.slide_max_acceleration_m_per_s2 {
            v.fail(
                "axes.slide_max_force_n",
                a.slide_max_force_n,
                format!(
                    ">= slide_mass_kg * slide_max_acceleration_m_per_s2 = {}",
                    a.slide_mass_kg * a.slide_max_acceleration_m_per_s2
                ),
            );
        }

        v.range("part.mass_kg", c.part.mass_kg, 1e-3, 50.0);
        v.range("part.radius_m", c.part.radius_m, 1e-3, 0.5);

        let p = &c.plant;
        let max_offset = -a.slide_home_m - c.part.radius_m - 5e-3;
        v.range("plant.initial_offset_m", p.initial_offset_m, 0.0, max_offset.max(0.0));
        v.range("plant.initial_angle_rad", p.initial_angle_rad, -1e3, 1e3);
        v.range("plant.friction_kinetic", p.friction_kinetic, 0.0, 2.0);
        v.range("plant.friction_static", p.friction_static, p.friction_kinetic, 2.0);
        v.range("plant.stribeck_velocity_m_per_s", p.stribeck_velocity_m_per_s, 1e-6, 1.0);
        v.range("plant.friction_viscous_n_s_per_m", p.friction_viscous_n_s_per_m, 0.0, 1e3);
        v.range("plant.friction_scatter", p.friction_scatter, 0.0, 0.3);
        v.range("plant.restitution", p.restitution, 0.05, 0.99);
        v.range("plant.restitution_scatter", p.restitution_scatter, 0.0, 0.3);
        v.range_u("plant.patch_rings", p.patch_rings as u64, 1, 64);
        v.range_u("plant.patch_sectors", p.patch_sectors as u64, 4, 256);
        v.range("plant.probe_spindle_error_m", p.probe_spindle_error_m, 0.0, 1e-3);
        v.range("plant.probe_spindle_phase_rad", p.probe_spindle_phase_rad, -10.0, 10.0);
        v.range("plant.slide_hard_stop_margin_m", p.slide_hard_stop_margin_m, 1e-4, 0.05);
        v.range("plant.contact_stiffness_n_per_m", p.contact_stiffness_n_per_m, 1e4, 1e10);
        v.range("plant.slide_friction_n", p.slide_friction_n, 0.0, a.slide_max_force_n);
        v.range("plant.slide_viscous_n_s_per_m", p.slide_viscous_n_s_per_m, 0.0, 1e4);
        v.range("plant.probe_noise_m", p.probe_noise_m, 0.0, 1e-3);
        v.range_u("plant.substeps", p.substeps as u64, 10, 10_000);
        // Longer and a dead motion is noticed too late.
        v.range_u("plant.watchdog_periods", p.watchdog_periods as u64, 1, 100);
        v.range(
            "plant.drive_quick_stop_deceleration_m_per_s2",
            p.drive_quick_stop_deceleration_m_per_s2,
            10.0,
            a.slide_max_acceleration_m_per_s2,
        );
        v.range_u("plant.lockstep_timeout_ms", p.lockstep_timeout_ms as u64, 1, 10_000);
        v.range_u("plant.realtime_priority", p.realtime_priority as u64, 0, 99);
        v.range("plant.stream_fault_after_s", p.stream_fault_after_s, 0.0, 1e6);
        v.range("plant.stream_fault_duration_s", p.stream_fault_duration_s, 0.0, 1e6);
        if v.ok() {
            // The contact must be resolved by the sub-steps: at least ~20 per contact.
            let m_eff = a.slide_mass_kg * c.part.mass_kg / (a.slide_mass_kg + c.part.mass_kg);
            let contact_s = core::f64::consts::PI * (m_eff / p.contact_stiffness_n_per_m).sqrt();
            let substep_s = c.servo_period_s() / p.substeps as f64;
            if contact_s < 20.0 * substep_s {
                v.fail(
                    "plant.substeps",
                    p.substeps as f64,
                    format!(
                        "high enough that a contact ({:.1} us) spans 20 sub-steps: >= {}",
                        contact_s * 1e6,
                        (20.0 * c.servo_period_s() / contact_s).ceil()
                    ),
                );
            }
        }

        let m = &c.motion;
        v.range("motion.position_bandwidth_hz", m.position_bandwidth_hz, 1.0, c.cell.servo_rate_hz / 10.0);
        v.range(
            "motion.approach_velocity_m_per_s",
            m.approach_velocity_m_per_s,
            1e-4,
            a.slide_max_velocity_m_per_s,
        );
        v.range(
            "motion.strike_acceleration_m_per_s2",
            m.strike_acceleration_m_per_s2,
            0.01,
            a.slide_max_acceleration_m_per_s2,
        );
        v.range("motion.strike_settle_s", m.strike_settle_s, 0.0, 1.0);
        v.range("motion.strike_margin_m", m.strike_margin_m, 0.0, 0.01);
        v.range("motion.contact_search_m", m.contact_search_m, 1e-4, 0.02);
        v.range(
            "motion.measure_table_velocity_rad_per_s",
            m.measure_table_velocity_rad_per_s,
            0.1,
            a.table_max_velocity_rad_per_s,
        );
        v.range("motion.align_tolerance_rad", m.align_tolerance_rad, 1e-6, 0.1);
        v.range("motion.align_timeout_s", m.align_timeout_s, 0.1, 60.0);
        v.range_u("motion.sensor_timeout_periods", m.sensor_timeout_periods as u64, 1, 1000);
        v.range("motion.max_command_age_s", m.max_command_age_s, 0.01, 600.0);
        v.range("motion.max_push_distance_m", m.max_push_distance_m, 1e-7, 1e-3);
        v.range("motion.overspeed_margin", m.overspeed_margin, 0.0, 0.1);
        // At least two periods: a contact slows the slide for that long before the brake.
        v.range("motion.following_error_time_s", m.following_error_time_s, 2.0 * c.servo_period_s(), 0.02);
        v.range(
            "motion.error_stop_deceleration_m_per_s2",
            m.error_stop_deceleration_m_per_s2,
            10.0,
            a.slide_max_acceleration_m_per_s2,
        );
        v.range("motion.slide_friction_n", m.slide_friction_n, 0.0, a.slide_max_force_n);
        v.range("motion.slide_viscous_n_s_per_m", m.slide_viscous_n_s_per_m, 0.0, 1e4);
        v.range_u("motion.realtime_priority", m.realtime_priority as u64, 0, 99);
        v.range("motion.cpu", m.cpu as f64, -1.0, 1023.0);

        let pl = &c.planner;
        v.range(
            "planner.constant_velocity_m_per_s",
            pl.constant_velocity_m_per_s,
            a.slide_min_strike_velocity_m_per_s,
            a.slide_max_velocity_m_per_s,
        );
        v.range(
            "planner.push_velocity_m_per_s",
            pl.push_velocity_m_per_s,
            1e-5,
            a.slide_min_strike_velocity_m_per_s,
        );
        v.range("planner.tolerance_m", pl.tolerance_m, a.slide_encoder_resolution_m, 1e-2);
        if let Some(um) = pl.tolerance_um {
            v.range("planner.tolerance_um", um, a.slide_encoder_resolution_m * 1e6, 1e4);
        }
        v.range_u("planner.max_strikes", pl.max_strikes as u64, 1, 1000);
        v.range("planner.friction_kinetic", pl.friction_kinetic, 1e-3, 2.0);
        v.range("planner.friction_static", pl.friction_static, pl.friction_kinetic, 2.0);
        v.range("planner.stribeck_velocity_m_per_s", pl.stribeck_velocity_m_per_s, 1e-6, 1.0);
        v.range("planner.friction_viscous_n_s_per_m", pl.friction_viscous_n_s_per_m, 0.0, 1e3);
        v.range("planner.restitution", pl.restitution, 0.0, 1.0);
        v.range("planner.max_fit_residual_m", pl.max_fit_residual_m, 1e-9, 1e-3);
        if c.supervisor.runs_dir.is_empty() && v.ok() {
            v.fail("supervisor.runs_dir", f64::NAN, "a folder path".into());
        }
        v.range_u("supervisor.planner_restarts", c.supervisor.planner_restarts as u64, 0, 100);
        v.range("planner.settle_s", pl.settle_s, 0.0, 10.0);
        v.finish()
    }
}

/// Collects the first range violation.
#[derive(Default)]
struct Validator {
    error: Option<ConfigError>,
}

impl Validator {
    fn ok(&self) -> bool {
        self.error.is_none()
    }
    fn fail(&mut self, key: &'static str, value: f64, allowed: String) {
        if self.error.is_none() {
            self.error = Some(ConfigError::OutOfRange { key, value: value.to_string(), allowed });
        }
    }
    fn range(&mut self, key: &'static str, value: f64, min: f64, max: f64) {
        if !(value.is_finite() && value >= min && value <= max) {
            self.fail(key, value, format!("a finite number in [{min}, {max}]"));
        }
    }
    fn range_u(&mut self, key: &'static str, value: u64, min: u64, max: u64) {
        if value < min || value > max {
            self.fail(key, value as f64, format!("an integer in [{min}, {max}]"));
        }
    }
    fn prefix(&mut self, key: &'static str, value: &str) {
        let valid = !value.is_empty()
            && value.len() <= 32
            && value.chars().all(|ch| ch.is_ascii_alphanumeric() || ch == '-' || ch == '_');
        if !valid && self.error.is_none() {
            self.error = Some(ConfigError::OutOfRange {
                key,
                value: format!("{value:?}"),
                allowed: "1 to 32 characters of [A-Za-z0-9_-]".into(),
            });
        }
    }
    fn finish(self) -> Result<(), ConfigError> {
        self.error.map_or(Ok(()), Err)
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
    section_table.insert(key.to_string(), value);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_round_trips_through_toml() {
        let text = CellConfig::default().to_toml();
        let parsed = CellConfig::from_toml_with_overrides(&text, &[]).unwrap();
        assert_eq!(parsed, CellConfig::default());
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
    fn malformed_override_is_refused() {
        assert!(matches!(
            CellConfig::from_toml_with_overrides("", &["planner".into()]),
            Err(ConfigError::BadOverride { .. })
        ));
    }
}
