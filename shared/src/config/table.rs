//! Every configuration key: field, default, unit, allowed range and doc, section by section.

use serde::{Deserialize, Serialize};

use super::keys::Bound::{Derived, Key as Of, Num};
use super::keys::{Bound, Key, KeyValue, Range};
use super::{CellConfig, ConfigError};
use crate::messages::Strategy;

choice! {
    /// How the cell strikes: with the table turning (the paper's continually rotating
    /// workpiece), or with it stopped at the strike's angle.
    pub enum PlannerMode {
        /// The table keeps turning; motion times each strike to the part's angle and the
        /// planner aims for the curved path the part takes on the turning table.
        OnTheFly = "on-the-fly",
        /// The table stops at the strike's angle; the slide starts from home each time.
        Stopped = "stopped",
    }
}

impl PlannerMode {
    /// Its code in messages (`CycleEvent::planner_mode`, `PlannerStatus::mode`); 0 is none.
    pub fn code(self) -> u32 {
        match self {
            PlannerMode::OnTheFly => 1,
            PlannerMode::Stopped => 2,
        }
    }

    pub fn from_code(code: u32) -> Option<Self> {
        [PlannerMode::OnTheFly, PlannerMode::Stopped].into_iter().find(|m| m.code() == code)
    }
}

choice! {
    /// A fault the simulated plant injects into its sensor stream (for fault-detection tests:
    /// what a broken cable, a stuck gauge or a misbehaving bridge would send).
    pub enum StreamFault {
        None = "none",
        /// Both encoders read zero counts (signal lost).
        EncoderDropout = "encoder-dropout",
        /// The probe repeats its last reading.
        FrozenProbe = "frozen-probe",
        /// Every sample is sent twice.
        Duplicate = "duplicate",
        /// After each sample, the previous one is sent again (an older sample arrives late).
        OutOfOrder = "out-of-order",
        /// Time stamps 1 s ahead of the sample's sequence.
        Future = "future",
        /// Time stamps 1 s behind the sample's sequence.
        Past = "past",
    }
}

choice! {
    /// The probe's tip: what touches the part's edge.
    pub enum ProbeTip {
        /// A ball (a point for radius 0): it reads the edge along its line, as a part of
        /// its radius larger would be read by a point.
        Ball = "ball",
        /// A flat anvil square to the probe's line: it reads the edge's extreme along the
        /// line wherever the contact falls.
        Flat = "flat",
    }
}

choice! {
    pub enum ClockMode {
        /// One sample per servo period of wall-clock time.
        Realtime = "realtime",
        /// One period per drive command: deterministic, as fast as the processes allow.
        Lockstep = "lockstep",
    }
}

const fn real(min: Bound, max: Bound) -> Range {
    Range::Real(min, max)
}

const fn int(min: i128, max: i128) -> Range {
    Range::Integer(min, max)
}

fn spindle_form_valid(text: &str) -> bool {
    crate::probe::parse_spindle_lobes(text).is_ok()
}

fn valid_prefix(text: &str) -> bool {
    !text.is_empty()
        && text.len() <= 32
        && text.chars().all(|ch| ch.is_ascii_alphanumeric() || ch == '-' || ch == '_')
}

section! {
    pub struct CellSection in cell {
        /// Prefix of every service and node name: two cells (or tests) on one machine with
        /// different prefixes never see each other.
        prefix: String = "cell".into(), "",
            Range::Text { valid: valid_prefix, allowed: "1 to 32 characters of [A-Za-z0-9_-]" };
        /// Servo rate: one sensor sample and one drive command per period.
        servo_rate_hz: f64 = 1000.0, "Hz", real(Num(100.0), Num(10_000.0));
        /// Wall-clock periods, or one period per drive command (deterministic, fast).
        clock: ClockMode = ClockMode::Realtime, "", Range::Choice(ClockMode::NAMES);
    }
}

