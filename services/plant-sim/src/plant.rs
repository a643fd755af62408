//! Rigid-body world of the cell, integrated with semi-implicit Euler at `plant.substeps`
//! sub-steps per servo period (fine enough to resolve the tip/part contact). Only what needs
//! them pays for them: the contact's geometry is looked at only in periods the tip can reach
//! the part in, and the patch friction is evaluated only as often as the slip changes (see
//! [`crate::friction_hold`]).
//!
//! Frames: the world frame has its origin on the table axis, +x along the slide's push.
//! The slide's tip is a point on the x axis at `slide_x_m`, approaching from negative x.
//!
//! Friction (see [`crate::friction`]) acts on the slip between the part and the table
//! surface under it, integrated over the contact patch, so sliding and spinning decay
//! together and a part on a turning table is carried along. Stick follows Karnopp: inside a
//! small slip-velocity band the part locks to the table as long as the force and the torque
//! that holding it there needs lie inside the patch's limit surface together (see
//! [`crate::limit_surface`]); locked, it moves exactly with the table, so integration error
//! cannot make it creep.

use cell_shared::config::{key, CellConfig, TrueTip, TrueTipContact};
use cell_shared::geometry::reduced_mass_kg;
use cell_shared::messages::{
    SensorSample, DRIVE_ENABLED, DRIVE_FAULT, DRIVE_FORCE_REPORTED, TRUTH_HARD_STOP, TRUTH_PART_LOST,
    TRUTH_PART_SLIPPING_UNPUSHED, TRUTH_WATCHDOG_TRIPPED,
};
use nalgebra::Vector2;

use crate::contact::{ContactForm, ContactLaw, RestitutionTable};
pub use crate::drive::PlantInputs;
use crate::drive::SlideDrive;
use crate::friction::{FrictionLaw, Patch};
use crate::friction_hold::{hold_substeps, HeldFriction};
use crate::limit_surface;
use crate::presliding::{Bristle, Deflection};
use crate::rng::Rng;
use crate::surface::Surface;
pub use sensors::true_spindle_form;
use sensors::{Sensed, Sensors};

mod placement;
mod sensors;
mod truth;

pub use cell_shared::geometry::GRAVITY_M_PER_S2;

/// A part the operator puts down (see [`Plant::place_part`]).
#[derive(Debug, Clone, Copy, Default)]
pub struct Placement {
    /// Offset of the centre from the table axis, and its direction in the table frame.
    pub offset_m: f64,
    pub angle_rad: f64,
    /// Another part's mass and radius (`None`: the same as the part now on the table).
    pub mass_kg: Option<f64>,
    pub radius_m: Option<f64>,
}

/// `v` turned by the angle whose sine and cosine are `turn`.
pub(crate) fn rotated(v: Vector2<f64>, (s, c): (f64, f64)) -> Vector2<f64> {
    Vector2::new(c * v.x - s * v.y, s * v.x + c * v.y)
}

/// Acceleration of the table surface at `r` (centripetal and tangential).
fn surface_acceleration(r: Vector2<f64>, rate: f64, accel: f64) -> Vector2<f64> {
    -r * rate * rate + Vector2::new(-r.y, r.x) * accel
}

#[derive(Debug, Clone)]
struct Params {
    period_s: f64,
    period_ns: u64,
    substeps: u32,
    slide_mass_kg: f64,
    slide_max_force_n: f64,
    slide_friction_n: f64,
    slide_viscous_n_s_per_m: f64,
    hard_stop_min_m: f64,
    hard_stop_max_m: f64,
    /// `plant.part_mass_kg` and `plant.part_radius_m`'s ranges: what a placed part may be.
    part_ranges: ((f64, f64), (f64, f64)),
    /// Where the slide waits: a part may be placed only where it turns clear of it.
    slide_home_m: f64,
    /// The tip's true position minus the encoder's (a calibration error).
    tip_position_error_m: f64,
    table_max_acceleration_rad_per_s2: f64,
    part_mass_kg: f64,
    part_inertia_kg_m2: f64,
    part_radius_m: f64,
    friction: FrictionLaw,
    friction_scatter: f64,
    restitution: f64,
    restitution_scatter: f64,
    restitution_reference_speed_m_per_s: f64,
    /// The tip: a Hertzian ball or a linear pad, and its friction on the part's edge.
    tip: TrueTip,
    tip_friction: f64,
    /// The slide's velocity limit: the fastest impact (a ball's shortest contact).
    slide_max_velocity_m_per_s: f64,
    presliding_stiffness_n_per_m: f64,
    presliding_damping_ratio: f64,
    patch_rings: usize,
    patch_sectors: usize,
    /// The most sub-steps one evaluation of the patch friction serves (a period's).
    friction_hold_max_substeps: u32,
}

