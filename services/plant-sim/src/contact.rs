//! The tip/part contact's normal force, in one of two law forms (the force never pulls: it
//! is clamped at zero):
//!
//! - **A ball tip** (`plant.tip_radius_m` > 0) meets the part's edge in a Hertzian contact
//!   with viscoelastic damping (Kuwabara & Kono 1987): `F = k·δ^{3/2} + η·δ^{1/2}·δ'`. Its
//!   restitution falls as the impact speed rises, `1 − ε ∝ v^{1/5}` for light damping: in
//!   normalised form (δ = δ*·x, δ* = (m·v²/k)^{2/5}, t = (δ*/v)·τ) the contact is
//!   `x'' = −(x^{3/2} + β·x^{1/2}·x')` with `β = η·v^{1/5}/(k^{3/5}·m^{2/5})`, so one η
//!   gives the configured restitution at `plant.restitution_reference_speed_m_per_s` only.
//! - **A compliant pad** (`plant.tip_radius_m` = 0): a linear spring-damper `F = k·δ + c·δ'`,
//!   whose restitution depends only on its damping ratio ζ, at every speed.
//!
//! Either way the damping is found once, by bisection on the normalised contact, for the
//! configured restitution; a strike's drawn restitution is looked up in a table of them.

/// Which law the contact follows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ContactForm {
    /// `k·δ + c·δ'` (k in N/m, c in N·s/m).
    Linear,
    /// `k·δ^{3/2} + η·δ^{1/2}·δ'` (k in N/m^{3/2}, η in N·s/m^{3/2}).
    Hertz,
}

/// A contact's parameters.
#[derive(Debug, Clone, Copy)]
pub struct ContactLaw {
    pub form: ContactForm,
    pub stiffness: f64,
    pub damping: f64,
}

impl ContactLaw {
    /// A linear contact between two masses (their reduced mass) with damping ratio `zeta`.
    pub fn linear(stiffness_n_per_m: f64, reduced_mass_kg: f64, zeta: f64) -> Self {
        Self {
            form: ContactForm::Linear,
            stiffness: stiffness_n_per_m,
            damping: 2.0 * zeta * (stiffness_n_per_m * reduced_mass_kg).sqrt(),
        }
    }

    /// A Hertzian contact between two masses whose normalised damping is `beta` at
    /// `reference_speed_m_per_s`.
    pub fn hertz(
        stiffness_n_per_m1_5: f64,
        reduced_mass_kg: f64,
        beta: f64,
        reference_speed_m_per_s: f64,
    ) -> Self {
        let eta = beta * stiffness_n_per_m1_5.powf(0.6) * reduced_mass_kg.powf(0.4)
            / reference_speed_m_per_s.powf(0.2);
        Self { form: ContactForm::Hertz, stiffness: stiffness_n_per_m1_5, damping: eta }
    }

    /// Compressive force for a penetration and its rate (zero when apart or pulling).
    pub fn force_n(&self, penetration_m: f64, penetration_rate_m_per_s: f64) -> f64 {
        if penetration_m <= 0.0 {
            return 0.0;
        }
        let force = match self.form {
            ContactForm::Linear => self.stiffness * penetration_m + self.damping * penetration_rate_m_per_s,
            ContactForm::Hertz => {
                let root = penetration_m.sqrt();
                root * (self.stiffness * penetration_m + self.damping * penetration_rate_m_per_s)
            }
        };
        force.max(0.0)
    }
}

