//! How a strike on a turning table meets the part. The tip is a point on the slide's line
//! (world y = 0), so its impulse goes along the normal from the contact point through the
//! part's centre. To push the part in a direction other than straight at the axis (as the
//! aim for a curved path asks), the table must bring the part to the slide's line with its
//! centre off it, by the angle α: the normal then tilts, and the part, turning with the
//! table, moves along that normal toward or away from the tip at the contact.
//!
//! The world frame here is the one at contact, the part near −x: its centre at
//! P = −d·(cos α, sin α), the direction to the axis at angle α, the contact normal
//! n = (√(R² − P_y²), P_y)/R. The impulse's direction, relative to the direction to the
//! axis, is atan2(n) − α; the part's velocity along n before the contact is (ω ẑ × P)·n.
//! Newton's restitution along n with the slide moving in x only gives the part
//! u = k·(v_s n_x − (ω ẑ × P)·n) along n, k = (1 + ε)·m_s / (m_s + m_p n_x²) (eq. 13 with
//! the slide's mass seen along n; eq. 15 for an infinitely heavy slide: k = 1 + ε; the
//! model's impact with the part's mass m_p n_x² for a slide its drive holds,
//! [`cell_models::servo_impact`]).

use cell_shared::messages::Strategy;
use nalgebra::Vector2;

use cell_models::strike_model::StrikeModel;

/// Newton steps for α (it converges quadratically from the small-angle start).
const ALPHA_ITERATIONS: usize = 20;

/// One strike's contact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StrikeGeometry {
    /// How far past the slide's line the part's centre is at contact (counter-clockwise).
    pub alpha_rad: f64,
    /// The contact normal (world frame at contact).
    pub normal: Vector2<f64>,
    /// The part's velocity along the normal before the contact (negative: toward the tip).
    pub part_normal_velocity_m_per_s: f64,
    /// Where the tip touches the part (world x; the part's true size and the tip's
    /// calibration not counted).
    pub contact_m: f64,
}

impl StrikeGeometry {
    /// The contact that pushes a part `offset_m` from the axis (radius `radius_m`, the
    /// table at `omega_rad_per_s`) at `direction_offset_rad` from straight at the axis.
    pub fn for_direction(
        offset_m: f64,
        radius_m: f64,
        omega_rad_per_s: f64,
        direction_offset_rad: f64,
    ) -> Self {
        let (d, r) = (offset_m, radius_m);
        // δ(α) = −α − asin(d sin α / R), decreasing in α (d < R).
        let delta = |alpha: f64| -alpha - (d * alpha.sin() / r).clamp(-1.0, 1.0).asin();
        let slope = |alpha: f64| {
            let s = d * alpha.sin() / r;
            -1.0 - d * alpha.cos() / (r * (1.0 - s * s).max(1e-12).sqrt())
        };
        let mut alpha = -direction_offset_rad / (1.0 + d / r);
        for _ in 0..ALPHA_ITERATIONS {
            let step = (delta(alpha) - direction_offset_rad) / slope(alpha);
            alpha -= step;
            if step.abs() < 1e-15 {
                break;
            }
        }
        Self::at(d, r, omega_rad_per_s, alpha)
    }

    /// The contact with the part's centre `alpha_rad` past the slide's line.
    pub fn at(offset_m: f64, radius_m: f64, omega_rad_per_s: f64, alpha_rad: f64) -> Self {
        let (sin, cos) = alpha_rad.sin_cos();
        let centre = Vector2::new(-offset_m * cos, -offset_m * sin);
        let half_chord = (radius_m * radius_m - centre.y * centre.y).max(0.0).sqrt();
        let normal = Vector2::new(half_chord, centre.y) / radius_m;
        let part_velocity = Vector2::new(-centre.y, centre.x) * omega_rad_per_s;
        Self {
            alpha_rad,
            normal,
            part_normal_velocity_m_per_s: part_velocity.dot(&normal),
            contact_m: centre.x - half_chord,
        }
    }

    /// The impulse's direction relative to straight at the axis.
    pub fn direction_offset_rad(&self) -> f64 {
        self.normal.y.atan2(self.normal.x) - self.alpha_rad
    }

    /// Part speed a slide velocity gives, as `strategy` believes `model`.
    pub fn part_velocity_m_per_s(&self, strategy: Strategy, model: &StrikeModel, slide_m_per_s: f64) -> f64 {
        let approach = slide_m_per_s * self.normal.x - self.part_normal_velocity_m_per_s;
        gain(strategy, model, self.normal.x) * approach.max(0.0)
    }

    /// Slide velocity that gives the part `part_m_per_s` (inverse of the above).
    pub fn slide_velocity_m_per_s(&self, strategy: Strategy, model: &StrikeModel, part_m_per_s: f64) -> f64 {
        (part_m_per_s / gain(strategy, model, self.normal.x) + self.part_normal_velocity_m_per_s)
            / self.normal.x
    }

