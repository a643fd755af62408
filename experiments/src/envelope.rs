//! `experiment envelope`: parts the cell was not tuned for. Each run draws the simulator's
//! truth (part, friction law, restitution, scatter, start, slide, tip calibration, presliding,
//! the probe's spindle error and drift) from an envelope, and the cell's belief apart from it
//! (priors off by stated ranges; the cell knows nothing of the last three), then runs one
//! cycle and judges it by the truth.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use cell_client::output::CycleSummary;
use cell_shared::config::{CellConfig, PlantSection, ProbeTip};
use cell_shared::geometry::GRAVITY_M_PER_S2;
use cell_shared::messages::{CycleEnd, Reason};

use crate::random::Lcg;
use crate::sim::CycleResult;

/// Where the draws come from. The axes are set to suit the radius range (a centred part's
/// edge within the tip's travel, the largest offset within the reach from home).
#[derive(Debug, Clone, Copy)]
pub struct Envelope {
    pub part_mass_kg: (f64, f64),
    pub part_radius_m: (f64, f64),
    pub friction_kinetic: (f64, f64),
    pub static_over_kinetic: (f64, f64),
    pub stribeck_velocity_m_per_s: (f64, f64),
    pub friction_viscous_n_s_per_m: (f64, f64),
    pub restitution: (f64, f64),
    pub friction_scatter: (f64, f64),
    /// Largest start offset as a fraction of the radius (the measurable limit).
    pub max_offset_of_radius: f64,
    /// The planner's priors: relative errors up to ± these.
    pub friction_prior_error: f64,
    pub restitution_prior_error: f64,
    pub part_mass_prior_error: f64,
    pub slide_mass_error: f64,
    /// Calibration errors up to ± these: the part's radius and the tip's position.
    pub radius_error_m: f64,
    pub tip_error_m: f64,
    /// Tangential stiffness of the part's stuck contact with the table (log-uniform).
    pub presliding_stiffness_n_per_m: (f64, f64),
    /// The probe's once-per-revolution spindle error up to this (at any phase), and its
    /// thermal drift up to ± this.
    pub spindle_error_m: f64,
    pub probe_drift_m_per_s: f64,
    /// The cell's calibration of the spindle error (`axes.probe_spindle_*`) is off by up to
    /// ± these in amplitude and phase: one probe cannot tell the error from an offset, so an
    /// uncalibrated micrometre of it is a micrometre off-centre.
    pub spindle_calibration_error_m: f64,
    pub spindle_phase_error_rad: f64,
    /// The part's form: peak-to-valley in lobes 2 to a highest lobe drawn from this range.
    pub form_peak_to_valley_m: (f64, f64),
    pub form_max_lobe: (u32, u32),
    /// The probe: its ball's radius (a share of runs have a flat anvil instead), its line's
    /// offset from the axis and its bandwidth; the belief has them calibrated to ± these.
    pub probe_tip_radius_m: (f64, f64),
    pub flat_tip_share: f64,
    pub probe_line_offset_m: f64,
    pub probe_bandwidth_hz: (f64, f64),
    pub tip_radius_calibration_m: f64,
    pub line_offset_calibration_m: f64,
    pub bandwidth_calibration: f64,
    /// The spindle's error motion beyond its first harmonic: repeatable (peak-to-valley)
    /// and non-repeatable (RMS), up to these.
    pub spindle_form_m: f64,
    pub spindle_nonrepeatable_m: f64,
    /// The cell's calibration of that repeatable error (`axes.probe_spindle_form`, by a
    /// reversal): each lobe's amplitude off by up to ± this share, its phase by ± these rad.
    pub spindle_form_calibration_share: f64,
    pub spindle_form_phase_error_rad: f64,
    /// The tip: its friction on the part's edge, and a ball of this radius (a share of runs
    /// have a compliant pad instead), of this contact modulus, whose restitution is the
    /// drawn one at this speed.
    pub tip_friction: (f64, f64),
    pub tip_radius_m: (f64, f64),
    pub pad_tip_share: f64,
    pub contact_modulus_pa: (f64, f64),
    pub restitution_reference_speed_m_per_s: (f64, f64),
    /// The table and the part's base: the friction map's variation, the lay's ratio (at any
    /// angle), the pressure centre's offset over the radius, the dwell's gain, up to these.
    pub friction_map_variation: f64,
    pub friction_lay_ratio: (f64, f64),
    pub pressure_centre_share: f64,
    pub static_friction_dwell_gain: f64,
    /// The slide's bearings against motion's feed-forward of them: off by up to ± this share.
    pub bearing_error: f64,
    /// A real drive (`plant.drive_cycle_s`): its current loop's bandwidth, its force ripple.
    pub drive_current_bandwidth_hz: (f64, f64),
    pub drive_force_ripple_share: f64,
    /// Motion's belief of that bandwidth (`axes.slide_current_bandwidth_hz`, as the drive's
    /// tuning reports it) off by up to ± this share.
    pub current_loop_calibration: f64,
    /// Effects left out of the truth.
    pub without: EffectsOff,
}

