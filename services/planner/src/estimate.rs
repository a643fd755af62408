//! Offset of the part from probe runout over a table revolution.
//!
//! The runout a radial probe reads of a disc of radius R whose centre sits at distance d
//! from the table axis is `d·cos β + sqrt(R² − d² sin² β) − R`, β the angle between the
//! offset and the probe line. The square root holds only even harmonics, so the first
//! harmonic of the runout over a revolution is exactly `d·cos β`. A least-squares fit of a
//! constant, the first harmonic and the even harmonics 2 to 8 of the table angle gives d
//! and its direction (the even terms soak up the geometry, so the residual is noise); the
//! normal equations accumulate sample by sample.
//!
//! The even harmonics of the square root fall off only as (d/R)^2k: beyond about 0.6 R the
//! truncated series leaves a residual far above the probe's noise. From the harmonic fit's
//! start, a Gauss–Newton fit of the disc's exact runout (offset, direction, the part's radius
//! and the probe's zero) then measures the whole range up to nearly R; it needs the
//! revolution's samples, which the fit keeps (a few thousand pairs in the planner, never in
//! motion).
//!
//! Real parts are not round: over a whole turn the fit takes the form's lobes 2 to
//! [`MAX_LOBE`] too (orthogonal there to the offset's first harmonic), and the estimate
//! carries the form it measured (see [`crate::form`]). Over part of a turn the form leaks
//! into the offset and no form is reported: such an estimate may aim a strike, never end a
//! cycle.
//!
//! The probe's range is finite: readings at its end stops are counted but not fitted. The
//! geometric fit fits points, so it measures from the arc the probe did read; the harmonic
//! series needs the whole revolution, so a partly saturated one starts from a circle fitted
//! to the edge points read instead. Too little arc in range is refused, naming the probe.

use cell_shared::config::ProbeTip;
use cell_shared::probe::{Probe, MIN_IN_RANGE_FRACTION};
use nalgebra::{DMatrix, DVector, Matrix3, Matrix4, SMatrix, SVector, Vector3, Vector4};

use crate::form::{FormHarmonics, MAX_LOBE, MIN_LOBE};

/// Constant and harmonics 1 to [`MAX_LOBE`]: the offset, the disc's geometry (even
/// harmonics) and the part's form.
const TERMS: usize = 1 + 2 * MAX_LOBE;

/// The fitted offset, in the table's frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OffsetEstimate {
    pub magnitude_m: f64,
    /// Direction of the offset in the table frame (world direction = this + table angle).
    pub table_frame_angle_rad: f64,
    /// Standard error of the magnitude.
    pub magnitude_std_error_m: f64,
    /// RMS of the fit residual.
    pub residual_rms_m: f64,
    /// Readings fitted: those inside the probe's range.
    pub samples: usize,
    /// The form measured with the offset: only from a whole turn, the one measurement that
    /// tells the two apart.
    pub form: Option<FormHarmonics>,
}

impl OffsetEstimate {
    /// The offset as a vector in the table frame.
    pub fn table_frame_m(&self) -> nalgebra::Vector2<f64> {
        let (s, c) = self.table_frame_angle_rad.sin_cos();
        nalgebra::Vector2::new(c, s) * self.magnitude_m
    }
}

/// Why no estimate could be made.
#[derive(Debug, Clone, PartialEq)]
pub enum EstimateError {
    TooFewSamples {
        samples: usize,
        needed: usize,
    },
    Singular,
    /// A quarter of a revolution or more of bit-identical readings: no working probe on a
    /// turning part reads that (its noise alone changes every reading).
    ProbeFrozen {
        identical_readings: usize,
    },
    /// Too little of the revolution read inside the probe's range (the rest at its end
    /// stops): the offset is beyond what the probe can measure.
    OutOfProbeRange {
        in_range: usize,
        readings: usize,
    },
}

impl core::fmt::Display for EstimateError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            EstimateError::TooFewSamples { samples, needed } => {
                write!(f, "only {samples} probe samples, need at least {needed}")
            }
            EstimateError::Singular => f.write_str("probe samples do not span the table revolution"),
            EstimateError::ProbeFrozen { identical_readings } => {
                write!(f, "the probe repeated one reading {identical_readings} times in a row: it is frozen")
            }
            EstimateError::OutOfProbeRange { in_range, readings } => write!(
                f,
                "only {in_range} of {readings} probe readings inside the probe's range, at least {:.0} % needed",
                100.0 * MIN_IN_RANGE_FRACTION
            ),
        }
    }
}

/// Accumulates (table angle, runout) pairs.
#[derive(Debug, Clone)]
pub struct RunoutFit {
    probe: Probe,
    /// Readings at the probe's end stops (not fitted).
    saturated: usize,
    ata: SMatrix<f64, TERMS, TERMS>,
    aty: SVector<f64, TERMS>,
    yty: f64,
    samples: usize,
    last_runout_m: Option<f64>,
    identical_run: usize,
    longest_identical_run: usize,
    /// (table angle, runout) of every sample, for the geometric fit.
    readings: Vec<(f64, f64)>,
    /// Lowest and highest table angle read (saturated readings too).
    angles_rad: Option<(f64, f64)>,
    /// The probe's lag in sample periods (0: not compensated) and the last angle read: a
    /// reading is taken at the angle the table had when the edge was where it reads.
    lag_periods: f64,
    last_angle_rad: Option<f64>,
}

/// A fit over at least this share of a revolution is a whole turn's (the harmonic series
/// needs the whole turn; a shorter arc is fitted by the disc's geometry alone).
const WHOLE_TURN: f64 = 0.99;

