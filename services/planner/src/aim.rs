//! Where a part struck on a turning table comes to rest, and how to aim the strike so it
//! rests on the table's axis.
//!
//! The part rests on the table, turning with it, until a central impulse along the slide's
//! push adds a velocity to it. The impulse changes no spin, so the part's spin relative to
//! the table stays zero and the slip is the same at every point of the contact patch: the
//! friction is the pure translation friction [`StrikeModel::deceleration`]. In the table's
//! (rotating) frame the slip u then obeys
//!
//! ```text
//! du/dt = −2 ω ẑ×u + ω² r − a(|u|)·u/|u|,     dr/dt = u,
//! ```
//!
//! Coriolis turns the velocity (clockwise for a counter-clockwise table) without changing
//! its speed, and the centrifugal term pulls outward. A strike aimed straight at the axis
//! therefore curves to the right of its aim and lands beside the axis, by ≈ ω·v0³/(3a²) for
//! a slide under constant deceleration a. [`aim`] turns the strike and rescales its
//! distance until the predicted landing is on the axis (or, for a strike the slide's cap
//! keeps short, on the radial line through the part).
//!
//! Everything here is in the table frame and in SI units; the world direction of a strike
//! is its table-frame direction plus the table's angle at contact.

use cell_shared::geometry::GRAVITY_M_PER_S2;
use nalgebra::Vector2;

use cell_models::strike_model::StrikeModel;

/// Time steps a slide takes under the Coulomb friction alone: RK4 at this many steps is
/// accurate far below a nanometre, and a slide costs a few tens of microseconds.
const STEPS_PER_SLIDE: f64 = 800.0;
/// A slide that has not stopped after this many nominal slides never will (the
/// centrifugal pull beats the friction): it is cut off there.
const MAX_SLIDES: usize = 50;
/// Fixed-point iterations of [`aim`]; it converges by orders of magnitude per step and
/// stops early once the landing no longer improves.
const MAX_AIM_ITERATIONS: usize = 40;
/// A predicted landing this close to its target is as good as the model (the plant's own
/// resolution is tens of nanometres).
const LANDING_TOLERANCE_M: f64 = 1e-12;

/// Where a slide on the turning table ends (table frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TurningSlide {
    pub end_m: Vector2<f64>,
    pub duration_s: f64,
    /// Arc length of the path over the table.
    pub path_length_m: f64,
}

/// A strike aimed for the axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aim {
    /// Strike direction in the table frame, relative to the direction from the part to the
    /// axis (positive counter-clockwise).
    pub direction_offset_rad: f64,
    /// The straight free-slide distance to ask the strategy for.
    pub requested_distance_m: f64,
    /// The part velocity the strategy gives for that distance.
    pub part_velocity_m_per_s: f64,
    /// Where the part is predicted to stop (table frame).
    pub landing_m: Vector2<f64>,
    pub slide_duration_s: f64,
}

impl Aim {
    /// The strike's direction in the table frame for a part at `part_m` (add the table's
    /// angle at contact for the world direction).
    pub fn direction_table_frame_rad(&self, part_m: Vector2<f64>) -> f64 {
        radial_angle_rad(part_m) + self.direction_offset_rad
    }
}

/// Slide state: position, slip velocity, path length so far.
#[derive(Debug, Clone, Copy)]
struct State {
    r_m: Vector2<f64>,
    u_m_per_s: Vector2<f64>,
    path_m: f64,
}

/// The rates of [`State`] in the rotating frame.
fn rates(model: &StrikeModel, omega: f64, s: &State) -> State {
    let u = s.u_m_per_s;
    let speed = u.norm();
    let coriolis = Vector2::new(u.y, -u.x) * (2.0 * omega); // −2ω ẑ×u
    let centrifugal = s.r_m * (omega * omega);
    // The caller never steps across the stop, so the speed is positive here; a zero
    // guards the direction anyway.
    let friction = if speed > 0.0 { -u * (model.deceleration(speed) / speed) } else { Vector2::zeros() };
    State { r_m: u, u_m_per_s: coriolis + centrifugal + friction, path_m: speed }
}

fn advance(s: &State, d: &State, h: f64) -> State {
    State {
        r_m: s.r_m + d.r_m * h,
        u_m_per_s: s.u_m_per_s + d.u_m_per_s * h,
        path_m: s.path_m + d.path_m * h,
    }
}