/// A set of [`Effect`]s left out.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct EffectsOff(u8);

impl EffectsOff {
    pub fn of(effects: &[Effect]) -> Self {
        Self(effects.iter().fold(0, |bits, &e| bits | 1 << e as u8))
    }

    pub fn contains(self, effect: Effect) -> bool {
        self.0 & 1 << effect as u8 != 0
    }

    pub fn names(self) -> Vec<&'static str> {
        Effect::ALL.into_iter().filter(|&e| self.contains(e)).map(Effect::name).collect()
    }
}

/// An effect of a real cell the envelope draws, which `--without` can leave out.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Effect {
    /// The tip's friction on the part's edge.
    TipFriction,
    /// A ball tip's Hertzian contact (without: every tip a linear pad).
    Hertz,
    /// The friction map and the lay.
    Surface,
    /// The part's pressure centre off its centre.
    PressureCentre,
    /// Static friction's growth with rest.
    Dwell,
    /// Slide bearings unlike motion's feed-forward.
    Bearings,
    /// A real drive (without: an ideal one).
    Drive,
}

impl Effect {
    pub const ALL: [Effect; 7] = [
        Effect::TipFriction,
        Effect::Hertz,
        Effect::Surface,
        Effect::PressureCentre,
        Effect::Dwell,
        Effect::Bearings,
        Effect::Drive,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Effect::TipFriction => "tip-friction",
            Effect::Hertz => "hertz",
            Effect::Surface => "surface",
            Effect::PressureCentre => "pressure-centre",
            Effect::Dwell => "dwell",
            Effect::Bearings => "bearings",
            Effect::Drive => "drive",
        }
    }
}

impl Default for Envelope {
    fn default() -> Self {
        Self {
            part_mass_kg: (0.1, 5.0),
            part_radius_m: (0.020, 0.060),
            friction_kinetic: (0.05, 0.35),
            static_over_kinetic: (1.0, 1.4),
            stribeck_velocity_m_per_s: (0.3e-3, 3e-3),
            friction_viscous_n_s_per_m: (0.0, 0.8),
            restitution: (0.5, 0.95),
            friction_scatter: (0.03, 0.10),
            max_offset_of_radius: 0.9,
            friction_prior_error: 0.5,
            restitution_prior_error: 0.5,
            part_mass_prior_error: 0.3,
            slide_mass_error: 0.05,
            radius_error_m: 0.2e-3,
            tip_error_m: 0.1e-3,
            // Tangential stiffness of a steel part's contact with a steel table: presliding at
            // breakaway (μs·W/σ0) from 0.5 nm (the lightest, slipperiest part, stiff end) to
            // 24 µm (the heaviest, stickiest, soft end). The plant's step is implicit in it.
            presliding_stiffness_n_per_m: (1e6, 1e8),
            spindle_error_m: 2e-6,
            spindle_calibration_error_m: 0.1e-6,
            spindle_phase_error_rad: 0.05,
            probe_drift_m_per_s: 20e-9,
            form_peak_to_valley_m: (0.0, 4e-6),
            form_max_lobe: (2, 12),
            probe_tip_radius_m: (0.5e-3, 2e-3),
            flat_tip_share: 0.2,
            probe_line_offset_m: 50e-6,
            probe_bandwidth_hz: (200.0, 1000.0),
            tip_radius_calibration_m: 5e-6,
            line_offset_calibration_m: 10e-6,
            bandwidth_calibration: 0.1,
            spindle_form_m: 0.2e-6,
            spindle_nonrepeatable_m: 0.05e-6,
            spindle_form_calibration_share: 0.1,
            spindle_form_phase_error_rad: 0.05,
            tip_friction: (0.0, 0.3),
            tip_radius_m: (0.5e-3, 5e-3),
            pad_tip_share: 0.2,
            // Hardened steel to carbide against a steel part.
            contact_modulus_pa: (80e9, 200e9),
            restitution_reference_speed_m_per_s: (0.01, 0.08),
            friction_map_variation: 0.15,
            friction_lay_ratio: (1.0, 1.3),
            pressure_centre_share: 0.1,
            static_friction_dwell_gain: 0.03,
            bearing_error: 0.5,
            drive_current_bandwidth_hz: (1000.0, 5000.0),
            drive_force_ripple_share: 0.03,
            current_loop_calibration: 0.1,
            without: EffectsOff::default(),
        }
    }
}

/// Clearance the tip's travel keeps beyond a centred part's edge, and the reach beyond the
/// largest start (the approach, the strike's run-up and its search).
const TRAVEL_BEYOND_EDGE_M: f64 = 5e-3;
const REACH_MARGIN_M: f64 = 10e-3;
/// How close a reported roundness must be to the truth's: 0.2 µm plus 10 % of it.
const ROUNDNESS_ALLOWANCE_M: f64 = 0.2e-6;
const ROUNDNESS_ALLOWANCE_SHARE: f64 = 0.1;
/// Strike limit of the envelope's cycles.
const STRIKE_LIMIT: u32 = 200;
/// How much more friction than the table's motion needs holds the part.
const TABLE_HOLD_MARGIN: f64 = 3.0;