/// The simulated cell.
#[derive(Debug, Clone)]
pub struct Plant {
    p: Params,
    patch: Patch,
    held_friction: HeldFriction,
    restitution_table: RestitutionTable,
    contact: ContactLaw,
    friction: FrictionLaw,
    surface: Surface,
    /// When the part last came to rest on the table, and the map's factor where it rests
    /// (fixed while it rests: it turns with the table).
    rest_started_s: f64,
    rest_map: f64,
    /// The stuck part's presliding bristle (off: stuck rigidly), and how far it gives way.
    bristle: Bristle,
    presliding: Deflection,
    /// The bristle's friction on the sliding part, as it relaxes toward the steady curve's
    /// (`None`: set sliding by a test, on the steady curve from there).
    sliding_friction_n: Option<Vector2<f64>>,
    friction_scale: f64,
    restitution_now: f64,
    sensors: Sensors,
    rng: Rng,
    time_ns: u64,
    sequence: u64,
    slide_x_m: f64,
    slide_v_m_per_s: f64,
    table_angle_rad: f64,
    table_rate_rad_per_s: f64,
    part_position_m: Vector2<f64>,
    part_velocity_m_per_s: Vector2<f64>,
    part_angle_rad: f64,
    part_spin_rad_per_s: f64,
    part_stuck: bool,
    contact_force_n: f64,
    in_contact: bool,
    contacts: u64,
    contact_started_s: f64,
    contact_peak_n: f64,
    last_contact_duration_s: f64,
    last_contact_peak_n: f64,
    contact_slide_velocity_before: f64,
    contact_slide_velocity_after: f64,
    elapsed_s: f64,
    drive: SlideDrive,
    /// The force the drive applied over the last period, its mean (the sample reports it).
    period_drive_force_n: f64,
    /// Fastest the slide has moved, and how often it has run into a hard stop (ground truth
    /// for safety tests: a stall between two published samples is not missed).
    peak_slide_speed_m_per_s: f64,
    recent_peak_slide_speed_m_per_s: f64,
    hard_stop_hits: u64,
    flags: u32,
}

