//! The slide drive's current loop as motion believes it (`axes.slide_current_bandwidth_hz`,
//! a drive setting): the motor's force follows the drive's demand through a first-order lag
//! of time constant τ. Motion wants a force over each period (its loop and the contact
//! detector take the period's mean); behind the lag a step of the demand delivers less, and
//! the rest leaks into the next period. So motion sends the demand whose lagged response has
//! the period's mean it wants, from the force the motor has now:
//!
//! f(t) = D + (f₀ − D)·e^(−t/τ), mean F = D + (f₀ − D)·ḡ, ḡ = (τ/T)(1 − e^(−T/τ)),
//! so D = (F − f₀·ḡ)/(1 − ḡ).
//!
//! Behind the drive's own velocity loop (`axes.slide_servo_gain_n_s_per_m` > 0), which
//! answers whatever the lag leaves, motion sends its force as it is: compensated there too,
//! the paper cell's held slide ends its adaptive cycle with the part stuck
//! (`experiments/src/paper.rs`), for a reason not yet found.
//!
//! The mean leaves one thing: where in the period the force acts. The step's impulse comes
//! early (f starts at f₀), so the slide moves (f₀ − D)·(G − ḡT²/2)/m further than a constant
//! F would take it, G = ∫₀ᵀ∫₀ᵗ e^(−s/τ) ds dt = τT − τ²(1 − e^(−T/τ)): 7 µm for a brake of
//! 1000 N behind a 2 kHz loop on 5 kg. The contact detector adds that to its free-slide model.

use cell_shared::config::CellConfig;

#[derive(Debug, Clone, Copy)]
pub struct CurrentLoop {
    /// e^(−T/τ): how much of the force's distance from the demand a period keeps.
    kept: f64,
    /// ḡ: the share of that distance in the period's mean.
    mean_share: f64,
    /// (G − ḡT²/2)/m: the displacement per newton of (f₀ − D) beyond the mean's.
    shape_m_per_n: f64,
    max_force_n: f64,
    /// Whether to send the demand that gives the mean wanted (else the force wanted).
    compensate: bool,
    /// The motor's force now (at the start of the period the next demand acts over).
    force_n: f64,
    /// The displacement the last demand's shape added over its period.
    last_shape_m: f64,
}

impl CurrentLoop {
    pub fn new(config: &CellConfig) -> Self {
        let a = &config.axes;
        let drive_loop_off = a.slide_servo_gain_n_s_per_m == 0.0;
        Self::with(
            a.slide_current_bandwidth_hz,
            config.servo_period_s(),
            a.slide_mass_kg,
            a.slide_max_force_n,
        )
        .compensating(drive_loop_off)
    }

    /// A loop of `bandwidth_hz` (0: the force follows at once) under a period of `period_s`,
    /// compensated.
    pub fn with(bandwidth_hz: f64, period_s: f64, mass_kg: f64, max_force_n: f64) -> Self {
        let (kept, mean_share, shape_m_per_n) = if bandwidth_hz > 0.0 {
            let (tau, t) = (1.0 / (core::f64::consts::TAU * bandwidth_hz), period_s);
            let decayed = -(-t / tau).exp_m1();
            let mean_share = tau / t * decayed;
            let g = tau * t - tau * tau * decayed;
            ((-t / tau).exp(), mean_share, (g - 0.5 * mean_share * t * t) / mass_kg)
        } else {
            (0.0, 0.0, 0.0)
        };
        Self {
            kept,
            mean_share,
            shape_m_per_n,
            max_force_n,
            compensate: true,
            force_n: 0.0,
            last_shape_m: 0.0,
        }
    }

    /// The same loop, its lag compensated or not (the force wanted sent as it is).
    pub fn compensating(self, compensate: bool) -> Self {
        Self { compensate, ..self }
    }

    /// Sends the demand that makes the coming period's mean force `wanted_n` (within the
    /// motor's limit; uncompensated, `wanted_n` itself), and carries the motor's force to the
    /// period's end.
    pub fn demand_for(&mut self, wanted_n: f64) -> f64 {
        let from_n = self.force_n;
        let demand_n = if self.compensate {
            ((wanted_n - from_n * self.mean_share) / (1.0 - self.mean_share))
                .clamp(-self.max_force_n, self.max_force_n)
        } else {
            wanted_n
        };
        self.last_shape_m = (from_n - demand_n) * self.shape_m_per_n;
        self.force_n = demand_n + (from_n - demand_n) * self.kept;
        demand_n
    }

