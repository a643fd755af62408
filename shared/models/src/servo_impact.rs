//! The impact of the tip on a part at rest when the slide's drive holds its velocity: how
//! fast the part leaves, and how heavy the slide acts in the contact.
//!
//! A free slide gives the part eq. 13's speed, (1 + ε)·m_s/(m_s + m_p) of its own. The
//! paper's servo "allows the slider to act as a very large free impact mass": its drive's
//! velocity loop (`axes.slide_servo_gain_n_s_per_m`, a drive setting) pushes back against the
//! slide's loss, g·(v − v_s), while the contact lasts. With the contact the simulator's (and
//! [`crate::contact_travel`]'s) linear spring k and damper c tuned to the restitution ε with
//! the free pair's reduced mass, clamped at zero force:
//!
//! ```text
//! m_s·v_s' = −F + g·(v − v_s),   m_p·v_p' = F,   F = max(0, k·δ + c·δ'),   δ' = v_s − v_p,
//! ```
//!
//! from δ = 0, v_s = v, v_p = 0 until F comes back to zero. It is linear and homogeneous in
//! the strike velocity v, so the part's speed is a fixed gain G of it whatever v is; it is
//! integrated once per model (fourth-order Runge–Kutta, 400 steps over the free contact's
//! duration, shorter where the loop's time constant m_s/g is), against the closed form at
//! g = 0. With the defaults (5.07 kg slide, 0.8 kg part, k 5e7 N/m, ε 0.85):
//!
//! | g (N·s/m) | 0 | 1e4 | 1e5 (the paper's) | 1e6 |
//! |---|---|---|---|---|
//! | G = v_p/v | 1.598 | 1.638 | 1.783 | 1.851 |
//! | effective slide mass | 5.07 kg | 7.3 kg | 78 kg | 6900 kg |
//!
//! The effective slide mass is the momentum's: the part's momentum over the velocity the
//! slide lost by the time the part left, m_p·v_p/(v − v_s). (Eq. 13 with ε and a mass put in
//! for m_s cannot stand for it: against a held slide the damper, tuned for the free pair,
//! damps less, and G passes 1 + ε near g = 1e6.)

use crate::contact_law::{damping_ratio_for_restitution, NormalisedContact};
use cell_shared::geometry::reduced_mass_kg;

/// Integration steps over the free contact's duration (the error is far below the model's).
const STEPS_PER_CONTACT: f64 = 400.0;
/// Steps per time constant of the drive's loop, where that is shorter (RK4 is stable to 2.8).
const STEPS_PER_LOOP_TIME_CONSTANT: f64 = 2.0;
/// A contact lasts at most this many free durations (a guard; the loop only shortens it a
/// little, by 8 % at g = 1e6).
const MAX_DURATIONS: f64 = 4.0;

/// The two bodies, the contact and the drive's loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImpactSetup {
    pub slide_mass_kg: f64,
    pub part_mass_kg: f64,
    pub contact_stiffness_n_per_m: f64,
    /// The free pair's coefficient of restitution (what tunes the contact's damper).
    pub restitution: f64,
    pub servo_gain_n_s_per_m: f64,
}

/// How a strike on a part at rest ends, per unit of strike velocity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ServoImpact {
    /// The part's speed as the contact ends, over the strike velocity.
    pub part_speed_gain: f64,
    /// The slide's velocity then, over the strike velocity.
    pub slide_speed_ratio: f64,
    pub duration_s: f64,
    part_mass_kg: f64,
}

impl ServoImpact {
    pub fn of(s: &ImpactSetup) -> Self {
        if s.servo_gain_n_s_per_m > 0.0 {
            Self::integrated(s)
        } else {
            Self::free(s)
        }
    }

    /// A free slide: momentum and Newton's restitution (eq. 13).
    fn free(s: &ImpactSetup) -> Self {
        let (m_s, m_p, e) = (s.slide_mass_kg, s.part_mass_kg, s.restitution);
        let omega = (s.contact_stiffness_n_per_m / reduced_mass_kg(m_s, m_p)).sqrt();
        Self {
            part_speed_gain: (1.0 + e) * m_s / (m_s + m_p),
            slide_speed_ratio: (m_s - e * m_p) / (m_s + m_p),
            duration_s: NormalisedContact::for_restitution(e).duration / omega,
            part_mass_kg: m_p,
        }
    }