impl Plant {
    pub fn new(config: &CellConfig) -> Self {
        let a = &config.axes;
        let pl = &config.plant;
        let period_s = config.servo_period_s();
        let angle = pl.initial_angle_rad;
        let friction = FrictionLaw {
            mu_kinetic: pl.friction_kinetic,
            mu_static: pl.friction_static,
            stribeck_velocity_m_per_s: pl.stribeck_velocity_m_per_s,
            viscous_n_s_per_m: pl.friction_viscous_n_s_per_m,
        };
        let mut plant = Self {
            p: Params {
                period_s,
                period_ns: (period_s * 1e9).round() as u64,
                substeps: pl.substeps,
                slide_mass_kg: config.true_slide_mass_kg(),
                slide_max_force_n: a.slide_max_force_n,
                slide_friction_n: pl.slide_friction_n,
                slide_viscous_n_s_per_m: pl.slide_viscous_n_s_per_m,
                hard_stop_min_m: a.slide_travel_min_m - pl.slide_hard_stop_margin_m,
                hard_stop_max_m: a.slide_travel_max_m + pl.slide_hard_stop_margin_m,
                slide_home_m: a.slide_home_m,
                part_ranges: (
                    key("plant.part_mass_kg").bounds(config).expect("a numeric key"),
                    key("plant.part_radius_m").bounds(config).expect("a numeric key"),
                ),
                tip_position_error_m: pl.tip_position_error_m,
                table_max_acceleration_rad_per_s2: a.table_max_acceleration_rad_per_s2,
                // The part's body is set below, by `set_part_body`.
                part_mass_kg: 0.0,
                part_inertia_kg_m2: 0.0,
                part_radius_m: 0.0,
                friction,
                friction_scatter: pl.friction_scatter,
                restitution: pl.restitution,
                restitution_scatter: pl.restitution_scatter,
                restitution_reference_speed_m_per_s: pl.restitution_reference_speed_m_per_s,
                tip: config.true_tip(),
                tip_friction: pl.tip_friction,
                slide_max_velocity_m_per_s: a.slide_max_velocity_m_per_s,
                presliding_stiffness_n_per_m: pl.presliding_stiffness_n_per_m,
                presliding_damping_ratio: pl.presliding_damping_ratio,
                patch_rings: pl.patch_rings as usize,
                patch_sectors: pl.patch_sectors as usize,
                friction_hold_max_substeps: pl.substeps,
            },
            patch: Patch::new(0.0, 1, 4),
            held_friction: HeldFriction::default(),
            // Five standard deviations of the scatter either side of the nominal restitution.
            restitution_table: RestitutionTable::around(
                contact_form(&config.true_tip()),
                pl.restitution,
                (5.0 * pl.restitution_scatter * pl.restitution).max(0.01),
            ),
            contact: ContactLaw::linear(pl.contact_stiffness_n_per_m, 1.0, 0.0),
            friction,
            surface: Surface::new(config),
            rest_started_s: 0.0,
            rest_map: 1.0,
            bristle: Bristle::default(),
            presliding: Deflection::default(),
            sliding_friction_n: None,
            friction_scale: 1.0,
            restitution_now: pl.restitution,
            sensors: Sensors::new(config),
            rng: Rng::new(pl.seed),
            time_ns: 0,
            sequence: 0,
            slide_x_m: a.slide_home_m,
            slide_v_m_per_s: 0.0,
            table_angle_rad: 0.0,
            table_rate_rad_per_s: 0.0,
            part_position_m: Vector2::new(angle.cos(), angle.sin()) * pl.initial_offset_m,
            part_velocity_m_per_s: Vector2::zeros(),
            part_angle_rad: 0.0,
            part_spin_rad_per_s: 0.0,
            part_stuck: true,
            contact_force_n: 0.0,
            in_contact: false,
            contacts: 0,
            contact_started_s: 0.0,
            contact_peak_n: 0.0,
            last_contact_duration_s: 0.0,
            last_contact_peak_n: 0.0,
            contact_slide_velocity_before: 0.0,
            contact_slide_velocity_after: 0.0,
            elapsed_s: 0.0,
            // Torque stays off until the first drive command arrives.
            drive: SlideDrive::new(config),
            period_drive_force_n: 0.0,
            peak_slide_speed_m_per_s: 0.0,
            recent_peak_slide_speed_m_per_s: 0.0,
            hard_stop_hits: 0,
            flags: 0,
        };
        plant.set_part_body(config.true_part_mass_kg(), config.true_part_radius_m());
        plant.come_to_rest();
        plant
    }

    /// The part has come to rest on the table: its static friction starts to age, at the
    /// map's factor where it rests.
    fn come_to_rest(&mut self) {
        self.rest_started_s = self.elapsed_s;
        let table_frame = rotated(self.part_position_m, (-self.table_angle_rad).sin_cos());
        self.rest_map = self.surface.map(table_frame).0;
    }

    /// Static friction where the part rests now, aged by its rest.
    fn resting_mu_static(&self) -> f64 {
        self.friction.mu_static
            * self.rest_map
            * self.surface.dwell_factor(self.elapsed_s - self.rest_started_s)
    }

    /// Gives the part a body: its mass and radius, and what follows from them (inertia of a
    /// uniform disc, the friction patch, the contact's reduced mass, the bristle's damping).
    fn set_part_body(&mut self, mass_kg: f64, radius_m: f64) {
        let p = &mut self.p;
        p.part_mass_kg = mass_kg;
        p.part_radius_m = radius_m;
        p.part_inertia_kg_m2 = 0.5 * mass_kg * radius_m * radius_m;
        self.patch = Patch::new(radius_m, p.patch_rings, p.patch_sectors);
        self.bristle = Bristle::new(p.presliding_stiffness_n_per_m, p.presliding_damping_ratio, mass_kg);
        self.contact = self.contact_law(self.p.restitution);
    }