/// A real drive's cycle: the plant's default (16 kHz), whatever the base configuration says.
fn real_drive_cycle_s() -> f64 {
    PlantSection::default().drive_cycle_s
}

/// Uniform in `[lo, hi)`.
fn uniform(rng: &mut Lcg, (lo, hi): (f64, f64)) -> f64 {
    lo + (hi - lo) * rng.uniform()
}

/// Uniform in `[−max, max)`.
fn signed(rng: &mut Lcg, max: f64) -> f64 {
    max * (2.0 * rng.uniform() - 1.0)
}

impl Envelope {
    /// The cell the envelope runs on: `base` with axes that reach every part it draws.
    pub fn cell(&self, base: &CellConfig) -> CellConfig {
        let mut c = base.clone();
        let (r_min, r_max) = self.part_radius_m;
        let a = &mut c.axes;
        a.slide_travel_max_m = -(r_min - self.radius_error_m - self.tip_error_m) + TRAVEL_BEYOND_EDGE_M;
        a.slide_home_m = -(r_max * (1.0 + self.max_offset_of_radius) + REACH_MARGIN_M);
        a.slide_travel_min_m = a.slide_home_m - REACH_MARGIN_M;
        // The heaviest, stickiest, least elastic part at the largest offset moves well under
        // a millimetre per strike at the slide's velocity cap: it needs far more strikes
        // than the default limit allows.
        c.planner.max_strikes = c.planner.max_strikes.max(STRIKE_LIMIT);
        // The probe reads the largest part's whole runout at the largest offset.
        let runout_m = r_max * self.max_offset_of_radius + REACH_MARGIN_M;
        (a.probe_range_min_m, a.probe_range_max_m) = (-runout_m, runout_m);
        // The table must not throw the part off its place: the slipperiest part (μs =
        // μk's lower end) at the largest offset must hold through the table's speed and
        // acceleration, ω²e and αe, with a margin of 3.
        let holds = self.friction_kinetic.0 * GRAVITY_M_PER_S2 / TABLE_HOLD_MARGIN;
        let e_max = r_max * self.max_offset_of_radius;
        let (omega, alpha) = ((0.7 * holds / e_max).sqrt(), 0.7 * holds / e_max);
        a.table_max_velocity_rad_per_s = a.table_max_velocity_rad_per_s.min(omega);
        a.table_max_acceleration_rad_per_s2 = a.table_max_acceleration_rad_per_s2.min(alpha);
        c.motion.measure_table_velocity_rad_per_s = c.motion.measure_table_velocity_rad_per_s.min(omega);
        c.planner.strike_table_velocity_rad_per_s = c.planner.strike_table_velocity_rad_per_s.min(omega);
        c
    }

    /// Run `seed`'s truth and belief on `cell` (see [`Envelope::cell`]).
    pub fn draw(&self, cell: &CellConfig, seed: u64) -> CellConfig {
        let mut rng = Lcg::new(seed);
        let mut c = cell.clone();
        let log_uniform =
            |rng: &mut Lcg, (lo, hi): (f64, f64)| (lo.ln() + (hi / lo).ln() * rng.uniform()).exp();
        let off_by = |rng: &mut Lcg, max: f64| 1.0 + max * (2.0 * rng.uniform() - 1.0);
        // The truth.
        let mass = log_uniform(&mut rng, self.part_mass_kg);
        let radius = uniform(&mut rng, self.part_radius_m);
        let mu_k = uniform(&mut rng, self.friction_kinetic);
        let p = &mut c.plant;
        p.seed = seed;
        p.part_mass_kg = Some(mass);
        p.part_radius_m = Some(radius);
        p.slide_mass_kg = Some(cell.axes.slide_mass_kg * off_by(&mut rng, self.slide_mass_error));
        p.friction_kinetic = mu_k;
        p.friction_static = mu_k * uniform(&mut rng, self.static_over_kinetic);
        p.stribeck_velocity_m_per_s = log_uniform(&mut rng, self.stribeck_velocity_m_per_s);
        p.friction_viscous_n_s_per_m = uniform(&mut rng, self.friction_viscous_n_s_per_m);
        p.restitution = uniform(&mut rng, self.restitution);
        p.friction_scatter = uniform(&mut rng, self.friction_scatter);
        p.tip_position_error_m = self.tip_error_m * (2.0 * rng.uniform() - 1.0);
        let reach = -cell.axes.slide_home_m - radius - REACH_MARGIN_M;
        let max_offset = (self.max_offset_of_radius * radius).min(reach);
        p.initial_offset_m = uniform(&mut rng, (1e-3, max_offset));
        p.initial_angle_rad = uniform(&mut rng, (0.0, core::f64::consts::TAU));
        // The belief, apart from it.
        c.part.mass_kg = mass * off_by(&mut rng, self.part_mass_prior_error);
        c.part.radius_m = radius + self.radius_error_m * (2.0 * rng.uniform() - 1.0);
        let friction = off_by(&mut rng, self.friction_prior_error);
        c.planner.friction_kinetic = (mu_k * friction).max(1e-3);
        c.planner.friction_static = c.planner.friction_kinetic * uniform(&mut rng, self.static_over_kinetic);
        c.planner.restitution =
            (c.plant.restitution * off_by(&mut rng, self.restitution_prior_error)).clamp(0.05, 0.99);
        // More of the truth, which the cell has no key for: drawn last, so a seed's other
        // draws are what they were before these were added.
        let p = &mut c.plant;
        p.presliding_stiffness_n_per_m = log_uniform(&mut rng, self.presliding_stiffness_n_per_m);
        p.probe_spindle_error_m = self.spindle_error_m * rng.uniform();
        p.probe_spindle_phase_rad = uniform(&mut rng, (0.0, core::f64::consts::TAU));
        p.probe_drift_m_per_s = self.probe_drift_m_per_s * (2.0 * rng.uniform() - 1.0);
        // The spindle error as calibrated, apart from it.
        let calibration_m = self.spindle_calibration_error_m * (2.0 * rng.uniform() - 1.0);
        c.axes.probe_spindle_error_m = (c.plant.probe_spindle_error_m + calibration_m).max(0.0);
        c.axes.probe_spindle_phase_rad =
            c.plant.probe_spindle_phase_rad + self.spindle_phase_error_rad * (2.0 * rng.uniform() - 1.0);
        // What the calibration states of itself: its bounds, not this draw's error.
        c.axes.probe_spindle_uncertainty_m =
            self.spindle_calibration_error_m + self.spindle_phase_error_rad * c.axes.probe_spindle_error_m;
        self.draw_form_and_probe(&mut c, &mut rng);
        self.draw_tip_and_surface(&mut c, &mut rng);
        c
    }

