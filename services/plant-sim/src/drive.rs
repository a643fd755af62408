//! The simulated slide drive: what a real servo drive does between motion's commands and the
//! motor. It applies each period's commanded force, and it acts on its own when the commands
//! stop or motion asks it to stop (IEC 61800-5-2 stop functions):
//!
//! - **A missed command** (motion late; or `DRIVE_HOLD`: motion is alive but has no valid
//!   sample to answer, which the watchdog does not count): the drive holds the *velocity* motion last asked
//!   for with its own velocity loop, never the last force (a held acceleration or braking
//!   force runs the slide away within milliseconds).
//! - **`watchdog_periods` missed in a row** (motion stalled or dead): the fault reaction, a
//!   quick-stop ramp at `quick_stop_deceleration` to rest, then torque off (SS1). The fault
//!   stays latched until motion acknowledges it with a torque-off command at rest.
//! - **`DRIVE_QUICK_STOP` commanded** (motion has no valid feedback): the same ramp from the
//!   drive's own encoder, then torque off.
//! - **Torque off, or a command that is not finite**: no force (STO).
//!
//! Like a real drive, its loops run at its own cycle (`plant.drive_cycle_s`, 16 kHz) on its
//! encoder: the velocity they act on is the count difference over the cycle, quantised in
//! steps of resolution/cycle (0.8 mm/s for 50 nm at 62.5 µs) and smoothed by the drive's
//! velocity filter (`plant.drive_velocity_filter_hz`, first order), and the force they ask
//! for is held through the cycle. The motor's current follows it through the current loop (a
//! first-order lag of `plant.drive_current_bandwidth_hz`), and the motor's force ripples
//! with its position, by `plant.drive_force_ripple_share` of the force over each
//! `plant.drive_ripple_pitch_m`. A cycle of 0 is an ideal drive: its loops act at every
//! sub-step on the true velocity, without lag or ripple.

use cell_shared::config::CellConfig;
use cell_shared::messages::{DriveCommand, DRIVE_ENABLED, DRIVE_HOLD, DRIVE_QUICK_STOP};

/// Time constant of the drive's own velocity loop (far faster than motion's position loop,
/// far slower than the plant's sub-step).
const VELOCITY_LOOP_TIME_CONSTANT_S: f64 = 0.5e-3;
/// Below this speed a quick stop is complete and torque goes off.
const AT_REST_M_PER_S: f64 = 20e-6;

/// What the drives receive for one period.
#[derive(Debug, Clone, Copy, Default)]
pub struct PlantInputs {
    pub slide_force_n: f64,
    /// The velocity motion's reference had for this period: what the drive holds when the
    /// next command is missing.
    pub slide_velocity_setpoint_m_per_s: f64,
    /// The hold stops the slide at this position at the latest...
    pub slide_hold_limit_m: f64,
    /// ...braking at this deceleration (not positive or not finite: the quick-stop ramp's).
    pub slide_hold_deceleration_m_per_s2: f64,
    pub table_velocity_rad_per_s: f64,
    /// Torque on. False: the slide coasts against its own friction, the table brakes to 0.
    pub enabled: bool,
    /// Motion asks the drive to stop the slide on its own (ramp, then torque off).
    pub quick_stop: bool,
    /// Motion has nothing valid to answer with: as if the command were missing.
    pub hold: bool,
}

impl PlantInputs {
    /// Torque on: a slide force and a table velocity (no set-point to hold: zero).
    pub const fn torque_on(slide_force_n: f64, table_velocity_rad_per_s: f64) -> Self {
        Self {
            slide_force_n,
            slide_velocity_setpoint_m_per_s: 0.0,
            slide_hold_limit_m: f64::NAN,
            slide_hold_deceleration_m_per_s2: f64::NAN,
            table_velocity_rad_per_s,
            enabled: true,
            quick_stop: false,
            hold: false,
        }
    }

