//! Periodic departures from a perfect circle: a part's form (its edge's radius as a function
//! of the angle on the part) and a spindle's repeatable error motion (as a function of the
//! table's angle). Both are sums of lobes drawn once from the plant's seed, with amplitudes
//! falling as 1/k as turned and ground parts' do, scaled to a stated peak-to-valley.
//!
//! The truth's roundness is not read off the harmonics: it is the peak-to-valley of the
//! profile's points about their least-squares circle, fitted to the points (ISO 12181's
//! reference), as a roundness instrument would evaluate it.

use core::f64::consts::TAU;

use nalgebra::{Matrix3, Vector2, Vector3};

use crate::rng::Rng;

/// Points at which a profile is evaluated for its least-squares circle (0.1° apart).
const PROFILE_POINTS: usize = 3600;
/// Gauss–Newton iterations of the least-squares circle (from the nominal circle it settles
/// in two or three for micrometre forms).
const CIRCLE_ITERATIONS: usize = 8;

/// One lobe: `amplitude_m · cos(lobes · θ + phase_rad)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lobe {
    pub lobes: u32,
    pub amplitude_m: f64,
    pub phase_rad: f64,
}

/// A sum of lobes.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Profile {
    pub lobes: Vec<Lobe>,
}

/// A profile's least-squares circle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LeastSquaresCircle {
    /// Its centre relative to the nominal circle's (in the profile's own frame).
    pub centre_m: Vector2<f64>,
    pub radius_m: f64,
    /// Peak-to-valley of the profile's points about it: the roundness.
    pub roundness_m: f64,
}

impl Profile {
    /// Lobes `first..=last` with amplitudes ∝ u/k (u uniform in [0.3, 1]) and uniform
    /// phases, scaled so that the profile's own peak-to-valley is `peak_to_valley_m`.
    pub fn draw(peak_to_valley_m: f64, first: u32, last: u32, rng: &mut Rng) -> Self {
        if peak_to_valley_m <= 0.0 || last < first {
            return Self::default();
        }
        let lobes: Vec<Lobe> = (first..=last)
            .map(|k| Lobe {
                lobes: k,
                amplitude_m: (0.3 + 0.7 * rng.uniform()) / k as f64,
                phase_rad: TAU * rng.uniform(),
            })
            .collect();
        let mut profile = Self { lobes };
        let scale = peak_to_valley_m / profile.peak_to_valley_m();
        for lobe in &mut profile.lobes {
            lobe.amplitude_m *= scale;
        }
        profile
    }

    /// The departure at angle `theta_rad`.
    pub fn at_m(&self, theta_rad: f64) -> f64 {
        self.lobes.iter().map(|l| l.amplitude_m * (l.lobes as f64 * theta_rad + l.phase_rad).cos()).sum()
    }

    /// Highest minus lowest departure (over 0.1° steps).
    pub fn peak_to_valley_m(&self) -> f64 {
        let values = (0..PROFILE_POINTS).map(|i| self.at_m(TAU * i as f64 / PROFILE_POINTS as f64));
        let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
        if lo.is_finite() {
            hi - lo
        } else {
            0.0
        }
    }

    /// The least-squares circle of the edge `radius_m + at_m(θ)`, fitted to its points by
    /// Gauss–Newton on the radial distances (centre and radius free).
    pub fn least_squares_circle(&self, radius_m: f64) -> LeastSquaresCircle {
        let points: Vec<Vector2<f64>> = (0..PROFILE_POINTS)
            .map(|i| {
                let theta = TAU * i as f64 / PROFILE_POINTS as f64;
                Vector2::new(theta.cos(), theta.sin()) * (radius_m + self.at_m(theta))
            })
            .collect();
        let (mut centre, mut rho) = (Vector2::zeros(), radius_m);
        for _ in 0..CIRCLE_ITERATIONS {
            let (mut jtj, mut jtr) = (Matrix3::zeros(), Vector3::zeros());
            for p in &points {
                let d = p - centre;
                let dist = d.norm();
                let j = Vector3::new(-d.x / dist, -d.y / dist, -1.0);
                let r = dist - rho;
                jtj += j * j.transpose();
                jtr -= j * r;
            }
            let Some(step) = jtj.try_inverse().map(|inv| inv * jtr) else { break };
            centre += Vector2::new(step[0], step[1]);
            rho += step[2];
        }
        let deviations = points.iter().map(|p| (p - centre).norm() - rho);
        let (lo, hi) =
            deviations.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
        LeastSquaresCircle { centre_m: centre, radius_m: rho, roundness_m: hi - lo }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_drawn_profile_has_the_stated_peak_to_valley_and_its_lobes() {
        let mut rng = Rng::new(3);
        let p = Profile::draw(2.0e-6, 2, 12, &mut rng);
        assert_eq!(p.lobes.len(), 11);
        assert!((p.peak_to_valley_m() - 2.0e-6).abs() < 1e-15, "{}", p.peak_to_valley_m());
        // Falling with the lobe number, within the draw's 0.3–1 spread.
        assert!(p.lobes[0].amplitude_m > p.lobes[10].amplitude_m);
        assert_eq!(Profile::draw(0.0, 2, 12, &mut rng), Profile::default());
    }

    /// An oval 1 µm out of round: its least-squares circle sits on its centre with its
    /// radius, and its roundness is 1 µm; an offset circle's is found where it is.
    #[test]
    fn the_least_squares_circle_of_an_oval_and_of_an_offset_circle() {
        let oval = Profile { lobes: vec![Lobe { lobes: 2, amplitude_m: 0.5e-6, phase_rad: 0.3 }] };
        let c = oval.least_squares_circle(0.03);
        assert!(c.centre_m.norm() < 1e-12, "{c:?}");
        assert!((c.radius_m - 0.03).abs() < 1e-12, "{c:?}");
        assert!((c.roundness_m - 1.0e-6).abs() < 1e-10, "{c:?}");
        // A first harmonic is not form: the edge of a circle whose centre is 2 µm off along
        // 40° (to first order).
        let shifted = Profile { lobes: vec![Lobe { lobes: 1, amplitude_m: 2e-6, phase_rad: -0.7 }] };
        let c = shifted.least_squares_circle(0.03);
        assert!((c.centre_m - Vector2::new(0.7f64.cos(), 0.7f64.sin()) * 2e-6).norm() < 1e-10, "{c:?}");
        assert!(c.roundness_m < 1e-9, "{c:?}");
    }
}