    /// The tip, the table's surface, the part's base and the slide's bearings (the truth;
    /// the cell has no key for any but the bearings, whose feed-forward stays as configured):
    /// drawn after the rest, so a seed's other draws are what they were before these were
    /// added, and drawn whether or not an effect is left out, so leaving one out changes no
    /// other.
    fn draw_tip_and_surface(&self, c: &mut CellConfig, rng: &mut Lcg) {
        let on = |effect: Effect| !self.without.contains(effect);
        let p = &mut c.plant;
        let tip_friction = uniform(rng, self.tip_friction);
        let pad = rng.uniform() < self.pad_tip_share;
        let tip_radius_m = uniform(rng, self.tip_radius_m);
        p.contact_modulus_pa = uniform(rng, self.contact_modulus_pa);
        p.restitution_reference_speed_m_per_s = uniform(rng, self.restitution_reference_speed_m_per_s);
        let map = self.friction_map_variation * rng.uniform();
        let lay = (uniform(rng, self.friction_lay_ratio), uniform(rng, (0.0, core::f64::consts::TAU)));
        let pressure = self.pressure_centre_share * rng.uniform();
        let dwell = self.static_friction_dwell_gain * rng.uniform();
        let bearings = (1.0 + signed(rng, self.bearing_error), 1.0 + signed(rng, self.bearing_error));
        let drive =
            (uniform(rng, self.drive_current_bandwidth_hz), self.drive_force_ripple_share * rng.uniform());
        let current_loop_belief = 1.0 + signed(rng, self.current_loop_calibration);
        p.tip_friction = if on(Effect::TipFriction) { tip_friction } else { 0.0 };
        p.tip_radius_m = if on(Effect::Hertz) && !pad { tip_radius_m } else { 0.0 };
        (p.friction_map_variation, p.friction_lay_ratio, p.friction_lay_angle_rad) =
            if on(Effect::Surface) { (map, lay.0, lay.1) } else { (0.0, 1.0, 0.0) };
        p.pressure_centre_share = if on(Effect::PressureCentre) { pressure } else { 0.0 };
        p.static_friction_dwell_gain = if on(Effect::Dwell) { dwell } else { 0.0 };
        if on(Effect::Drive) {
            p.drive_cycle_s = real_drive_cycle_s();
            (p.drive_current_bandwidth_hz, p.drive_force_ripple_share) = drive;
            c.axes.slide_current_bandwidth_hz = drive.0 * current_loop_belief;
        } else {
            // An ideal drive, known to be one.
            p.drive_cycle_s = 0.0;
            c.axes.slide_current_bandwidth_hz = 0.0;
        }
        let (friction_n, viscous) = (c.motion.slide_friction_n, c.motion.slide_viscous_n_s_per_m);
        (p.slide_friction_n, p.slide_viscous_n_s_per_m) = if on(Effect::Bearings) {
            (friction_n * bearings.0, viscous * bearings.1)
        } else {
            (friction_n, viscous)
        };
    }