section! {
    /// The machine's axes: what motion may command and how the encoders count.
    pub struct AxesSection in axes {
        /// Slide encoder resolution.
        slide_encoder_resolution_m: f64 = 50e-9, "m", real(Num(1e-9), Num(1e-5));
        /// Table encoder counts per revolution.
        table_encoder_counts_per_rev: u32 = 1 << 20, "counts", int(360, 1 << 30);
        /// Effective free mass of the slide (motor, carriage, tip).
        slide_mass_kg: f64 = 5.07, "kg", real(Num(0.1), Num(100.0));
        /// Slide velocity limit (5000 mm/min).
        slide_max_velocity_m_per_s: f64 = 5.0 / 60.0, "m/s", real(Num(1e-4), Num(1.0));
        // Below it encoder quantisation (3 counts per period = 0.15 mm/s at 1 kHz) is a large
        // share of the velocity, so contact detection and the before/after measurement lose
        // their precision, and the part's free slide is dominated by near-static friction.
        /// Slowest strike the slide delivers faithfully (120 mm/min); smaller moves are pushed.
        slide_min_strike_velocity_m_per_s: f64 = 2.0e-3, "m/s",
            real(Num(1e-5), Of("axes.slide_max_velocity_m_per_s"));
        /// Slide acceleration limit (2e5 mm/s²).
        slide_max_acceleration_m_per_s2: f64 = 200.0, "m/s²", real(Num(0.1), Num(1000.0));
        /// Slide force limit (at least mass × acceleration limit).
        slide_max_force_n: f64 = 1500.0, "N", real(Num(1.0), Num(1e5));
        /// The slide drive's own velocity loop (a drive setting, known to motion): it adds
        /// this gain times (motion's velocity set-point − the slide's velocity) to motion's
        /// force, within the motor's force, so in a contact the slide acts as a heavier mass
        /// (the paper's servo lets "the slider act as a very large free impact mass"). 0:
        /// motion's force alone, a free slide in the contact. The set-point is ramped through
        /// each period, as drives interpolate cyclic set-points. The planner's impact model
        /// takes the loop in (`shared/models/src/servo_impact.rs`). The drive's loop acts on
        /// its encoder's velocity at its own cycle (`plant.drive_cycle_s`): at most half the
        /// slide mass per cycle (per simulated sub-step for an ideal drive), for the loop to
        /// stay well damped; about 1e4 on a real drive (at 62.5 µs, the encoder's 0.8 mm/s
        /// steps are 8 N of noise at that gain).
        slide_servo_gain_n_s_per_m: f64 = 0.0, "N·s/m",
            real(Num(0.0), Derived("0.5 · slide mass / max(plant.drive_cycle_s, sub-step)", |c| {
                let substep_s = c.servo_period_s() / c.plant.substeps as f64;
                0.5 * c.true_slide_mass_kg() / c.plant.drive_cycle_s.max(substep_s)
            }));
        /// The slide drive's current loop (a drive setting, known to motion): the motor's
        /// force follows the drive's demand through a first-order lag of this bandwidth.
        /// Motion sends the demand whose lagged force has each period's mean it wants, and
        /// its contact detector follows where in the period that force acts
        /// (`services/motion/src/axis/current_loop.rs`). The simulated drive's own is
        /// `plant.drive_current_bandwidth_hz`. 0: the force follows at once.
        slide_current_bandwidth_hz: f64 = 2000.0, "Hz", real(Num(0.0), Num(1e6));
        /// Soft travel limit of the tip position (world x; the table axis is at 0), low end.
        slide_travel_min_m: f64 = -0.120, "m", real(Num(-1.0), Num(0.0));
        /// Soft travel limit of the tip position, high end.
        slide_travel_max_m: f64 = -0.0285, "m",
            real(Derived("axes.slide_travel_min_m + 1 mm", |c| c.axes.slide_travel_min_m + 1e-3), Num(0.0));
        /// Where the slide waits between strikes.
        slide_home_m: f64 = -0.100, "m", real(Of("axes.slide_travel_min_m"), Of("axes.slide_travel_max_m"));
        /// Table velocity limit.
        table_max_velocity_rad_per_s: f64 = 2.0 * core::f64::consts::PI, "rad/s", real(Num(0.01), Num(100.0));
        /// Table acceleration limit.
        table_max_acceleration_rad_per_s2: f64 = 20.0, "rad/s²", real(Num(0.01), Num(1000.0));
        /// Angle of the radial probe's line in the world frame (the slide pushes along +x).
        probe_angle_rad: f64 = core::f64::consts::FRAC_PI_2, "rad", real(Num(-10.0), Num(10.0));
        // A 60 mm gauge centred on its zero: reads the whole runout of the default 30 mm part
        // up to 0.9 R (±27 mm); 50 nm (14 nm rms of rounding) is far below its noise.
        /// The probe's lowest reading (its end stop), relative to its zero, the edge of a
        /// centred part; a reading at either limit is saturated, never a measurement.
        probe_range_min_m: f64 = -0.030, "m", real(Num(-0.1), Derived("-100 × axes.probe_resolution_m", |c| {
            -100.0 * c.axes.probe_resolution_m
        }));
        /// The probe's highest reading (its end stop), relative to its zero.
        probe_range_max_m: f64 = 0.030, "m",
            real(Derived("100 × axes.probe_resolution_m", |c| 100.0 * c.axes.probe_resolution_m), Num(0.1));
        /// The probe's resolution: each reading is rounded to a multiple of it.
        probe_resolution_m: f64 = 50e-9, "m", real(Num(1e-9), Num(1e-5));
        /// The probe's tip, as fitted (a ball or a flat anvil).
        probe_tip: ProbeTip = ProbeTip::Ball, "", Range::Choice(ProbeTip::NAMES);
        /// The ball tip's radius, as measured (0: a point).
        probe_tip_radius_m: f64 = 1.0e-3, "m", real(Num(0.0), Num(0.01));
        // A line off the axis by e turns the measured direction by e/R; it changes the
        // measured offset only by d·e²/2R², so it aims strikes, never decides a verdict.
        /// How far the probe's line passes the table axis, along the probe's direction
        /// turned +90°, as calibrated (by reading a master across the axis).
        probe_line_offset_m: f64 = 0.0, "m", real(Num(-5e-3), Num(5e-3));
        /// The probe's bandwidth (first order), as its data sheet gives it: its reading
        /// lags the edge by 1/(2π·bandwidth), so the planner takes each reading at the table
        /// angle of that moment.
        probe_bandwidth_hz: f64 = 300.0, "Hz", real(Num(1.0), Num(1e6));
        /// The spindle's once-per-revolution radial error at the probe, as calibrated (by a
        /// reversal against a master): amplitude. The planner takes
        /// amplitude × cos(table angle + phase) off every reading, since one probe cannot
        /// tell this first harmonic from a part's offset.
        probe_spindle_error_m: f64 = 0.0, "m", real(Num(0.0), Num(1e-3));
        /// The calibrated spindle error's phase (see `axes.probe_spindle_error_m`).
        probe_spindle_phase_rad: f64 = 0.0, "rad", real(Num(-10.0), Num(10.0));
        /// The spindle's repeatable radial error beyond its first harmonic, as calibrated (a
        /// reversal gives it): `LOBE:AMPLITUDE_M:PHASE_RAD` items, comma-separated, each
        /// read as amplitude × cos(lobe · table angle + phase) and taken off every reading;
        /// uncalibrated, it reads as the part's form, never as its offset. Empty: none.
        probe_spindle_form: String = String::new(), "",
            Range::Text { valid: spindle_form_valid, allowed: "LOBE:AMPLITUDE_M:PHASE_RAD items, comma-separated, lobes 2 to 15 once each, amplitudes >= 0 (or empty)" };
        /// How far that calibration may be off (the amplitude of the first harmonic it may
        /// leave in): no measurement can show it, so the planner counts it against the
        /// tolerance before it calls a part centred.
        probe_spindle_uncertainty_m: f64 = 0.0, "m",
            real(Num(0.0), Derived("half the tolerance", |c| CellConfig::max_spindle_uncertainty_m(c.tolerance_m())));
    }
}

