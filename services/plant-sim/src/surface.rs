//! What a real table surface and a real part add to the friction law: the law is
//! [`crate::friction::FrictionLaw`] everywhere, but
//!
//! - **a friction map**: the coefficient varies over the table, `μ·m(p)`, m a smooth field
//!   of a few plane waves (wavelengths 80–300 mm, longer than any part, so across one part's
//!   patch it is its value and gradient at the centre), within ±`plant.friction_map_variation`;
//! - **a lay**: a ground surface resists slip across its grinding marks more than along
//!   them, by `plant.friction_lay_ratio` (the marks straight, along the table frame's
//!   `plant.friction_lay_angle_rad`; elliptic Coulomb friction of maximum dissipation,
//!   `F = −μN·S²u/|Su|`, S = diag(1/√ratio, √ratio) in the lay's frame, so the coefficients
//!   along and across have the isotropic one as their geometric mean);
//! - **a pressure centre off the part's centre**: a part's base is never flat, so its weight
//!   is not spread evenly; with a linear pressure `p ∝ 1 + 4(e·ρ)/R²` the centre of pressure is
//!   at e (`plant.pressure_centre_share` of R, fixed in the part, its direction drawn from the
//!   seed), and a sliding part feels a torque μ·N·e;
//! - **dwell**: static friction grows with the time the part has rested, `μs·(1 + g·ln(1 +
//!   t/τ))` (the contact ages, Rabinowicz; Dieterich), `g` = `plant.static_friction_dwell_gain`,
//!   τ = `plant.static_friction_dwell_time_s`.

use core::f64::consts::TAU;

use cell_shared::config::CellConfig;
use nalgebra::Vector2;

use crate::plant::rotated;
use crate::rng::Rng;

/// Plane waves of the friction map.
const MAP_WAVES: usize = 6;
const MAP_WAVELENGTHS_M: (f64, f64) = (0.08, 0.3);
/// Separate streams of the seed, so the map and the pressure centre leave every other draw
/// as it was.
const MAP_SEED: u64 = 0x6d61_7000;
const PRESSURE_SEED: u64 = 0x7072_6573;

/// One plane wave of the map: wave vector (rad/m) and phase.
#[derive(Debug, Clone, Copy)]
struct Wave {
    k_per_m: Vector2<f64>,
    phase_rad: f64,
}

/// The table's surface and the part's base, as the friction sees them.
#[derive(Debug, Clone)]
pub struct Surface {
    waves: [Wave; MAP_WAVES],
    /// Each wave's amplitude: the map's variation over the number of waves, so it never
    /// leaves ±variation.
    wave_amplitude: f64,
    /// The lay's direction in the table frame, and the slip's scale along and across it.
    lay_rad: f64,
    along: f64,
    across: f64,
    /// The pressure centre in the part's frame, as a share of its radius.
    pressure_centre: Vector2<f64>,
    dwell_gain: f64,
    dwell_time_s: f64,
}

/// The friction's local setting for one evaluation over the patch (world frame).
#[derive(Debug, Clone, Copy)]
pub struct LocalFriction {
    /// The map at the part's centre, and its gradient (1/m).
    pub scale: f64,
    pub gradient_per_m: Vector2<f64>,
    /// The lay's direction (unit) and the slip's scale along and across it.
    pub lay: Vector2<f64>,
    pub along: f64,
    pub across: f64,
    /// `4e/R²` (1/m): a patch point at ρ carries `1 + pressure·ρ` of its share of the weight.
    pub pressure_per_m: Vector2<f64>,
}

impl LocalFriction {
    /// Even pressure, the same friction everywhere and in every direction.
    pub const UNIFORM: LocalFriction = LocalFriction {
        scale: 1.0,
        gradient_per_m: Vector2::new(0.0, 0.0),
        lay: Vector2::new(1.0, 0.0),
        along: 1.0,
        across: 1.0,
        pressure_per_m: Vector2::new(0.0, 0.0),
    };