    /// What `describe` says of the tip, the surface and the bearings, and what is left out.
    fn describe_tip_and_surface(&self) -> String {
        let round = |v: f64| (v * 1e3).round() / 1e3;
        let names = self.without.names();
        let left_out = if names.is_empty() {
            String::new()
        } else {
            format!(" Left out of the truth (--without): {}.", names.join(", "))
        };
        format!(
            " The tip's friction on the part's edge {}–{}; the tip a ball of {}–{} mm ({:.0} % a compliant pad) \
             in a Hertzian contact of E* {}–{} GPa, the drawn ε at {}–{} mm/s; the table's friction map ±0–{:.0} \
             %, its lay {}–{} at any angle, the part's pressure centre 0–{} R off its centre, static friction \
             +0–{:.0} % per e-fold of rest; the slide's bearings ±{:.0} % off motion's feed-forward; a real drive \
             (a {} µs cycle on its \
             encoder, a current loop of {}–{} kHz known to motion within ±{:.0} %, force ripple 0–{:.0} %).{left_out}",
            round(self.tip_friction.0),
            round(self.tip_friction.1),
            round(self.tip_radius_m.0 * 1e3),
            round(self.tip_radius_m.1 * 1e3),
            self.pad_tip_share * 100.0,
            round(self.contact_modulus_pa.0 * 1e-9),
            round(self.contact_modulus_pa.1 * 1e-9),
            round(self.restitution_reference_speed_m_per_s.0 * 1e3),
            round(self.restitution_reference_speed_m_per_s.1 * 1e3),
            self.friction_map_variation * 100.0,
            round(self.friction_lay_ratio.0),
            round(self.friction_lay_ratio.1),
            round(self.pressure_centre_share),
            self.static_friction_dwell_gain * 100.0,
            self.bearing_error * 100.0,
            real_drive_cycle_s() * 1e6,
            round(self.drive_current_bandwidth_hz.0 * 1e-3),
            round(self.drive_current_bandwidth_hz.1 * 1e-3),
            self.current_loop_calibration * 100.0,
            self.drive_force_ripple_share * 100.0,
        )
    }

    /// The part's form, the probe's geometry and the spindle's error motion (the truth), and
    /// the probe as calibrated (the belief): drawn after the rest, so a seed's other draws
    /// are what they were before these were added.
    fn draw_form_and_probe(&self, c: &mut CellConfig, rng: &mut Lcg) {
        let p = &mut c.plant;
        p.form_peak_to_valley_m = uniform(rng, self.form_peak_to_valley_m);
        let (lo, hi) = self.form_max_lobe;
        p.form_max_lobe = (lo + ((hi - lo + 1) as f64 * rng.uniform()) as u32).min(hi);
        p.probe_tip = if rng.uniform() < self.flat_tip_share { ProbeTip::Flat } else { ProbeTip::Ball };
        p.probe_tip_radius_m = uniform(rng, self.probe_tip_radius_m);
        p.probe_line_offset_m = signed(rng, self.probe_line_offset_m);
        p.probe_bandwidth_hz = uniform(rng, self.probe_bandwidth_hz);
        p.spindle_form_m = self.spindle_form_m * rng.uniform();
        p.spindle_nonrepeatable_m = self.spindle_nonrepeatable_m * rng.uniform();
        let a = &mut c.axes;
        a.probe_tip = p.probe_tip;
        a.probe_tip_radius_m = (p.probe_tip_radius_m + signed(rng, self.tip_radius_calibration_m)).max(0.0);
        a.probe_line_offset_m = p.probe_line_offset_m + signed(rng, self.line_offset_calibration_m);
        a.probe_bandwidth_hz = p.probe_bandwidth_hz * (1.0 + signed(rng, self.bandwidth_calibration));
        let lobes: Vec<String> = plant_sim::plant::true_spindle_form(c)
            .lobes
            .iter()
            .map(|l| {
                let amplitude_m = l.amplitude_m * (1.0 + signed(rng, self.spindle_form_calibration_share));
                let phase_rad = l.phase_rad + signed(rng, self.spindle_form_phase_error_rad);
                format!("{}:{amplitude_m:e}:{phase_rad}", l.lobes)
            })
            .collect();
        c.axes.probe_spindle_form = lobes.join(",");
    }