section! {
    /// The nominal part, as the operator knows it.
    pub struct PartSection in part {
        /// Mass of the part.
        mass_kg: f64 = 0.8, "kg", real(Num(1e-3), Num(50.0));
        /// Radius of the part.
        radius_m: f64 = 0.030, "m", real(Num(1e-3), Num(0.5));
        // A turned part is out of round by several µm, a ground one by about 0.5 µm.
        /// The part's roundness tolerance (peak-to-valley about the least-squares circle, as
        /// its drawing gives it): a part measured rounder is centred on that circle's centre;
        /// one out of round by more ends its cycle with that verdict. Until a whole turn has
        /// measured the form, it bounds how much form a shorter measurement may take for
        /// offset.
        roundness_tolerance_m: f64 = 5.0e-6, "m", real(Num(1e-8), Num(1e-3));
    }
}

section! {
    /// The simulated world's truth. What the cell believes is in `[part]`, `[axes]`,
    /// `[motion]` and `[planner]`; the truth may differ (experiments draw it apart).
    pub struct PlantSection in plant {
        /// Seed of the simulation's random draws (scatter, noise).
        seed: u64 = 1, "", Range::Any;
        /// The part's true mass (unset: `part.mass_kg`, what the cell believes).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        part_mass_kg: Option<f64> = None, "kg", real(Num(1e-3), Num(50.0));
        /// The part's true radius (unset: `part.radius_m`).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        part_radius_m: Option<f64> = None, "m", real(Num(1e-3), Num(0.5));
        /// The slide's true free mass (unset: `axes.slide_mass_kg`).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        slide_mass_kg: Option<f64> = None, "kg", real(Num(0.1), Num(100.0));
        /// Tip calibration error: the tip's true position minus the one the slide encoder
        /// gives (positive: the tip sits further toward the axis than the cell believes).
        tip_position_error_m: f64 = 0.0, "m", real(Num(-5e-3), Num(5e-3));
        /// Distance of the part's centre from the table axis at start.
        initial_offset_m: f64 = 0.020, "m", real(
            Num(0.0),
            Derived("max(0, -axes.slide_home_m - plant.part_radius_m - 5 mm)", |c| {
                (-c.axes.slide_home_m - c.true_part_radius_m() - 5e-3).max(0.0)
            }),
        );
        /// Direction of the initial offset in the table frame.
        initial_angle_rad: f64 = 1.0, "rad", real(Num(-1e3), Num(1e3));
        /// Kinetic friction coefficient of the part on the table.
        friction_kinetic: f64 = 0.14, "", real(Num(0.0), Num(2.0));
        /// Static friction coefficient of the part on the table.
        friction_static: f64 = 0.17, "", real(Of("plant.friction_kinetic"), Num(2.0));
        /// Stribeck velocity: friction rises from kinetic toward static below about this speed.
        stribeck_velocity_m_per_s: f64 = 1.0e-3, "m/s", real(Num(1e-6), Num(1.0));
        /// Viscous friction of the part on the table.
        friction_viscous_n_s_per_m: f64 = 0.4, "N·s/m", real(Num(0.0), Num(1e3));
        /// Relative standard deviation of the friction coefficients, drawn anew per strike.
        friction_scatter: f64 = 0.03, "", real(Num(0.0), Num(0.3));
        /// The friction map: how far the coefficients vary over the table (a smooth field of
        /// wavelengths 80–300 mm drawn from `plant.seed`), as a share either way.
        friction_map_variation: f64 = 0.05, "", real(Num(0.0), Num(0.5));
        /// The table's lay: friction across its grinding marks over friction along them.
        friction_lay_ratio: f64 = 1.1, "", real(Num(0.5), Num(2.0));
        /// The lay's direction in the table frame.
        friction_lay_angle_rad: f64 = 0.0, "rad", real(Num(-10.0), Num(10.0));
        /// The part's centre of pressure on the table, off its centre by this share of its
        /// radius (fixed in the part, its direction drawn from `plant.seed`): a sliding part
        /// feels a torque μ·N·e. At most 1/4 (a linear pressure that stays positive).
        pressure_centre_share: f64 = 0.02, "", real(Num(0.0), Num(0.25));
        /// Static friction grows with the time the part has rested: by this share per
        /// e-fold of the rest over `plant.static_friction_dwell_time_s`.
        static_friction_dwell_gain: f64 = 0.01, "", real(Num(0.0), Num(0.2));
        /// The dwell's time scale.
        static_friction_dwell_time_s: f64 = 0.01, "s", real(Num(1e-4), Num(100.0));
        // 1e7: the default part's breakaway at 0.13 µm; the envelope draws 1e6–1e8.
        /// Presliding (a LuGre bristle): tangential stiffness of the part's contact with the
        /// table. A stuck part gives way by F/stiffness under a force F, and springs back;
        /// sliding, its friction relaxes toward the steady law over a sliding distance of
        /// that law's force over the stiffness, and it sticks carrying what it slid on (0:
        /// off, the part stuck rigidly and its friction the steady law at once).
        presliding_stiffness_n_per_m: f64 = 1.0e7, "N/m", real(Num(0.0), Num(1e10));
        /// Presliding: the bristle's damping, as a ratio of critical on the part's mass.
        presliding_damping_ratio: f64 = 1.0, "", real(Num(0.0), Num(10.0));
        /// Tip/part coefficient of restitution (a ball tip's at
        /// `plant.restitution_reference_speed_m_per_s`: a Hertzian contact's falls with speed).
        restitution: f64 = 0.85, "", real(Num(0.05), Num(0.99));
        /// The impact speed at which a ball tip's contact has `plant.restitution`.
        restitution_reference_speed_m_per_s: f64 = 0.03, "m/s", real(Num(1e-4), Num(1.0));
        /// Relative standard deviation of the restitution, drawn anew per strike.
        restitution_scatter: f64 = 0.02, "", real(Num(0.0), Num(0.3));
        /// Contact patch sampling: rings of equal area.
        patch_rings: u32 = 6, "", int(1, 64);
        /// Contact patch sampling: sectors per ring.
        patch_sectors: u32 = 12, "", int(4, 256);
        /// Tip/part contact stiffness of a compliant pad (`plant.tip_radius_m` = 0: a linear
        /// spring-damper); the damping is derived from `restitution`.
        contact_stiffness_n_per_m: f64 = 5.0e7, "N/m", real(Num(1e4), Num(1e10));
        /// The tip's ball: radius (0: a compliant pad, see `plant.contact_stiffness_n_per_m`).
        /// A ball meets the part's edge in a Hertzian contact, its normal through the part's
        /// centre; its stiffness follows from the radii and `plant.contact_modulus_pa`.
        tip_radius_m: f64 = 2.0e-3, "m", real(Num(0.0), Num(0.02));
        /// The tip/part pair's contact modulus E* (steel on steel: 115 GPa).
        contact_modulus_pa: f64 = 115e9, "Pa", real(Num(1e8), Num(1e12));
        /// Coulomb friction between the tip and the part's edge: the edge slides across the
        /// tip as the table turns, so a strike on the fly pushes the part sideways and spins it.
        tip_friction: f64 = 0.15, "", real(Num(0.0), Num(1.0));
        /// Coulomb friction of the slide's bearings.
        slide_friction_n: f64 = 2.0, "N", real(Num(0.0), Of("axes.slide_max_force_n"));
        /// Viscous friction of the slide's bearings.
        slide_viscous_n_s_per_m: f64 = 10.0, "N·s/m", real(Num(0.0), Num(1e4));
        /// Standard deviation of the probe's noise.
        probe_noise_m: f64 = 0.25e-6, "m", real(Num(0.0), Num(1e-3));
        /// Once-per-revolution spindle error seen by the probe: amplitude.
        probe_spindle_error_m: f64 = 0.0, "m", real(Num(0.0), Num(1e-3));
        /// Once-per-revolution spindle error seen by the probe: phase.
        probe_spindle_phase_rad: f64 = 0.0, "rad", real(Num(-10.0), Num(10.0));
        /// The probe's thermal drift: its reading grows by this rate times plant time.
        probe_drift_m_per_s: f64 = 0.0, "m/s", real(Num(-1e-6), Num(1e-6));
        /// The probe's true tip.
        probe_tip: ProbeTip = ProbeTip::Ball, "", Range::Choice(ProbeTip::NAMES);
        /// The true ball tip's radius (0: a point).
        probe_tip_radius_m: f64 = 1.0e-3, "m", real(Num(0.0), Num(0.01));
        /// How far the probe's line truly passes the table axis (see
        /// `axes.probe_line_offset_m`): what a calibration leaves.
        probe_line_offset_m: f64 = 20e-6, "m", real(Num(-5e-3), Num(5e-3));
        /// The probe's true bandwidth (a first-order lag of its reading).
        probe_bandwidth_hz: f64 = 300.0, "Hz", real(Num(1.0), Num(1e6));
        // A turned part is out of round by several µm, a ground one by about 0.5 µm.
        /// The part's form: peak-to-valley of its edge about its least-squares circle, in
        /// lobes 2 to `plant.form_max_lobe` with amplitudes falling as 1/lobes, drawn from
        /// `plant.seed` (0: an exact disc).
        form_peak_to_valley_m: f64 = 1.0e-6, "m", real(Num(0.0), Num(1e-3));
        /// The part's form: its highest lobe.
        form_max_lobe: u32 = 12, "", int(2, 50);
        /// The spindle's repeatable radial error motion beyond the first harmonic (which
        /// `plant.probe_spindle_error_m` gives): peak-to-valley, in lobes 2 to 8 drawn from
        /// `plant.seed`. It reads as the part's form, never as its offset.
        spindle_form_m: f64 = 0.1e-6, "m", real(Num(0.0), Num(1e-4));
        /// The spindle's non-repeatable radial error motion (asynchronous: different every
        /// turn): RMS, correlated over about 5 ms.
        spindle_nonrepeatable_m: f64 = 0.03e-6, "m", real(Num(0.0), Num(1e-4));
        /// Hard stops sit this far beyond the soft travel limits.
        slide_hard_stop_margin_m: f64 = 2.0e-3, "m", real(Num(1e-4), Num(0.05));
        /// Integration sub-steps per servo period (a contact must span 20 of them).
        substeps: u32 = 200, "", int(10, 10_000);
        // 50 ms at 1 kHz: longer than this VM's scheduling stalls under SCHED_FIFO (up to
        // 46 ms seen); the hold never carries the slide past motion's hold limit. Longer than
        // 100 and a dead motion is noticed too late.
        /// Drive watchdog: periods without a drive command before the drive quick-stops the
        /// slide and takes torque off (until then it holds motion's last velocity set-point
        /// up to motion's hold limit, never the last force).
        watchdog_periods: u32 = 50, "periods", int(1, 100);
        // A real drive's is 62.5 µs (16 kHz).
        /// The slide drive's own cycle: its loops sample its encoder (the velocity a count
        /// difference over the cycle) and hold their force demand this long, and the motor's
        /// force follows through the current loop, with ripple (0: an ideal drive, acting every
        /// sub-step on the true velocity, without lag or ripple).
        drive_cycle_s: f64 = 62.5e-6, "s", real(Num(0.0), Derived("1 / cell.servo_rate_hz", |c| c.servo_period_s()));
        /// The drive's velocity filter: its loops act on the count difference through a
        /// first-order low-pass of this corner (0: unfiltered).
        drive_velocity_filter_hz: f64 = 1000.0, "Hz", real(Num(0.0), Num(1e6));
        /// The drive's current loop: the motor's force follows the demand through a first-
        /// order lag of this bandwidth (0: at once).
        drive_current_bandwidth_hz: f64 = 2000.0, "Hz", real(Num(0.0), Num(1e6));
        /// The motor's force ripple: the force varies by this share of itself with the
        /// slide's position.
        drive_force_ripple_share: f64 = 0.02, "", real(Num(0.0), Num(0.2));
        /// The ripple's period along the slide's travel (the motor's pole pitch).
        drive_ripple_pitch_m: f64 = 0.03, "m", real(Num(1e-3), Num(1.0));
        /// The drive's own quick-stop ramp (watchdog, or motion without feedback).
        drive_quick_stop_deceleration_m_per_s2: f64 = 100.0, "m/s²",
            real(Num(10.0), Of("axes.slide_max_acceleration_m_per_s2"));
        /// SCHED_FIFO priority of the simulated drives (0: normal scheduling). Below motion's:
        /// the plant stands in for hardware that never waits.
        realtime_priority: u32 = 70, "", int(0, 99);
        /// Sensor-stream fault to inject, from `stream_fault_after_s` of plant time for
        /// `stream_fault_duration_s`.
        stream_fault: StreamFault = StreamFault::None, "", Range::Choice(StreamFault::NAMES);
        /// Plant time at which the stream fault starts.
        stream_fault_after_s: f64 = 0.0, "s", real(Num(0.0), Num(1e6));
        /// How long the stream fault lasts.
        stream_fault_duration_s: f64 = 0.0, "s", real(Num(0.0), Num(1e6));
    }
}