fn rk4(model: &StrikeModel, omega: f64, s: &State, h: f64) -> State {
    let k1 = rates(model, omega, s);
    let k2 = rates(model, omega, &advance(s, &k1, 0.5 * h));
    let k3 = rates(model, omega, &advance(s, &k2, 0.5 * h));
    let k4 = rates(model, omega, &advance(s, &k3, h));
    State {
        r_m: s.r_m + (k1.r_m + (k2.r_m + k3.r_m) * 2.0 + k4.r_m) * (h / 6.0),
        u_m_per_s: s.u_m_per_s
            + (k1.u_m_per_s + (k2.u_m_per_s + k3.u_m_per_s) * 2.0 + k4.u_m_per_s) * (h / 6.0),
        path_m: s.path_m + (k1.path_m + 2.0 * (k2.path_m + k3.path_m) + k4.path_m) * (h / 6.0),
    }
}

/// Largest deceleration friction can give at any speed up to `speed`: the Stribeck term
/// falls and the viscous one grows with speed, so neither exceeds its end value.
fn deceleration_bound(model: &StrikeModel, speed: f64) -> f64 {
    GRAVITY_M_PER_S2 * model.friction_kinetic.max(model.friction_static)
        + (model.friction_viscous_n_s_per_m / model.part_mass_kg).max(0.0) * speed
}

/// The last bit of a slide, from speed `speed` to rest: too short for the Coriolis turn to
/// matter to more than a picometre, so it runs straight along the velocity with the
/// centrifugal pull's component along it. Returns (distance, duration).
fn stop_tail(model: &StrikeModel, speed: f64, centrifugal_along: f64) -> (f64, f64) {
    // Simpson over the speed: distance = ∫ v dv / a_eff(v), duration = ∫ dv / a_eff(v).
    const N: usize = 8;
    let h = speed / N as f64;
    let (mut distance, mut duration) = (0.0, 0.0);
    for i in 0..=N {
        let v = i as f64 * h;
        let weight = if i == 0 || i == N {
            1.0
        } else if i % 2 == 1 {
            4.0
        } else {
            2.0
        };
        // The ω²|r| < μs g assumption keeps this positive at the stop.
        let a = (model.deceleration(v) - centrifugal_along).max(f64::MIN_POSITIVE);
        distance += weight * v / a;
        duration += weight / a;
    }
    (distance * h / 3.0, duration * h / 3.0)
}

/// Slide of a part that starts at `start_m` with velocity `velocity_m_per_s` relative to a
/// table turning at `omega_rad_per_s` (both in the table frame), until friction stops it.
///
/// RK4 at a fixed step of 1/800 of the Coulomb slide's duration (so the landing changes
/// smoothly with the strike and [`aim`]'s iteration converges), until the speed is within
/// two steps of the stop; the rest, a few nanometres, is integrated over the speed. No
/// allocation.
pub fn slide_on_turning_table(
    model: &StrikeModel,
    omega_rad_per_s: f64,
    start_m: Vector2<f64>,
    velocity_m_per_s: Vector2<f64>,
) -> TurningSlide {
    let v0 = velocity_m_per_s.norm();
    let coulomb = GRAVITY_M_PER_S2 * model.friction_kinetic.min(model.friction_static);
    let reference = if coulomb > 0.0 { coulomb } else { model.deceleration(v0) };
    if v0 == 0.0 || reference.is_nan() || reference <= 0.0 {
        return TurningSlide { end_m: start_m, duration_s: 0.0, path_length_m: 0.0 };
    }
    let dt = v0 / reference / STEPS_PER_SLIDE;
    let omega2 = omega_rad_per_s * omega_rad_per_s;
    let mut s = State { r_m: start_m, u_m_per_s: velocity_m_per_s, path_m: 0.0 };
    let mut t = 0.0;
    let max_steps = MAX_SLIDES * STEPS_PER_SLIDE as usize;
    for _ in 0..max_steps {
        let speed = s.u_m_per_s.norm();
        // Within one step the speed falls by at most (a + ω²|r|)·dt; at twice that from
        // rest, the next step might reach the stop, where the direction u/|u| jumps.
        let fastest_fall = deceleration_bound(model, speed) + omega2 * s.r_m.norm();
        if speed <= 2.0 * fastest_fall * dt {
            let along = s.u_m_per_s / speed;
            let (distance, duration) = stop_tail(model, speed, omega2 * s.r_m.dot(&along));
            // The velocity turns at −2ω over the tail; its path's mean direction is the
            // one it has a third of the way through (exact for a constant deceleration).
            let (sin, cos) = (-2.0 / 3.0 * omega_rad_per_s * duration).sin_cos();
            let turned = Vector2::new(cos * along.x - sin * along.y, sin * along.x + cos * along.y);
            return TurningSlide {
                end_m: s.r_m + turned * distance,
                duration_s: t + duration,
                path_length_m: s.path_m + distance,
            };
        }
        s = rk4(model, omega_rad_per_s, &s, dt);
        t += dt;
    }
    TurningSlide { end_m: s.r_m, duration_s: t, path_length_m: s.path_m }
}