    /// The envelope as the report states it.
    pub fn describe(&self, cell: &CellConfig) -> String {
        // Rounded to what the ranges are given in (no float noise from the unit change).
        let round = |v: f64| (v * 1e3).round() / 1e3;
        let pm = |(lo, hi): (f64, f64), k: f64| format!("{}–{}", round(lo * k), round(hi * k));
        format!(
            "part mass {} kg (log-uniform), radius {} mm, μk {}, μs/μk {}, Stribeck velocity {} mm/s, \
             viscous {} N·s/m, ε {}, friction scatter {} %, start offset 1 mm to {} R (within the reach) at any \
             angle; priors off by up to ±{:.0} % (friction), ±{:.0} % (restitution), ±{:.0} % (part mass); slide \
             mass ±{:.0} %; radius calibration ±{} mm, tip calibration ±{} mm; unknown to the cell, \
             a LuGre bristle of {:e}–{:e} N/m (log-uniform; presliding, and through sliding), spindle error 0–{} µm at any phase \
             (calibrated to ±{} µm and ±{} rad, the bound the cell counts against the tolerance), probe drift ±{} nm/s; \
             the part out of round by {} µm peak-to-valley in lobes 2 to {}–{}; the probe a ball of {} mm ({:.0} % a flat \
             anvil) on a line up to ±{} µm off the axis, bandwidth {} Hz, calibrated to ±{} µm, ±{} µm and ±{:.0} %; the \
             spindle's error motion beyond its first harmonic up to {} µm repeatable (calibrated to ±{:.0} % and ±{} rad per lobe) and {} µm RMS not. Axes to suit: travel [{}, {}] mm, \
             home {} mm; strike limit {}; the probe reads ±{} mm; the table at most {} rad/s and {} rad/s², measuring at {} rad/s (the slipperiest part \
             at the largest offset holds with a margin of {TABLE_HOLD_MARGIN}).{}",
            pm(self.part_mass_kg, 1.0),
            pm(self.part_radius_m, 1e3),
            pm(self.friction_kinetic, 1.0),
            pm(self.static_over_kinetic, 1.0),
            pm(self.stribeck_velocity_m_per_s, 1e3),
            pm(self.friction_viscous_n_s_per_m, 1.0),
            pm(self.restitution, 1.0),
            pm(self.friction_scatter, 100.0),
            self.max_offset_of_radius,
            self.friction_prior_error * 100.0,
            self.restitution_prior_error * 100.0,
            self.part_mass_prior_error * 100.0,
            self.slide_mass_error * 100.0,
            self.radius_error_m * 1e3,
            self.tip_error_m * 1e3,
            self.presliding_stiffness_n_per_m.0,
            self.presliding_stiffness_n_per_m.1,
            round(self.spindle_error_m * 1e6),
            round(self.spindle_calibration_error_m * 1e6),
            round(self.spindle_phase_error_rad),
            round(self.probe_drift_m_per_s * 1e9),
            pm(self.form_peak_to_valley_m, 1e6),
            self.form_max_lobe.0,
            self.form_max_lobe.1,
            pm(self.probe_tip_radius_m, 1e3),
            self.flat_tip_share * 100.0,
            round(self.probe_line_offset_m * 1e6),
            pm(self.probe_bandwidth_hz, 1.0),
            round(self.tip_radius_calibration_m * 1e6),
            round(self.line_offset_calibration_m * 1e6),
            self.bandwidth_calibration * 100.0,
            round(self.spindle_form_m * 1e6),
            self.spindle_form_calibration_share * 100.0,
            round(self.spindle_form_phase_error_rad),
            round(self.spindle_nonrepeatable_m * 1e6),
            round(cell.axes.slide_travel_min_m * 1e3),
            round(cell.axes.slide_travel_max_m * 1e3),
            round(cell.axes.slide_home_m * 1e3),
            cell.planner.max_strikes,
            round(cell.axes.probe_range_max_m * 1e3),
            round(cell.axes.table_max_velocity_rad_per_s),
            round(cell.axes.table_max_acceleration_rad_per_s2),
            round(cell.motion.measure_table_velocity_rad_per_s),
            self.describe_tip_and_surface(),
        )
    }
}

/// How one run ended, judged by the truth.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub enum Verdict {
    Centred,
    /// The cell says converged, the truth says not (a bias the measurement cannot see).
    ConvergedOffCentre,
    Failed(String),
}

impl Verdict {
    fn of(end: CycleEnd, motion_reason: Option<Reason>, true_offset_m: f64, tolerance_m: f64) -> Self {
        match (end, true_offset_m < tolerance_m) {
            (CycleEnd::Converged, true) => Verdict::Centred,
            (CycleEnd::Converged, false) => Verdict::ConvergedOffCentre,
            (end, _) => Verdict::Failed(match motion_reason {
                Some(reason) => format!("{}: {}", end.describe(), reason.describe()),
                None => end.describe().to_string(),
            }),
        }
    }

    pub fn describe(&self) -> String {
        match self {
            Verdict::Centred => "centred".into(),
            Verdict::ConvergedOffCentre => "converged by the measurement, off-centre by the truth".into(),
            Verdict::Failed(why) => why.clone(),
        }
    }
}

/// One run: its draw, how it ended by the truth, its strikes and the informed planner's
/// estimate of them.
pub struct EnvelopeRun {
    pub seed: u64,
    pub config: CellConfig,
    pub verdict: Verdict,
    pub end: CycleEnd,
    pub strikes: usize,
    pub final_true_offset_m: f64,
    pub informed_estimate: usize,
    /// The roundness the cycle reported (NaN: not measured) and the truth's.
    pub measured_roundness_m: f64,
    pub true_roundness_m: f64,
}

