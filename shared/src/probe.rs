//! The radial probe as a gauge: a finite range with end stops and a resolution. The plant
//! shows its readings through it, the planner tells a saturated reading from a measured one
//! by it, and the configuration check asks it whether a start offset can be measured at
//! all, so all three agree on one definition.
//!
//! A reading is the runout relative to the probe's zero, the edge of a centred part. The
//! gauge rounds to its resolution and stops at its limits: a reading at or beyond a limit is
//! the end stop, never a measurement (a true runout that rounds onto the limit exactly is
//! indistinguishable from it and counts as saturated too).

use core::f64::consts::TAU;

use crate::config::{AxesSection, ProbeTip};

/// Share of a revolution that must read inside the range for the offset to be measured: on
/// less, the geometric fit's four unknowns rest on too short an arc (at this share a
/// symmetric range still sees the two runout crossings of zero, 45° each).
pub const MIN_IN_RANGE_FRACTION: f64 = 0.25;

/// What the configuration check asks beyond [`MIN_IN_RANGE_FRACTION`]: a start it admits is
/// never refused by the planner for a sample or two counted at the range's edge.
pub const CHECK_MARGIN_FRACTION: f64 = 0.01;

/// Angles at which [`Probe::in_range_fraction`] evaluates the runout (0.1° apart).
const FRACTION_ANGLES: usize = 3600;

/// Exact runout of a disc of radius `radius_m` whose centre sits `offset_m` from the table
/// axis, at angle `beta_rad` between the offset and the probe line (0 for a centred part).
pub fn disc_runout_m(offset_m: f64, beta_rad: f64, radius_m: f64) -> f64 {
    let (sin_b, cos_b) = beta_rad.sin_cos();
    offset_m * cos_b + (radius_m * radius_m - offset_m * offset_m * sin_b * sin_b).sqrt() - radius_m
}

/// The highest lobe of the spindle's calibrated repeatable error.
pub const SPINDLE_MAX_LOBE: usize = 15;

/// The spindle's repeatable error beyond its first harmonic, as calibrated: lobe k's
/// amplitude and phase (`amplitude · cos(k · table angle + phase)`), k from 2.
pub type SpindleLobes = [(f64, f64); SPINDLE_MAX_LOBE + 1];

/// `axes.probe_spindle_form` read: `LOBE:AMPLITUDE_M:PHASE_RAD` items, comma-separated (a
/// lobe at most once, 2 to [`SPINDLE_MAX_LOBE`], amplitudes finite and ≥ 0, phases finite);
/// empty for none.
pub fn parse_spindle_lobes(text: &str) -> Result<SpindleLobes, String> {
    let mut lobes = [(0.0, 0.0); SPINDLE_MAX_LOBE + 1];
    let mut seen = [false; SPINDLE_MAX_LOBE + 1];
    for item in text.split(',').map(str::trim).filter(|i| !i.is_empty()) {
        let fields: Vec<&str> = item.split(':').map(str::trim).collect();
        let [k, amplitude, phase] = fields[..] else {
            return Err(format!("{item:?} is not LOBE:AMPLITUDE_M:PHASE_RAD"));
        };
        let k: usize = k.parse().map_err(|_| format!("{item:?}: lobe {k:?} is not a whole number"))?;
        if !(2..=SPINDLE_MAX_LOBE).contains(&k) || seen[k] {
            return Err(format!("{item:?}: lobe {k} is outside 2 to {SPINDLE_MAX_LOBE} or given twice"));
        }
        let number = |v: &str| v.parse::<f64>().ok().filter(|x| x.is_finite());
        let (Some(a), Some(p)) = (number(amplitude), number(phase)) else {
            return Err(format!("{item:?}: amplitude and phase must be finite numbers"));
        };
        if a < 0.0 {
            return Err(format!("{item:?}: the amplitude must be >= 0"));
        }
        (lobes[k], seen[k]) = ((a, p), true);
    }
    Ok(lobes)
}

