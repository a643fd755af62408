//! A part's form as harmonics of the table angle: what a whole turn of probe runout leaves
//! once the offset (the first harmonic) and the constant are off, so about the
//! least-squares circle (ISO 12181's reference). The planner fits it, the messages carry
//! it, the outputs and plots read it: one definition for all of them.

use core::f64::consts::TAU;

/// The highest lobe (undulations per revolution) a form holds (ISO 12181's 15 undulations
/// per revolution is the coarsest standard filter).
pub const FORM_MAX_LOBE: usize = 15;
/// The lowest: lobe 1 is the offset.
pub const FORM_MIN_LOBE: usize = 2;
/// Lobes a result names as the form's dominant ones.
pub const DOMINANT_LOBES: usize = 3;
/// Points at which a form is evaluated for its peak-to-valley (0.1° apart: a lobe 15's peak
/// is missed by at most (1 − cos(15 · 0.05°)) = 9·10⁻⁵ of its amplitude).
const PROFILE_POINTS: usize = 3600;

/// `Σ cos_m[k] cos kθ + sin_m[k] sin kθ` over lobes [`FORM_MIN_LOBE`]`..=`[`FORM_MAX_LOBE`]
/// (entries below [`FORM_MIN_LOBE`] stay zero), θ the table angle.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FormHarmonics {
    pub cos_m: [f64; FORM_MAX_LOBE + 1],
    pub sin_m: [f64; FORM_MAX_LOBE + 1],
}

impl FormHarmonics {
    /// The form's departure at table angle `theta_rad`.
    pub fn at_m(&self, theta_rad: f64) -> f64 {
        (FORM_MIN_LOBE..=FORM_MAX_LOBE)
            .map(|k| {
                let (s, c) = (k as f64 * theta_rad).sin_cos();
                self.cos_m[k] * c + self.sin_m[k] * s
            })
            .sum()
    }

    /// Lobe k's amplitude.
    pub fn amplitude_m(&self, lobe: usize) -> f64 {
        self.cos_m[lobe].hypot(self.sin_m[lobe])
    }

    /// Highest minus lowest departure over the turn: the roundness.
    pub fn peak_to_valley_m(&self) -> f64 {
        let values = (0..PROFILE_POINTS).map(|i| self.at_m(TAU * i as f64 / PROFILE_POINTS as f64));
        let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
        hi - lo
    }

    /// The `n` largest lobes, largest first, as (lobes, amplitude).
    pub fn dominant_lobes(&self, n: usize) -> Vec<(usize, f64)> {
        let mut lobes: Vec<(usize, f64)> =
            (FORM_MIN_LOBE..=FORM_MAX_LOBE).map(|k| (k, self.amplitude_m(k))).collect();
        lobes.sort_by(|a, b| b.1.total_cmp(&a.1));
        lobes.truncate(n);
        lobes
    }

    /// This form less `other`, lobe by lobe.
    pub fn minus(&self, other: &Self) -> Self {
        Self {
            cos_m: core::array::from_fn(|k| self.cos_m[k] - other.cos_m[k]),
            sin_m: core::array::from_fn(|k| self.sin_m[k] - other.sin_m[k]),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roundness_of_an_oval_and_a_trilobe() {
        let mut oval = FormHarmonics::default();
        oval.cos_m[2] = 0.5e-6;
        assert!((oval.peak_to_valley_m() - 1.0e-6).abs() < 1e-12, "{oval:?}");
        assert_eq!(oval.dominant_lobes(DOMINANT_LOBES)[0], (2, 0.5e-6));
        // Lobes 2 and 3 in phase at 0: the peaks add there (2 a), the valleys do not.
        let mut two = oval;
        two.sin_m[3] = 0.2e-6;
        let dominant = two.dominant_lobes(DOMINANT_LOBES);
        assert_eq!(dominant[0].0, 2);
        assert_eq!(dominant[1], (3, 0.2e-6));
        let pv = two.peak_to_valley_m();
        assert!(pv > 1.0e-6 && pv < 1.4e-6, "{pv}");
        assert_eq!(two.minus(&oval).amplitude_m(2), 0.0);
        assert_eq!(two.minus(&oval).amplitude_m(3), 0.2e-6);
    }
}