impl EnvelopeRun {
    /// A cycle on the in-process cell.
    pub fn in_process(seed: u64, config: CellConfig, r: &CycleResult, informed_estimate: usize) -> Self {
        Self {
            seed,
            verdict: Verdict::of(r.end, r.motion_reason, r.final_true_offset_m, r.tolerance_m),
            end: r.end,
            strikes: r.strikes.len(),
            final_true_offset_m: r.final_true_offset_m,
            informed_estimate,
            measured_roundness_m: r.measured_roundness_m,
            true_roundness_m: r.true_roundness_m,
            config,
        }
    }

    /// A cycle through the four daemons (the truth from plant-sim's ground truth).
    pub fn on_daemons(seed: u64, config: CellConfig, s: &CycleSummary, informed_estimate: usize) -> Self {
        let true_offset_m = s.true_offset_m.unwrap_or(f64::NAN);
        Self {
            seed,
            verdict: Verdict::of(s.end, s.motion_reason, true_offset_m, s.tolerance_m),
            end: s.end,
            strikes: s.strikes as usize,
            final_true_offset_m: true_offset_m,
            informed_estimate,
            measured_roundness_m: s.form.peak_to_valley_m,
            true_roundness_m: s.true_roundness_m.unwrap_or(f64::NAN),
            config,
        }
    }
}

/// The report: success rate, strikes beside the informed planner's estimates, failures by
/// reason.
pub fn report(runs: &[EnvelopeRun]) -> (String, serde_json::Value) {
    let total = runs.len();
    let centred: Vec<&EnvelopeRun> = runs.iter().filter(|r| r.verdict == Verdict::Centred).collect();
    let mut strikes: Vec<usize> = centred.iter().map(|r| r.strikes).collect();
    let mut estimates: Vec<usize> = centred.iter().map(|r| r.informed_estimate).collect();
    let mut excess: Vec<i64> =
        centred.iter().map(|r| r.strikes as i64 - r.informed_estimate as i64).collect();
    strikes.sort_unstable();
    estimates.sort_unstable();
    excess.sort_unstable();
    let mut failures: BTreeMap<String, usize> = BTreeMap::new();
    for r in runs.iter().filter(|r| r.verdict != Verdict::Centred) {
        *failures.entry(r.verdict.describe()).or_default() += 1;
    }
    let rate = centred.len() as f64 / total.max(1) as f64;
    let (strikes, estimates, excess) = (spread(&strikes), spread(&estimates), spread(&excess));
    let mut table = format!(
        "Centred within the tolerance by ground truth: {} of {total} ({:.1} %).\n\n\
         | of the centred runs | median | p90 | max |\n|---|---|---|---|\n\
         | strikes | {} | {} | {} |\n| informed-planner estimate (perfect knowledge) | {} | {} | {} |\n\
         | strikes − the run's own estimate | {} | {} | {} |\n",
        centred.len(),
        rate * 100.0,
        strikes.0,
        strikes.1,
        strikes.2,
        estimates.0,
        estimates.1,
        estimates.2,
        excess.0,
        excess.1,
        excess.2,
    );
    // The roundness each run reported against the truth's, within 0.2 µm + 10 % of it.
    let measured: Vec<&EnvelopeRun> = runs.iter().filter(|r| r.measured_roundness_m.is_finite()).collect();
    let roundness_errors_m: Vec<f64> =
        measured.iter().map(|r| (r.measured_roundness_m - r.true_roundness_m).abs()).collect();
    let roundness_within = measured
        .iter()
        .zip(&roundness_errors_m)
        .filter(|(r, e)| **e <= ROUNDNESS_ALLOWANCE_M + ROUNDNESS_ALLOWANCE_SHARE * r.true_roundness_m)
        .count();
    let mut sorted_errors_um: Vec<f64> = roundness_errors_m.iter().map(|e| e * 1e6).collect();
    sorted_errors_um.sort_by(f64::total_cmp);
    let error_um = spread(&sorted_errors_um);
    let _ = write!(
        table,
        "\nRoundness reported within 0.2 µm + 10 % of the truth's: {roundness_within} of {} runs that measured it \
         (error median {:.3} µm, p90 {:.3} µm, max {:.3} µm).\n",
        measured.len(),
        error_um.0,
        error_um.1,
        error_um.2
    );
    if failures.is_empty() {
        table.push_str("\nNo failures.\n");
    } else {
        table.push_str("\n| failure | runs |\n|---|---|\n");
        for (why, n) in &failures {
            let _ = writeln!(table, "| {why} | {n} |");
        }
    }
    let json = serde_json::json!({
        "runs": total, "centred": centred.len(), "success_rate": rate,
        "strikes": {"median": strikes.0, "p90": strikes.1},
        "excess_over_informed_estimate": {"median": excess.0, "p90": excess.1},
        "failures": failures,
        "roundness": {"measured": measured.len(), "within_allowance": roundness_within,
                      "error_um": {"median": error_um.0, "p90": error_um.1, "max": error_um.2}},
    });
    (table, json)
}

/// Median, p90 and max of sorted values (zeros when there are none).
fn spread<T: Copy + Default>(sorted: &[T]) -> (T, T, T) {
    match sorted.last() {
        Some(&max) => (crate::batch::percentile(sorted, 0.5), crate::batch::percentile(sorted, 0.9), max),
        None => Default::default(),
    }
}