section! {
    pub struct MotionSection in motion {
        /// Bandwidth of the slide's position loop.
        position_bandwidth_hz: f64 = 40.0, "Hz",
            real(Num(1.0), Derived("cell.servo_rate_hz / 10", |c| c.cell.servo_rate_hz / 10.0));
        /// Velocity of the approach to the strike's start.
        approach_velocity_m_per_s: f64 = 0.05, "m/s", real(Num(1e-4), Of("axes.slide_max_velocity_m_per_s"));
        /// Acceleration up to the strike velocity.
        strike_acceleration_m_per_s2: f64 = 2.0, "m/s²",
            real(Num(0.01), Of("axes.slide_max_acceleration_m_per_s2"));
        /// Time the strike velocity is held before the expected contact.
        strike_settle_s: f64 = 0.040, "s", real(Num(0.0), Num(1.0));
        /// Extra distance before the expected contact at which the strike starts.
        strike_margin_m: f64 = 0.5e-3, "m", real(Num(0.0), Num(0.01));
        /// Distance past the expected contact after which "no contact" is declared.
        contact_search_m: f64 = 1.0e-3, "m", real(Num(1e-4), Num(0.02));
        /// Table speed while standing still (30 rpm; the planner measures runout meanwhile).
        measure_table_velocity_rad_per_s: f64 = core::f64::consts::PI, "rad/s",
            real(Num(0.1), Of("axes.table_max_velocity_rad_per_s"));
        /// On the fly: how far outside the part's swept circle the slide waits (before a
        /// strike, and parked after one), beyond the strike's own run-up.
        park_clearance_m: f64 = 1.0e-3, "m", real(Num(1e-4), Num(0.02));
        /// How close the table must turn to the strike's angle.
        align_tolerance_rad: f64 = 2.0e-4, "rad", real(Num(1e-6), Num(0.1));
        /// Longest alignment of the table before the strike is refused.
        align_timeout_s: f64 = 5.0, "s", real(Num(0.1), Num(60.0));
        // Three periods is the target on a PREEMPT_RT kernel; these VMs still show
        // multi-millisecond wake-up stalls under SCHED_FIFO, so the default allows 25.
        /// Missing sensor periods before error-stop.
        sensor_timeout_periods: u32 = 25, "periods", int(1, 1000);
        // Plant time: under the lockstep clock the plant may run far ahead of a busy planner.
        // Measurements older than the last strike are refused regardless.
        /// Oldest measurement (plant time) an impulse command may have been planned from.
        max_command_age_s: f64 = 60.0, "s", real(Num(0.01), Num(600.0));
        /// Longest push motion accepts (a push is for residuals, not for travel).
        max_push_distance_m: f64 = 50e-6, "m", real(Num(1e-7), Num(1e-3));
        /// Overspeed trip: measured slide speed above the velocity limit by this fraction.
        overspeed_margin: f64 = 0.05, "", real(Num(0.0), Num(0.1));
        // A contact slows the slide for a period or two before motion brakes (so at least two
        // periods); anything longer is a slide not under control.
        /// Following-error trip: the slide further from its reference than it covers in this
        /// time at its velocity limit.
        following_error_time_s: f64 = 0.005, "s",
            real(Derived("2 / cell.servo_rate_hz", |c| 2.0 * c.servo_period_s()), Num(0.02));
        /// Deceleration of error-stop's controlled stop (SS1), after which torque goes off.
        error_stop_deceleration_m_per_s2: f64 = 100.0, "m/s²",
            real(Num(10.0), Of("axes.slide_max_acceleration_m_per_s2"));
        /// Slide friction feed-forward (should match the slide's bearings).
        slide_friction_n: f64 = 2.0, "N", real(Num(0.0), Of("axes.slide_max_force_n"));
        /// Slide viscous feed-forward (should match the slide's bearings).
        slide_viscous_n_s_per_m: f64 = 10.0, "N·s/m", real(Num(0.0), Num(1e4));
        /// SCHED_FIFO priority of the servo thread (0: normal scheduling).
        realtime_priority: u32 = 80, "", int(0, 99);
        /// CPU to pin the servo thread to (-1: no pinning).
        cpu: i32 = -1, "", int(-1, 1023);
    }
}

