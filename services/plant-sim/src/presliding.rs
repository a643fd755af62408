//! Presliding: below breakaway a real part is not rigidly stuck. The asperities of its
//! contact with the table deflect elastically, so a tangential load F moves it by F/σ0
//! before anything slides, and it springs back when the load goes (Dahl 1968; the bristle
//! of LuGre, Canudas de Wit et al. 1995). A stuck part here carries such a bristle
//! between itself and the point of the table it stuck to: a spring σ0 and a damper σ1,
//! translational only (the stuck part turns rigidly with the table).
//!
//! A part that sticks while still loaded (a push that slowed to rest with the tip pressing)
//! sticks with its bristle already carrying that load, as the friction it slid on had: the
//! friction force runs on through the stick, and the part springs back by load/σ0 once the
//! load goes, to the point it stuck to.
//!
//! Breakaway is left where it is without the bristle (the friction that holding the part
//! needs leaves the limit surface, [`crate::limit_surface`]), so the law changes what happens
//! below breakaway and nothing else: in steady state the bristle's force is that need.
//!
//! The bristle carries on through sliding, as LuGre's does: sliding at v, its deflection
//! obeys ż = v − σ0|v|/g(v)·z, g the steady friction, so the friction force F = σ0·z relaxes
//! toward the steady curve's g(v)·v̂ at the rate σ0|v|/g: over a sliding distance of the
//! presliding deflection g/σ0, not at once. At breakaway the friction is the load the
//! bristle held and turns toward the slip from there; slowing to rest, the friction lags the
//! slip's turns (a part struck slowly, or pushed, slides its last micrometres on a friction
//! that remembers where it came from). The spin's torque is the limit surface's at once,
//! and the damper σ1 acts only while stuck (in sliding it would add force at every change
//! of the slip, which LuGre's authors themselves fade out with speed).
//!
//! The spring and the damper are integrated implicitly (backward Euler), so the sub-step
//! bounds neither: explicit, critically damped, the stiffest bristle on the lightest part
//! would need ω·h < 0.83, and the implicit step also lands exactly on F/σ0 at rest.

use nalgebra::Vector2;

/// A part's bristle: stiffness and damping (zero stiffness: off, the part stuck rigidly).
#[derive(Debug, Clone, Copy, Default)]
pub struct Bristle {
    stiffness_n_per_m: f64,
    damping_n_s_per_m: f64,
}

/// The bristle's deflection (the part's displacement from the point it stuck to) and its rate.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Deflection {
    pub displacement_m: Vector2<f64>,
    pub rate_m_per_s: Vector2<f64>,
}

impl Bristle {
    /// A bristle of `stiffness_n_per_m` under a part of `mass_kg`, damped at `damping_ratio`
    /// of critical (σ1 = 2ζ·sqrt(σ0·m): the same ratio for every part's mass).
    pub fn new(stiffness_n_per_m: f64, damping_ratio: f64, mass_kg: f64) -> Self {
        let damping_n_s_per_m = 2.0 * damping_ratio * (stiffness_n_per_m * mass_kg).sqrt();
        Self { stiffness_n_per_m, damping_n_s_per_m }
    }

    pub fn on(&self) -> bool {
        self.stiffness_n_per_m > 0.0
    }

    /// The deflection at rest under `load_n` (see [`Bristle::step`]): what the bristle of a
    /// part that sticks under that load starts from. Zero when the bristle is off.
    pub fn holding(&self, load_n: Vector2<f64>) -> Deflection {
        if !self.on() {
            return Deflection::default();
        }
        Deflection { displacement_m: load_n / self.stiffness_n_per_m, rate_m_per_s: Vector2::zeros() }
    }

    /// The bristle's force as friction on a part sliding at `slip_speed_m_per_s` for `h`
    /// seconds, from `now_n` toward the steady sliding friction `steady_n` (exact for a
    /// constant slip: the deficit decays as e^(−σ0·|v|·h/|g|)). Off: the steady friction.
    pub fn sliding_force_n(
        &self,
        h: f64,
        slip_speed_m_per_s: f64,
        steady_n: Vector2<f64>,
        now_n: Vector2<f64>,
    ) -> Vector2<f64> {
        let steady_norm = steady_n.norm();
        if !self.on() || steady_norm == 0.0 {
            return steady_n;
        }
        let kept = (-self.stiffness_n_per_m * slip_speed_m_per_s * h / steady_norm).exp();
        steady_n + (now_n - steady_n) * kept
    }

    /// The force a stuck part's bristle holds it with at `deflection` (its spring's; the
    /// friction a part breaking loose starts sliding on).
    pub fn spring_force_n(&self, deflection: &Deflection) -> Vector2<f64> {
        -deflection.displacement_m * self.stiffness_n_per_m
    }