    /// What the drives take from motion's drive command.
    pub fn from_command(cmd: &DriveCommand) -> Self {
        Self {
            slide_force_n: cmd.slide_force_n,
            slide_velocity_setpoint_m_per_s: cmd.slide_velocity_setpoint_m_per_s,
            slide_hold_limit_m: cmd.slide_hold_limit_m,
            slide_hold_deceleration_m_per_s2: cmd.slide_hold_deceleration_m_per_s2,
            table_velocity_rad_per_s: cmd.table_velocity_rad_per_s,
            enabled: cmd.flags & DRIVE_ENABLED != 0,
            quick_stop: cmd.flags & DRIVE_QUICK_STOP != 0,
            hold: cmd.flags & DRIVE_HOLD != 0,
        }
    }

    fn finite(&self) -> bool {
        self.slide_force_n.is_finite()
            && self.slide_velocity_setpoint_m_per_s.is_finite()
            && self.table_velocity_rad_per_s.is_finite()
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Mode {
    /// Torque off.
    Off,
    /// Applying motion's force; the velocity loop's set-point ramps from `from_m_per_s` at
    /// the period's start to the command's at its end.
    Following { force_n: f64, from_m_per_s: f64 },
    /// A command is missing: hold the last velocity set-point, but stop at the hold limit.
    Holding { velocity_m_per_s: f64, missed: u32 },
    /// Ramping the velocity set-point to zero, then torque off.
    QuickStop { velocity_m_per_s: f64 },
}

/// What the drive does in one sub-step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveOutput {
    pub slide_force_n: f64,
    pub table_velocity_rad_per_s: f64,
}

/// What the drive's loops read and what the motor makes of their demand.
#[derive(Debug, Clone)]
struct DriveHardware {
    /// 0: ideal (every sub-step, the true velocity).
    cycle_s: f64,
    encoder_resolution_m: f64,
    /// Time on the drive's own clock, and when it next samples its encoder.
    clock_s: f64,
    next_sample_s: f64,
    last_counts: Option<i64>,
    /// The encoder's position and velocity as the drive's loops see them.
    measured_m: f64,
    measured_m_per_s: f64,
    /// The force the loops ask for, held through the cycle, and the motor's force.
    demand_n: f64,
    force_n: f64,
    /// `2π·bandwidth` (0: no lag).
    current_rad_per_s: f64,
    /// The velocity filter's share of a new count difference per cycle (1: none).
    velocity_filter_share: f64,
    ripple_share: f64,
    ripple_rad_per_m: f64,
}

impl DriveHardware {
    fn new(config: &CellConfig) -> Self {
        let pl = &config.plant;
        Self {
            cycle_s: pl.drive_cycle_s,
            encoder_resolution_m: config.axes.slide_encoder_resolution_m,
            clock_s: 0.0,
            next_sample_s: 0.0,
            last_counts: None,
            measured_m: 0.0,
            measured_m_per_s: 0.0,
            demand_n: 0.0,
            force_n: 0.0,
            current_rad_per_s: core::f64::consts::TAU * pl.drive_current_bandwidth_hz,
            velocity_filter_share: if pl.drive_velocity_filter_hz > 0.0 {
                -(-core::f64::consts::TAU * pl.drive_velocity_filter_hz * pl.drive_cycle_s).exp_m1()
            } else {
                1.0
            },
            ripple_share: if pl.drive_cycle_s > 0.0 { pl.drive_force_ripple_share } else { 0.0 },
            ripple_rad_per_m: core::f64::consts::TAU / pl.drive_ripple_pitch_m,
        }
    }

    /// Advances the drive's clock by a sub-step of `h` at the slide's true `x` and `v`: the
    /// time since the loops last acted when they act in this sub-step, else `None`.
    fn tick(&mut self, h: f64, x: f64, v: f64) -> Option<f64> {
        if self.cycle_s == 0.0 {
            (self.measured_m, self.measured_m_per_s) = (x, v);
            return Some(h);
        }
        self.clock_s += h;
        if self.clock_s < self.next_sample_s {
            return None;
        }
        self.next_sample_s += self.cycle_s;
        let counts = (x / self.encoder_resolution_m).round() as i64;
        let moved = counts - self.last_counts.unwrap_or(counts);
        self.last_counts = Some(counts);
        self.measured_m = counts as f64 * self.encoder_resolution_m;
        let count_velocity = moved as f64 * self.encoder_resolution_m / self.cycle_s;
        self.measured_m_per_s += (count_velocity - self.measured_m_per_s) * self.velocity_filter_share;
        Some(self.cycle_s)
    }