section! {
    pub struct PlannerSection in planner {
        /// How each strike's velocity is chosen.
        strategy: Strategy = Strategy::Adaptive, "", Range::Choice(Strategy::NAMES);
        /// Strike with the table turning (`on-the-fly`) or stopped at the strike's angle.
        mode: PlannerMode = PlannerMode::OnTheFly, "", Range::Choice(PlannerMode::NAMES);
        /// On the fly: the fastest the table turns for a strike (the planner may choose
        /// slower, so that the part's friction holds it on the table).
        strike_table_velocity_rad_per_s: f64 = 2.0 * core::f64::consts::PI, "rad/s",
            real(Num(0.1), Of("axes.table_max_velocity_rad_per_s"));
        /// Strike velocity of the `constant` strategy (2000 mm/min).
        constant_velocity_m_per_s: f64 = 2.0 / 60.0, "m/s",
            real(Of("axes.slide_min_strike_velocity_m_per_s"), Of("axes.slide_max_velocity_m_per_s"));
        /// Tolerance on the final offset.
        tolerance_m: f64 = 2.5e-6, "m", real(Of("axes.slide_encoder_resolution_m"), Num(1e-2));
        /// The tolerance in micrometres, instead of `tolerance_m`: a file gives one of the
        /// two (both is refused), and a `--set` of either replaces the other.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        tolerance_um: Option<f64> = None, "µm", real(
            Derived("axes.slide_encoder_resolution_m in µm", |c| c.axes.slide_encoder_resolution_m * 1e6),
            Num(1e4),
        );
        /// Strike limit of a cycle.
        max_strikes: u32 = 30, "", int(1, 1000);
        /// The planner's model of the part/table kinetic friction (where `adaptive`'s
        /// identification starts).
        friction_kinetic: f64 = 0.14, "", real(Num(1e-3), Num(2.0));
        /// The planner's model of the part/table static friction.
        friction_static: f64 = 0.17, "", real(Of("planner.friction_kinetic"), Num(2.0));
        /// The planner's model of the Stribeck velocity.
        stribeck_velocity_m_per_s: f64 = 1.0e-3, "m/s", real(Num(1e-6), Num(1.0));
        /// The planner's model of the part's viscous friction.
        friction_viscous_n_s_per_m: f64 = 0.4, "N·s/m", real(Num(0.0), Num(1e3));
        /// The planner's model of the tip/part restitution.
        restitution: f64 = 0.85, "", real(Num(0.0), Num(1.0));
        /// The planner's model of the tip/part contact stiffness: with the masses and the
        /// restitution, how long a contact lasts and how far the part moves meanwhile.
        contact_stiffness_n_per_m: f64 = 5.0e7, "N/m", real(Num(1e4), Num(1e10));
        // A uniform error of ±50 % has a standard deviation of 29 %.
        /// How far the friction belief (`friction_kinetic`, `friction_static`) may be off:
        /// one standard deviation, as a share of it. The identification starts from it;
        /// motion allows for three of them above the belief when it judges whether a struck
        /// part keeps ahead of a coasting slide.
        friction_uncertainty: f64 = 0.3, "", real(Num(0.0), Num(1.0));
        /// How far `restitution` may be off: one standard deviation, as a share of it (the
        /// identification's prior; motion allows for as much below it as above friction).
        restitution_uncertainty: f64 = 0.3, "", real(Num(0.0), Num(1.0));
        /// How far `part.mass_kg` may be off: one standard deviation, as a share of it (the
        /// identification's prior).
        part_mass_uncertainty: f64 = 0.3, "", real(Num(0.0), Num(1.0));
        /// How far `contact_stiffness_n_per_m` may be off: one standard deviation of its
        /// natural logarithm (1: a factor of e either way; a ball tip's Hertzian stiffness
        /// grows with the impact). The part's travel while the contact lasts, which the
        /// friction's identification takes off each strike's travel, is that uncertain.
        contact_stiffness_uncertainty: f64 = 1.0, "", real(Num(0.0), Num(5.0));
        /// Largest RMS residual of the runout fit that still counts as a measurement.
        max_fit_residual_m: f64 = 2.0e-6, "m", real(Num(1e-9), Num(1e-3));
        /// Time to wait after a strike for the part to come to rest before measuring.
        settle_s: f64 = 0.2, "s", real(Num(0.0), Num(10.0));
        /// Creep velocity of the slow-push fallback (`adaptive` pushes residuals that the
        /// slowest strike would overshoot); slow, so the part stops with the tip (6 mm/min).
        push_velocity_m_per_s: f64 = 0.1e-3, "m/s", real(Num(1e-5), Of("axes.slide_min_strike_velocity_m_per_s"));
    }
}

