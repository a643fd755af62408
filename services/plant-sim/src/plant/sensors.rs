//! What the cell's sensors show of the world: the encoders, quantised; the radial probe,
//! where its true tip meets the part's true edge (its form included), through the gauge's
//! lag, with noise, the spindle's repeatable and non-repeatable error motion and its
//! thermal drift, as its gauge shows them (rounded to its resolution, held at its end
//! stops).

use cell_shared::config::{CellConfig, ProbeTip};
use cell_shared::geometry::Encoders;
use cell_shared::probe::Probe;
use nalgebra::Vector2;

use crate::profile::{LeastSquaresCircle, Profile};
use crate::rng::Rng;

/// The spindle's repeatable error beyond the first harmonic: lobes 2 to this.
const SPINDLE_MAX_LOBE: u32 = 8;
/// Correlation time of the spindle's non-repeatable error motion.
const NONREPEATABLE_CORRELATION_S: f64 = 5e-3;
/// Seeds of the form's and the spindle's draws, apart from the noise's (`plant.seed` mixed
/// in): the part is the same part whatever the noise does.
const FORM_SEED: u64 = 0x5EED_F0A3;
const SPINDLE_SEED: u64 = 0x5EED_5B1D;

/// The sensors, with their errors, derived once from the configuration.
#[derive(Debug, Clone)]
pub(super) struct Sensors {
    encoders: Encoders,
    /// The gauge's range and resolution: what it shows of the runout.
    probe: Probe,
    probe_direction: Vector2<f64>,
    probe_angle_rad: f64,
    probe_noise_m: f64,
    spindle_error_m: f64,
    spindle_phase_rad: f64,
    probe_drift_m_per_s: f64,
    tip: ProbeTip,
    tip_radius_m: f64,
    line_offset_m: f64,
    /// The gauge's first-order lag, its decay over a period, and its state (reading, and
    /// the input it last saw).
    lag_s: f64,
    period_s: f64,
    lag_decay: f64,
    lagged: Option<(f64, f64)>,
    /// The part's form (of the angle on the part) and the spindle's repeatable error (of
    /// the table's angle) beyond its first harmonic.
    pub(super) form: Profile,
    /// The form's least-squares circle (its centre in the part's frame): the truth's
    /// centre and roundness of the part.
    pub(super) form_circle: LeastSquaresCircle,
    spindle_form: Profile,
    /// Non-repeatable error motion: RMS, per-sample correlation and its state.
    nonrepeatable_m: f64,
    nonrepeatable_rho: f64,
    nonrepeatable_now_m: f64,
}

/// The instant of the world the sensors look at.
pub(super) struct Sensed {
    pub time_ns: u64,
    pub slide_x_m: f64,
    pub table_angle_rad: f64,
    pub part_centre_m: Vector2<f64>,
    pub part_radius_m: f64,
    /// The part's orientation in the world frame (its form turns with it).
    pub part_angle_rad: f64,
}

/// What the sensors read.
pub(super) struct Reading {
    pub slide_encoder_counts: i64,
    pub table_encoder_counts: i64,
    /// NaN when the probe's line misses the part.
    pub probe_runout_m: f64,
}

/// The spindle's true repeatable error beyond its first harmonic (`plant.spindle_form_m`,
/// drawn from `plant.seed`): what a reversal calibration of it would find.
pub fn true_spindle_form(config: &CellConfig) -> Profile {
    let pl = &config.plant;
    Profile::draw(pl.spindle_form_m, 2, SPINDLE_MAX_LOBE, &mut Rng::new(pl.seed ^ SPINDLE_SEED))
}

impl Sensors {
    pub(super) fn new(config: &CellConfig) -> Self {
        let (a, pl) = (&config.axes, &config.plant);
        let period_s = config.servo_period_s();
        let lag_s = 1.0 / (core::f64::consts::TAU * pl.probe_bandwidth_hz);
        let form =
            Profile::draw(pl.form_peak_to_valley_m, 2, pl.form_max_lobe, &mut Rng::new(pl.seed ^ FORM_SEED));
        Self {
            encoders: Encoders::new(a),
            probe: Probe::new(a),
            probe_direction: Vector2::new(a.probe_angle_rad.cos(), a.probe_angle_rad.sin()),
            probe_angle_rad: a.probe_angle_rad,
            probe_noise_m: pl.probe_noise_m,
            spindle_error_m: pl.probe_spindle_error_m,
            spindle_phase_rad: pl.probe_spindle_phase_rad,
            probe_drift_m_per_s: pl.probe_drift_m_per_s,
            tip: pl.probe_tip,
            tip_radius_m: pl.probe_tip_radius_m,
            line_offset_m: pl.probe_line_offset_m,
            lag_s,
            period_s,
            lag_decay: (-period_s / lag_s).exp(),
            lagged: None,
            form_circle: form.least_squares_circle(config.true_part_radius_m()),
            form,
            spindle_form: true_spindle_form(config),
            nonrepeatable_m: pl.spindle_nonrepeatable_m,
            nonrepeatable_rho: (-period_s / NONREPEATABLE_CORRELATION_S).exp(),
            nonrepeatable_now_m: 0.0,
        }
    }