    /// The contact with the drive's loop, integrated from a unit strike velocity.
    fn integrated(s: &ImpactSetup) -> Self {
        let (m_s, m_p, k, g) =
            (s.slide_mass_kg, s.part_mass_kg, s.contact_stiffness_n_per_m, s.servo_gain_n_s_per_m);
        let m = reduced_mass_kg(m_s, m_p);
        let damping = 2.0 * damping_ratio_for_restitution(s.restitution) * (k * m).sqrt();
        let free_duration_s = core::f64::consts::PI * (m / k).sqrt();
        let dt = (free_duration_s / STEPS_PER_CONTACT).min(m_s / g / STEPS_PER_LOOP_TIME_CONSTANT);
        let force = |x: &State| Self::unclamped(x, k, damping).max(0.0);
        let rate = |x: &State| {
            let f = force(x);
            State {
                penetration_m: x.slide_m_per_s - x.part_m_per_s,
                slide_m_per_s: (-f + g * (1.0 - x.slide_m_per_s)) / m_s,
                part_m_per_s: f / m_p,
            }
        };
        let mut x = State { penetration_m: 0.0, slide_m_per_s: 1.0, part_m_per_s: 0.0 };
        let mut t = 0.0;
        while t < MAX_DURATIONS * free_duration_s {
            let k1 = rate(&x);
            let k2 = rate(&x.plus(&k1, 0.5 * dt));
            let k3 = rate(&x.plus(&k2, 0.5 * dt));
            let k4 = rate(&x.plus(&k3, dt));
            let next = x.plus(&k1, dt / 6.0).plus(&k2, dt / 3.0).plus(&k3, dt / 3.0).plus(&k4, dt / 6.0);
            // The unclamped force through zero ends the contact: placed between the steps.
            let (before, after) = (Self::unclamped(&x, k, damping), Self::unclamped(&next, k, damping));
            if t > 0.0 && after <= 0.0 {
                let f = before / (before - after);
                return Self {
                    part_speed_gain: x.part_m_per_s + f * (next.part_m_per_s - x.part_m_per_s),
                    slide_speed_ratio: x.slide_m_per_s + f * (next.slide_m_per_s - x.slide_m_per_s),
                    duration_s: t + f * dt,
                    part_mass_kg: m_p,
                };
            }
            x = next;
            t += dt;
        }
        Self {
            part_speed_gain: x.part_m_per_s,
            slide_speed_ratio: x.slide_m_per_s,
            duration_s: t,
            part_mass_kg: m_p,
        }
    }

    fn unclamped(x: &State, k: f64, damping: f64) -> f64 {
        k * x.penetration_m + damping * (x.slide_m_per_s - x.part_m_per_s)
    }

    /// The slide's effective mass in the contact: the part's momentum over the velocity the
    /// slide lost by its end (the free mass itself for a free slide).
    pub fn effective_slide_mass_kg(&self) -> f64 {
        self.part_mass_kg * self.part_speed_gain / (1.0 - self.slide_speed_ratio).max(1e-12)
    }
}

/// The contact's state from a unit strike velocity (velocities per unit of it, the
/// penetration in metres per m/s of it).
#[derive(Debug, Clone, Copy)]
struct State {
    penetration_m: f64,
    slide_m_per_s: f64,
    part_m_per_s: f64,
}

impl State {
    fn plus(&self, rate: &State, dt: f64) -> State {
        State {
            penetration_m: self.penetration_m + rate.penetration_m * dt,
            slide_m_per_s: self.slide_m_per_s + rate.slide_m_per_s * dt,
            part_m_per_s: self.part_m_per_s + rate.part_m_per_s * dt,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn setup(servo_gain_n_s_per_m: f64) -> ImpactSetup {
        ImpactSetup {
            slide_mass_kg: 5.07,
            part_mass_kg: 0.8,
            contact_stiffness_n_per_m: 5e7,
            restitution: 0.85,
            servo_gain_n_s_per_m,
        }
    }

    #[test]
    fn a_vanishing_loop_integrates_to_the_free_impact() {
        // The integration at a gain too small to matter against eq. 13's closed form.
        let free = ServoImpact::of(&setup(0.0));
        let integrated = ServoImpact::of(&setup(1e-9));
        assert!((free.part_speed_gain - 1.85 * 5.07 / 5.87).abs() < 1e-12, "{free:?}");
        assert!((integrated.part_speed_gain - free.part_speed_gain).abs() < 1e-6, "{integrated:?}");
        assert!((integrated.slide_speed_ratio - free.slide_speed_ratio).abs() < 1e-6, "{integrated:?}");
        assert!((integrated.duration_s / free.duration_s - 1.0).abs() < 1e-3, "{integrated:?}");
        assert!((free.effective_slide_mass_kg() - 5.07).abs() < 1e-9);
        assert!((integrated.effective_slide_mass_kg() / 5.07 - 1.0).abs() < 1e-5);
    }

    #[test]
    fn a_stiff_loop_makes_the_slide_an_immovable_wall() {
        // Held at its velocity, the slide is a wall moving at v: the part meets the same
        // spring and damper alone, a damping ratio √(m/m_p) of the pair's, so it leaves at
        // (1 + ε_wall)·v with ε_wall the clamped contact's restitution at that ratio.
        let s = setup(1e8);
        let zeta_wall = damping_ratio_for_restitution(0.85) * (reduced_mass_kg(5.07, 0.8) / 0.8).sqrt();
        let wall = 1.0 + NormalisedContact::for_damping_ratio(zeta_wall).restitution;
        let held = ServoImpact::of(&s);
        assert!((held.part_speed_gain / wall - 1.0).abs() < 1e-3, "{held:?} against {wall}");
        assert!(held.effective_slide_mass_kg() > 1000.0 * 5.07, "{held:?}");
    }

    #[test]
    fn the_stiffer_the_loop_the_faster_the_part_and_the_heavier_the_slide() {
        let mut last = ServoImpact::of(&setup(0.0));
        for gain in [1e3, 1e4, 1e5, 1e6] {
            let next = ServoImpact::of(&setup(gain));
            assert!(next.part_speed_gain > last.part_speed_gain, "{gain}: {next:?}");
            assert!(next.effective_slide_mass_kg() > last.effective_slide_mass_kg(), "{gain}: {next:?}");
            last = next;
        }
        // The paper's gain: the part 11.6 % faster than off a free slide.
        let paper = ServoImpact::of(&setup(1e5));
        assert!((paper.part_speed_gain - 1.783).abs() < 2e-3, "{paper:?}");
    }
}