    /// The deflection `h` seconds on, of a part of `mass_kg` under `load_n`: every force on
    /// it besides the bristle's, less what moving with the table surface takes (m·a_surface).
    pub fn step(&self, h: f64, mass_kg: f64, load_n: Vector2<f64>, now: Deflection) -> Deflection {
        let (k, c) = (self.stiffness_n_per_m, self.damping_n_s_per_m);
        // m (ż' − ż)/h = load − k z' − c ż', with z' = z + h ż'.
        let rate_m_per_s = (now.rate_m_per_s + (load_n - now.displacement_m * k) * (h / mass_kg))
            / (1.0 + h * c / mass_kg + h * h * k / mass_kg);
        Deflection { displacement_m: now.displacement_m + rate_m_per_s * h, rate_m_per_s }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn settle(bristle: &Bristle, mass_kg: f64, load_n: Vector2<f64>, steps: usize) -> Deflection {
        settle_from(bristle, mass_kg, load_n, Deflection::default(), steps)
    }

    fn settle_from(
        bristle: &Bristle,
        mass_kg: f64,
        load_n: Vector2<f64>,
        from: Deflection,
        steps: usize,
    ) -> Deflection {
        (0..steps).fold(from, |d, _| bristle.step(5e-6, mass_kg, load_n, d))
    }

    #[test]
    fn a_steady_load_deflects_by_load_over_stiffness() {
        let bristle = Bristle::new(1e6, 1.0, 0.8);
        let d = settle(&bristle, 0.8, Vector2::new(1.2, -0.5), 20_000);
        let expected = Vector2::new(1.2e-6, -0.5e-6);
        assert!((d.displacement_m - expected).norm() < 1e-15, "{d:?}");
        assert!(d.rate_m_per_s.norm() < 1e-12);
    }

    #[test]
    fn the_stiffest_bristle_on_the_lightest_part_is_stable_at_the_sub_step() {
        // ω·h = sqrt(1e10 / 0.01)·5 µs = 5: far past what an explicit step survives.
        let bristle = Bristle::new(1e10, 0.0, 0.01);
        let d = settle(&bristle, 0.01, Vector2::new(1.0, 0.0), 1000);
        assert!((d.displacement_m.x - 1e-10).abs() < 1e-16, "{d:?}");
    }

    #[test]
    fn critical_damping_does_not_overshoot() {
        let bristle = Bristle::new(1e7, 1.0, 0.5);
        let mut d = Deflection::default();
        for _ in 0..20_000 {
            d = bristle.step(5e-6, 0.5, Vector2::new(2.0, 0.0), d);
            assert!(d.displacement_m.x <= 2e-7 * (1.0 + 1e-12), "{d:?}");
        }
    }

    #[test]
    fn a_part_that_sticks_under_a_load_stays_put_until_it_goes_then_springs_back() {
        let bristle = Bristle::new(1e6, 1.0, 0.8);
        let load = Vector2::new(0.7, 0.0);
        let held = bristle.holding(load);
        assert_eq!(held.displacement_m, Vector2::new(0.7e-6, 0.0));
        let d = (0..1000).fold(held, |d, _| bristle.step(5e-6, 0.8, load, d));
        assert!((d.displacement_m - held.displacement_m).norm() < 1e-18, "{d:?}");
        let back = settle_from(&bristle, 0.8, Vector2::zeros(), held, 20_000);
        assert!(back.displacement_m.norm() < 1e-15, "{back:?}");
    }

    #[test]
    fn sliding_relaxes_the_friction_over_the_presliding_distance() {
        // σ0 1e6 N/m, steady friction 1.2 N: the deficit decays over 1.2 µm of sliding. At
        // 1 mm/s for 1.2 ms (1.2 µm) it keeps e^-1 of itself, whatever the sub-step.
        let bristle = Bristle::new(1e6, 1.0, 0.8);
        let steady = Vector2::new(-1.2, 0.0);
        let start = Vector2::new(0.0, 1.0);
        for (h, steps) in [(5e-6, 240), (1.2e-3, 1)] {
            let f = (0..steps).fold(start, |f, _| bristle.sliding_force_n(h, 1e-3, steady, f));
            let expected = steady + (start - steady) * (-1.0f64).exp();
            assert!((f - expected).norm() < 1e-12, "{h}: {f:?}");
        }
        // Not sliding, it holds what it has; without a bristle it is the steady friction.
        assert_eq!(bristle.sliding_force_n(1e-3, 0.0, steady, start), start);
        assert_eq!(Bristle::default().sliding_force_n(1e-3, 0.0, steady, start), steady);
        // Stuck at a deflection, its spring pulls the part back toward the root.
        let d = Deflection { displacement_m: Vector2::new(0.5e-6, 0.0), rate_m_per_s: Vector2::zeros() };
        assert_eq!(bristle.spring_force_n(&d), Vector2::new(-0.5, 0.0));
    }

    #[test]
    fn off_holds_nothing() {
        assert!(!Bristle::new(0.0, 1.0, 0.8).on() && Bristle::new(1e6, 1.0, 0.8).on());
        assert_eq!(Bristle::new(0.0, 1.0, 0.8).holding(Vector2::new(1.0, 0.0)), Deflection::default());
    }
}