    /// The slide's velocities before and after this contact as a head-on strike on a part at
    /// rest would have measured them (its normal approach, relative to the part): what the
    /// identifier's head-on impact model reads.
    pub fn head_on_velocities(&self, before_m_per_s: f64, after_m_per_s: f64) -> (f64, f64) {
        let relative = |v: f64| v * self.normal.x - self.part_normal_velocity_m_per_s;
        (relative(before_m_per_s), relative(after_m_per_s))
    }
}

/// Part speed per unit of normal approach speed (see the module's formula).
/// The slide moves along x only, so along the normal the part weighs m_p·n_x² against it.
fn gain(strategy: Strategy, model: &StrikeModel, normal_x: f64) -> f64 {
    let e = 1.0 + model.restitution;
    let seen_part_mass_kg = model.part_mass_kg * normal_x * normal_x;
    match strategy {
        Strategy::EnergyEq15 => e,
        Strategy::EnergyEq13 => e * model.slide_mass_kg / (model.slide_mass_kg + seen_part_mass_kg),
        _ => StrikeModel { part_mass_kg: seen_part_mass_kg, ..*model }.impact().part_speed_gain,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cell_shared::config::CellConfig;

    #[test]
    fn straight_at_the_axis_is_the_head_on_strike_of_the_paper() {
        let model = StrikeModel::prior(&CellConfig::default());
        let g = StrikeGeometry::for_direction(0.020, 0.030, 6.0, 0.0);
        assert_eq!(g.alpha_rad, 0.0);
        assert_eq!(g.normal, Vector2::new(1.0, 0.0));
        assert!(g.part_normal_velocity_m_per_s.abs() < 1e-15);
        assert!((g.contact_m + 0.050).abs() < 1e-15);
        // Eq. 13 and its inverse.
        let v = 0.05;
        let vp = g.part_velocity_m_per_s(Strategy::Adaptive, &model, v);
        assert!((vp - model.part_velocity_from_slide(v)).abs() < 1e-15);
        assert!((g.slide_velocity_m_per_s(Strategy::Adaptive, &model, vp) - v).abs() < 1e-15);
        assert!((g.part_velocity_m_per_s(Strategy::EnergyEq15, &model, v) - v * 1.85).abs() < 1e-15);
    }

    #[test]
    fn a_turned_strike_tilts_the_normal_and_meets_a_part_moving_along_it() {
        let (d, r, omega) = (0.020, 0.030, 6.0);
        for delta in [-0.3, -0.05, 0.05, 0.3] {
            let g = StrikeGeometry::for_direction(d, r, omega, delta);
            assert!((g.direction_offset_rad() - delta).abs() < 1e-12, "{delta}: {g:?}");
            // The part's centre sits on the far side of the slide's line from the way the
            // impulse turns, by less than the impulse turns (the normal tilts with it).
            assert!(g.alpha_rad * delta < 0.0 && g.alpha_rad.abs() < delta.abs(), "{g:?}");
            // Small angles: α ≈ −δ / (1 + d/R).
            assert!((g.alpha_rad + delta / (1.0 + d / r)).abs() < 0.02 * delta.abs(), "{g:?}");
            // The tip meets the edge on the slide's line: |contact − centre| = R.
            let centre = Vector2::new(-d * g.alpha_rad.cos(), -d * g.alpha_rad.sin());
            assert!(((Vector2::new(g.contact_m, 0.0) - centre).norm() - r).abs() < 1e-15);
            // Turning counter-clockwise, a part before the line (α < 0) comes toward the tip.
            let toward = g.part_normal_velocity_m_per_s < 0.0;
            assert_eq!(toward, g.alpha_rad < 0.0, "{g:?}");
            // ω d sin(α − β): the part's speed along the normal.
            let beta = g.normal.y.atan2(g.normal.x);
            assert!((g.part_normal_velocity_m_per_s - omega * d * (g.alpha_rad - beta).sin()).abs() < 1e-15);
        }
    }

    #[test]
    fn the_slide_velocity_makes_up_for_the_parts_approach() {
        let model = StrikeModel::prior(&CellConfig::default());
        let g = StrikeGeometry::for_direction(0.005, 0.030, 6.0, 0.3);
        let vp = 0.12;
        let v = g.slide_velocity_m_per_s(Strategy::Adaptive, &model, vp);
        assert!((g.part_velocity_m_per_s(Strategy::Adaptive, &model, v) - vp).abs() < 1e-15);
        // Seen head-on: the approach relative to the part, which eq. 13 turns into vp.
        let (before, _) = g.head_on_velocities(v, 0.0);
        let head_on = model.slide_mass_kg * (1.0 + model.restitution)
            / (model.slide_mass_kg + model.part_mass_kg * g.normal.x * g.normal.x);
        assert!((before * head_on - vp).abs() < 1e-12);
    }
}
