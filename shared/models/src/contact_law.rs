//! The tip's contact law as the planner models it: a linear spring k and a damper c tuned
//! to the restitution, the force clamped at zero (the tip cannot pull). Between the slide
//! m_s and the part m_p (reduced mass m = m_s·m_p/(m_s + m_p)) the penetration δ obeys
//! m·δ'' = −(k·δ + c·δ'), δ(0) = 0, δ'(0) = v the slide's velocity. In normalised time
//! τ = ω·t, ω = √(k/m), with δ = (v/ω)·y:
//!
//! ```text
//! y'' = −(y + 2ζ·y'),   y(0) = 0,   y'(0) = 1,
//! ```
//!
//! linear until the force y + 2ζ·y' first comes to zero, at ω_d·τ_s = π − atan2(2ζ·ω_d,
//! 1 − 2ζ²) (ω_d = √(1 − ζ²)); then ε = −y'(τ_s), the penetration left is y_s = 2ζ·ε, and
//! the contact lasted T = τ_s/ω. What that does to the part is [`crate::contact_travel`];
//! to a slide held by the drive's velocity loop, [`crate::servo_impact`].

use core::f64::consts::PI;

/// Critical damping, just under: at and beyond it the clamped contact gives no lower
/// restitution than ≈ 0.136; a belief below that is taken as this contact.
const MAX_DAMPING_RATIO: f64 = 1.0 - 1e-9;

/// How the normalised contact y'' = −(y + 2ζ·y'), y(0) = 0, y'(0) = 1 ends.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NormalisedContact {
    /// −y' at the end: Newton's restitution.
    pub restitution: f64,
    /// ω·T.
    pub duration: f64,
    /// y at the end (the damper brings the force to zero before the spring has relaxed).
    pub penetration: f64,
}

impl NormalisedContact {
    /// The closed form for damping ratio `zeta` (clamped to [0, critical)).
    pub fn for_damping_ratio(zeta: f64) -> Self {
        let zeta = zeta.clamp(0.0, MAX_DAMPING_RATIO);
        let wd = (1.0 - zeta * zeta).sqrt();
        let phase = PI - (2.0 * zeta * wd).atan2(1.0 - 2.0 * zeta * zeta);
        let duration = phase / wd;
        let decay = (-zeta * duration).exp();
        let (sin, cos) = phase.sin_cos();
        Self { restitution: -decay * (cos - zeta / wd * sin), duration, penetration: decay * sin / wd }
    }

    /// The contact that gives `restitution`.
    pub fn for_restitution(restitution: f64) -> Self {
        Self::for_damping_ratio(damping_ratio_for_restitution(restitution))
    }
}

/// The clamped contact's damping ratio that gives `restitution` (bisection: the
/// restitution falls as the damping rises).
pub fn damping_ratio_for_restitution(restitution: f64) -> f64 {
    let (mut lo, mut hi) = (0.0, MAX_DAMPING_RATIO);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if NormalisedContact::for_damping_ratio(mid).restitution > restitution {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_undamped_contact_is_a_half_sine_and_elastic() {
        let n = NormalisedContact::for_damping_ratio(0.0);
        assert!((n.restitution - 1.0).abs() < 1e-12);
        assert!((n.duration - PI).abs() < 1e-12);
        assert!(n.penetration.abs() < 1e-12);
    }

    #[test]
    fn the_clamp_ends_the_contact_where_the_force_vanishes() {
        for zeta in [0.01, 0.0535, 0.2, 0.5, 0.9] {
            let n = NormalisedContact::for_damping_ratio(zeta);
            // Force zero: y + 2ζ·y' = 0 with y' = −ε.
            assert!((n.penetration - 2.0 * zeta * n.restitution).abs() < 1e-12, "ζ {zeta}");
            // Before the unclamped contact would end (back at zero penetration, ω_d·τ = π).
            assert!(n.duration < PI / (1.0 - zeta * zeta).sqrt(), "ζ {zeta}");
            // More damping than the unclamped law needs for the same restitution, which is
            // exp(−ζπ/ω_d) there.
            let unclamped = (-zeta * PI / (1.0 - zeta * zeta).sqrt()).exp();
            assert!(n.restitution > unclamped, "ζ {zeta}");
        }
        let n = NormalisedContact::for_restitution(0.85);
        assert!((n.restitution - 0.85).abs() < 1e-12);
        // The plant's own bisection on its RK4 contact gives ζ = 0.05348 for ε 0.85.
        assert!((n.penetration / (2.0 * 0.85) - 0.05348).abs() < 1e-5, "{n:?}");
    }
}
