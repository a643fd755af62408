//! Rigid-body world of the cell, integrated with semi-implicit Euler at `plant.substeps`
//! sub-steps per servo period (fine enough to resolve the tip/part contact).
//!
//! Frames: the world frame has its origin on the table axis, +x along the slide's push.
//! The slide's tip is a point on the x axis at `slide_x_m`, approaching from negative x.
//! Friction acts on the slip between the part and the table surface under it, so a part
//! on a turning table is carried along (stick) until a force above μs·W breaks it loose.

use cell_shared::config::CellConfig;
use cell_shared::geometry::Encoders;
use cell_shared::messages::{GroundTruth, SensorSample, DRIVE_ENABLED};
use nalgebra::Vector2;

use crate::contact::ContactLaw;
use crate::rng::Rng;

const GRAVITY_M_PER_S2: f64 = 9.80665;
/// Below this slip speed a slipping part may re-stick.
const STICK_SPEED_M_PER_S: f64 = 1e-7;

/// What the drives receive for one period.
#[derive(Debug, Clone, Copy, Default)]
pub struct PlantInputs {
    pub slide_force_n: f64,
    pub table_velocity_rad_per_s: f64,
    /// Torque on. False: the slide coasts against its own friction, the table holds speed 0.
    pub enabled: bool,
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
    table_max_velocity_rad_per_s: f64,
    table_max_acceleration_rad_per_s2: f64,
    part_mass_kg: f64,
    part_radius_m: f64,
    mu_kinetic: f64,
    mu_static: f64,
    probe_noise_m: f64,
    probe_direction: Vector2<f64>,
}

/// The simulated cell.
#[derive(Debug, Clone)]
pub struct Plant {
    p: Params,
    contact: ContactLaw,
    encoders: Encoders,
    rng: Rng,
    time_ns: u64,
    sequence: u64,
    slide_x_m: f64,
    slide_v_m_per_s: f64,
    table_angle_rad: f64,
    table_rate_rad_per_s: f64,
    part_position_m: Vector2<f64>,
    part_velocity_m_per_s: Vector2<f64>,
    part_stuck: bool,
    contact_force_n: f64,
    in_contact: bool,
    contacts: u64,
    drive_enabled: bool,
}

impl Plant {
    pub fn new(config: &CellConfig) -> Self {
        let a = &config.axes;
        let pl = &config.plant;
        let part_mass = config.part.mass_kg;
        let reduced_mass = a.slide_mass_kg * part_mass / (a.slide_mass_kg + part_mass);
        let period_s = config.servo_period_s();
        let angle = pl.initial_angle_rad;
        Self {
            p: Params {
                period_s,
                period_ns: (period_s * 1e9).round() as u64,
                substeps: pl.substeps,
                slide_mass_kg: a.slide_mass_kg,
                slide_max_force_n: a.slide_max_force_n,
                slide_friction_n: pl.slide_friction_n,
                slide_viscous_n_s_per_m: pl.slide_viscous_n_s_per_m,
                table_max_velocity_rad_per_s: a.table_max_velocity_rad_per_s,
                table_max_acceleration_rad_per_s2: a.table_max_acceleration_rad_per_s2,
                part_mass_kg: part_mass,
                part_radius_m: config.part.radius_m,
                mu_kinetic: pl.friction_kinetic,
                mu_static: pl.friction_static,
                probe_noise_m: pl.probe_noise_m,
                probe_direction: Vector2::new(a.probe_angle_rad.cos(), a.probe_angle_rad.sin()),
            },
            contact: ContactLaw::tuned(pl.contact_stiffness_n_per_m, reduced_mass, pl.restitution),
            encoders: Encoders::new(a),
            rng: Rng::new(pl.seed),
            time_ns: 0,
            sequence: 0,
            slide_x_m: a.slide_home_m,
            slide_v_m_per_s: 0.0,
            table_angle_rad: 0.0,
            table_rate_rad_per_s: 0.0,
            part_position_m: Vector2::new(angle.cos(), angle.sin()) * pl.initial_offset_m,
            part_velocity_m_per_s: Vector2::zeros(),
            part_stuck: true,
            contact_force_n: 0.0,
            in_contact: false,
            contacts: 0,
            drive_enabled: false,
        }
    }