    /// The motor's force is `force_n` now, whatever motion sent (torque off: 0; a period the
    /// drive held on its own: what it reported).
    pub fn reset(&mut self, force_n: f64) {
        self.force_n = force_n;
        self.last_shape_m = 0.0;
    }

    /// The displacement the last demand's shape added over its period, beyond its mean
    /// force's spread evenly.
    pub fn last_shape_m(&self) -> f64 {
        self.last_shape_m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The motor's force through a period of `n` steps from `from_n` toward `demand_n`
    /// (exact exponential per step): its mean and the displacement it gives from rest.
    fn lagged(tau: f64, t: f64, mass: f64, from_n: f64, demand_n: f64) -> (f64, f64, f64) {
        let n = 100_000;
        let h = t / n as f64;
        let (mut f, mut v, mut x, mut sum) = (from_n, 0.0, 0.0, 0.0);
        for _ in 0..n {
            let next = demand_n + (f - demand_n) * (-h / tau).exp();
            let mean = demand_n + (f - demand_n) * tau / h * (1.0 - (-h / tau).exp());
            x += (v + 0.5 * mean / mass * h) * h;
            v += mean / mass * h;
            sum += mean * h;
            f = next;
        }
        (sum / t, x, f)
    }

    #[test]
    fn the_demand_gives_the_mean_wanted_and_the_shape_its_displacement() {
        // 2 kHz (τ 79.6 µs) under 1 ms on 5.07 kg: a brake from 3 N to −1000 N.
        let (bandwidth, t, mass) = (2000.0, 1e-3, 5.07);
        let tau = 1.0 / (core::f64::consts::TAU * bandwidth);
        let mut current = CurrentLoop::with(bandwidth, t, mass, 1500.0);
        current.reset(3.0);
        let demand = current.demand_for(-1000.0);
        let (mean, x, end) = lagged(tau, t, mass, 3.0, demand);
        assert!((mean + 1000.0).abs() < 1e-6, "mean {mean} N for demand {demand} N");
        let even_m = 0.5 * mean / mass * t * t;
        assert!(
            (x - even_m - current.last_shape_m()).abs() < 1e-12,
            "{} {}",
            x - even_m,
            current.last_shape_m()
        );
        // (f₀ − D)(τT/2 − τ²)/m = 1089.7 N · 33.5e-9 m·s²/5.07 kg = 7.2 µm further than the
        // mean would take it (the brake's force came late).
        assert!((current.last_shape_m() - 7.19e-6).abs() < 0.02e-6, "{}", current.last_shape_m());
        assert!((current.force_n - end).abs() < 1e-6);
        // Held on, the next period's demand gives back the first's overshoot: −992.5 N.
        let next = current.demand_for(-1000.0);
        let (mean, _, _) = lagged(tau, t, mass, end, next);
        assert!((mean + 1000.0).abs() < 1e-6 && (next + 992.5).abs() < 0.01, "{next} {mean}");
    }

    #[test]
    fn uncompensated_the_force_wanted_is_sent_and_its_shape_kept() {
        // 3 N to −1000 N sent as is: (f₀ − D)(τT/2 − τ²)/m = 1003 N · 33.5e-9/5.07 = 6.6 µm.
        let (t, mass) = (1e-3, 5.07);
        let tau = 1.0 / (core::f64::consts::TAU * 2000.0);
        let mut current = CurrentLoop::with(2000.0, t, mass, 1500.0).compensating(false);
        current.reset(3.0);
        assert_eq!(current.demand_for(-1000.0), -1000.0);
        let (mean, x, _) = lagged(tau, t, mass, 3.0, -1000.0);
        assert!((x - 0.5 * mean / mass * t * t - current.last_shape_m()).abs() < 1e-12);
        assert!((current.last_shape_m() - 6.62e-6).abs() < 0.02e-6, "{}", current.last_shape_m());
    }

    #[test]
    fn without_a_lag_the_demand_is_the_force_wanted() {
        let mut current = CurrentLoop::with(0.0, 1e-3, 5.07, 1500.0);
        assert_eq!(current.demand_for(-700.0), -700.0);
        assert_eq!(current.last_shape_m(), 0.0);
        // Within the motor's limit either way.
        let mut current = CurrentLoop::with(2000.0, 1e-3, 5.07, 1500.0);
        assert_eq!(current.demand_for(1490.0), 1500.0);
    }
}