/// Gauss–Newton iterations of the geometric fit at most (from the harmonic fit's start it
/// converges in a handful).
const GEOMETRIC_ITERATIONS: usize = 30;
/// The part's radius is fitted only from offsets above this fraction of it (below, the
/// radius hardly shows in the runout and is left at what the cell believes).
const FIT_RADIUS_ABOVE: f64 = 0.05;

/// 1, then cos kθ and sin kθ for k = 1 to [`MAX_LOBE`] (by angle addition from the first).
fn regressors(table_angle_rad: f64) -> SVector<f64, TERMS> {
    let (s1, c1) = table_angle_rad.sin_cos();
    let mut a = SVector::<f64, TERMS>::zeros();
    a[0] = 1.0;
    let (mut c, mut s) = (c1, s1);
    for k in 1..=MAX_LOBE {
        a[2 * k - 1] = c;
        a[2 * k] = s;
        (c, s) = (c * c1 - s * s1, s * c1 + c * s1);
    }
    a
}

impl RunoutFit {
    pub fn new(probe: Probe) -> Self {
        Self {
            probe,
            saturated: 0,
            ata: SMatrix::zeros(),
            aty: SVector::zeros(),
            yty: 0.0,
            samples: 0,
            last_runout_m: None,
            identical_run: 0,
            longest_identical_run: 0,
            readings: Vec::new(),
            angles_rad: None,
            lag_periods: 0.0,
            last_angle_rad: None,
        }
    }

    /// A fit of readings `period_s` apart, each lagging the edge by the probe's lag.
    pub fn sampled_every(probe: Probe, period_s: f64) -> Self {
        Self { lag_periods: probe.lag_s / period_s, ..Self::new(probe) }
    }

    pub fn add(&mut self, table_angle_rad: f64, runout_m: f64) {
        let last_angle_rad = self.last_angle_rad.replace(table_angle_rad);
        let table_angle_rad = match last_angle_rad {
            Some(last) => table_angle_rad - (table_angle_rad - last) * self.lag_periods,
            // The first reading of a lagging probe: the table's rate, so the angle it
            // belongs to, is not known yet.
            None if self.lag_periods > 0.0 => return,
            None => table_angle_rad,
        };
        let (lo, hi) = self.angles_rad.unwrap_or((table_angle_rad, table_angle_rad));
        self.angles_rad = Some((lo.min(table_angle_rad), hi.max(table_angle_rad)));
        if self.probe.saturated(runout_m) {
            self.saturated += 1;
            return;
        }
        // A frozen probe repeats its raw reading; the fit takes the calibrated spindle error off.
        self.identical_run = if self.last_runout_m == Some(runout_m) { self.identical_run + 1 } else { 1 };
        self.longest_identical_run = self.longest_identical_run.max(self.identical_run);
        self.last_runout_m = Some(runout_m);
        let runout_m = runout_m - self.probe.spindle_error_at_m(table_angle_rad);
        let a = regressors(table_angle_rad);
        self.ata += a * a.transpose();
        self.aty += a * runout_m;
        self.yty += runout_m * runout_m;
        self.samples += 1;
        self.readings.push((table_angle_rad, runout_m));
    }

    pub fn samples(&self) -> usize {
        self.samples
    }

    /// The table arc the readings span.
    pub fn arc_rad(&self) -> f64 {
        self.angles_rad.map_or(0.0, |(lo, hi)| hi - lo)
    }

    /// Solves the fit. `probe_angle_rad` is the probe line's direction in the world frame,
    /// `part_radius_m` the part's radius as the cell believes it (the geometric fit's start).
    pub fn estimate(
        &self,
        probe_angle_rad: f64,
        part_radius_m: f64,
    ) -> Result<OffsetEstimate, EstimateError> {
        // A ball rides on a part its radius larger.
        let radius_m = part_radius_m + self.probe.geometry.tip_radius_m;
        let readings = self.samples + self.saturated;
        if (self.samples as f64) < MIN_IN_RANGE_FRACTION * readings as f64 {
            return Err(EstimateError::OutOfProbeRange { in_range: self.samples, readings });
        }
        let needed = 4 * TERMS;
        if self.samples < needed {
            return Err(EstimateError::TooFewSamples { samples: self.samples, needed });
        }
        if self.longest_identical_run * 4 >= self.samples {
            return Err(EstimateError::ProbeFrozen { identical_readings: self.longest_identical_run });
        }
        if self.saturated > 0 || self.arc_rad() < WHOLE_TURN * core::f64::consts::TAU {
            let (d, psi) = self.circle_start(probe_angle_rad, radius_m).ok_or(EstimateError::Singular)?;
            let no_form = vec![0.0; self.readings.len()];
            let fit = self.geometric_fit(d, psi, probe_angle_rad, radius_m, &no_form);
            return fit.map(|f| f.estimate).ok_or(EstimateError::Singular);
        }
        let harmonic = self.harmonic_estimate(probe_angle_rad)?;
        let (d, psi) = (harmonic.magnitude_m, harmonic.table_frame_angle_rad);
        Ok(self.form_aware_estimate(d, psi, probe_angle_rad, radius_m).unwrap_or(harmonic))
    }