    /// The contact of the tip with the part now on the table at `restitution` (a ball's at
    /// the reference speed).
    fn contact_law(&self, restitution: f64) -> ContactLaw {
        let p = &self.p;
        let m = reduced_mass_kg(p.slide_mass_kg, p.part_mass_kg);
        let damping = self.restitution_table.damping(restitution);
        match p.tip.contact_with(p.part_radius_m) {
            TrueTipContact::Ball { stiffness_n_per_m1_5 } => {
                ContactLaw::hertz(stiffness_n_per_m1_5, m, damping, p.restitution_reference_speed_m_per_s)
            }
            TrueTipContact::Pad { stiffness_n_per_m } => ContactLaw::linear(stiffness_n_per_m, m, damping),
        }
    }

    /// Advances one servo period. `command` is this period's drive command, or `None` when
    /// none arrived in time: the drive then acts on its own (see [`crate::drive`]).
    pub fn step_period(&mut self, command: Option<&PlantInputs>) {
        // Out of the tip's reach for the whole period, the contact's geometry (a square root
        // and a division every sub-step) can only give no force.
        let contact_possible = self.in_contact || self.tip_may_reach_part_within(self.p.period_s);
        self.run_period(command, contact_possible);
    }

    /// One period, with the contact looked for at every sub-step or (the tip out of reach)
    /// at none.
    fn run_period(&mut self, command: Option<&PlantInputs>, contact_possible: bool) {
        self.drive.on_period(command, self.slide_v_m_per_s);
        self.set_flag(TRUTH_WATCHDOG_TRIPPED, self.drive.faulted());
        let h = self.p.period_s / self.p.substeps as f64;
        let mut force_sum_n = 0.0;
        for _ in 0..self.p.substeps {
            let out = self.drive.substep(h, self.slide_x_m, self.slide_v_m_per_s);
            force_sum_n += out.slide_force_n;
            self.substep(h, out.slide_force_n, out.table_velocity_rad_per_s, contact_possible);
        }
        self.period_drive_force_n = force_sum_n / self.p.substeps as f64;
        self.time_ns += self.p.period_ns;
        self.sequence += 1;
    }

    pub fn watchdog_tripped(&self) -> bool {
        self.flags & TRUTH_WATCHDOG_TRIPPED != 0
    }

    fn set_flag(&mut self, flag: u32, on: bool) {
        if on {
            self.flags |= flag;
        } else {
            self.flags &= !flag;
        }
    }

    /// Whether the tip can touch the part within `duration_s`. The gap closes no faster
    /// than their speeds now plus what the motor's largest force and the largest friction
    /// (or the turning table, the part stuck to it) can add; friction on the slide only
    /// slows it. Twice that, for the sub-steps' discretisation.
    fn tip_may_reach_part_within(&self, duration_s: f64) -> bool {
        let gap_m =
            (self.part_position_m - self.tip_centre_m()).norm() - self.p.part_radius_m - self.p.tip.radius_m;
        let r_m = self.part_position_m.norm();
        let rate = self.table_rate_rad_per_s.abs();
        let slip_bound = self.part_velocity_m_per_s.norm()
            + rate * r_m
            + (self.part_spin_rad_per_s.abs() + rate) * self.p.part_radius_m;
        let part_accel = self.friction.mu_static * GRAVITY_M_PER_S2
            + self.friction.viscous_n_s_per_m * slip_bound / self.p.part_mass_kg
            + (rate * rate + self.p.table_max_acceleration_rad_per_s2) * r_m;
        let speeds = self.slide_v_m_per_s.abs() + self.part_velocity_m_per_s.norm();
        let accels = self.p.slide_max_force_n / self.p.slide_mass_kg + part_accel;
        let closing_m = speeds * duration_s + 0.5 * accels * duration_s * duration_s;
        // Written so that a NaN, which compares false, leaves the tip within reach.
        let out_of_reach = gap_m > 2.0 * closing_m;
        !out_of_reach
    }