/// Where the probe's tip meets a round part, as the cell believes it (`axes.probe_tip`,
/// `axes.probe_tip_radius_m`, `axes.probe_line_offset_m`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProbeGeometry {
    pub tip: ProbeTip,
    pub tip_radius_m: f64,
    pub line_offset_m: f64,
}

impl ProbeGeometry {
    /// A point on a line through the axis: the runout is [`disc_runout_m`].
    pub const POINT: Self = Self { tip: ProbeTip::Ball, tip_radius_m: 0.0, line_offset_m: 0.0 };

    /// The runout of a round part of radius `radius_m` whose centre sits `offset_m` from
    /// the axis at `beta_rad` from the probe's line, relative to a centred part's reading.
    /// A ball rides on a part its radius larger, along a line `line_offset_m` to the side:
    /// `d cos β + √(R'² − (d sin β − e)²) − √(R'² − e²)`; a flat anvil reads the edge's
    /// extreme along the line, `d cos β`, wherever it touches. NaN when the line misses.
    pub fn runout_m(&self, offset_m: f64, beta_rad: f64, radius_m: f64) -> f64 {
        let (sin_b, cos_b) = beta_rad.sin_cos();
        match self.tip {
            ProbeTip::Flat => offset_m * cos_b,
            ProbeTip::Ball => {
                let (r, e) = (radius_m + self.tip_radius_m, self.line_offset_m);
                let across = offset_m * sin_b - e;
                offset_m * cos_b + (r * r - across * across).sqrt() - (r * r - e * e).sqrt()
            }
        }
    }
}

/// The gauge's range and resolution (`axes.probe_range_min_m`, `axes.probe_range_max_m`,
/// `axes.probe_resolution_m`), its tip's geometry and its lag (`axes.probe_bandwidth_hz`),
/// and the spindle error calibrated at it (`axes.probe_spindle_error_m`,
/// `axes.probe_spindle_phase_rad`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Probe {
    pub range_min_m: f64,
    pub range_max_m: f64,
    pub resolution_m: f64,
    pub spindle_error_m: f64,
    pub spindle_phase_rad: f64,
    pub geometry: ProbeGeometry,
    /// How far its reading lags the edge: 1/(2π·bandwidth) of a first-order gauge.
    pub lag_s: f64,
    /// The spindle's calibrated repeatable error beyond its first harmonic
    /// (`axes.probe_spindle_form`).
    pub spindle_lobes: SpindleLobes,
}

impl Probe {
    pub fn new(axes: &AxesSection) -> Self {
        Self {
            range_min_m: axes.probe_range_min_m,
            range_max_m: axes.probe_range_max_m,
            resolution_m: axes.probe_resolution_m,
            spindle_error_m: axes.probe_spindle_error_m,
            spindle_phase_rad: axes.probe_spindle_phase_rad,
            geometry: ProbeGeometry {
                tip: axes.probe_tip,
                tip_radius_m: axes.probe_tip_radius_m,
                line_offset_m: axes.probe_line_offset_m,
            },
            lag_s: 1.0 / (TAU * axes.probe_bandwidth_hz),
            // Checked when the configuration was read.
            spindle_lobes: parse_spindle_lobes(&axes.probe_spindle_form)
                .unwrap_or([(0.0, 0.0); SPINDLE_MAX_LOBE + 1]),
        }
    }

    /// The calibrated spindle error in a reading taken at `table_angle_rad` (the encoder's
    /// accumulated angle): what a measurement takes off it.
    pub fn spindle_error_at_m(&self, table_angle_rad: f64) -> f64 {
        let lobes: f64 = (2..=SPINDLE_MAX_LOBE)
            .filter(|&k| self.spindle_lobes[k].0 != 0.0)
            .map(|k| self.spindle_lobes[k].0 * (k as f64 * table_angle_rad + self.spindle_lobes[k].1).cos())
            .sum();
        self.spindle_error_m * (table_angle_rad + self.spindle_phase_rad).cos() + lobes
    }

    /// What the gauge shows for a runout: rounded to the resolution, held at the end stops.
    /// NaN (the probe's line misses the part) stays NaN.
    pub fn reading_m(&self, runout_m: f64) -> f64 {
        ((runout_m / self.resolution_m).round() * self.resolution_m).clamp(self.range_min_m, self.range_max_m)
    }