    /// A whole turn: the disc's geometry and the form's lobes, fitted in turn (each is
    /// orthogonal to the other over the turn, so two rounds settle both).
    fn form_aware_estimate(
        &self,
        start_m: f64,
        start_rad: f64,
        probe_angle_rad: f64,
        radius_m: f64,
    ) -> Option<OffsetEstimate> {
        let mut form_m = vec![0.0; self.readings.len()];
        let (mut d, mut psi) = (start_m, start_rad);
        let mut form = FormHarmonics::default();
        for _ in 0..2 {
            let e = self.geometric_fit(d, psi, probe_angle_rad, radius_m, &form_m)?;
            (d, psi) = (e.estimate.magnitude_m, e.estimate.table_frame_angle_rad);
            form = self.fit_form(&e.residuals_m, &form_m)?;
            for (f, &(theta, _)) in form_m.iter_mut().zip(&self.readings) {
                *f = form.at_m(theta);
            }
        }
        // What is left once both are off is the probe's noise; the form's lobes are
        // unknowns of the fit too, so they count against its degrees of freedom.
        let e = self.geometric_fit(d, psi, probe_angle_rad, radius_m, &form_m)?;
        let n = self.readings.len();
        let dof = n.saturating_sub(4 + 2 * (MAX_LOBE + 1 - MIN_LOBE)).max(1);
        let std_error_m = e.estimate.magnitude_std_error_m * ((n - 4) as f64 / dof as f64).sqrt();
        Some(OffsetEstimate { magnitude_std_error_m: std_error_m, form: Some(form), ..e.estimate })
    }

    /// The form's lobes fitted to what the disc leaves (`residuals_m`, the form already
    /// taken off being `form_m`), by linear least squares with a constant.
    fn fit_form(&self, residuals_m: &[f64], form_m: &[f64]) -> Option<FormHarmonics> {
        let columns = 1 + 2 * (MAX_LOBE + 1 - MIN_LOBE);
        let mut ata = DMatrix::<f64>::zeros(columns, columns);
        let mut aty = DVector::<f64>::zeros(columns);
        let mut a = DVector::<f64>::zeros(columns);
        for ((&(theta, _), r), f) in self.readings.iter().zip(residuals_m).zip(form_m) {
            let h = regressors(theta);
            a[0] = 1.0;
            for k in MIN_LOBE..=MAX_LOBE {
                let j = 1 + 2 * (k - MIN_LOBE);
                a[j] = h[2 * k - 1];
                a[j + 1] = h[2 * k];
            }
            ata.syger(1.0, &a, &a, 1.0);
            aty.axpy(r + f, &a, 1.0);
        }
        let x = ata.cholesky()?.solve(&aty);
        let mut form = FormHarmonics::default();
        for k in MIN_LOBE..=MAX_LOBE {
            let j = 1 + 2 * (k - MIN_LOBE);
            form.cos_m[k] = x[j];
            form.sin_m[k] = x[j + 1];
        }
        Some(form)
    }

    /// The part's centre (distance, table-frame direction) from an algebraic circle fit
    /// (x² + y² + D x + E y + F = 0, linear least squares) to the edge points the probe
    /// read: the reading plus the believed radius along the probe line, turned into the
    /// table frame. Good on any arc, and close enough for the geometric fit to finish.
    fn circle_start(&self, probe_angle_rad: f64, radius_m: f64) -> Option<(f64, f64)> {
        let (mut ata, mut atb) = (Matrix3::zeros(), Vector3::zeros());
        for &(theta, y) in &self.readings {
            let (sin_phi, cos_phi) = (probe_angle_rad - theta).sin_cos();
            let rho = radius_m + y;
            let a = Vector3::new(rho * cos_phi, rho * sin_phi, 1.0);
            ata += a * a.transpose();
            atb -= a * (rho * rho);
        }
        let p = ata.try_inverse()? * atb;
        let (x, y) = (-0.5 * p[0], -0.5 * p[1]);
        let d = x.hypot(y);
        d.is_finite().then_some((d, y.atan2(x)))
    }

    fn harmonic_estimate(&self, probe_angle_rad: f64) -> Result<OffsetEstimate, EstimateError> {
        let inverse = self.ata.try_inverse().ok_or(EstimateError::Singular)?;
        let beta = inverse * self.aty;
        let residual_ss =
            (self.yty - 2.0 * beta.dot(&self.aty) + (beta.transpose() * self.ata * beta)[0]).max(0.0);
        let dof = (self.samples - TERMS) as f64;
        let sigma2 = residual_ss / dof;
        let (a, b) = (beta[1], beta[2]);
        let magnitude = a.hypot(b);
        // Var(|(a,b)|) by the delta method.
        let magnitude_var = if magnitude > 0.0 {
            let (ua, ub) = (a / magnitude, b / magnitude);
            sigma2 * (ua * ua * inverse[(1, 1)] + 2.0 * ua * ub * inverse[(1, 2)] + ub * ub * inverse[(2, 2)])
        } else {
            sigma2 * inverse[(1, 1)]
        };
        // a = d cos(ψ − α), b = −d sin(ψ − α).
        Ok(OffsetEstimate {
            magnitude_m: magnitude,
            table_frame_angle_rad: probe_angle_rad + (-b).atan2(a),
            magnitude_std_error_m: magnitude_var.max(0.0).sqrt(),
            residual_rms_m: (residual_ss / self.samples as f64).sqrt(),
            samples: self.samples,
            form: None,
        })
    }
}

/// A geometric fit's estimate and what it leaves of each reading.
struct GeometricFit {
    estimate: OffsetEstimate,
    residuals_m: Vec<f64>,
}