    /// The motor's force this sub-step: the demand through the current loop, rippled at the
    /// slide's position. Torque off cuts the current at once.
    fn motor_force_n(&mut self, h: f64, x: f64, torque_on: bool) -> f64 {
        if !torque_on {
            self.force_n = 0.0;
            return 0.0;
        }
        let follow = if self.cycle_s == 0.0 || self.current_rad_per_s == 0.0 {
            1.0
        } else {
            -(-self.current_rad_per_s * h).exp_m1()
        };
        self.force_n += (self.demand_n - self.force_n) * follow;
        self.force_n * (1.0 + self.ripple_share * (self.ripple_rad_per_m * x).sin())
    }
}

#[derive(Debug, Clone)]
pub struct SlideDrive {
    hardware: DriveHardware,
    mass_kg: f64,
    /// The velocity loop's gain while following motion (`axes.slide_servo_gain_n_s_per_m`).
    servo_gain_n_s_per_m: f64,
    max_force_n: f64,
    max_velocity_m_per_s: f64,
    max_acceleration_m_per_s2: f64,
    max_table_rad_per_s: f64,
    quick_stop_m_per_s2: f64,
    watchdog_periods: u32,
    period_s: f64,
    /// Time into the current period (the velocity set-point's ramp).
    elapsed_s: f64,
    mode: Mode,
    /// The velocity set-point of the last command (held while the next is missing) and the
    /// position the hold stops at, at the latest (NaN: no limit given, stop at once).
    hold_velocity: f64,
    hold_limit_m: f64,
    hold_deceleration_m_per_s2: f64,
    table_rad_per_s: f64,
    /// The command watchdog fired; cleared by a torque-off command once at rest.
    fault: bool,
    /// Periods spent holding (a wrapping count: the status counter each sample reports).
    held_periods: u32,
}

impl SlideDrive {
    pub fn new(config: &CellConfig) -> Self {
        let a = &config.axes;
        Self {
            hardware: DriveHardware::new(config),
            mass_kg: a.slide_mass_kg,
            servo_gain_n_s_per_m: config.axes.slide_servo_gain_n_s_per_m,
            max_force_n: a.slide_max_force_n,
            max_velocity_m_per_s: a.slide_max_velocity_m_per_s,
            max_acceleration_m_per_s2: a.slide_max_acceleration_m_per_s2,
            max_table_rad_per_s: a.table_max_velocity_rad_per_s,
            quick_stop_m_per_s2: config.plant.drive_quick_stop_deceleration_m_per_s2,
            watchdog_periods: config.plant.watchdog_periods,
            period_s: config.servo_period_s(),
            elapsed_s: 0.0,
            mode: Mode::Off,
            hold_velocity: 0.0,
            hold_limit_m: f64::NAN,
            hold_deceleration_m_per_s2: config.plant.drive_quick_stop_deceleration_m_per_s2,
            table_rad_per_s: 0.0,
            fault: false,
            held_periods: 0,
        }
    }

    /// Takes this period's command (`None`: none arrived in time). `slide_m_per_s` is the
    /// slide's velocity now (where a quick stop starts its ramp). A period it holds through
    /// is counted, so motion learns of it from the next sample.
    pub fn on_period(&mut self, command: Option<&PlantInputs>, slide_m_per_s: f64) {
        self.elapsed_s = 0.0;
        self.take_command(command, slide_m_per_s);
        if let Mode::Holding { .. } = self.mode {
            self.held_periods = self.held_periods.wrapping_add(1);
        }
    }