/// Direction from a part at `part_m` to the axis (0 for a part on the axis).
fn radial_angle_rad(part_m: Vector2<f64>) -> f64 {
    (-part_m.y).atan2(-part_m.x)
}

fn unit(angle_rad: f64) -> Vector2<f64> {
    let (sin, cos) = angle_rad.sin_cos();
    Vector2::new(cos, sin)
}

/// Angle in (−π, π].
fn wrap_rad(angle_rad: f64) -> f64 {
    let wrapped = angle_rad.rem_euclid(core::f64::consts::TAU);
    if wrapped > core::f64::consts::PI {
        wrapped - core::f64::consts::TAU
    } else {
        wrapped
    }
}

/// The strike at `offset_rad` from the radial direction with the strategy's velocity for
/// `distance_m`. On a still table the straight slide, exactly as the planner plans it.
fn strike(
    model: &StrikeModel,
    omega_rad_per_s: f64,
    part_m: Vector2<f64>,
    offset_rad: f64,
    v: f64,
) -> TurningSlide {
    let direction = unit(radial_angle_rad(part_m) + offset_rad);
    if omega_rad_per_s == 0.0 {
        let slide = slide_on_turning_table(model, 0.0, part_m, direction * v);
        let distance_m = model.slide_distance_stribeck(v);
        return TurningSlide { end_m: part_m + direction * distance_m, path_length_m: distance_m, ..slide };
    }
    slide_on_turning_table(model, omega_rad_per_s, part_m, direction * v)
}

/// The strike for a part at `part_m` (table frame) on a table turning at `omega_rad_per_s`,
/// aimed so the part comes to rest on the axis.
///
/// `part_velocity_for(distance_m, direction_offset_rad)` is the part velocity the strategy
/// gives for a straight free slide of `distance_m` struck that way (the strike's geometry
/// may change what a slide velocity gives), and whether the slide's cap (or a constant
/// strike) held it short of what the distance asks. Only the turning table's
/// effect is corrected: the target is where the strategy's own plan would land the part on
/// a still table (by this model), on the radial line — the axis for `adaptive`, whose plan
/// is this model's (short of it by the travel during the contact, which the strike adds
/// before the slide these paths follow: [`cell_models::contact_travel`]); a Coulomb-only strategy
/// keeps its own shortfall. A few fixed-point steps
/// turn the aim by the angle between the predicted travel and the radial direction, and
/// scale the requested distance by |target| / |travel| as long as the velocity follows the
/// distance; once it does not (capped, or constant) only the direction is corrected, onto
/// the radial line. On a still table: offset 0 and the straight plan.
pub fn aim(
    model: &StrikeModel,
    omega_rad_per_s: f64,
    part_m: Vector2<f64>,
    part_velocity_for: impl Fn(f64, f64) -> (f64, bool),
) -> Aim {
    let offset_m = part_m.norm();
    let mut plan = uncompensated(model, omega_rad_per_s, part_m, &part_velocity_for);
    if omega_rad_per_s == 0.0 || offset_m == 0.0 {
        return plan;
    }
    let radial = radial_angle_rad(part_m);
    let target_travel_m = model.slide_distance_stribeck(plan.part_velocity_m_per_s);
    let target_m = part_m + unit(radial) * target_travel_m;
    // The target point, or the radial line once the velocity no longer follows the
    // distance (capped, or a constant strike).
    let mut distance_follows = true;
    let miss_m = |plan: &Aim, distance_follows: bool| {
        if distance_follows {
            (plan.landing_m - target_m).norm()
        } else {
            unit(radial).perp(&plan.landing_m).abs()
        }
    };
    let mut best = plan;
    for _ in 0..MAX_AIM_ITERATIONS {
        let travel = plan.landing_m - part_m;
        let travel_m = travel.norm();
        if miss_m(&plan, distance_follows) <= LANDING_TOLERANCE_M || travel_m == 0.0 {
            break;
        }
        let offset_rad = plan.direction_offset_rad + wrap_rad(radial - travel.y.atan2(travel.x));
        let mut distance_m = plan.requested_distance_m;
        let mut v = part_velocity_for(distance_m, offset_rad).0;
        if distance_follows {
            let scaled_m = distance_m * target_travel_m / travel_m;
            match part_velocity_for(scaled_m, offset_rad) {
                // Capped (or constant): the distance is what it is, only the direction is
                // left to correct, onto the radial line.
                (_, true) => {
                    distance_follows = false;
                    best = plan;
                }
                (scaled_v, false) => (distance_m, v) = (scaled_m, scaled_v),
            }
        }
        let slide = strike(model, omega_rad_per_s, part_m, offset_rad, v);
        plan = Aim {
            direction_offset_rad: offset_rad,
            requested_distance_m: distance_m,
            part_velocity_m_per_s: v,
            landing_m: slide.end_m,
            slide_duration_s: slide.duration_s,
        };
        // Converged to rounding: a step no longer improves the landing.
        if miss_m(&plan, distance_follows) >= miss_m(&best, distance_follows) {
            break;
        }
        best = plan;
    }
    best
}

