//! The patch friction, held between evaluations while the slip it depends on has not moved.
//!
//! Summing the patch grid is by far the dearest part of a sub-step, and a sliding part's
//! friction changes slowly next to the sub-step that the stiff tip contact needs: the
//! force and torque are smooth functions of the slip and the spin (Coulomb's is even
//! constant while a part slides straight). So an evaluation is reused for as many sub-steps
//! as the slip and the rim speed of the spin can take to change by `SLIP_CHANGE_FRACTION`
//! of their size, never less than the Stribeck velocity (where μ changes fastest with
//! speed): at full speed that is hundreds of sub-steps, as the part comes to rest a few.

use nalgebra::Vector2;

/// How far the slip may move, as a fraction of its size, before friction is evaluated again:
/// the held force lags the true one by half of that at most, which moves where a part slides
/// to rest by about 1e-4 of its slide (a larger fraction: fewer evaluations, a larger lag).
const SLIP_CHANGE_FRACTION: f64 = 0.005;

/// A friction force and torque, for how many more sub-steps they hold, and the table's
/// acceleration the hold was reckoned with (the slip changes with it).
#[derive(Debug, Clone, Copy, Default)]
pub struct HeldFriction {
    force_n: Vector2<f64>,
    torque_n_m: f64,
    table_accel_rad_per_s2: f64,
    substeps_left: u32,
}

impl HeldFriction {
    /// The held friction for this sub-step, if it still holds: its sub-steps are not used up
    /// and the table still accelerates as it did.
    pub fn take(&mut self, table_accel_rad_per_s2: f64) -> Option<(Vector2<f64>, f64)> {
        if self.substeps_left == 0 || table_accel_rad_per_s2 != self.table_accel_rad_per_s2 {
            return None;
        }
        self.substeps_left -= 1;
        Some((self.force_n, self.torque_n_m))
    }

    /// Holds a fresh evaluation for `substeps` more sub-steps at this table acceleration.
    pub fn hold(
        &mut self,
        force_n: Vector2<f64>,
        torque_n_m: f64,
        table_accel_rad_per_s2: f64,
        substeps: u32,
    ) {
        *self = Self { force_n, torque_n_m, table_accel_rad_per_s2, substeps_left: substeps };
    }

    /// Something the friction depends on changed outright (the part stuck, a strike drew a
    /// new friction, a hook set the motion): evaluate afresh at the next sub-step.
    pub fn release(&mut self) {
        self.substeps_left = 0;
    }
}

/// Sub-steps of `substep_s` for which friction evaluated at a slip of `slip_m_per_s` and a
/// rim speed (relative spin × radius) of `rim_m_per_s` holds, when together they change at
/// no more than `change_m_per_s2`; at least 1, at most `max_substeps`.
pub fn hold_substeps(
    slip_m_per_s: f64,
    rim_m_per_s: f64,
    stribeck_velocity_m_per_s: f64,
    change_m_per_s2: f64,
    substep_s: f64,
    max_substeps: u32,
) -> u32 {
    let size = slip_m_per_s.max(rim_m_per_s).max(stribeck_velocity_m_per_s);
    // No change at all gives infinity, which the cast saturates.
    let substeps = SLIP_CHANGE_FRACTION * size / (change_m_per_s2 * substep_s);
    (substeps as u32).clamp(1, max_substeps)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_held_evaluation_runs_out_or_is_released() {
        let mut held = HeldFriction::default();
        assert!(held.take(0.0).is_none());
        held.hold(Vector2::new(-1.0, 0.0), 0.5, 0.0, 2);
        assert_eq!(held.take(0.0), Some((Vector2::new(-1.0, 0.0), 0.5)));
        assert!(held.take(0.0).is_some() && held.take(0.0).is_none());
        held.hold(Vector2::zeros(), 0.0, 0.0, 5);
        held.release();
        assert!(held.take(0.0).is_none());
    }

    #[test]
    fn a_change_of_the_table_acceleration_ends_the_hold() {
        let mut held = HeldFriction::default();
        held.hold(Vector2::new(-1.0, 0.0), 0.5, 0.0, 5);
        assert!(held.take(20.0).is_none());
    }

    #[test]
    fn the_hold_shortens_as_the_part_slows_down_to_the_stribeck_velocity() {
        // 1.4 m/s² of friction at 5 µs sub-steps: 0.5 % of 0.1 m/s is 71.4 sub-steps.
        assert_eq!(hold_substeps(0.1, 0.0, 1e-3, 1.4, 5e-6, 200), 71);
        assert_eq!(hold_substeps(1e-4, 0.0, 1e-3, 1.4, 5e-6, 200), 1);
        assert_eq!(hold_substeps(0.1, 0.0, 1e-3, 0.0, 5e-6, 200), 200, "no change: the cap");
        assert_eq!(hold_substeps(0.0, 3.0, 1e-3, 1.4, 5e-6, 10_000), 2142, "the rim speed counts");
    }
}