/// How the normalised contact of `form` with damping `damping` (ζ or β) ends: its
/// restitution and its duration (in normalised time).
pub fn normalised_contact(form: ContactForm, damping: f64) -> (f64, f64) {
    // Each lasts about π (linear) or 3.2 (Hertz) in normalised time; RK4 at 1e-3 is exact
    // to ~1e-10 there.
    let dt = 1e-3;
    let (mut x, mut v) = (0.0f64, 1.0f64);
    let force = |x: f64, v: f64| match form {
        ContactForm::Linear => x + 2.0 * damping * v,
        ContactForm::Hertz => x.max(0.0).sqrt() * (x + damping * v),
    };
    let accel = |x: f64, v: f64| -(force(x, v).max(0.0));
    for step in 1..=20_000 {
        let (k1x, k1v) = (v, accel(x, v));
        let (k2x, k2v) = (v + 0.5 * dt * k1v, accel(x + 0.5 * dt * k1x, v + 0.5 * dt * k1v));
        let (k3x, k3v) = (v + 0.5 * dt * k2v, accel(x + 0.5 * dt * k2x, v + 0.5 * dt * k2v));
        let (k4x, k4v) = (v + dt * k3v, accel(x + dt * k3x, v + dt * k3v));
        let (x0, v0) = (x, v);
        x += dt / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
        v += dt / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        // Separation: back at zero penetration, or the force has vanished while receding.
        if x <= 0.0 || (v < 0.0 && force(x, v) <= 0.0) {
            // The crossing, interpolated within the step (the duration to ~1e-6).
            let f0 = if x <= 0.0 { x0 } else { force(x0, v0) };
            let f1 = if x <= 0.0 { x } else { force(x, v) };
            let share = if f0 > f1 { f0 / (f0 - f1) } else { 1.0 };
            return (-(v0 + (v - v0) * share), (step as f64 - 1.0 + share) * dt);
        }
    }
    (0.0, 20.0)
}