    /// The friction force per unit of `μ·N` at a point slipping at `slip` (not zero): minus
    /// the slip's direction for an even surface, turned toward the lay otherwise, scaled by
    /// the map at `rho` from the part's centre.
    pub fn unit_force(&self, rho: Vector2<f64>, slip: Vector2<f64>) -> Vector2<f64> {
        let map = self.scale + self.gradient_per_m.dot(&rho);
        let (u_along, u_across) = (slip.dot(&self.lay), self.lay.perp(&slip));
        let scaled = (self.along * u_along).hypot(self.across * u_across);
        let across_dir = Vector2::new(-self.lay.y, self.lay.x);
        -(self.lay * (self.along * self.along * u_along)
            + across_dir * (self.across * self.across * u_across))
            * (map / scaled)
    }
}

impl Surface {
    pub fn new(config: &CellConfig) -> Self {
        let pl = &config.plant;
        let mut rng = Rng::new(pl.seed ^ MAP_SEED);
        let waves = core::array::from_fn(|_| {
            let (lo, hi) = MAP_WAVELENGTHS_M;
            let wavelength_m = lo + (hi - lo) * rng.uniform();
            let direction = TAU * rng.uniform();
            Wave {
                k_per_m: Vector2::new(direction.cos(), direction.sin()) * (TAU / wavelength_m),
                phase_rad: TAU * rng.uniform(),
            }
        });
        let pressure_rad = TAU * Rng::new(pl.seed ^ PRESSURE_SEED).uniform();
        let root = pl.friction_lay_ratio.sqrt();
        Self {
            waves,
            wave_amplitude: pl.friction_map_variation / MAP_WAVES as f64,
            lay_rad: pl.friction_lay_angle_rad,
            along: 1.0 / root,
            across: root,
            pressure_centre: Vector2::new(pressure_rad.cos(), pressure_rad.sin()) * pl.pressure_centre_share,
            dwell_gain: pl.static_friction_dwell_gain,
            dwell_time_s: pl.static_friction_dwell_time_s,
        }
    }

    /// The map's factor at `table_m` (table frame) and its gradient there (table frame, 1/m).
    pub fn map(&self, table_m: Vector2<f64>) -> (f64, Vector2<f64>) {
        let (mut value, mut gradient) = (1.0, Vector2::zeros());
        for w in &self.waves {
            let (s, c) = (w.k_per_m.dot(&table_m) + w.phase_rad).sin_cos();
            value += self.wave_amplitude * c;
            gradient -= w.k_per_m * (self.wave_amplitude * s);
        }
        (value, gradient)
    }

    /// The friction's setting for a part of `radius_m` at `centre_m` (world) turned by
    /// `part_rad`, on the table turned by `table_rad`.
    pub fn local(
        &self,
        centre_m: Vector2<f64>,
        radius_m: f64,
        part_rad: f64,
        table_rad: f64,
    ) -> LocalFriction {
        let turn = |v: Vector2<f64>, rad: f64| rotated(v, rad.sin_cos());
        let (scale, gradient_table) = self.map(turn(centre_m, -table_rad));
        let lay_rad = self.lay_rad + table_rad;
        LocalFriction {
            scale,
            gradient_per_m: turn(gradient_table, table_rad),
            lay: Vector2::new(lay_rad.cos(), lay_rad.sin()),
            along: self.along,
            across: self.across,
            pressure_per_m: turn(self.pressure_centre, part_rad) * (4.0 / radius_m),
        }
    }

