//! The least-squares pieces of the contact detector, on positions indexed by servo period: a
//! quadratic trend through the cruise, and the broken line (hinge) that places a contact's
//! onset between two samples.

/// `p(k) ≈ a + b·u + c·u²` with `u = k − centre` (k in periods, p in metres). The quadratic
/// term takes up a constant force the model does not know of (friction other than believed:
/// the servo's correction of it then looks like a steady acceleration that never happens).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Trend {
    centre: f64,
    a: f64,
    b: f64,
    c: f64,
    /// Root-mean-square residual of the fit (over degrees of freedom).
    pub rms_m: f64,
}

impl Trend {
    /// Least squares through `(k, p)` samples (at least four, not all at one k).
    pub fn fit(samples: impl Iterator<Item = (f64, f64)> + Clone) -> Self {
        let (n, k_sum) = samples.clone().fold((0.0, 0.0), |(n, s), (k, _)| (n + 1.0, s + k));
        let centre = k_sum / n;
        // Normal equations in the centred index (well conditioned at any k).
        let mut s = [0.0f64; 5];
        let mut r = [0.0f64; 3];
        for (k, p) in samples.clone() {
            let u = k - centre;
            let powers = [1.0, u, u * u, u * u * u, u * u * u * u];
            for (sum, power) in s.iter_mut().zip(powers) {
                *sum += power;
            }
            for (sum, power) in r.iter_mut().zip(powers) {
                *sum += power * p;
            }
        }
        let [a, b, c] = solve3([[s[0], s[1], s[2]], [s[1], s[2], s[3]], [s[2], s[3], s[4]]], r);
        let mut trend = Self { centre, a, b, c, rms_m: 0.0 };
        let rss: f64 = samples.map(|(k, p)| (p - trend.at(k)).powi(2)).sum();
        trend.rms_m = (rss / (n - 3.0).max(1.0)).sqrt();
        trend
    }

    pub fn at(&self, k: f64) -> f64 {
        let u = k - self.centre;
        self.a + (self.b + self.c * u) * u
    }

    /// dp/dk: metres per period.
    pub fn slope_m_per_period(&self, k: f64) -> f64 {
        self.b + 2.0 * self.c * (k - self.centre)
    }
}