    /// Whether a reading is the gauge's end stop rather than a measurement.
    pub fn saturated(&self, reading_m: f64) -> bool {
        reading_m <= self.range_min_m || reading_m >= self.range_max_m
    }

    /// Share of a table revolution in which a part `offset_m` off-centre reads inside the
    /// range.
    pub fn in_range_fraction(&self, offset_m: f64, radius_m: f64) -> f64 {
        let inside = (0..FRACTION_ANGLES)
            .filter(|i| {
                let beta = TAU * *i as f64 / FRACTION_ANGLES as f64;
                let runout = self.geometry.runout_m(offset_m, beta, radius_m);
                // NaN: the probe's line misses a part off-centre by more than its radius.
                runout.is_finite() && !self.saturated(runout)
            })
            .count();
        inside as f64 / FRACTION_ANGLES as f64
    }

    /// Whether a part `offset_m` off-centre leaves enough of a revolution in range, with the
    /// configuration check's margin.
    pub fn measures(&self, offset_m: f64, radius_m: f64) -> bool {
        self.in_range_fraction(offset_m, radius_m) >= MIN_IN_RANGE_FRACTION + CHECK_MARGIN_FRACTION
    }

    /// Largest offset of a part of this radius that the probe measures with the check's
    /// margin (to 1 µm; the in-range share falls as the offset grows). At most the radius.
    pub fn max_measurable_offset_m(&self, radius_m: f64) -> f64 {
        let (mut lo, mut hi) = (0.0, radius_m);
        if self.measures(hi, radius_m) {
            return hi;
        }
        while hi - lo > 1e-6 {
            let mid = 0.5 * (lo + hi);
            if self.measures(mid, radius_m) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        lo
    }

    /// What an operator is told when the probe could not measure a part of this radius: its
    /// range and where the part must be put down instead.
    pub fn beyond_range_advice(&self, radius_m: f64) -> String {
        format!(
            "the probe reads {}: place a part of radius {:.3} mm within {:.3} mm of the axis",
            self.range_text(),
            radius_m * 1e3,
            self.max_measurable_offset_m(radius_m) * 1e3
        )
    }

    /// The range in millimetres, as messages name it.
    pub fn range_text(&self) -> String {
        format!("[{:+.3}, {:+.3}] mm", self.range_min_m * 1e3, self.range_max_m * 1e3)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn narrow() -> Probe {
        Probe {
            range_min_m: -2e-3,
            range_max_m: 2e-3,
            resolution_m: 1e-6,
            spindle_error_m: 0.0,
            spindle_phase_rad: 0.0,
            geometry: ProbeGeometry::POINT,
            lag_s: 0.0,
            spindle_lobes: [(0.0, 0.0); SPINDLE_MAX_LOBE + 1],
        }
    }

    #[test]
    fn readings_are_rounded_and_held_at_the_end_stops() {
        let p = narrow();
        assert_eq!(p.reading_m(1.2345e-3), 1.235e-3);
        assert_eq!(p.reading_m(5e-3), 2e-3);
        assert_eq!(p.reading_m(-7e-3), -2e-3);
        assert!(p.saturated(p.reading_m(5e-3)) && p.saturated(p.reading_m(-7e-3)));
        assert!(!p.saturated(p.reading_m(1.999e-3)));
        assert!(p.reading_m(f64::NAN).is_nan());
    }

    /// A ball reads like a point on a part its radius larger; a line 0.5 mm off the axis
    /// turns the first harmonic by e/R (17 mrad on a 30 mm part); a flat anvil reads the
    /// first harmonic alone, d²/4R (3.3 mm at 20 mm) above the point's mean.
    #[test]
    fn the_tips_geometry_in_the_runout() {
        let ball = ProbeGeometry { tip_radius_m: 1e-3, ..ProbeGeometry::POINT };
        for beta in [0.0, 0.7, 2.0, -1.3] {
            let (a, b) = (ball.runout_m(5e-3, beta, 0.03), disc_runout_m(5e-3, beta, 0.031));
            assert!((a - b).abs() < 1e-15, "{a} {b}");
        }
        let off = ProbeGeometry { line_offset_m: 0.5e-3, ..ProbeGeometry::POINT };
        // The runout's first harmonic over a turn: its phase is turned by about e/R.
        let n = 3600;
        let (mut c, mut s) = (0.0, 0.0);
        for i in 0..n {
            let beta = TAU * i as f64 / n as f64;
            let y = off.runout_m(10e-6, beta, 0.03);
            c += y * beta.cos();
            s += y * beta.sin();
        }
        let turned = s.atan2(c);
        assert!((turned.abs() - 0.5e-3 / 0.03).abs() < 2e-4, "{turned}");
        let flat = ProbeGeometry { tip: ProbeTip::Flat, ..ProbeGeometry::POINT };
        let gap = |d: f64| {
            let mean = |g: ProbeGeometry| {
                (0..n).map(|i| g.runout_m(d, TAU * i as f64 / n as f64, 0.03)).sum::<f64>()
            };
            (mean(flat) - mean(ProbeGeometry::POINT)) / n as f64
        };
        let first_order = |d: f64| d * d / (4.0 * 0.03);
        assert!((gap(5e-3) / first_order(5e-3) - 1.0).abs() < 0.01, "{}", gap(5e-3));
        // At 20 mm (two thirds of the radius) the higher orders add 0.35 mm.
        assert!((3.3e-3..3.7e-3).contains(&gap(20e-3)), "{}", gap(20e-3));
    }

    #[test]
    fn the_spindles_calibrated_lobes_are_read_and_refused_with_reasons() {
        let lobes = parse_spindle_lobes(" 2:0.05e-6:1.2, 7:1e-8:-0.4 ").unwrap();
        assert_eq!((lobes[2], lobes[7], lobes[3]), ((0.05e-6, 1.2), (1e-8, -0.4), (0.0, 0.0)));
        assert_eq!(parse_spindle_lobes(""), Ok([(0.0, 0.0); SPINDLE_MAX_LOBE + 1]));
        for (bad, says) in [
            ("2:1e-8", "not LOBE:AMPLITUDE_M:PHASE_RAD"),
            ("1:1e-8:0", "outside 2 to 15"),
            ("2:1e-8:0,2:1e-8:0", "given twice"),
            ("x:1e-8:0", "not a whole number"),
            ("3:-1e-8:0", ">= 0"),
            ("3:nan:0", "finite"),
        ] {
            let err = parse_spindle_lobes(bad).unwrap_err();
            assert!(err.contains(says), "{bad}: {err}");
        }
        let probe = Probe { spindle_lobes: lobes, ..narrow() };
        let at = 0.3;
        let expected = 0.05e-6 * (2.0 * at + 1.2f64).cos() + 1e-8 * (7.0 * at - 0.4f64).cos();
        assert!((probe.spindle_error_at_m(at) - expected).abs() < 1e-18);
    }

    #[test]
    fn in_range_share_falls_with_the_offset() {
        let p = narrow();
        assert_eq!(p.in_range_fraction(1e-3, 0.03), 1.0);
        // On a disc so large that its runout is d·cos β (the square root's share is 20 µm),
        // |d cos β| < 2 mm on 4·asin(2/20) of the revolution (6.38 %)...
        let far = p.in_range_fraction(20e-3, 10.0);
        assert!((far - 0.0638).abs() < 0.002, "{far}");
        // ...and on 26 % of a turn at d = 2 mm / sin(23.4°) = 5.03 mm.
        let max = p.max_measurable_offset_m(10.0);
        assert!((max - 5.03e-3).abs() < 0.03e-3, "{max}");
        // The 30 mm part's runout dips by d²/2R across the probe line: less in range.
        assert!(p.in_range_fraction(20e-3, 0.03) < far);
        let max = p.max_measurable_offset_m(0.03);
        assert!(p.measures(max, 0.03) && !p.measures(max + 2e-6, 0.03), "{max}");
    }
}