    fn substep(&mut self, h: f64, motor_force_n: f64, table_target_rad_per_s: f64, contact_possible: bool) {
        // Table: a velocity-mode drive with an acceleration (torque) limit.
        let max_dw = self.p.table_max_acceleration_rad_per_s2 * h;
        let dw = (table_target_rad_per_s - self.table_rate_rad_per_s).clamp(-max_dw, max_dw);
        let table_accel = dw / h;
        self.table_rate_rad_per_s += dw;
        let table_rate = self.table_rate_rad_per_s;

        let (contact_on_part, contact_torque) =
            if contact_possible { self.contact_force(h) } else { (Vector2::zeros(), 0.0) };
        self.step_slide(h, motor_force_n - contact_on_part.x);
        self.step_part(h, (contact_on_part, contact_torque), table_rate, table_accel);
        self.table_angle_rad += table_rate * h;
        self.elapsed_s += h;
    }

    /// The tip's ball (or pad, a point) on the x axis against the part's circular edge: the
    /// normal force along the line of centres, so through the part's centre, and the tip's
    /// friction against the edge sliding across it, which pushes the part sideways and
    /// turns it. The force on the part and its torque about the part's centre.
    fn contact_force(&mut self, h: f64) -> (Vector2<f64>, f64) {
        let to_centre = self.part_position_m - self.tip_centre_m();
        let distance = to_centre.norm();
        let normal = if distance > 0.0 { to_centre / distance } else { Vector2::x() };
        let penetration = self.p.part_radius_m + self.p.tip.radius_m - distance;
        let tip_velocity = Vector2::new(self.slide_v_m_per_s, 0.0);
        let penetration_rate = (tip_velocity - self.part_velocity_m_per_s).dot(&normal);
        if penetration > 0.0 && !self.in_contact && penetration_rate > 0.0 {
            self.begin_contact();
        }
        let force = self.contact.force_n(penetration, penetration_rate);
        if force > 0.0 {
            self.in_contact = true;
            self.contact_peak_n = self.contact_peak_n.max(force);
        } else if self.in_contact {
            self.in_contact = false;
            self.last_contact_duration_s = self.elapsed_s - self.contact_started_s;
            self.last_contact_peak_n = self.contact_peak_n;
            self.contact_slide_velocity_after = self.slide_v_m_per_s;
        }
        self.contact_force_n = force;
        if force == 0.0 {
            return (Vector2::zeros(), 0.0);
        }
        // The edge's point in contact, from the part's centre, and how it slides on the tip.
        let arm = -normal * self.p.part_radius_m;
        let edge_velocity =
            self.part_velocity_m_per_s + Vector2::new(-arm.y, arm.x) * self.part_spin_rad_per_s;
        let slip = edge_velocity - tip_velocity;
        let sliding = slip - normal * slip.dot(&normal);
        let friction =
            -sliding * (self.p.tip_friction * force / sliding.norm().max(self.tip_stick_band(force, h)));
        let torque = arm.x * friction.y - arm.y * friction.x;
        (normal * force + friction, torque)
    }

    /// Below this sliding speed the tip's friction is viscous (regularised Coulomb): the
    /// speed its full force changes the edge's sliding by in two sub-steps (the edge moves
    /// as a mass of m/3 tangentially: translation m and the disc's rotation m·R²/I = 2m),
    /// so the explicit step cannot overshoot through zero and chatter.
    fn tip_stick_band(&self, normal_force_n: f64, h: f64) -> f64 {
        let p = &self.p;
        let mobility = 1.0 / p.part_mass_kg + p.part_radius_m * p.part_radius_m / p.part_inertia_kg_m2;
        (2.0 * p.tip_friction * normal_force_n * mobility * h).max(1e-6)
    }

    /// A new strike: draw this strike's friction and restitution from the scatter.
    fn begin_contact(&mut self) {
        self.contacts += 1;
        self.contact_started_s = self.elapsed_s;
        self.contact_slide_velocity_before = self.slide_v_m_per_s;
        self.contact_peak_n = 0.0;
        self.friction_scale = (1.0 + self.p.friction_scatter * self.rng.normal()).max(0.0);
        self.friction = self.p.friction.scaled(self.friction_scale);
        self.held_friction.release();
        self.restitution_now =
            (self.p.restitution * (1.0 + self.p.restitution_scatter * self.rng.normal())).clamp(0.05, 0.99);
        self.contact = self.contact_law(self.restitution_now);
    }