/// Cramer's rule for the 3×3 normal equations (symmetric, positive definite here).
fn solve3(m: [[f64; 3]; 3], r: [f64; 3]) -> [f64; 3] {
    let det = |m: &[[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(&m);
    let mut x = [0.0; 3];
    for (col, xi) in x.iter_mut().enumerate() {
        let mut mc = m;
        for (row, ri) in r.iter().enumerate() {
            mc[row][col] = *ri;
        }
        *xi = det(&mc) / d;
    }
    x
}

/// Sub-divisions of a period at which the hinge's corner is tried.
const HINGE_STEPS_PER_PERIOD: f64 = 32.0;

/// The contact as a broken line in the residual: zero until `onset_k`, then falling at
/// `deficit_m_per_period` (the slide's velocity loss, times the period).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hinge {
    pub onset_k: f64,
    pub deficit_m_per_period: f64,
}

impl Hinge {
    /// The least-squares corner in `[first_k, last_k]` of residuals `(k, e)` (`e` measured minus
    /// trend). Corners that fit equally well (within `tie_m²`) are one answer: the middle of
    /// them, so one sample past the corner, which cannot tell where in its period the corner
    /// lies, gives the period's middle rather than its start.
    pub fn fit(residuals: &[(f64, f64)], first_k: f64, last_k: f64, tie_m: f64) -> Option<Self> {
        let e2: f64 = residuals.iter().map(|(_, e)| e * e).sum();
        let steps = ((last_k - first_k) * HINGE_STEPS_PER_PERIOD).round() as usize;
        let rss_at = |onset_k: f64| {
            let (eh, hh) = residuals.iter().fold((0.0, 0.0), |(eh, hh), &(k, e)| {
                let h = (k - onset_k).max(0.0);
                (eh + e * h, hh + h * h)
            });
            // A corner with nothing after it, or with the slide speeding up, is no contact.
            (hh > 0.0 && eh < 0.0).then(|| (e2 - eh * eh / hh, -eh / hh))
        };
        let corner = |i: usize| first_k + i as f64 / HINGE_STEPS_PER_PERIOD;
        let best = (0..=steps).filter_map(|i| rss_at(corner(i))).map(|(rss, _)| rss).reduce(f64::min)?;
        let tied = |i: &usize| rss_at(corner(*i)).is_some_and(|(rss, _)| rss <= best + tie_m * tie_m);
        let first = (0..=steps).find(tied)?;
        let last = (0..=steps).rev().find(tied)?;
        let onset_k = 0.5 * (corner(first) + corner(last));
        let (_, deficit_m_per_period) = rss_at(onset_k)?;
        Some(Self { onset_k, deficit_m_per_period })
    }

    /// The compliant contact lasts a fraction of a period: a sample within a period of the
    /// onset may have seen only part of the impulse, and drags the corner's slope. With two
    /// or more samples beyond that, the straight line through them alone is the slide after
    /// the contact; where it meets zero is the impulse's centroid, the onset's estimate
    /// (kept only inside `[first_k, last_k]`).
    pub fn refit_after_contact(&self, residuals: &[(f64, f64)], first_k: f64, last_k: f64) -> Option<Self> {
        let after = || residuals.iter().filter(|(k, _)| *k >= self.onset_k + 1.0);
        let n = after().count() as f64;
        if n < 2.0 {
            return None;
        }
        let (k_mean, e_mean) = after().fold((0.0, 0.0), |(k, e), r| (k + r.0 / n, e + r.1 / n));
        let (ke, kk) = after().fold((0.0, 0.0), |(ke, kk), (k, e)| {
            (ke + (k - k_mean) * (e - e_mean), kk + (k - k_mean) * (k - k_mean))
        });
        let slope = ke / kk;
        let onset_k = k_mean - e_mean / slope;
        (slope < 0.0 && (first_k..=last_k).contains(&onset_k))
            .then_some(Self { onset_k, deficit_m_per_period: -slope })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_quadratic_is_fitted_exactly() {
        let p = |k: f64| 1e-3 + 2e-6 * k - 3e-9 * k * k;
        let t = Trend::fit((100..128).map(|k| (k as f64, p(k as f64))));
        assert!((t.at(131.0) - p(131.0)).abs() < 1e-15);
        assert!((t.slope_m_per_period(131.0) - (2e-6 - 6e-9 * 131.0)).abs() < 1e-14);
        assert!(t.rms_m < 1e-15);
    }

    #[test]
    fn the_hinge_corner_and_slope_come_back_from_exact_residuals() {
        // Onset at 10.3 periods, then 60 nm per period lost (60 µm/s at 1 kHz).
        let e = |k: f64| -60e-9 * (k - 10.3).max(0.0);
        let r: [(f64, f64); 6] = core::array::from_fn(|i| (8.0 + i as f64, e(8.0 + i as f64)));
        let h = Hinge::fit(&r, 8.0, 13.0, 1e-12).expect("a corner");
        assert!((h.onset_k - 10.3).abs() < 1.0 / 32.0, "{h:?}");
        assert!((h.deficit_m_per_period - 60e-9).abs() < 1e-9, "{h:?}");
    }

    #[test]
    fn one_sample_past_the_corner_gives_the_middle_of_its_period() {
        let r = [(8.0, 0.0), (9.0, 0.0), (10.0, -1e-6)];
        let h = Hinge::fit(&r, 8.0, 10.0, 1e-12).expect("a corner");
        assert!((h.onset_k - 9.5).abs() < 1.0 / 32.0, "{h:?}");
        assert!((h.deficit_m_per_period - 2e-6).abs() < 0.1e-6, "{h:?}");
    }

    #[test]
    fn samples_a_period_past_the_corner_alone_give_the_slide_after_the_contact() {
        // The sample at 10 saw a third of the impulse; those after it the whole of it.
        let r = [(8.0, 0.0), (9.0, 0.0), (10.0, -0.1e-6), (11.0, -1.7e-6), (12.0, -2.7e-6)];
        let h = Hinge::fit(&r, 8.0, 10.0, 1e-12).expect("a corner");
        let after = h.refit_after_contact(&r, 8.0, 10.0).expect("two samples after");
        assert!((after.deficit_m_per_period - 1e-6).abs() < 1e-12, "{after:?}");
        assert!((after.onset_k - 9.3).abs() < 1e-9, "{after:?}");
    }

    #[test]
    fn a_slide_that_speeds_up_has_no_contact() {
        let r = [(8.0, 0.0), (9.0, 1e-7), (10.0, 2e-7)];
        assert_eq!(Hinge::fit(&r, 8.0, 10.0, 1e-12), None);
    }
}