    fn take_command(&mut self, command: Option<&PlantInputs>, slide_m_per_s: f64) {
        let Some(c) = command else { return self.on_missed_command(slide_m_per_s) };
        if c.hold {
            // Motion is alive but blind for this period: hold, without counting it as missed.
            if let Mode::Following { .. } = self.mode {
                self.mode = Mode::Holding { velocity_m_per_s: self.hold_velocity, missed: 0 };
            }
            return;
        }
        if self.fault || self.quick_stopping() {
            // A stop in progress finishes whatever motion says; the latch clears only on an
            // explicit torque-off at rest (motion has seen the fault).
            if self.mode == Mode::Off && !c.enabled && !c.quick_stop {
                self.fault = false;
            }
            return;
        }
        if c.quick_stop {
            self.mode = Mode::QuickStop { velocity_m_per_s: slide_m_per_s };
            self.table_rad_per_s = 0.0;
        } else if !c.enabled || !c.finite() {
            self.mode = Mode::Off;
            self.table_rad_per_s = 0.0;
        } else {
            // The set-point is the reference's velocity at the period's end; the drive
            // interpolates to it (as drives do between cyclic set-points), from the last one
            // when it was following, else from where the slide is. A step instead would jerk
            // a stiff loop's slide to the new velocity at the period's start, where motion's
            // contact detector models a period's force as spread over it.
            let from_m_per_s = match self.mode {
                Mode::Following { .. } => self.hold_velocity,
                _ => slide_m_per_s,
            };
            self.mode = Mode::Following {
                force_n: c.slide_force_n.clamp(-self.max_force_n, self.max_force_n),
                from_m_per_s,
            };
            self.hold_velocity = c
                .slide_velocity_setpoint_m_per_s
                .clamp(-self.max_velocity_m_per_s, self.max_velocity_m_per_s);
            self.hold_limit_m = c.slide_hold_limit_m;
            let decel = c.slide_hold_deceleration_m_per_s2;
            self.hold_deceleration_m_per_s2 = if decel > 0.0 && decel.is_finite() {
                decel.min(self.max_acceleration_m_per_s2)
            } else {
                self.quick_stop_m_per_s2
            };
            self.table_rad_per_s =
                c.table_velocity_rad_per_s.clamp(-self.max_table_rad_per_s, self.max_table_rad_per_s);
        }
    }

    fn on_missed_command(&mut self, slide_m_per_s: f64) {
        self.mode = match self.mode {
            Mode::Following { .. } => Mode::Holding { velocity_m_per_s: self.hold_velocity, missed: 1 },
            Mode::Holding { velocity_m_per_s, missed } => {
                Mode::Holding { velocity_m_per_s, missed: missed + 1 }
            }
            other => other,
        };
        if let Mode::Holding { missed, .. } = self.mode {
            if missed >= self.watchdog_periods {
                self.fault = true;
                self.table_rad_per_s = 0.0;
                self.mode = Mode::QuickStop { velocity_m_per_s: slide_m_per_s };
            }
        }
    }

    /// The drive's output for a sub-step of `h` seconds at slide position `x` and velocity
    /// `v` (the truth; the drive's loops see them through its encoder, at its cycle).
    pub fn substep(&mut self, h: f64, x: f64, v: f64) -> DriveOutput {
        if let Some(dt) = self.hardware.tick(h, x, v) {
            let (x_seen, v_seen) = (self.hardware.measured_m, self.hardware.measured_m_per_s);
            self.hardware.demand_n = self.demand_n(dt, x_seen, v_seen);
        }
        let force = self.hardware.motor_force_n(h, x, self.mode != Mode::Off);
        self.elapsed_s += h;
        DriveOutput { slide_force_n: force, table_velocity_rad_per_s: self.table_rad_per_s }
    }