    fn step_slide(&mut self, h: f64, applied_n: f64) {
        let v = self.slide_v_m_per_s;
        let m = self.p.slide_mass_kg;
        let coulomb = self.p.slide_friction_n;
        let new_v = if v == 0.0 && applied_n.abs() <= coulomb {
            0.0 // static: the bearings hold
        } else {
            let direction = if v != 0.0 { v.signum() } else { applied_n.signum() };
            let friction = coulomb * direction + self.p.slide_viscous_n_s_per_m * v;
            let next = v + (applied_n - friction) / m * h;
            // Friction alone cannot reverse the motion: stop instead.
            if v != 0.0 && next * v < 0.0 && applied_n.abs() <= coulomb {
                0.0
            } else {
                next
            }
        };
        self.slide_v_m_per_s = new_v;
        self.slide_x_m += new_v * h;
        // Travel hard stops: an inelastic end stop beyond each soft limit.
        self.peak_slide_speed_m_per_s = self.peak_slide_speed_m_per_s.max(new_v.abs());
        self.recent_peak_slide_speed_m_per_s = self.recent_peak_slide_speed_m_per_s.max(new_v.abs());
        let at_stop = self.slide_x_m >= self.p.hard_stop_max_m || self.slide_x_m <= self.p.hard_stop_min_m;
        if at_stop && self.flags & TRUTH_HARD_STOP == 0 {
            self.hard_stop_hits += 1;
        }
        if at_stop {
            self.slide_x_m = self.slide_x_m.clamp(self.p.hard_stop_min_m, self.p.hard_stop_max_m);
            self.slide_v_m_per_s = 0.0;
        }
        self.set_flag(TRUTH_HARD_STOP, at_stop);
    }

    fn step_part(
        &mut self,
        h: f64,
        (contact_on_part, contact_torque): (Vector2<f64>, f64),
        table_rate: f64,
        table_accel: f64,
    ) {
        let m = self.p.part_mass_kg;
        let weight = m * GRAVITY_M_PER_S2;
        let r = self.part_position_m;
        let perp = Vector2::new(-r.y, r.x);
        let surface_accel = surface_acceleration(r, table_rate, table_accel);

        if self.part_stuck {
            let mu_static = self.resting_mu_static();
            if self.can_stick(surface_accel, table_accel, (contact_on_part, contact_torque), mu_static) {
                let turn = (table_rate * h).sin_cos();
                self.part_position_m = rotated(r, turn);
                self.part_velocity_m_per_s =
                    Vector2::new(-self.part_position_m.y, self.part_position_m.x) * table_rate;
                if self.bristle.on() {
                    self.step_presliding(h, turn, contact_on_part - surface_accel * m);
                }
                self.part_spin_rad_per_s = table_rate;
                self.part_angle_rad += table_rate * h;
                return;
            }
            self.part_stuck = false;
            // It breaks loose on the force its bristle held it with.
            self.sliding_friction_n =
                self.bristle.on().then(|| self.bristle.spring_force_n(&self.presliding));
        }
        self.set_flag(
            TRUTH_PART_SLIPPING_UNPUSHED,
            contact_on_part.norm() == 0.0 && !self.in_contact_recently(),
        );

        let slip = self.part_velocity_m_per_s - perp * table_rate;
        let spin = self.part_spin_rad_per_s - table_rate;
        let (steady, torque) = if slip.norm() > 0.0 || spin != 0.0 {
            self.patch_friction(h, weight, (slip, spin), table_accel, contact_on_part.norm() != 0.0)
        } else {
            // Breaking loose from rest: friction opposes the force that tears the part away.
            let tearing = contact_on_part - surface_accel * m;
            (-tearing / tearing.norm().max(f64::MIN_POSITIVE) * self.resting_mu_static() * weight, 0.0)
        };
        let friction = self.bristle_friction(h, table_rate, slip.norm(), steady);
        self.part_velocity_m_per_s += (contact_on_part + friction) / m * h;
        self.part_spin_rad_per_s += (torque + contact_torque) / self.p.part_inertia_kg_m2 * h;
        self.part_position_m += self.part_velocity_m_per_s * h;
        self.part_angle_rad += self.part_spin_rad_per_s * h;

        // Karnopp band: slip below what one sub-step of static friction can change.
        let band = 2.0 * self.friction.mu_static * GRAVITY_M_PER_S2 * h;
        let r = self.part_position_m;
        let surface_velocity = Vector2::new(-r.y, r.x) * table_rate;
        let new_slip = self.part_velocity_m_per_s - surface_velocity;
        let new_spin = self.part_spin_rad_per_s - table_rate;
        let slip_stopped = new_slip.norm() < band || new_slip.dot(&slip) < 0.0;
        let spin_stopped = (new_spin * self.p.part_radius_m).abs() < band || new_spin * spin < 0.0;
        // The tip may still press on it (a push that has slowed to rest): the part sticks if
        // the friction holding it there needs, inertia less the contact force, is on the
        // limit surface; otherwise it would chatter about zero slip as long as the tip presses.
        let surface_accel_now = surface_acceleration(r, table_rate, table_accel);
        if slip_stopped
            && spin_stopped
            && self.can_stick(surface_accel_now, table_accel, (contact_on_part, contact_torque), {
                // Just come to rest: the map's static friction here, not yet aged.
                let table_frame = rotated(r, (-self.table_angle_rad).sin_cos());
                self.friction.mu_static * self.surface.map(table_frame).0
            })
        {
            self.part_stuck = true;
            self.come_to_rest();
            self.held_friction.release();
            // The bristle carries on the friction it slid on, and springs back from it.
            self.presliding = match self.sliding_friction_n {
                Some(friction_n) => self.bristle.holding(-friction_n),
                None => self.bristle.holding(contact_on_part - surface_accel_now * m),
            };
            self.part_velocity_m_per_s = surface_velocity;
            self.part_spin_rad_per_s = table_rate;
        }
        let lost = r.norm() > self.p.part_radius_m * 0.999; // centre past the edge of the probe's reach
        self.set_flag(TRUTH_PART_LOST, lost);
    }