/// A text field of a CSV line: quoted when it holds a comma (a verdict may), so it stays one field.
fn csv_text(text: &str) -> String {
    if text.contains([',', '"']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_string()
    }
}

/// One line per run, for a closer look at any of them.
pub fn runs_csv(runs: &[EnvelopeRun]) -> String {
    let mut csv = String::from(
        "seed,verdict,end,strikes,informed_estimate,final_true_offset_um,part_mass_kg,believed_part_mass_kg,\
         part_radius_mm,believed_part_radius_mm,friction_kinetic,believed_friction_kinetic,restitution,\
         believed_restitution,friction_scatter,start_offset_mm,tip_error_um,presliding_stiffness_n_per_m,\
         spindle_error_um,spindle_phase_rad,calibrated_spindle_error_um,calibrated_spindle_phase_rad,\
         probe_drift_nm_per_s,true_roundness_um,measured_roundness_um,form_max_lobe,probe_tip,probe_tip_radius_mm,\
         probe_line_offset_um,believed_probe_line_offset_um,probe_bandwidth_hz,spindle_form_um,\
         spindle_nonrepeatable_um\n",
    );
    for r in runs {
        let c = &r.config;
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{:.4},{:.4},{:.4},{:.3},{:.3},{:.4},{:.4},{:.3},{:.3},{:.3},{:.3},{:.1},{:.3e},{:.3},{:.3},{:.3},{:.3},{:.2},{:.3},{:.3},{},{},{:.3},{:.1},{:.1},{:.0},{:.3},{:.3}",
            r.seed,
            csv_text(&r.verdict.describe()),
            csv_text(r.end.describe()),
            r.strikes,
            r.informed_estimate,
            r.final_true_offset_m * 1e6,
            c.true_part_mass_kg(),
            c.part.mass_kg,
            c.true_part_radius_m() * 1e3,
            c.part.radius_m * 1e3,
            c.plant.friction_kinetic,
            c.planner.friction_kinetic,
            c.plant.restitution,
            c.planner.restitution,
            c.plant.friction_scatter,
            c.plant.initial_offset_m * 1e3,
            c.plant.tip_position_error_m * 1e6,
            c.plant.presliding_stiffness_n_per_m,
            c.plant.probe_spindle_error_m * 1e6,
            c.plant.probe_spindle_phase_rad,
            c.axes.probe_spindle_error_m * 1e6,
            c.axes.probe_spindle_phase_rad,
            c.plant.probe_drift_m_per_s * 1e9,
            r.true_roundness_m * 1e6,
            r.measured_roundness_m * 1e6,
            c.plant.form_max_lobe,
            c.plant.probe_tip.name(),
            c.plant.probe_tip_radius_m * 1e3,
            c.plant.probe_line_offset_m * 1e6,
            c.axes.probe_line_offset_m * 1e6,
            c.plant.probe_bandwidth_hz,
            c.plant.spindle_form_m * 1e6,
            c.plant.spindle_nonrepeatable_m * 1e6,
        );
    }
    csv
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_are_valid_configurations_within_the_envelope_and_apart_from_the_belief() {
        let e = Envelope::default();
        let cell = e.cell(&CellConfig::default());
        cell.validate().expect("the envelope's cell is a valid configuration");
        let mut apart = 0;
        for seed in 1..=300 {
            let c = e.draw(&cell, seed);
            c.validate().unwrap_or_else(|err| panic!("seed {seed}: {err}"));
            let (m, r) = (c.true_part_mass_kg(), c.true_part_radius_m());
            assert!((0.1..=5.0).contains(&m) && (0.02..=0.06).contains(&r), "seed {seed}: {m} kg, {r} m");
            assert!(c.plant.initial_offset_m <= 0.9 * r + 1e-12);
            assert!((c.part.mass_kg / m - 1.0).abs() <= 0.3 + 1e-12);
            assert!((c.part.radius_m - r).abs() <= 0.2e-3 + 1e-12);
            let p = &c.plant;
            assert!((1e6..=1e8).contains(&p.presliding_stiffness_n_per_m), "seed {seed}");
            assert!(p.probe_spindle_error_m <= 2e-6 && p.probe_drift_m_per_s.abs() <= 20e-9, "seed {seed}");
            apart += (c.part.mass_kg != m && c.planner.friction_kinetic != c.plant.friction_kinetic) as u32;
        }
        assert_eq!(apart, 300, "every draw's belief differs from its truth");
        assert_eq!(e.draw(&cell, 7), e.draw(&cell, 7), "a seed is one draw");
    }

    #[test]
    fn a_verdict_with_a_comma_is_one_csv_field() {
        assert_eq!(csv_text("centred"), "centred");
        let off = Verdict::ConvergedOffCentre.describe();
        assert_eq!(csv_text(&off), "\"converged by the measurement, off-centre by the truth\"");
        assert_eq!(csv_text("a \"b\", c"), "\"a \"\"b\"\", c\"");
    }
}