/// Inverse of [`normalised_contact`]'s restitution by bisection (it falls as the damping
/// rises).
pub fn damping_for_restitution(form: ContactForm, restitution: f64) -> f64 {
    let (mut lo, mut hi) = (0.0f64, if form == ContactForm::Linear { 1.0 } else { 10.0 });
    for _ in 0..50 {
        let mid = 0.5 * (lo + hi);
        if normalised_contact(form, mid).0 > restitution {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Dampings for a band of restitutions, computed once, so a strike whose restitution is
/// drawn from the scatter gets its contact law in nanoseconds instead of a bisection (which
/// would stall the plant's servo period).
#[derive(Debug, Clone)]
pub struct RestitutionTable {
    first: f64,
    step: f64,
    damping: Vec<f64>,
}

impl RestitutionTable {
    const POINTS: usize = 41;

    /// Covers `restitution ± spread` (clamped to [0.05, 0.99]).
    pub fn around(form: ContactForm, restitution: f64, spread: f64) -> Self {
        let first = (restitution - spread).max(0.05);
        let last = (restitution + spread).min(0.99).max(first + 1e-6);
        let step = (last - first) / (Self::POINTS - 1) as f64;
        let damping =
            (0..Self::POINTS).map(|i| damping_for_restitution(form, first + i as f64 * step)).collect();
        Self { first, step, damping }
    }

    /// Linear interpolation; outside the band the nearest end is used.
    pub fn damping(&self, restitution: f64) -> f64 {
        let x = ((restitution - self.first) / self.step).clamp(0.0, (Self::POINTS - 1) as f64);
        let i = (x.floor() as usize).min(Self::POINTS - 2);
        let frac = x - i as f64;
        self.damping[i] * (1.0 - frac) + self.damping[i + 1] * frac
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cell_shared::config::{hertz_stiffness_n_per_m1_5, HERTZ_DURATION_FACTOR};

    /// Restitution and duration of a real contact of `law` between a mass and a wall, from
    /// `speed`, by RK4 on the dimensional law.
    fn impact(law: &ContactLaw, mass_kg: f64, speed_m_per_s: f64) -> (f64, f64) {
        let dt = 1e-8;
        let (mut x, mut v, mut t) = (0.0f64, speed_m_per_s, 0.0);
        let accel = |x: f64, v: f64| -law.force_n(x, v) / mass_kg;
        loop {
            let (k1x, k1v) = (v, accel(x, v));
            let (k2x, k2v) = (v + 0.5 * dt * k1v, accel(x + 0.5 * dt * k1x, v + 0.5 * dt * k1v));
            let (k3x, k3v) = (v + 0.5 * dt * k2v, accel(x + 0.5 * dt * k2x, v + 0.5 * dt * k2v));
            let (k4x, k4v) = (v + dt * k3v, accel(x + dt * k3x, v + dt * k3v));
            x += dt / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
            v += dt / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
            t += dt;
            if x <= 0.0 || (v < 0.0 && law.force_n(x, v) <= 0.0) {
                return (-v / speed_m_per_s, t);
            }
        }
    }

    #[test]
    fn table_interpolates_to_the_exact_damping() {
        for form in [ContactForm::Linear, ContactForm::Hertz] {
            let table = RestitutionTable::around(form, 0.85, 0.1);
            for e in [0.75, 0.8, 0.8321, 0.85, 0.9, 0.95] {
                let got = normalised_contact(form, table.damping(e)).0;
                assert!((got - e).abs() < 1e-4, "{form:?} e {e}: {got}");
            }
        }
    }

    #[test]
    fn undamped_contacts_are_elastic_and_last_their_closed_form() {
        let (e, duration) = normalised_contact(ContactForm::Linear, 0.0);
        assert!((e - 1.0).abs() < 1e-6 && (duration - core::f64::consts::PI).abs() < 1e-5, "{e} {duration}");
        let (e, duration) = normalised_contact(ContactForm::Hertz, 0.0);
        assert!((e - 1.0).abs() < 1e-6, "{e}");
        // 2·(5/4)^{2/5}·1.47162 in units of δ*/v, δ* = (m·v²/k)^{2/5}.
        assert!((duration - HERTZ_DURATION_FACTOR).abs() < 1e-4, "{duration} vs {HERTZ_DURATION_FACTOR}");
    }

    #[test]
    fn an_undamped_hertz_contact_lasts_as_its_speed_to_the_minus_fifth() {
        // Steel ball of 2 mm on a 30 mm part's edge, a 0.7 kg pair: t = 3.218·(m/k)^0.4·v^−0.2.
        let k = hertz_stiffness_n_per_m1_5(115e9, 2e-3, 0.03);
        let law = ContactLaw::hertz(k, 0.7, 0.0, 0.05);
        for v in [0.01, 0.05, 0.2] {
            let (e, t) = impact(&law, 0.7, v);
            let expected = HERTZ_DURATION_FACTOR * (0.7 / k).powf(0.4) * v.powf(-0.2);
            assert!(
                (e - 1.0).abs() < 1e-4 && (t - expected).abs() < 1e-3 * expected,
                "v {v}: {t} vs {expected}"
            );
        }
    }

    #[test]
    fn a_hertz_contact_gives_its_restitution_at_the_reference_speed_only() {
        let k = hertz_stiffness_n_per_m1_5(115e9, 2e-3, 0.03);
        let beta = damping_for_restitution(ContactForm::Hertz, 0.85);
        let law = ContactLaw::hertz(k, 0.7, beta, 0.05);
        let (at_reference, _) = impact(&law, 0.7, 0.05);
        assert!((at_reference - 0.85).abs() < 1e-3, "{at_reference}");
        let (slow, _) = impact(&law, 0.7, 0.005);
        let (fast, _) = impact(&law, 0.7, 0.5);
        assert!(slow > at_reference + 0.02 && fast < at_reference - 0.02, "{slow} {at_reference} {fast}");
    }

    #[test]
    fn lightly_damped_hertz_loses_as_the_fifth_root_of_speed() {
        // 1 − ε ∝ β ∝ v^{1/5} for light damping: 32 times the speed loses twice as much.
        let beta = damping_for_restitution(ContactForm::Hertz, 0.99);
        let twice = normalised_contact(ContactForm::Hertz, 2.0 * beta).0;
        let ratio = (1.0 - twice) / (1.0 - 0.99);
        assert!((ratio - 2.0).abs() < 0.03, "{ratio}");
        let k = hertz_stiffness_n_per_m1_5(115e9, 2e-3, 0.03);
        let law = ContactLaw::hertz(k, 0.7, beta, 0.01);
        let (e_fast, _) = impact(&law, 0.7, 0.32);
        assert!((e_fast - twice).abs() < 1e-3, "{e_fast} vs {twice}");
    }

    #[test]
    fn a_linear_contact_restitution_is_the_same_at_every_speed() {
        let zeta = damping_for_restitution(ContactForm::Linear, 0.85);
        let law = ContactLaw::linear(5e7, 0.7, zeta);
        for v in [0.005, 0.05, 0.5] {
            let (e, _) = impact(&law, 0.7, v);
            assert!((e - 0.85).abs() < 1e-3, "v {v}: {e}");
        }
    }

    #[test]
    fn clamp_needs_more_damping_than_the_unclamped_formula() {
        // Without the clamp ζ = −ln ε / √(π² + ln² ε); the clamp ends contact early (less
        // dissipation), so it needs a larger ζ for the same ε.
        let e: f64 = 0.85;
        let unclamped = -e.ln() / (core::f64::consts::PI.powi(2) + e.ln().powi(2)).sqrt();
        assert!(damping_for_restitution(ContactForm::Linear, e) > unclamped);
    }
}
