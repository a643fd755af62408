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

#[derive(Debug, Clone)]
pub struct SlideDrive {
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

    /// The drive's output for a sub-step of `h` seconds at slide position `x` and velocity `v`.
    pub fn substep(&mut self, h: f64, x: f64, v: f64) -> DriveOutput {
        let force = match self.mode {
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
        };
        self.elapsed_s += h;
        DriveOutput { slide_force_n: force, table_velocity_rad_per_s: self.table_rad_per_s }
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
