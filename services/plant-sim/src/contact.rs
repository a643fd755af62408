//! Compliant tip/part contact: a linear spring-damper whose force never pulls (clamped at
//! zero). With the clamp, the coefficient of restitution depends only on the damping ratio
//! ζ — not on the stiffness, the masses or the impact speed — so ζ is found once, by
//! bisection on the normalised contact, to give exactly the configured ε.

/// Spring-damper contact parameters.
#[derive(Debug, Clone, Copy)]
pub struct ContactLaw {
    pub stiffness_n_per_m: f64,
    pub damping_n_s_per_m: f64,
}

impl ContactLaw {
    /// A contact between two masses (their reduced mass) with the given damping ratio.
    pub fn with_damping_ratio(stiffness_n_per_m: f64, reduced_mass_kg: f64, zeta: f64) -> Self {
        Self {
            stiffness_n_per_m,
            damping_n_s_per_m: 2.0 * zeta * (stiffness_n_per_m * reduced_mass_kg).sqrt(),
        }
    }

    /// Compressive force for a penetration and its rate (zero when apart or pulling).
    pub fn force_n(&self, penetration_m: f64, penetration_rate_m_per_s: f64) -> f64 {
        if penetration_m <= 0.0 {
            return 0.0;
        }
        (self.stiffness_n_per_m * penetration_m + self.damping_n_s_per_m * penetration_rate_m_per_s).max(0.0)
    }
}

/// Restitution of the clamped normalised contact x'' = -(x + 2ζx'), x(0)=0, x'(0)=1.
pub fn restitution_for_damping_ratio(zeta: f64) -> f64 {
    // The contact lasts about π in normalised time; RK4 at 1e-3 is exact to ~1e-12 there.
    let dt = 1e-3;
    let (mut x, mut v) = (0.0f64, 1.0f64);
    let accel = |x: f64, v: f64| -((x + 2.0 * zeta * v).max(0.0));
    for _ in 0..20_000 {
        // RK4 on the clamped law.
        let (k1x, k1v) = (v, accel(x, v));
        let (k2x, k2v) = (v + 0.5 * dt * k1v, accel(x + 0.5 * dt * k1x, v + 0.5 * dt * k1v));
        let (k3x, k3v) = (v + 0.5 * dt * k2v, accel(x + 0.5 * dt * k2x, v + 0.5 * dt * k2v));
        let (k4x, k4v) = (v + dt * k3v, accel(x + dt * k3x, v + dt * k3v));
        x += dt / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
        v += dt / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        // Separation: back at zero penetration, or the force has vanished while receding.
        if x <= 0.0 || (v < 0.0 && x + 2.0 * zeta * v <= 0.0) {
            return -v;
        }
    }
    0.0
}

/// Inverse of [`restitution_for_damping_ratio`] by bisection (monotonic decreasing).
pub fn damping_ratio_for_restitution(restitution: f64) -> f64 {
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    for _ in 0..50 {
        let mid = 0.5 * (lo + hi);
        if restitution_for_damping_ratio(mid) > restitution {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Damping ratios for a band of restitutions, computed once, so a strike whose restitution
/// is drawn from the scatter gets its contact law in nanoseconds instead of a bisection
/// (which would stall the plant's servo period).
#[derive(Debug, Clone)]
pub struct RestitutionTable {
    first: f64,
    step: f64,
    zeta: Vec<f64>,
}

impl RestitutionTable {
    const POINTS: usize = 41;

    /// Covers `restitution ± spread` (clamped to [0.05, 0.99]).
    pub fn around(restitution: f64, spread: f64) -> Self {
        let first = (restitution - spread).max(0.05);
        let last = (restitution + spread).min(0.99).max(first + 1e-6);
        let step = (last - first) / (Self::POINTS - 1) as f64;
        let zeta =
            (0..Self::POINTS).map(|i| damping_ratio_for_restitution(first + i as f64 * step)).collect();
        Self { first, step, zeta }
    }

    /// Linear interpolation; outside the band the nearest end is used.
    pub fn damping_ratio(&self, restitution: f64) -> f64 {
        let x = ((restitution - self.first) / self.step).clamp(0.0, (Self::POINTS - 1) as f64);
        let i = (x.floor() as usize).min(Self::POINTS - 2);
        let frac = x - i as f64;
        self.zeta[i] * (1.0 - frac) + self.zeta[i + 1] * frac
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_interpolates_to_the_exact_ratio() {
        let table = RestitutionTable::around(0.85, 0.1);
        for e in [0.75, 0.8, 0.8321, 0.85, 0.9, 0.95] {
            let got = restitution_for_damping_ratio(table.damping_ratio(e));
            assert!((got - e).abs() < 1e-4, "e {e}: {got}");
        }
    }

    #[test]
    fn undamped_contact_is_elastic() {
        assert!((restitution_for_damping_ratio(0.0) - 1.0).abs() < 1e-3);
    }

    #[test]
    fn tuned_ratio_reproduces_restitution() {
        for e in [0.5, 0.85, 0.95] {
            let zeta = damping_ratio_for_restitution(e);
            assert!((restitution_for_damping_ratio(zeta) - e).abs() < 1e-6, "e {e}");
        }
    }

    #[test]
    fn clamp_needs_more_damping_than_the_unclamped_formula() {
        // Without the clamp ζ = -ln e / sqrt(π² + ln² e); the clamp ends contact early
        // (less dissipation), so it needs a larger ζ for the same ε.
        let e: f64 = 0.85;
        let unclamped = -e.ln() / (core::f64::consts::PI.powi(2) + e.ln().powi(2)).sqrt();
        assert!(damping_ratio_for_restitution(e) > unclamped);
    }
}