impl RunoutFit {
    /// Gauss–Newton on y(θ) = d·cos β + √(R² − d²·sin² β) + k, β = ψ + θ − probe angle,
    /// of the readings less `form_m` (the form at each reading), from (`start_m`,
    /// `start_rad`). None when it does not converge to a disc that covers the axis.
    fn geometric_fit(
        &self,
        start_m: f64,
        start_rad: f64,
        probe_angle_rad: f64,
        radius_m: f64,
        form_m: &[f64],
    ) -> Option<GeometricFit> {
        // A flat anvil's reading holds no radius at all.
        let fit_radius = start_m > FIT_RADIUS_ABOVE * radius_m && self.probe.geometry.tip == ProbeTip::Ball;
        let mut p = Vector4::new(start_m, start_rad, radius_m, 0.0);
        let (_, _, mean_residual, _) = self.normal_equations(&p, probe_angle_rad, fit_radius, form_m)?;
        p[3] = mean_residual;
        for _ in 0..GEOMETRIC_ITERATIONS {
            let (jtj, jtr, _, _) = self.normal_equations(&p, probe_angle_rad, fit_radius, form_m)?;
            let step = jtj.try_inverse()? * jtr;
            p += step;
            if step[0].abs() < 1e-13 && step[1].abs() < 1e-12 {
                break;
            }
        }
        let (jtj, _, _, residual_ss) = self.normal_equations(&p, probe_angle_rad, fit_radius, form_m)?;
        let covariance = jtj.try_inverse()?;
        let n = self.readings.len();
        let sigma2 = residual_ss / (n - 4) as f64;
        let (d, psi) = if p[0] < 0.0 { (-p[0], p[1] + core::f64::consts::PI) } else { (p[0], p[1]) };
        let std_error = (sigma2 * covariance[(0, 0)]).max(0.0).sqrt();
        let estimate = OffsetEstimate {
            magnitude_m: d,
            table_frame_angle_rad: psi,
            magnitude_std_error_m: std_error,
            residual_rms_m: (residual_ss / n as f64).sqrt(),
            samples: self.samples,
            form: None,
        };
        let residuals_m = self
            .readings
            .iter()
            .zip(form_m)
            .map(|(&(theta, y), f)| y - f - self.disc_model(&p, theta, probe_angle_rad).0)
            .collect();
        (d.is_finite() && std_error.is_finite()).then_some(GeometricFit { estimate, residuals_m })
    }

    /// The runout of a round part at parameters p = (d, ψ, R, k), R with the ball's radius,
    /// and table angle θ, as the probe's geometry reads it (see
    /// [`cell_shared::probe::ProbeGeometry::runout_m`]), and its gradient in p. NaN when the
    /// probe's line would miss the part.
    fn disc_model(&self, p: &Vector4<f64>, theta: f64, probe_angle_rad: f64) -> (f64, Vector4<f64>) {
        let (d, psi, r, k) = (p[0], p[1], p[2], p[3]);
        let (sin_b, cos_b) = (psi + theta - probe_angle_rad).sin_cos();
        if self.probe.geometry.tip == ProbeTip::Flat {
            return (d * cos_b + k, Vector4::new(cos_b, -d * sin_b, 0.0, 1.0));
        }
        let across = d * sin_b - self.probe.geometry.line_offset_m;
        let s2 = r * r - across * across;
        if s2 <= 0.0 {
            return (f64::NAN, Vector4::zeros());
        }
        let s = s2.sqrt();
        let gradient =
            Vector4::new(cos_b - across * sin_b / s, -d * sin_b - across * d * cos_b / s, r / s, 1.0);
        (d * cos_b + s + k, gradient)
    }