    /// The stuck part gives way on its bristle under `load_n` (see [`crate::presliding`]): the
    /// bristle's root is the point of the table it stuck to, which the table carries on by
    /// `turn` (sine, cosine) this sub-step, and the bristle with it (the Coriolis term of a
    /// micrometre's deflection on the turning table is left out). Its rate adds to the
    /// surface's velocity.
    fn step_presliding(&mut self, h: f64, turn: (f64, f64), load_n: Vector2<f64>) {
        let now = Deflection {
            displacement_m: rotated(self.presliding.displacement_m, turn),
            rate_m_per_s: rotated(self.presliding.rate_m_per_s, turn),
        };
        let next = self.bristle.step(h, self.p.part_mass_kg, load_n, now);
        self.part_position_m += next.displacement_m - now.displacement_m;
        self.part_velocity_m_per_s += next.rate_m_per_s;
        self.presliding = next;
    }

    /// The friction on the sliding part: the bristle's, relaxed this sub-step toward the
    /// `steady` friction at `slip_speed` (see [`crate::presliding`]). The bristle turns with
    /// the table it stands on.
    fn bristle_friction(
        &mut self,
        h: f64,
        table_rate: f64,
        slip_speed: f64,
        steady: Vector2<f64>,
    ) -> Vector2<f64> {
        if !self.bristle.on() {
            return steady;
        }
        let now = self.sliding_friction_n.map_or(steady, |now| rotated(now, (table_rate * h).sin_cos()));
        let friction = self.bristle.sliding_force_n(h, slip_speed, steady, now);
        self.sliding_friction_n = Some(friction);
        friction
    }

    /// The patch's friction on the part slipping at `slip` with relative spin `spin`: the last
    /// evaluation while it holds (see [`crate::friction_hold`]), else a fresh one. Pushed by
    /// the tip, the slip changes within a few sub-steps: nothing is held.
    fn patch_friction(
        &mut self,
        h: f64,
        weight_n: f64,
        (slip, spin): (Vector2<f64>, f64),
        table_accel: f64,
        pushed: bool,
    ) -> (Vector2<f64>, f64) {
        if !pushed {
            if let Some(held) = self.held_friction.take(table_accel) {
                return held;
            }
        }
        let local = self.surface.local(
            self.part_position_m,
            self.p.part_radius_m,
            self.part_angle_rad,
            self.table_angle_rad,
        );
        let (force, torque) = self.patch.force_and_torque(&self.friction, weight_n, slip, spin, &local);
        if !pushed {
            let substeps = hold_substeps(
                slip.norm(),
                spin.abs() * self.p.part_radius_m,
                self.friction.stribeck_velocity_m_per_s,
                self.slip_change_bound_m_per_s2(force, torque, table_accel),
                h,
                self.p.friction_hold_max_substeps,
            );
            // This sub-step is the first of them.
            self.held_friction.hold(force, torque, table_accel, substeps - 1);
        }
        (force, torque)
    }