    /// Advances one servo period under constant drive inputs.
    pub fn step_period(&mut self, input: &PlantInputs) {
        self.drive_enabled =
            input.enabled && input.slide_force_n.is_finite() && input.table_velocity_rad_per_s.is_finite();
        let force = if self.drive_enabled {
            input.slide_force_n.clamp(-self.p.slide_max_force_n, self.p.slide_max_force_n)
        } else {
            0.0
        };
        let table_target = if self.drive_enabled {
            input
                .table_velocity_rad_per_s
                .clamp(-self.p.table_max_velocity_rad_per_s, self.p.table_max_velocity_rad_per_s)
        } else {
            0.0
        };
        let h = self.p.period_s / self.p.substeps as f64;
        for _ in 0..self.p.substeps {
            self.substep(h, force, table_target);
        }
        self.time_ns += self.p.period_ns;
        self.sequence += 1;
    }

    fn substep(&mut self, h: f64, motor_force_n: f64, table_target_rad_per_s: f64) {
        // Table: a velocity-mode drive with an acceleration limit.
        let max_dw = self.p.table_max_acceleration_rad_per_s2 * h;
        let dw = (table_target_rad_per_s - self.table_rate_rad_per_s).clamp(-max_dw, max_dw);
        let table_accel = dw / h;
        self.table_rate_rad_per_s += dw;
        let table_rate = self.table_rate_rad_per_s;

        // Contact: point tip on the x axis against the part's circular edge.
        let tip = Vector2::new(self.slide_x_m, 0.0);
        let to_centre = self.part_position_m - tip;
        let distance = to_centre.norm();
        let normal = if distance > 0.0 { to_centre / distance } else { Vector2::x() };
        let penetration = self.p.part_radius_m - distance;
        let tip_velocity = Vector2::new(self.slide_v_m_per_s, 0.0);
        let penetration_rate = (tip_velocity - self.part_velocity_m_per_s).dot(&normal);
        let contact_n = self.contact.force_n(penetration, penetration_rate);
        if contact_n > 0.0 && !self.in_contact {
            self.contacts += 1;
        }
        self.in_contact = contact_n > 0.0;
        self.contact_force_n = contact_n;
        let contact_on_part = normal * contact_n;

        self.step_slide(h, motor_force_n - contact_on_part.x);
        self.step_part(h, contact_on_part, table_rate, table_accel);
        self.table_angle_rad += table_rate * h;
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
    }

    fn step_part(&mut self, h: f64, contact_on_part: Vector2<f64>, table_rate: f64, table_accel: f64) {
        let m = self.p.part_mass_kg;
        let weight = m * GRAVITY_M_PER_S2;
        let r = self.part_position_m;
        let perp = Vector2::new(-r.y, r.x);
        // Acceleration of the table surface under the part's centre.
        let surface_accel = -r * table_rate * table_rate + perp * table_accel;

        if self.part_stuck {
            let friction_needed = surface_accel * m - contact_on_part;
            if friction_needed.norm() <= self.p.mu_static * weight {
                let (s, c) = (table_rate * h).sin_cos();
                self.part_position_m = Vector2::new(c * r.x - s * r.y, s * r.x + c * r.y);
                self.part_velocity_m_per_s =
                    Vector2::new(-self.part_position_m.y, self.part_position_m.x) * table_rate;
                return;
            }
            self.part_stuck = false;
        }

        let surface_velocity = perp * table_rate;
        let slip = self.part_velocity_m_per_s - surface_velocity;
        let slip_speed = slip.norm();
        let slip_direction = if slip_speed > 0.0 {
            slip / slip_speed
        } else {
            // Breaking loose: friction opposes the force that tears the part from the table.
            let tearing = contact_on_part - surface_accel * m;
            tearing / tearing.norm().max(f64::MIN_POSITIVE)
        };
        let friction = -slip_direction * self.p.mu_kinetic * weight;
        self.part_velocity_m_per_s += (contact_on_part + friction) / m * h;
        self.part_position_m += self.part_velocity_m_per_s * h;

        let r = self.part_position_m;
        let surface_velocity = Vector2::new(-r.y, r.x) * table_rate;
        let new_slip = self.part_velocity_m_per_s - surface_velocity;
        let reversed = new_slip.dot(&slip) <= 0.0 || new_slip.norm() < STICK_SPEED_M_PER_S;
        if reversed && contact_on_part.norm() == 0.0 {
            let friction_needed = (-r * table_rate * table_rate + Vector2::new(-r.y, r.x) * table_accel) * m;
            if friction_needed.norm() <= self.p.mu_static * weight {
                self.part_stuck = true;
                self.part_velocity_m_per_s = surface_velocity;
            }
        }
    }