    /// The force the drive's loops ask for, acting `h` seconds after they last did, the
    /// slide seen at `x` moving at `v`.
    fn demand_n(&mut self, h: f64, x: f64, v: f64) -> f64 {
        match self.mode {
            Mode::Off => 0.0,
            // Motion's force, and the drive's own loop on motion's velocity set-point.
            Mode::Following { force_n, from_m_per_s } => {
                let share = (self.elapsed_s + 0.5 * h) / self.period_s;
                let setpoint_m_per_s = from_m_per_s + (self.hold_velocity - from_m_per_s) * share.min(1.0);
                (force_n + self.servo_gain_n_s_per_m * (setpoint_m_per_s - v))
                    .clamp(-self.max_force_n, self.max_force_n)
            }
            Mode::Holding { velocity_m_per_s, .. } => self.track(self.limited(velocity_m_per_s, x), 0.0, v),
            Mode::QuickStop { velocity_m_per_s } => {
                let step = self.quick_stop_m_per_s2 * h;
                let next = if velocity_m_per_s.abs() <= step {
                    0.0
                } else {
                    velocity_m_per_s - step * velocity_m_per_s.signum()
                };
                if next == 0.0 && v.abs() < AT_REST_M_PER_S {
                    self.mode = Mode::Off;
                    0.0
                } else {
                    self.mode = Mode::QuickStop { velocity_m_per_s: next };
                    self.track(next, (next - velocity_m_per_s) / h, v)
                }
            }
        }
    }

    /// The held velocity, no faster than lets the slide stop at the hold limit at the hold's
    /// deceleration (a NaN limit leaves no room: `max` drops the NaN, so nothing is held).
    fn limited(&self, velocity_m_per_s: f64, x: f64) -> f64 {
        let room_m = ((self.hold_limit_m - x) * velocity_m_per_s.signum()).max(0.0);
        let reachable = (2.0 * self.hold_deceleration_m_per_s2 * room_m).sqrt();
        velocity_m_per_s.signum() * velocity_m_per_s.abs().min(reachable)
    }

    /// The drive's velocity loop: feed-forward of the set-point's acceleration plus a
    /// proportional correction, within the motor's force.
    fn track(&self, setpoint_m_per_s: f64, setpoint_accel_m_per_s2: f64, v: f64) -> f64 {
        let force =
            self.mass_kg * (setpoint_accel_m_per_s2 + (setpoint_m_per_s - v) / VELOCITY_LOOP_TIME_CONSTANT_S);
        force.clamp(-self.max_force_n, self.max_force_n)
    }

    /// Torque on (the drive acts on the slide).
    pub fn torque_on(&self) -> bool {
        self.mode != Mode::Off
    }

    /// Periods the drive has held a set-point of its own so far (wrapping).
    pub fn held_periods(&self) -> u32 {
        self.held_periods
    }

    /// The command watchdog fired and motion has not yet acknowledged it.
    pub fn faulted(&self) -> bool {
        self.fault
    }

