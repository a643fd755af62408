//! What the cell's sensors show of the world: the encoders, quantised; the radial probe,
//! with noise, the spindle's once-per-revolution error and its thermal drift, as its gauge
//! shows them (rounded to its resolution, held at its end stops).

use cell_shared::config::CellConfig;
use cell_shared::geometry::Encoders;
use cell_shared::probe::Probe;
use nalgebra::Vector2;

use crate::rng::Rng;

/// The sensors, with their errors, derived once from the configuration.
#[derive(Debug, Clone)]
pub(super) struct Sensors {
    encoders: Encoders,
    /// The gauge's range and resolution: what it shows of the runout.
    probe: Probe,
    probe_direction: Vector2<f64>,
    probe_noise_m: f64,
    spindle_error_m: f64,
    spindle_phase_rad: f64,
    probe_drift_m_per_s: f64,
}

/// The instant of the world the sensors look at.
pub(super) struct Sensed {
    pub time_ns: u64,
    pub slide_x_m: f64,
    pub table_angle_rad: f64,
    pub part_centre_m: Vector2<f64>,
    pub part_radius_m: f64,
}

/// What the sensors read.
pub(super) struct Reading {
    pub slide_encoder_counts: i64,
    pub table_encoder_counts: i64,
    /// NaN when the probe's line misses the part.
    pub probe_runout_m: f64,
}

impl Sensors {
    pub(super) fn new(config: &CellConfig) -> Self {
        let (a, pl) = (&config.axes, &config.plant);
        Self {
            encoders: Encoders::new(a),
            probe: Probe::new(a),
            probe_direction: Vector2::new(a.probe_angle_rad.cos(), a.probe_angle_rad.sin()),
            probe_noise_m: pl.probe_noise_m,
            spindle_error_m: pl.probe_spindle_error_m,
            spindle_phase_rad: pl.probe_spindle_phase_rad,
            probe_drift_m_per_s: pl.probe_drift_m_per_s,
        }
    }

    /// The readings at this instant; the probe's noise is drawn from `rng`.
    pub(super) fn read(&self, s: &Sensed, rng: &mut Rng) -> Reading {
        let spindle = self.spindle_error_m * (s.table_angle_rad + self.spindle_phase_rad).cos();
        let drift = self.probe_drift_m_per_s * (s.time_ns as f64 * 1e-9);
        Reading {
            slide_encoder_counts: self.encoders.slide_counts(s.slide_x_m),
            table_encoder_counts: self.encoders.table_counts(s.table_angle_rad),
            probe_runout_m: self.probe.reading_m(
                self.runout_m(s.part_centre_m, s.part_radius_m)
                    + spindle
                    + drift
                    + self.probe_noise_m * rng.normal(),
            ),
        }
    }

    /// Distance from the table axis to the part's edge along the probe's line, minus the
    /// radius: the runout a radial probe reads. Its first harmonic over a revolution is
    /// exactly the offset (the square-root term holds only even harmonics).
    pub(super) fn runout_m(&self, part_centre_m: Vector2<f64>, part_radius_m: f64) -> f64 {
        let c = part_centre_m;
        let along = c.dot(&self.probe_direction);
        let disc = part_radius_m * part_radius_m - c.norm_squared() + along * along;
        if disc < 0.0 {
            return f64::NAN; // the probe's line misses the part
        }
        along + disc.sqrt() - part_radius_m
    }
}
