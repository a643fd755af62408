//! What a strike did, judged from the measurement after it: how far it moved the part,
//! whether it had the effect planned, and what the identifier and the contact bias learn
//! from it.

use cell_shared::messages::{ImpulseCommand, ImpulseMode, ImpulseReport};

use super::Planner;
use crate::contact_bias::ContactBias;
use crate::estimate::OffsetEstimate;
use crate::identify::StrikeObservation;
use crate::impulse_plan::ImpulseInFlight;

/// An impulse that moved the part less than this share of what it was planned to had no
/// effect (two in a row: the part is stuck).
const WITHOUT_EFFECT_SHARE: f64 = 0.1;

/// Distance the part moved along the strike's direction (toward the axis), from the
/// offset vectors before and after (both in the table frame, where the resting part stays).
pub(crate) fn travel_along_strike(before: &OffsetEstimate, after: &OffsetEstimate) -> f64 {
    let (sb, cb) = before.table_frame_angle_rad.sin_cos();
    let (sa, ca) = after.table_frame_angle_rad.sin_cos();
    let along_after = after.magnitude_m * (ca * cb + sa * sb);
    before.magnitude_m - along_after
}

impl Planner {
    /// A strike motion felt no contact for: whether the measurement after it shows the tip
    /// missed the part (it moved less than [`WITHOUT_EFFECT_SHARE`] of the plan) or met it
    /// while motion missed the samples that would have shown it.
    pub(super) fn missed_the_part(&self, flight: &ImpulseInFlight, after: &OffsetEstimate) -> bool {
        travel_along_strike(&flight.offset_before, after)
            < WITHOUT_EFFECT_SHARE * self.planned_travel_m(&flight.cmd)
    }

    /// Feeds a strike's outcome to the identifier; true when it had no effect: moved the
    /// part less than [`WITHOUT_EFFECT_SHARE`] of what the configured model expected (a push
    /// teaches nothing about free-slide friction or restitution and is judged against its
    /// own distance). Where the tip met the part (against `bias`: the contact bias and the
    /// value the command used) is learnt from both. A strike without effect teaches nothing:
    /// motion may have taken something else for the contact (seen: a false alarm 0.5 mm
    /// short of a 0.11 kg part, whose position taken for the contact's put the next pushes
    /// short of the part), and its velocities are not an impact's.
    pub(super) fn learn_from_strike(
        &mut self,
        flight: &ImpulseInFlight,
        (bias, bias_used_m): (&mut ContactBias, f64),
        report: &ImpulseReport,
        after: &OffsetEstimate,
    ) -> bool {
        let (cmd, before) = (&flight.cmd, &flight.offset_before);
        let travel = travel_along_strike(before, after);
        let travel_std_m =
            (before.magnitude_std_error_m.powi(2) + after.magnitude_std_error_m.powi(2)).sqrt().max(1e-8);
        let prior = self.model;
        if cmd.impulse_mode() == Some(ImpulseMode::Push) {
            bias.observe_push(bias_used_m, cmd.push_distance_m, travel, travel_std_m);
        }
        if travel < WITHOUT_EFFECT_SHARE * self.planned_travel_m(cmd) {
            return true;
        }
        if matches!(cmd.impulse_mode(), Some(ImpulseMode::Push | ImpulseMode::Drive)) {
            // A push teaches only the contact bias; the paper's baseline (drive) plans from
            // the geometry alone and learns nothing.
            return false;
        }
        if let Some(landing_m) = flight.landing_m {
            let std_m = before.magnitude_std_error_m.hypot(after.magnitude_std_error_m);
            let planned = (before.table_frame_m(), landing_m);
            self.deflection.observe(flight.deflection_rad, planned, after.table_frame_m(), std_m);
        }
        bias.observe_strike(
            cmd.expected_contact_m - bias_used_m,
            report.contact_position_m,
            cmd.strike_velocity_m_per_s,
            self.period_s,
        );
        // On the fly the identifier reads the contact as the head-on strike it models.
        let (before_m_per_s, after_m_per_s) = match flight.geometry {
            Some(g) => g.head_on_velocities(
                report.velocity_before_contact_m_per_s,
                report.velocity_after_contact_m_per_s,
            ),
            None => (report.velocity_before_contact_m_per_s, report.velocity_after_contact_m_per_s),
        };
        self.identifier.observe(
            &prior,
            &StrikeObservation {
                velocity_before_m_per_s: before_m_per_s,
                velocity_after_m_per_s: after_m_per_s,
                // What friction saw: the curved path's length, not its chord.
                travel_m: travel * flight.path_over_chord,
                travel_std_m,
            },
        );
        false
    }

    /// How far the configured model expects `cmd` to move the part: a push or a drive its
    /// own distance, a strike its velocity's free slide.
    fn planned_travel_m(&self, cmd: &ImpulseCommand) -> f64 {
        match cmd.impulse_mode() {
            Some(ImpulseMode::Push | ImpulseMode::Drive) => cmd.push_distance_m,
            _ => self
                .model
                .slide_distance_stribeck(self.model.part_velocity_from_slide(cmd.strike_velocity_m_per_s)),
        }
    }
}