    /// The sensor sample at the current instant (encoders quantised, probe with noise).
    pub fn sample(&mut self) -> SensorSample {
        SensorSample {
            sequence: self.sequence,
            time_ns: self.time_ns,
            slide_encoder_counts: self.encoders.slide_counts(self.slide_x_m),
            table_encoder_counts: self.encoders.table_counts(self.table_angle_rad),
            probe_runout_m: self.probe_runout_m() + self.p.probe_noise_m * self.rng.normal(),
            drive_flags: if self.drive_enabled { DRIVE_ENABLED } else { 0 },
            _reserved: 0,
        }
    }

    /// Distance from the table axis to the part's edge along the probe's line, minus the
    /// radius: the runout a radial probe reads. Its first harmonic over a revolution is
    /// exactly the offset (the square-root term holds only even harmonics).
    pub fn probe_runout_m(&self) -> f64 {
        let c = self.part_position_m;
        let along = c.dot(&self.p.probe_direction);
        let radius = self.p.part_radius_m;
        let disc = radius * radius - c.norm_squared() + along * along;
        if disc < 0.0 {
            return f64::NAN; // the probe's line misses the part
        }
        along + disc.sqrt() - radius
    }

    pub fn ground_truth(&self) -> GroundTruth {
        GroundTruth {
            time_ns: self.time_ns,
            sequence: self.sequence,
            part_x_m: self.part_position_m.x,
            part_y_m: self.part_position_m.y,
            part_speed_m_per_s: self.part_velocity_m_per_s.norm(),
            slide_position_m: self.slide_x_m,
            slide_velocity_m_per_s: self.slide_v_m_per_s,
            table_angle_rad: self.table_angle_rad,
            contact_force_n: self.contact_force_n,
            contacts: self.contacts,
        }
    }

    pub fn time_ns(&self) -> u64 {
        self.time_ns
    }

    pub fn contacts(&self) -> u64 {
        self.contacts
    }

    pub fn part_stuck(&self) -> bool {
        self.part_stuck
    }

    /// Test and scenario hook: places the slide (tip) at a position with a velocity.
    pub fn set_slide(&mut self, position_m: f64, velocity_m_per_s: f64) {
        self.slide_x_m = position_m;
        self.slide_v_m_per_s = velocity_m_per_s;
    }