    /// Static friction's factor after the part has rested `rest_s`.
    pub fn dwell_factor(&self, rest_s: f64) -> f64 {
        1.0 + self.dwell_gain * (rest_s.max(0.0) / self.dwell_time_s).ln_1p()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::friction::{FrictionLaw, Patch};

    fn surface(set: &[&str]) -> Surface {
        let overrides: Vec<String> = set.iter().map(|s| s.to_string()).collect();
        Surface::new(&CellConfig::from_toml_with_overrides("", &overrides).unwrap())
    }

    fn coulomb(mu: f64) -> FrictionLaw {
        FrictionLaw { mu_kinetic: mu, mu_static: mu, stribeck_velocity_m_per_s: 1e-9, viscous_n_s_per_m: 0.0 }
    }

    #[test]
    fn the_map_stays_within_its_variation_and_its_gradient_is_its_slope() {
        let s = surface(&["plant.friction_map_variation=0.15"]);
        let (mut lo, mut hi) = (f64::MAX, f64::MIN);
        for i in 0..100 {
            for j in 0..100 {
                let p = Vector2::new(i as f64 * 2e-3 - 0.1, j as f64 * 2e-3 - 0.1);
                let (m, g) = s.map(p);
                (lo, hi) = (lo.min(m), hi.max(m));
                let step = Vector2::new(1e-6, 0.0);
                let slope = (s.map(p + step).0 - s.map(p - step).0) / 2e-6;
                assert!((slope - g.x).abs() < 1e-6, "{slope} vs {}", g.x);
            }
        }
        assert!(lo >= 0.85 && hi <= 1.15 && hi - lo > 0.1, "{lo}..{hi}");
    }

    #[test]
    fn across_the_lay_friction_is_higher_by_the_ratio() {
        // Ratio 1.3 along x: μ/√1.3 along, μ·√1.3 across, and an oblique slip is pushed
        // toward the lay (the force leans off the slip's line).
        let s = surface(&[
            "plant.friction_lay_ratio=1.3",
            "plant.friction_lay_angle_rad=0.0",
            "plant.friction_map_variation=0.0",
        ]);
        let local = s.local(Vector2::zeros(), 0.03, 0.0, 0.0);
        let along = local.unit_force(Vector2::zeros(), Vector2::new(1.0, 0.0));
        let across = local.unit_force(Vector2::zeros(), Vector2::new(0.0, 1.0));
        assert!((along.x + 1.0 / 1.3f64.sqrt()).abs() < 1e-12 && along.y.abs() < 1e-12, "{along:?}");
        assert!((across.y + 1.3f64.sqrt()).abs() < 1e-12, "{across:?}");
        let oblique = local.unit_force(Vector2::zeros(), Vector2::new(1.0, 1.0));
        assert!(oblique.y.abs() > 1.2 * oblique.x.abs(), "{oblique:?}");
        // Turning the table turns the lay with it.
        let turned = s.local(Vector2::zeros(), 0.03, 0.0, core::f64::consts::FRAC_PI_2);
        let f = turned.unit_force(Vector2::zeros(), Vector2::new(0.0, 1.0));
        assert!((f.y + 1.0 / 1.3f64.sqrt()).abs() < 1e-12, "{f:?}");
    }

    #[test]
    fn a_pressure_centre_off_the_centre_gives_a_sliding_part_a_torque_mu_n_e() {
        // e = 0.1 R across the slide: torque μ·N·e about the centre (sign: e × F).
        let s = surface(&[
            "plant.pressure_centre_share=0.1",
            "plant.friction_map_variation=0.0",
            "plant.friction_lay_ratio=1.0",
        ]);
        let (r, n, mu) = (0.03, 10.0, 0.2);
        let mut local = s.local(Vector2::zeros(), r, 0.0, 0.0);
        local.pressure_per_m = Vector2::new(0.0, 4.0 * 0.1 / r); // e along +y
        let patch = Patch::new(r, 24, 48);
        let (f, t) = patch.force_and_torque(&coulomb(mu), n, Vector2::new(0.1, 0.0), 0.0, &local);
        assert!((f.x + mu * n).abs() < 1e-9 * n, "{f:?}");
        let expected = 0.1 * r * mu * n; // e_y · (−F_x) = +μNe
        assert!((t - expected).abs() < 0.01 * expected, "{t} vs {expected}");
    }

    #[test]
    fn static_friction_grows_with_the_log_of_the_rest() {
        let s =
            surface(&["plant.static_friction_dwell_gain=0.02", "plant.static_friction_dwell_time_s=0.01"]);
        assert_eq!(s.dwell_factor(0.0), 1.0);
        let (a, b) = (s.dwell_factor(1.0), s.dwell_factor(10.0));
        assert!((a - (1.0 + 0.02 * 101f64.ln())).abs() < 1e-12, "{a}");
        // Each decade adds g·ln 10 once the rest is long against τ.
        assert!(((b - a) - 0.02 * 10f64.ln()).abs() < 1e-3, "{}", b - a);
    }
}