    /// The drive is stopping the slide on its own (watchdog or commanded quick stop).
    pub fn quick_stopping(&self) -> bool {
        matches!(self.mode, Mode::QuickStop { .. })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const H: f64 = 5e-6;

    /// A real drive's cycle (16 kHz), the defaults for the rest, then `set`.
    fn config(set: &[&str]) -> CellConfig {
        let overrides: Vec<String> =
            ["plant.drive_cycle_s=62.5e-6"].iter().chain(set).map(|s| s.to_string()).collect();
        CellConfig::from_toml_with_overrides("", &overrides).unwrap()
    }

    #[test]
    fn the_drives_velocity_is_a_count_difference_over_its_cycle() {
        // 1.23 mm/s read by 50 nm counts every 62.5 µs: steps of 0.8 mm/s, right on average.
        let mut hw = DriveHardware::new(&config(&["plant.drive_velocity_filter_hz=0"]));
        let (v, mut x, mut seen) = (1.23e-3, 0.0, Vec::new());
        for _ in 0..200_000 {
            x += v * H;
            if hw.tick(H, x, v).is_some() {
                seen.push(hw.measured_m_per_s);
            }
        }
        let step = 50e-9 / 62.5e-6;
        assert!(seen.iter().all(|s| (s / step - (s / step).round()).abs() < 1e-6), "not quantised");
        let mean = seen[1..].iter().sum::<f64>() / (seen.len() - 1) as f64;
        assert!((mean - v).abs() < 0.01 * v, "{mean}");
        // One sample each 62.5 µs (12 or 13 sub-steps of 5 µs).
        assert!((seen.len() as f64 - 200_000.0 * H / 62.5e-6).abs() <= 1.0, "{}", seen.len());
    }

    #[test]
    fn the_current_follows_the_demand_through_its_lag_and_ripples() {
        // 2 kHz: 1 − e⁻¹ of a step after 1/(2π·2000) = 79.6 µs. Ripple 2 % at a quarter pitch.
        let mut hw = DriveHardware::new(&config(&["plant.drive_force_ripple_share=0.0"]));
        hw.demand_n = 100.0;
        let steps = (1.0 / (core::f64::consts::TAU * 2000.0) / H).round() as usize;
        let mut force = 0.0;
        for _ in 0..steps {
            force = hw.motor_force_n(H, 0.0, true);
        }
        let t = steps as f64 * H;
        let expected = 100.0 * (1.0 - (-core::f64::consts::TAU * 2000.0 * t).exp());
        assert!((force - expected).abs() < 1e-9 && (force - 63.2).abs() < 0.5, "{force} vs {expected}");
        assert_eq!(hw.motor_force_n(H, 0.0, false), 0.0, "torque off cuts the current at once");
        let mut rippled = DriveHardware::new(&config(&["plant.drive_current_bandwidth_hz=0"]));
        rippled.demand_n = 100.0;
        assert!((rippled.motor_force_n(H, 0.03 / 4.0, true) - 102.0).abs() < 1e-9);
    }

    /// The loop's force on a slide moving at its set-point of 1.23 mm/s for 0.2 s at gain
    /// 1e4 on `c`'s drive: the largest and the RMS (after the first period).
    fn loop_noise_n(c: &CellConfig) -> (f64, f64) {
        let mut drive = SlideDrive::new(c);
        let v = 1.23e-3;
        let cmd = PlantInputs { slide_velocity_setpoint_m_per_s: v, ..PlantInputs::torque_on(0.0, 0.0) };
        let (mut x, mut largest, mut sum_sq, mut n) = (0.0, 0.0f64, 0.0, 0);
        for period in 0..200 {
            drive.on_period(Some(&cmd), v);
            for _ in 0..200 {
                x += v * H;
                let f = drive.substep(H, x, v).slide_force_n;
                if period > 0 {
                    (largest, sum_sq, n) = (largest.max(f.abs()), sum_sq + f * f, n + 1);
                }
            }
        }
        (largest, (sum_sq / n as f64).sqrt())
    }

    #[test]
    fn the_loop_on_quantised_velocity_adds_a_counts_worth_of_noise() {
        // Unfiltered, the loop's force is gain × the velocity's quantisation error: never
        // more than 1e4 × 0.8 mm/s = 8 N. The 1 kHz filter passes sqrt(α/(2 − α)) of white
        // noise, α = 1 − exp(−2π·1000·62.5 µs) = 0.325: 0.44 of it.
        let set = ["axes.slide_servo_gain_n_s_per_m=1e4", "plant.drive_force_ripple_share=0"];
        let (largest, raw) =
            loop_noise_n(&config(&[&set[..], &["plant.drive_velocity_filter_hz=0"]].concat()));
        assert!(largest <= 8.0 + 1e-9 && raw > 1.0, "largest {largest} N, rms {raw} N");
        let (_, filtered) = loop_noise_n(&config(&set));
        assert!(filtered < 0.7 * raw && filtered > 0.1 * raw, "filtered {filtered} N against {raw} N");
        let (largest, _) = loop_noise_n(&config(&[&set[..], &["plant.drive_cycle_s=0"]].concat()));
        assert!(largest < 1e-9, "an ideal drive sees no noise: {largest} N");
    }
}