    /// Test and scenario hook: gives the part a velocity in the world frame.
    pub fn set_part_velocity(&mut self, velocity_m_per_s: Vector2<f64>) {
        self.part_velocity_m_per_s = velocity_m_per_s;
        self.part_stuck = velocity_m_per_s.norm() == 0.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config(set: &[&str]) -> CellConfig {
        let overrides: Vec<String> = set.iter().map(|s| s.to_string()).collect();
        CellConfig::from_toml_with_overrides("", &overrides).unwrap()
    }

    fn coast() -> PlantInputs {
        PlantInputs { slide_force_n: 0.0, table_velocity_rad_per_s: 0.0, enabled: true }
    }

    /// Paper's free impact: 5.07 kg slide at 139 mm/s on a resting 0.8 kg part, ε 0.85.
    fn free_impact(speed_m_per_s: f64) -> (f64, f64) {
        let mut c = config(&[
            "plant.friction_kinetic=0.0",
            "plant.friction_static=0.0",
            "plant.slide_friction_n=0.0",
            "plant.slide_viscous_n_s_per_m=0.0",
            "plant.initial_angle_rad=3.141592653589793",
        ]);
        c.plant.initial_offset_m = 0.040;
        let mut plant = Plant::new(&c);
        // Tip 0.05 mm before the part's edge at x = -0.070.
        plant.set_slide(-0.07005, speed_m_per_s);
        for _ in 0..50 {
            plant.step_period(&coast());
        }
        assert_eq!(plant.contacts(), 1);
        let truth = plant.ground_truth();
        (truth.slide_velocity_m_per_s, truth.part_speed_m_per_s)
    }

    #[test]
    fn free_impact_matches_paper() {
        let (slide, part) = free_impact(0.139);
        assert!((part - 0.222).abs() < 0.002, "part {part}");
        assert!((slide - 0.104).abs() < 0.002, "slide {slide}");
    }

    #[test]
    fn restitution_holds_across_speeds() {
        for v in [0.010, 0.050, 0.139] {
            let (slide, part) = free_impact(v);
            let e = (part - slide) / v;
            assert!((e - 0.85).abs() < 0.01, "v {v}: e {e}");
        }
    }

    #[test]
    fn coulomb_free_slide_matches_analytic() {
        // v0 = 0.1 m/s, μk 0.14: d = v²/(2μg) = 3.641 mm in t = v/(μg) = 72.8 ms.
        let c = config(&["plant.initial_offset_m=0.0"]);
        let mut plant = Plant::new(&c);
        plant.set_part_velocity(Vector2::new(0.1, 0.0));
        let mut stop_time_s = None;
        for k in 0..200 {
            plant.step_period(&coast());
            if stop_time_s.is_none() && plant.part_stuck() {
                stop_time_s = Some((k + 1) as f64 * c.servo_period_s());
            }
        }
        let d = plant.ground_truth().part_x_m;
        let expected_d = 0.1f64.powi(2) / (2.0 * 0.14 * GRAVITY_M_PER_S2);
        assert!((d - expected_d).abs() / expected_d < 0.005, "d {d} vs {expected_d}");
        let t = stop_time_s.expect("part stopped");
        let expected_t = 0.1 / (0.14 * GRAVITY_M_PER_S2);
        assert!((t - expected_t).abs() / expected_t < 0.015, "t {t} vs {expected_t}");
    }

    #[test]
    fn resting_part_turns_with_the_table() {
        let c = config(&["plant.probe_noise_m=0.0"]);
        let mut plant = Plant::new(&c);
        let start = plant.ground_truth();
        for _ in 0..2000 {
            plant.step_period(&PlantInputs {
                slide_force_n: 0.0,
                table_velocity_rad_per_s: 1.0,
                enabled: true,
            });
        }
        let end = plant.ground_truth();
        assert!(plant.part_stuck());
        assert!((start.offset_m() - end.offset_m()).abs() < 1e-9, "offset changed");
        let turned = end.part_y_m.atan2(end.part_x_m) - start.part_y_m.atan2(start.part_x_m);
        assert!((cell_shared::geometry::wrap_pi(turned - end.table_angle_rad)).abs() < 1e-6);
    }

    #[test]
    fn probe_reads_offset_along_its_line() {
        let c = config(&["plant.probe_noise_m=0.0", "plant.initial_angle_rad=1.5707963267948966"]);
        let plant = Plant::new(&c);
        // Part centred 20 mm along +y, probe on +y: runout = +20 mm exactly.
        assert!((plant.probe_runout_m() - 0.020).abs() < 1e-12);
    }

    #[test]
    fn encoder_quantises_to_50_nm() {
        let c = config(&[]);
        let mut plant = Plant::new(&c);
        plant.set_slide(-0.05000002, 0.0);
        assert_eq!(plant.sample().slide_encoder_counts, -1_000_000);
    }
}