    /// JᵀJ, Jᵀr, the mean residual and the residual sum of squares at parameters p = (d, ψ,
    /// R, k); the radius column is zero (and its diagonal one) when the radius is not fitted.
    /// None when the disc would not cover the axis at some angle (d > R).
    fn normal_equations(
        &self,
        p: &Vector4<f64>,
        probe_angle_rad: f64,
        fit_radius: bool,
        form_m: &[f64],
    ) -> Option<(Matrix4<f64>, Vector4<f64>, f64, f64)> {
        let mut jtj = Matrix4::zeros();
        let mut jtr = Vector4::zeros();
        let (mut sum_r, mut sum_rr) = (0.0, 0.0);
        for (&(theta, y), f) in self.readings.iter().zip(form_m) {
            let (model, mut j) = self.disc_model(p, theta, probe_angle_rad);
            if !model.is_finite() {
                return None;
            }
            if !fit_radius {
                j[2] = 0.0;
            }
            let residual = y - f - model;
            jtj += j * j.transpose();
            jtr += j * residual;
            sum_r += residual;
            sum_rr += residual * residual;
        }
        if !fit_radius {
            jtj[(2, 2)] = 1.0;
        }
        Some((jtj, jtr, sum_r / self.readings.len() as f64, sum_rr))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::{FRAC_PI_2, TAU};

    /// Exact runout of a disc (radius r, centre at d along ψ in the table frame).
    fn runout(d: f64, psi: f64, r: f64, table: f64, probe: f64) -> f64 {
        cell_shared::probe::disc_runout_m(d, psi + table - probe, r)
    }

    fn fit(d: f64, psi: f64, noise: impl Fn(usize) -> f64) -> OffsetEstimate {
        fit_disc(d, psi, 0.03, 0.03, noise)
    }

    /// The default gauge (±30 mm, 50 nm), a point on a line through the axis, without lag.
    fn default_probe() -> Probe {
        let gauge = Probe::new(&cell_shared::config::AxesSection::default());
        Probe { geometry: cell_shared::probe::ProbeGeometry::POINT, lag_s: 0.0, ..gauge }
    }

    /// A probe of ±`half_range_m` with 50 nm resolution.
    fn narrow_probe(half_range_m: f64) -> Probe {
        Probe { range_min_m: -half_range_m, range_max_m: half_range_m, ..default_probe() }
    }

    /// A revolution of a disc of radius `r_true`, fitted by a cell that believes `r_believed`.
    fn fit_disc(
        d: f64,
        psi: f64,
        r_true: f64,
        r_believed: f64,
        noise: impl Fn(usize) -> f64,
    ) -> OffsetEstimate {
        read_disc(default_probe(), d, psi, r_true, noise).estimate(FRAC_PI_2, r_believed).unwrap()
    }

    /// A revolution of 2000 readings of a disc through `probe`.
    fn read_disc(probe: Probe, d: f64, psi: f64, r_true: f64, noise: impl Fn(usize) -> f64) -> RunoutFit {
        let mut f = RunoutFit::new(probe);
        let n = 2000;
        for i in 0..n {
            let table = 0.3 + TAU * i as f64 / n as f64;
            f.add(table, probe.reading_m(runout(d, psi, r_true, table, FRAC_PI_2) + noise(i)));
        }
        f
    }

    /// Deterministic pseudo-noise of 0.25 µm rms.
    fn probe_noise(i: usize) -> f64 {
        0.25e-6 * 2f64.sqrt() * ((i as f64) * 12.9898).sin()
    }

    /// A spindle error of 1.5 µm once per revolution reads as 1.5 µm of offset to one probe;
    /// calibrated (`axes.probe_spindle_error_m`, `_phase_rad`), it is taken off each reading.
    #[test]
    fn a_calibrated_spindle_error_is_taken_off_the_readings() {
        let (d, psi, r) = (2e-6, 0.7, 0.03);
        let (amplitude_m, phase_rad) = (1.5e-6, 2.0);
        let read = |probe: Probe| {
            let mut f = RunoutFit::new(probe);
            for i in 0..2000 {
                let table = 0.3 + TAU * i as f64 / 2000.0;
                let spindle = amplitude_m * (table + phase_rad).cos();
                f.add(table, probe.reading_m(runout(d, psi, r, table, FRAC_PI_2) + spindle));
            }
            f.estimate(FRAC_PI_2, r).unwrap()
        };
        let uncalibrated = read(default_probe());
        assert!((uncalibrated.magnitude_m - d).abs() > 0.5e-6, "{uncalibrated:?}");
        let calibrated =
            read(Probe { spindle_error_m: amplitude_m, spindle_phase_rad: phase_rad, ..default_probe() });
        assert!((calibrated.magnitude_m - d).abs() < 0.05e-6, "{calibrated:?}");
    }

    #[test]
    fn measures_from_a_twentieth_to_nine_tenths_of_the_radius_at_any_phase() {
        let r = 0.03;
        for fraction in [0.05, 0.2, 0.5, 0.7, 0.8, 0.9] {
            for phase_deg in [-170.0, -90.0, -20.0, 0.0, 45.0, 135.0] {
                let (d, psi) = (fraction * r, f64::to_radians(phase_deg));
                let e = fit_disc(d, psi, r, r, probe_noise);
                let allowed = 1e-3 * d + 1e-6;
                assert!((e.magnitude_m - d).abs() < allowed, "{fraction} R at {phase_deg}°: {e:?}");
                let angle_error = cell_shared::geometry::wrap_pi(e.table_frame_angle_rad - psi);
                assert!(angle_error.abs() * d < allowed, "{fraction} R at {phase_deg}°: {angle_error} rad");
                // The probe's noise is all that is left (the harmonic series alone leaves
                // tens of micrometres at 0.9 R).
                assert!(e.residual_rms_m < 0.3e-6, "{fraction} R at {phase_deg}°: residual {e:?}");
            }
        }
    }

    #[test]
    fn a_part_radius_other_than_believed_does_not_bias_a_large_offset() {
        for (r_true, d) in [(0.0302, 0.027), (0.0298, 0.025), (0.0302, 0.005)] {
            let e = fit_disc(d, 0.7, r_true, 0.03, probe_noise);
            assert!((e.magnitude_m - d).abs() < 1e-3 * d + 1e-6, "R {r_true}, d {d}: {e:?}");
            assert!(e.residual_rms_m < 0.3e-6, "R {r_true}, d {d}: {e:?}");
        }
    }

    #[test]
    fn recovers_20_mm_at_40_degrees_from_noiseless_runout() {
        let psi = 40f64.to_radians();
        let e = fit(0.020, psi, |_| 0.0);
        assert!((e.magnitude_m - 0.020).abs() < 0.5e-6, "{e:?}");
        let angle = cell_shared::geometry::wrap_pi(e.table_frame_angle_rad).to_degrees();
        assert!((angle - 40.0).abs() < 0.0005, "{angle}°");
        assert!(e.residual_rms_m < 2e-6, "residual {} m", e.residual_rms_m);
    }

    #[test]
    fn micrometre_offset_under_probe_noise() {
        let e = fit(3.0e-6, -2.0, probe_noise);
        assert!((e.magnitude_m - 3.0e-6).abs() < 0.1e-6, "{e:?}");
        assert!(e.magnitude_std_error_m > 0.0 && e.magnitude_std_error_m < 0.05e-6, "{e:?}");
        assert!((e.residual_rms_m - 0.25e-6).abs() < 0.03e-6, "{e:?}");
    }

    /// Form of 0.8 µm in 2 lobes, 0.5 µm in 3 and 0.2 µm in 7 (2.6 µm peak-to-valley), at
    /// phases of its own, of the angle on the part (for a part off-centre the form sits on
    /// its own centre, a second-order difference at micrometre offsets).
    fn form_m(part_angle: f64) -> f64 {
        0.8e-6 * (2.0 * part_angle + 0.4).cos()
            + 0.5e-6 * (3.0 * part_angle - 1.1).cos()
            + 0.2e-6 * (7.0 * part_angle + 2.0).cos()
    }

    /// `n` readings over `arc_rad` of a part off-centre by `d` along `psi` with [`form_m`].
    fn read_form(d: f64, psi: f64, arc_rad: f64, n: usize) -> RunoutFit {
        let probe = default_probe();
        let mut f = RunoutFit::new(probe);
        for i in 0..n {
            let table = 0.3 + arc_rad * i as f64 / n as f64;
            // The probe reads the edge at the part angle facing it: the probe's angle less
            // the table's.
            let form = form_m(FRAC_PI_2 - table);
            f.add(table, probe.reading_m(runout(d, psi, 0.03, table, FRAC_PI_2) + form + probe_noise(i)));
        }
        f
    }

    /// A whole turn tells the form from the offset: the offset as if the part were round,
    /// the form's lobes measured, the residual the probe's noise.
    #[test]
    fn a_whole_turn_measures_offset_and_form_apart() {
        for (d, phase_deg) in [(1.5e-6, 30.0), (4e-6, -120.0), (0.3e-3, 75.0), (12e-3, 200.0)] {
            let psi = f64::to_radians(phase_deg);
            let e = read_form(d, psi, TAU, 2000).estimate(FRAC_PI_2, 0.03).unwrap();
            let at = format!("{d} m at {phase_deg}°: {e:?}");
            assert!((e.magnitude_m - d).abs() < 0.05e-6 + 1e-4 * d, "{at}");
            assert!(e.residual_rms_m < 0.3e-6, "{at}");
            if d > 1e-3 {
                // Far off-centre the probe meets the edge up to asin(d/R) away from its own
                // line, so the form it reads is not this test's function of the table angle.
                continue;
            }
            let form = e.form.expect("a whole turn measures the form");
            for (lobe, amplitude) in [(2, 0.8e-6), (3, 0.5e-6), (7, 0.2e-6), (5, 0.0), (12, 0.0)] {
                let got = form.amplitude_m(lobe);
                assert!((got - amplitude).abs() < 0.03e-6, "{at}: lobe {lobe} {got}");
            }
            let pv = form.peak_to_valley_m();
            let truth = (0..36000).map(|i| form_m(TAU * i as f64 / 36000.0));
            let truth_pv =
                truth.clone().fold(f64::NEG_INFINITY, f64::max) - truth.fold(f64::INFINITY, f64::min);
            assert!((pv - truth_pv).abs() < 0.1e-6, "{at}: {pv} vs {truth_pv}");
            let dominant: Vec<usize> = form.dominant_lobes(3).iter().map(|l| l.0).collect();
            assert_eq!(dominant, [2, 3, 7], "{at}");
        }
    }

    /// The spindle's repeatable error beyond its first harmonic reads as form: uncalibrated
    /// it adds to the part's, calibrated (`axes.probe_spindle_form`) it is taken off.
    #[test]
    fn a_calibrated_spindle_form_is_not_taken_for_the_parts() {
        let spindle = |table: f64| 0.15e-6 * (2.0 * table + 0.9).cos();
        let read = |probe: Probe| {
            let mut f = RunoutFit::new(probe);
            for i in 0..2000 {
                let table = 0.3 + TAU * i as f64 / 2000.0;
                let edge =
                    runout(2e-6, 0.4, 0.03, table, FRAC_PI_2) + form_m(FRAC_PI_2 - table) + spindle(table);
                f.add(table, probe.reading_m(edge + probe_noise(i)));
            }
            f.estimate(FRAC_PI_2, 0.03).unwrap().form.unwrap()
        };
        // The part's own lobe 2 is 0.8 µm at phase 0.4 in its frame: −2θ + 0.4 − π in the
        // table's (its angle facing the probe is π/2 − θ).
        let part_lobe_2 = |table: f64| 0.8e-6 * (2.0 * (FRAC_PI_2 - table) + 0.4).cos();
        let lobe_2_of = |f: &FormHarmonics| {
            let c = (0..360).map(|i| TAU * i as f64 / 360.0);
            c.map(|t| {
                let fitted = f.cos_m[2] * (2.0 * t).cos() + f.sin_m[2] * (2.0 * t).sin();
                (fitted - part_lobe_2(t)).abs()
            })
            .fold(0.0, f64::max)
        };
        let uncalibrated = read(default_probe());
        assert!(lobe_2_of(&uncalibrated) > 0.1e-6, "{uncalibrated:?}");
        let mut lobes = default_probe().spindle_lobes;
        lobes[2] = (0.15e-6, 0.9);
        let calibrated = read(Probe { spindle_lobes: lobes, ..default_probe() });
        assert!(lobe_2_of(&calibrated) < 0.02e-6, "{calibrated:?}");
    }

    /// The same part read over a quarter turn: the form leaks into the offset, as much as
    /// [`crate::form::first_harmonic_leakage`] allows and far more than the standard error
    /// says, and no form is reported.
    #[test]
    fn a_quarter_turn_cannot_tell_form_from_offset() {
        let (d, psi) = (1.0e-6, 0.5);
        let quarter = read_form(d, psi, FRAC_PI_2, 250).estimate(FRAC_PI_2, 0.03).unwrap();
        assert_eq!(quarter.form, None);
        let error = (quarter.magnitude_m - d).abs();
        let angles = crate::form::arc_angles(FRAC_PI_2, 250);
        let bound: f64 = [(2, 0.8e-6), (3, 0.5e-6), (7, 0.2e-6)]
            .iter()
            .map(|&(lobe, a)| a * crate::form::first_harmonic_leakage(angles.clone(), lobe))
            .sum();
        assert!(error > 0.5e-6 && error > 3.0 * quarter.magnitude_std_error_m, "{quarter:?}");
        assert!(error < bound + 0.1e-6, "{error} beyond the leakage bound {bound}");
    }

    /// Readings of a round part as vector geometry gives them (the tip meets the edge
    /// where the probe's line, `line_offset_m` to its side, crosses the circle of the part's
    /// radius plus the ball's; a flat reads the edge's extreme along the line), through a
    /// first-order lag of `lag_s` sampled at 1 kHz with the table at 2π rad/s.
    fn read_geometry(
        d: f64,
        psi: f64,
        tip: ProbeTip,
        ball_m: f64,
        line_offset_m: f64,
        lag_s: f64,
    ) -> Vec<(f64, f64)> {
        let (u, v) = (nalgebra::Vector2::new(0.0, 1.0), nalgebra::Vector2::new(-1.0, 0.0));
        let zero = match tip {
            ProbeTip::Flat => 0.03,
            ProbeTip::Ball => ((0.03 + ball_m).powi(2) - line_offset_m.powi(2)).sqrt(),
        };
        // The continuous lag's exact step for an input linear between samples.
        let (period, a) = (1e-3, (-1e-3 / lag_s.max(1e-12)).exp());
        let mut lagged: Option<(f64, f64)> = None;
        (0..1000)
            .map(|i| {
                let table = 0.3 + TAU * i as f64 / 1000.0;
                let c = nalgebra::Vector2::new((psi + table).cos(), (psi + table).sin()) * d;
                let reach = match tip {
                    ProbeTip::Flat => c.dot(&u) + 0.03,
                    ProbeTip::Ball => {
                        let across = c.dot(&v) - line_offset_m;
                        c.dot(&u) + ((0.03 + ball_m).powi(2) - across * across).sqrt()
                    }
                };
                let x = reach - zero;
                let y = lagged.map_or(x, |(y, x0)| {
                    let slope = (x - x0) / period;
                    a * y + (1.0 - a) * x0 + slope * (period - lag_s * (1.0 - a))
                });
                lagged = Some((y, x));
                (table, y)
            })
            .collect()
    }

    /// The probe's geometry and lag as the cell believes them: a 1 mm ball on a line 0.5 mm
    /// off the axis, or a flat anvil, read at 300 Hz bandwidth, measure the offset and its
    /// direction; believed a point on the axis without lag, the direction is off by e/R
    /// (16 mrad) and by the lag's ωτ (3.3 mrad).
    #[test]
    fn the_probes_geometry_and_lag_are_fitted_as_believed() {
        use cell_shared::probe::ProbeGeometry;
        let lag_s = 1.0 / (TAU * 300.0);
        for (tip, ball_m, e) in [(ProbeTip::Ball, 1e-3, 0.5e-3), (ProbeTip::Flat, 0.0, 0.0)] {
            for (d, psi) in [(20e-6, 0.4), (3e-3, -2.0), (20e-3, 1.0)] {
                let readings = read_geometry(d, psi, tip, ball_m, e, lag_s);
                let fit_with = |probe: Probe, lagged: bool| {
                    let mut f =
                        if lagged { RunoutFit::sampled_every(probe, 1e-3) } else { RunoutFit::new(probe) };
                    // The first readings hold the lag's start: not yet in the fit.
                    for &(table, y) in &readings[5..] {
                        f.add(table, y);
                    }
                    f.estimate(FRAC_PI_2, 0.03).unwrap()
                };
                let geometry = ProbeGeometry { tip, tip_radius_m: ball_m, line_offset_m: e };
                let believed = fit_with(Probe { geometry, lag_s, ..default_probe() }, true);
                let at = format!("{tip:?} {d} m at {psi}: {believed:?}");
                assert!((believed.magnitude_m - d).abs() < 1e-4 * d + 0.01e-6, "{at}");
                let turned =
                    |e: &OffsetEstimate| cell_shared::geometry::wrap_pi(e.table_frame_angle_rad - psi);
                assert!(turned(&believed).abs() < 3e-4, "{at}: turned {}", turned(&believed));
                if tip == ProbeTip::Ball && d < 1e-3 {
                    let naive = fit_with(default_probe(), false);
                    let expected = e / (0.03 + ball_m) + TAU * lag_s;
                    assert!((turned(&naive).abs() - expected).abs() < 0.1 * expected, "{at}: {naive:?}");
                }
            }
        }
    }

    #[test]
    fn too_few_samples_is_an_error() {
        let mut f = RunoutFit::new(default_probe());
        f.add(0.0, 0.0);
        assert!(matches!(f.estimate(0.0, 0.03), Err(EstimateError::TooFewSamples { samples: 1, .. })));
    }

    #[test]
    fn a_frozen_probe_is_refused_not_read_as_centred() {
        // Half a revolution of one repeated reading would fit a small, confident offset.
        let mut f = RunoutFit::new(default_probe());
        let n = 2000;
        for i in 0..n {
            let table = TAU * i as f64 / n as f64;
            let reading = if i < n / 2 { runout(20e-6, 0.5, 0.03, table, FRAC_PI_2) } else { 7e-6 };
            f.add(table, reading);
        }
        assert_eq!(
            f.estimate(FRAC_PI_2, 0.03),
            Err(EstimateError::ProbeFrozen { identical_readings: n / 2 })
        );
    }

    #[test]
    fn measures_from_the_arc_a_narrow_probe_reads() {
        // ±2 mm: from 2.5 mm up, part of every revolution reads an end stop (at 5 mm, 70 %).
        let (probe, r) = (narrow_probe(2e-3), 0.03);
        for d in [2.5e-3, 3.5e-3, 5.0e-3] {
            for phase_deg in [-170.0, -90.0, -20.0, 0.0, 45.0, 135.0] {
                let psi = f64::to_radians(phase_deg);
                let f = read_disc(probe, d, psi, r, probe_noise);
                assert!(f.saturated > 0, "{d}: the probe never saturated");
                let e = f.estimate(FRAC_PI_2, r).unwrap();
                let allowed = 1e-3 * d + 1e-6;
                assert!((e.magnitude_m - d).abs() < allowed, "{d} at {phase_deg}°: {e:?}");
                let angle_error = cell_shared::geometry::wrap_pi(e.table_frame_angle_rad - psi);
                assert!(angle_error.abs() * d < allowed, "{d} at {phase_deg}°: {angle_error} rad");
                assert!(e.residual_rms_m < 0.3e-6, "{d} at {phase_deg}°: {e:?}");
                // The standard error it reports covers the error it makes...
                assert!(
                    (e.magnitude_m - d).abs() < 3.0 * e.magnitude_std_error_m,
                    "{d} at {phase_deg}°: {e:?}"
                );
                // ...and is larger than the whole turn's: fewer points on a shorter arc.: a larger standard error than the whole turn's.
                let full = fit_disc(d, psi, r, r, probe_noise);
                assert!(e.magnitude_std_error_m > full.magnitude_std_error_m, "{e:?} vs {full:?}");
                assert!(e.samples < full.samples);
            }
        }
    }

    /// Readings over `arc_rad` of a turn (1 kHz at 2π rad/s: 1000 per revolution).
    fn read_arc(d: f64, psi: f64, arc_rad: f64, noise: impl Fn(usize) -> f64) -> RunoutFit {
        let probe = default_probe();
        let mut f = RunoutFit::new(probe);
        let n = (1000.0 * arc_rad / TAU) as usize;
        for i in 0..n {
            let table = 0.3 + TAU * i as f64 / 1000.0;
            f.add(table, probe.reading_m(runout(d, psi, 0.03, table, FRAC_PI_2) + noise(i)));
        }
        f
    }

    #[test]
    fn a_quarter_turn_measures_the_offset_with_an_honest_standard_error() {
        for arc_rad in [FRAC_PI_2, 3.0, 5.0] {
            for d in [2e-6, 50e-6, 1.2e-3, 7.5e-3, 20e-3] {
                for phase_deg in [-170.0, -60.0, 10.0, 100.0] {
                    let psi = f64::to_radians(phase_deg);
                    let f = read_arc(d, psi, arc_rad, probe_noise);
                    assert!((f.arc_rad() - arc_rad).abs() < 0.02, "{}", f.arc_rad());
                    let e = f.estimate(FRAC_PI_2, 0.03).unwrap();
                    let at = format!("{d} m at {phase_deg}° over {arc_rad} rad: {e:?}");
                    // Within 3 of its standard errors, and that no worse than 0.2 µm (plus
                    // 3·10⁻⁴ of the offset: from 1.5 mm the part's radius is fitted too).
                    assert!((e.magnitude_m - d).abs() < 3.0 * e.magnitude_std_error_m + 1e-9, "{at}");
                    assert!(e.magnitude_std_error_m < 0.2e-6 + 3e-4 * d, "{at}");
                    let angle_error = cell_shared::geometry::wrap_pi(e.table_frame_angle_rad - psi);
                    assert!(angle_error.abs() * d < 1e-3 * d + 0.5e-6, "{at}: {angle_error} rad");
                    assert!(e.residual_rms_m < 0.3e-6, "{at}");
                }
            }
        }
        // A shorter arc is a less certain one than the whole turn.
        let quarter = read_arc(50e-6, 1.0, FRAC_PI_2, probe_noise).estimate(FRAC_PI_2, 0.03).unwrap();
        let whole = read_arc(50e-6, 1.0, TAU, probe_noise).estimate(FRAC_PI_2, 0.03).unwrap();
        assert!(quarter.magnitude_std_error_m > 1.5 * whole.magnitude_std_error_m, "{quarter:?} {whole:?}");
    }

    #[test]
    fn a_partly_saturated_revolution_of_a_part_other_than_believed_is_not_biased() {
        let probe = narrow_probe(2e-3);
        for (r_true, d) in [(0.0302, 4e-3), (0.0298, 3e-3)] {
            let e = read_disc(probe, d, 0.7, r_true, probe_noise).estimate(FRAC_PI_2, 0.03).unwrap();
            assert!((e.magnitude_m - d).abs() < 1e-3 * d + 1e-6, "R {r_true}, d {d}: {e:?}");
        }
    }

    #[test]
    fn an_offset_beyond_the_probes_range_is_refused_not_guessed() {
        let probe = narrow_probe(2e-3);
        let far = read_disc(probe, 20e-3, 0.4, 0.03, probe_noise);
        assert!(matches!(
            far.estimate(FRAC_PI_2, 0.03),
            Err(EstimateError::OutOfProbeRange { readings: 2000, .. })
        ));
        // A probe that never leaves its end stop is refused the same way, not as frozen.
        let mut stuck = RunoutFit::new(probe);
        for i in 0..2000 {
            stuck.add(TAU * i as f64 / 2000.0, 2e-3);
        }
        assert_eq!(
            stuck.estimate(FRAC_PI_2, 0.03),
            Err(EstimateError::OutOfProbeRange { in_range: 0, readings: 2000 })
        );
        // What the configuration check admits the planner measures, at any phase; a little
        // further out (0.5 mm: 3 % less of the turn in range) it refuses.
        let max = probe.max_measurable_offset_m(0.03);
        for phase_deg in [-170.0, -90.0, -20.0, 0.0, 45.0, 135.0] {
            let psi = f64::to_radians(phase_deg);
            let e = read_disc(probe, max, psi, 0.03, probe_noise).estimate(FRAC_PI_2, 0.03).unwrap();
            assert!((e.magnitude_m - max).abs() < 1e-3 * max + 1e-6, "{max} at {phase_deg}°: {e:?}");
        }
        let beyond = read_disc(probe, max + 0.5e-3, 0.4, 0.03, probe_noise);
        assert!(matches!(beyond.estimate(FRAC_PI_2, 0.03), Err(EstimateError::OutOfProbeRange { .. })));
    }
}