    /// A bound on how fast the slip and the spin's rim speed change together under this
    /// friction while the table keeps its acceleration: the slip is the part's velocity less
    /// the surface's under it, which changes with the table's acceleration and, as the part
    /// moves over the turning table, with its rate.
    fn slip_change_bound_m_per_s2(&self, force_n: Vector2<f64>, torque_n_m: f64, table_accel: f64) -> f64 {
        let table_accel = table_accel.abs();
        let slip = force_n.norm() / self.p.part_mass_kg
            + table_accel * self.part_position_m.norm()
            + self.table_rate_rad_per_s.abs() * self.part_velocity_m_per_s.norm();
        let rim = (torque_n_m.abs() / self.p.part_inertia_kg_m2 + table_accel) * self.p.part_radius_m;
        slip + rim
    }

    /// Whether static friction `mu_static` can hold the part on the table surface: the force
    /// and the torque that holding it needs, on the patch's limit surface together.
    fn can_stick(
        &self,
        surface_accel: Vector2<f64>,
        table_accel: f64,
        (contact_on_part, contact_torque): (Vector2<f64>, f64),
        mu_static: f64,
    ) -> bool {
        let weight = self.p.part_mass_kg * GRAVITY_M_PER_S2;
        let force_needed = surface_accel * self.p.part_mass_kg - contact_on_part;
        let torque_needed = self.p.part_inertia_kg_m2 * table_accel - contact_torque;
        limit_surface::holds(force_needed.norm(), torque_needed, mu_static, weight, self.p.part_radius_m)
    }

    fn in_contact_recently(&self) -> bool {
        self.in_contact || self.contacts > 0 && self.elapsed_s - self.contact_started_s < 1.0
    }

    /// The sensor sample at the current instant (see [`Sensors`]).
    pub fn sample(&mut self) -> SensorSample {
        let sensed = Sensed {
            time_ns: self.time_ns,
            slide_x_m: self.slide_x_m,
            table_angle_rad: self.table_angle_rad,
            part_centre_m: self.part_position_m,
            part_radius_m: self.p.part_radius_m,
            part_angle_rad: self.part_angle_rad,
        };
        let reading = self.sensors.read(&sensed, &mut self.rng);
        SensorSample {
            sequence: self.sequence,
            time_ns: self.time_ns,
            slide_encoder_counts: reading.slide_encoder_counts,
            table_encoder_counts: reading.table_encoder_counts,
            probe_runout_m: reading.probe_runout_m,
            slide_drive_force_n: self.period_drive_force_n,
            drive_flags: if self.drive.torque_on() { DRIVE_ENABLED } else { 0 }
                | if self.drive.faulted() { DRIVE_FAULT } else { 0 }
                | DRIVE_FORCE_REPORTED,
            drive_held_periods: self.drive.held_periods(),
            released_requests: 0, // the runner counts them
            last_released_request_id: 0,
            published_ns: 0,
            _reserved: 0,
        }
    }

    /// The runout a radial probe reads of the part now, without noise (see
    /// [`Sensors::runout_m`]).
    pub fn probe_runout_m(&self) -> f64 {
        self.sensors.runout_m(self.part_position_m, self.p.part_radius_m, self.part_angle_rad)
    }

    /// Where the tip's foremost point really is: the encoder's position plus the calibration
    /// error.
    fn tip_m(&self) -> Vector2<f64> {
        Vector2::new(self.slide_x_m + self.p.tip_position_error_m, 0.0)
    }

    /// The centre of the tip's ball, behind its foremost point by its radius (a pad's: that
    /// point).
    fn tip_centre_m(&self) -> Vector2<f64> {
        self.tip_m() - Vector2::new(self.p.tip.radius_m, 0.0)
    }
}

/// The law form of `tip`'s contact.
fn contact_form(tip: &TrueTip) -> ContactForm {
    if tip.radius_m > 0.0 {
        ContactForm::Hertz
    } else {
        ContactForm::Linear
    }
}

#[cfg(test)]
mod tests;