section! {
    /// The supervisor: where run records go, how daemons are kept.
    pub struct SupervisorSection in supervisor {
        /// Folder of the run records (relative to the working directory).
        runs_dir: String = "runs".into(), "", Range::Text { valid: |dir| !dir.is_empty(), allowed: "a folder path" };
        /// How often `up` restarts a planner (or the recorder) that died (motion is never
        /// restarted).
        planner_restarts: u32 = 3, "", int(0, 100);
        /// How many records of converged cycles the recorder keeps in `runs_dir`, newest
        /// first; it removes older ones after writing each record.
        keep_runs: u32 = 200, "", int(1, 1_000_000);
        /// How many records of failed or lost cycles it keeps (kept longer: they are the
        /// ones worth reading).
        keep_failed_runs: u32 = 1000, "", int(1, 1_000_000);
        /// At most this much in cycle records altogether: the oldest go first, converged
        /// before failed (the newest record is always kept). Experiments are not counted.
        keep_runs_max_bytes: u64 = 10_000_000_000, "B", int(10_000_000, 1_000_000_000_000_000);
    }
}

/// Sub-steps of the plant's integration a tip/part contact must span at least.
pub const MIN_CONTACT_SUBSTEPS: u32 = 20;

/// Relations between keys that a range cannot say; checked once every key is in range.
pub(super) fn check_relations(c: &CellConfig) -> Result<(), ConfigError> {
    let a = &c.axes;
    let refuse =
        |key, value: f64, allowed| Err(ConfigError::OutOfRange { key, value: value.to_string(), allowed });
    if a.slide_max_force_n < a.slide_mass_kg * a.slide_max_acceleration_m_per_s2 {
        let needed = a.slide_mass_kg * a.slide_max_acceleration_m_per_s2;
        let allowed = format!(">= slide_mass_kg * slide_max_acceleration_m_per_s2 = {needed}");
        return refuse("axes.slide_max_force_n", a.slide_max_force_n, allowed);
    }
    // The contact must be resolved by the sub-steps (the shortest: the fastest strike's).
    let contact_s = c.true_shortest_contact_s();
    let substep_s = c.servo_period_s() / c.plant.substeps as f64;
    let min = MIN_CONTACT_SUBSTEPS as f64;
    if contact_s < min * substep_s {
        let allowed = format!(
            "high enough that a contact ({:.1} us) spans {MIN_CONTACT_SUBSTEPS} sub-steps: >= {}",
            contact_s * 1e6,
            (min * c.servo_period_s() / contact_s).ceil()
        );
        return refuse("plant.substeps", c.plant.substeps as f64, allowed);
    }
    super::reach::check_geometry(c)
}