/// The same strike aimed straight at the axis (offset 0, the distance |P|), with where it
/// is predicted to land: what [`aim`] corrects.
pub fn uncompensated(
    model: &StrikeModel,
    omega_rad_per_s: f64,
    part_m: Vector2<f64>,
    part_velocity_for: impl Fn(f64, f64) -> (f64, bool),
) -> Aim {
    let distance_m = part_m.norm();
    let (v, _) = part_velocity_for(distance_m, 0.0);
    let slide = strike(model, omega_rad_per_s, part_m, 0.0, v);
    Aim {
        direction_offset_rad: 0.0,
        requested_distance_m: distance_m,
        part_velocity_m_per_s: v,
        landing_m: slide.end_m,
        slide_duration_s: slide.duration_s,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::strategy::strike_velocity;
    use cell_shared::config::CellConfig;
    use cell_shared::messages::Strategy;

    fn default_model() -> StrikeModel {
        StrikeModel::prior(&CellConfig::default())
    }

    /// Coulomb friction only: μk = μs = 0.14, no viscous term.
    fn coulomb_model() -> StrikeModel {
        StrikeModel { friction_static: 0.14, friction_viscous_n_s_per_m: 0.0, ..default_model() }
    }

    /// A strategy whose velocity always follows the distance, whatever the strike's way.
    fn free(v: impl Fn(f64) -> f64) -> impl Fn(f64, f64) -> (f64, bool) {
        move |d, _| (v(d), false)
    }

    /// Landing's distance to the right (negative) or left (positive) of the radial line
    /// from the part through the axis.
    fn sideways_m(part_m: Vector2<f64>, landing_m: Vector2<f64>) -> f64 {
        unit(radial_angle_rad(part_m)).perp(&landing_m)
    }

    #[test]
    fn a_still_table_gives_the_straight_stribeck_slide() {
        let m = default_model();
        for distance_m in [10e-6, 1e-3, 5e-3, 20e-3] {
            let v = m.part_velocity_for_stribeck(distance_m);
            let heading = 2.3_f64;
            let start = Vector2::new(0.004, -0.002);
            let slide = slide_on_turning_table(&m, 0.0, start, unit(heading) * v);
            let travel = slide.end_m - start;
            let expected = m.slide_distance_stribeck(v);
            assert!((travel.norm() - expected).abs() < 1e-3 * expected, "{distance_m}: {travel:?}");
            assert!((slide.path_length_m - expected).abs() < 1e-3 * expected);
            assert!(wrap_rad(travel.y.atan2(travel.x) - heading).abs() < 1e-9);
            // The Coulomb duration v0/(μk g) bounds it from above; viscous friction shortens it.
            assert!(slide.duration_s < v / (m.friction_kinetic * GRAVITY_M_PER_S2));
            assert!(slide.duration_s > 0.9 * v / (m.friction_kinetic * GRAVITY_M_PER_S2));
        }
        // And the aim on a still table is the straight plan.
        let part = Vector2::new(-0.003, 0.001);
        let plan = aim(&m, 0.0, part, free(|d| m.part_velocity_for_stribeck(d)));
        assert_eq!(plan.direction_offset_rad, 0.0);
        assert_eq!(plan.requested_distance_m, part.norm());
        assert_eq!(plan.part_velocity_m_per_s, m.part_velocity_for_stribeck(part.norm()));
        assert!(plan.landing_m.norm() < 1e-9, "{:?}", plan.landing_m);
    }

    #[test]
    fn a_straight_strike_misses_to_the_right_by_omega_v_cubed_over_three_a_squared() {
        // Coriolis −2ω ẑ×u turns the velocity clockwise on a counter-clockwise table: to the
        // right of the strike. Speed falls as v0 − a t while the direction turns at −2ω, so
        // the sideways travel is −∫ 2ω t (v0 − a t) dt = −ω v0³/(3a²) (26.6 µm here).
        let m = coulomb_model();
        let omega = 1.047;
        let a = m.friction_kinetic * GRAVITY_M_PER_S2;
        for part in [Vector2::new(-0.001, 0.0), Vector2::new(0.0006, 0.0008)] {
            let straight = uncompensated(&m, omega, part, free(|d| m.part_velocity_for_stribeck(d)));
            let v0 = straight.part_velocity_m_per_s;
            let expected = omega * v0.powi(3) / (3.0 * a * a);
            assert!((expected - 26.6e-6).abs() < 0.1e-6, "{expected}");
            let sideways = sideways_m(part, straight.landing_m);
            assert!(sideways < 0.0, "lands to the right: {sideways}");
            assert!((-sideways - expected).abs() < 0.1 * expected, "{sideways} vs {expected}");
            // Turning the other way mirrors it.
            let other = uncompensated(&m, -omega, part, free(|d| m.part_velocity_for_stribeck(d)));
            assert!((sideways_m(part, other.landing_m) + sideways).abs() < 1e-9);
        }
    }

    #[test]
    fn the_compensated_strike_lands_on_the_axis() {
        let m = default_model();
        for omega in [0.5, 1.0, 3.0, core::f64::consts::TAU] {
            for offset_m in [10e-6, 1e-3, 5e-3] {
                for angle in [0.0, 2.0] {
                    let part = unit(angle) * offset_m;
                    let plan = aim(&m, omega, part, free(|d| m.part_velocity_for_stribeck(d)));
                    let straight = uncompensated(&m, omega, part, free(|d| m.part_velocity_for_stribeck(d)));
                    assert!(
                        plan.landing_m.norm() < 0.01e-6,
                        "ω {omega}, {offset_m} m: lands {:?} (straight {:?})",
                        plan.landing_m,
                        straight.landing_m
                    );
                    // Aimed to the left of the axis, to curve back onto it.
                    assert!(plan.direction_offset_rad > 0.0);
                    assert!(plan.landing_m.norm() < straight.landing_m.norm());
                    assert_eq!(
                        plan.part_velocity_m_per_s,
                        m.part_velocity_for_stribeck(plan.requested_distance_m)
                    );
                }
            }
        }
    }

    #[test]
    fn a_capped_strike_lands_on_the_radial_line() {
        let m = default_model();
        let v_cap = m.part_velocity_from_slide(m.max_velocity_m_per_s);
        let capped = |d: f64, _| {
            let v = m.part_velocity_from_slide(strike_velocity(Strategy::Adaptive, &m, d, 0.0));
            (v, v >= v_cap)
        };
        let part = Vector2::new(-0.020, 0.0);
        let omega = core::f64::consts::PI;
        let plan = aim(&m, omega, part, capped);
        let straight = uncompensated(&m, omega, part, capped);
        assert_eq!(plan.part_velocity_m_per_s, v_cap);
        assert_eq!(plan.requested_distance_m, 0.020);
        assert!(sideways_m(part, plan.landing_m).abs() <= 1e-6, "{:?}", plan.landing_m);
        // Still short of the axis: the cap's slide is about 6.4 mm.
        assert!((10e-3..16e-3).contains(&plan.landing_m.norm()), "{:?}", plan.landing_m);
        // Aimed straight at 30 rpm it misses the radial line by about 1.3 mm, to the right.
        // (ω·v0³/(3a²) with Coulomb friction alone gives 1.31 mm; the viscous term and the
        // centrifugal pull shorten the slide, and the model says 1.04 mm.)
        let miss = sideways_m(part, straight.landing_m);
        assert!((miss + 1.3e-3).abs() < 0.3 * 1.3e-3, "{miss}");
    }

    #[test]
    fn a_constant_strike_is_only_turned() {
        let m = default_model();
        let part = Vector2::new(0.0, 0.003);
        let plan = aim(&m, 2.0, part, |_, _| (0.05, true));
        assert_eq!(plan.requested_distance_m, 0.003);
        assert_eq!(plan.part_velocity_m_per_s, 0.05);
        assert!(sideways_m(part, plan.landing_m).abs() < 1e-9, "{:?}", plan.landing_m);
    }
}
