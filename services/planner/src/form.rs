//! A part's form: how far its edge departs from a circle, as the probe measures it.
//!
//! Over a whole revolution the form's lobes (2 and up) are orthogonal to the first harmonic
//! that carries the offset, so a fit of both tells them apart; the form is what is left, as
//! harmonics of the table angle, and its roundness is their peak-to-valley about the
//! least-squares circle (ISO 12181's reference: the first harmonic and the constant taken
//! off). Over part of a turn they are not orthogonal: [`first_harmonic_leakage`] is how
//! much of a lobe a fit of the offset alone takes for offset.

use nalgebra::{Matrix2x3, Matrix3, Vector3};

pub use cell_shared::form::{FormHarmonics, FORM_MAX_LOBE as MAX_LOBE, FORM_MIN_LOBE as MIN_LOBE};

/// Worst case, over the lobe's phase, of the first-harmonic amplitude that a least-squares
/// fit of a constant and the first harmonic takes from one unit of lobe `lobe` read at
/// `angles_rad`: the offset error per metre of that lobe's amplitude. The fit is the one
/// the geometric fit reduces to at small offsets (the part's radius is not fitted there).
pub fn first_harmonic_leakage(angles_rad: impl Iterator<Item = f64> + Clone, lobe: u32) -> f64 {
    let mut normal = Matrix3::zeros();
    // Columns: the fit's right-hand side for a lobe of phase 0 (cos kθ) and of phase π/2
    // (−sin kθ); any phase is a unit combination of the two.
    let mut rhs = nalgebra::Matrix3x2::zeros();
    for theta in angles_rad {
        let (s1, c1) = theta.sin_cos();
        let (sk, ck) = (lobe as f64 * theta).sin_cos();
        let a = Vector3::new(1.0, c1, s1);
        normal += a * a.transpose();
        rhs.column_mut(0).axpy(ck, &a, 1.0);
        rhs.column_mut(1).axpy(-sk, &a, 1.0);
    }
    let Some(inverse) = normal.try_inverse() else { return f64::INFINITY };
    let fitted = inverse * rhs;
    // The first harmonic's (cos, sin) coefficients as a map of the lobe's (cos p, sin p):
    // its largest gain is the largest singular value.
    let first: Matrix2x3<f64> = Matrix2x3::new(0.0, 1.0, 0.0, 0.0, 0.0, 1.0);
    let gain = first * fitted;
    gain.singular_values().max()
}

/// `n` table angles evenly over `arc_rad` from 0, both ends included.
pub fn arc_angles(arc_rad: f64, n: usize) -> impl Iterator<Item = f64> + Clone {
    let step = arc_rad / (n.max(2) - 1) as f64;
    (0..n).map(move |i| i as f64 * step)
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::{FRAC_PI_2, PI, TAU};

    /// The quarter-turn fit's leakage, per µm of form: 3.49 µm of offset for 2 lobes, 6.21
    /// for 3; over half a turn 2.235 and 1.41; over a whole turn none (to sampling).
    #[test]
    fn leakage_of_form_into_the_offset_by_arc() {
        let leak = |arc, lobe| first_harmonic_leakage(arc_angles(arc, 500), lobe);
        for (arc, lobe, expected) in
            [(FRAC_PI_2, 2, 3.493), (FRAC_PI_2, 3, 6.207), (PI, 2, 2.235), (PI, 3, 1.411)]
        {
            let got = leak(arc, lobe);
            assert!((got - expected).abs() < 0.001, "{lobe} lobes over {arc} rad: {got}, not {expected}");
        }
        // A whole turn of samples (the closing sample repeats the first: not quite uniform).
        for lobe in 2..=MAX_LOBE as u32 {
            assert!(leak(TAU, lobe) < 0.005, "{lobe}: {}", leak(TAU, lobe));
            let uniform = (0..1000).map(|i| TAU * i as f64 / 1000.0);
            assert!(first_harmonic_leakage(uniform, lobe) < 1e-12, "{lobe}");
        }
    }

    /// The leakage is what a real fit does: an oval part's readings over a quarter turn,
    /// fitted for a constant and the first harmonic, give an offset of the leakage's size.
    #[test]
    fn the_leakage_is_the_worst_case_of_a_real_fit() {
        let angles: Vec<f64> = arc_angles(FRAC_PI_2, 400).collect();
        let bound = first_harmonic_leakage(angles.iter().copied(), 2);
        let mut worst: f64 = 0.0;
        for phase_deg in 0..180 {
            let p = f64::to_radians(phase_deg as f64);
            let (mut n, mut b) = (Matrix3::zeros(), Vector3::zeros());
            for &t in &angles {
                let a = Vector3::new(1.0, t.cos(), t.sin());
                n += a * a.transpose();
                b += a * (2.0 * t + p).cos();
            }
            let x = n.try_inverse().unwrap() * b;
            worst = worst.max(x[1].hypot(x[2]));
        }
        assert!(worst <= bound + 1e-9 && worst > 0.99 * bound, "{worst} vs {bound}");
    }
}