    /// The readings at this instant; the probe's noise is drawn from `rng`.
    pub(super) fn read(&mut self, s: &Sensed, rng: &mut Rng) -> Reading {
        let spindle = self.spindle_error_m * (s.table_angle_rad + self.spindle_phase_rad).cos()
            + self.spindle_form.at_m(s.table_angle_rad)
            + self.nonrepeatable(rng);
        let drift = self.probe_drift_m_per_s * (s.time_ns as f64 * 1e-9);
        let edge = self.runout_m(s.part_centre_m, s.part_radius_m, s.part_angle_rad) + spindle;
        let shown = self.lag(edge) + drift + self.probe_noise_m * rng.normal();
        Reading {
            slide_encoder_counts: self.encoders.slide_counts(s.slide_x_m),
            table_encoder_counts: self.encoders.table_counts(s.table_angle_rad),
            probe_runout_m: self.probe.reading_m(shown),
        }
    }

    /// The spindle's non-repeatable error motion now (a first-order Gauss–Markov process).
    fn nonrepeatable(&mut self, rng: &mut Rng) -> f64 {
        if self.nonrepeatable_m == 0.0 {
            return 0.0;
        }
        let rho = self.nonrepeatable_rho;
        self.nonrepeatable_now_m =
            rho * self.nonrepeatable_now_m + (1.0 - rho * rho).sqrt() * self.nonrepeatable_m * rng.normal();
        self.nonrepeatable_now_m
    }

    /// The gauge's first-order lag over the period since the last reading, exact for an
    /// edge that moved linearly meanwhile. A line that misses the part (NaN) restarts it.
    fn lag(&mut self, edge_m: f64) -> f64 {
        if !edge_m.is_finite() {
            self.lagged = None;
            return edge_m;
        }
        let (tau, h, a) = (self.lag_s, self.period_s, self.lag_decay);
        let y = self.lagged.map_or(edge_m, |(y, x0)| {
            let slope = (edge_m - x0) / h;
            a * y + (1.0 - a) * x0 + slope * (h - tau * (1.0 - a))
        });
        self.lagged = Some((y, edge_m));
        y
    }

    /// Where the probe's true tip meets the part's true edge along its line, relative to
    /// where it meets a centred round part: the runout. A ball's centre rides on the edge
    /// offset by its radius (the form is micrometres on a tip of a millimetre: the ball's
    /// own filtering of it is left out), along the line `line_offset_m` to the side of the
    /// axis; a flat anvil square to the line touches the edge's extreme along it. NaN when
    /// the line misses the part.
    pub(super) fn runout_m(
        &self,
        part_centre_m: Vector2<f64>,
        part_radius_m: f64,
        part_angle_rad: f64,
    ) -> f64 {
        let u = self.probe_direction;
        let v = Vector2::new(-u.y, u.x);
        let c = part_centre_m;
        let form_at = |world_angle_rad: f64| self.form.at_m(world_angle_rad - part_angle_rad);
        match self.tip {
            ProbeTip::Flat => c.dot(&u) + form_at(self.probe_angle_rad),
            ProbeTip::Ball => {
                let (e, r) = (self.line_offset_m, part_radius_m + self.tip_radius_m);
                let across = e - c.dot(&v);
                let reach = |radius: f64| {
                    let inside = radius * radius - across * across;
                    (inside >= 0.0).then(|| c.dot(&u) + inside.sqrt())
                };
                let Some(round) = reach(r) else { return f64::NAN };
                // The edge's departure where the ball touches it, along the normal there.
                let contact = e * v + round * u - c;
                let Some(edge) = reach(r + form_at(contact.y.atan2(contact.x))) else { return f64::NAN };
                edge - (r * r - e * e).sqrt()
            }
        }
    }
}
