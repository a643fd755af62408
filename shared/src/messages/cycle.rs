//! A positioning cycle's events and where its time went.

use iceoryx2::prelude::ZeroCopySend;
use serde::Serialize;

use super::codes::CycleEventKind;
use super::impulse::ImpulseTimes;
use crate::form::FormHarmonics;

/// Where a cycle's plant time went so far. The five add up to the cycle's time but for the
/// messages' own delays (a few periods).
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, Serialize)]
#[repr(C)]
pub struct CyclePhaseTimes {
    /// Collecting probe runout for an offset estimate.
    pub measuring_s: f64,
    /// Waiting for a struck part to come to rest before measuring.
    pub settling_s: f64,
    /// Stopped: the table turning to the strike's angle; on the fly: waiting for the part to
    /// come round to it.
    pub awaiting_angle_s: f64,
    /// The slide's move to the run-up's start.
    pub approach_s: f64,
    /// Run-up, contact, braking and the retract.
    pub striking_s: f64,
}

impl CyclePhaseTimes {
    pub fn total_s(&self) -> f64 {
        self.measuring_s + self.settling_s + self.awaiting_angle_s + self.approach_s + self.striking_s
    }

    /// Adds what motion measured of one impulse.
    pub fn add_impulse(&mut self, t: &ImpulseTimes) {
        self.awaiting_angle_s += t.aligning_s;
        self.approach_s += t.approach_s;
        self.striking_s += t.strike_s + t.retract_s;
    }
}

pub use crate::form::FORM_MAX_LOBE;

/// A part's form as a whole turn of probe runout measured it ([`FormHarmonics`], laid flat
/// for the message) and its peak-to-valley.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, Serialize)]
#[repr(C)]
pub struct MeasuredForm {
    /// Peak-to-valley of the form (NaN: no whole turn measured it).
    pub peak_to_valley_m: f64,
    /// `cos_m[k]`, `sin_m[k]`: lobe k's coefficients of cos kθ and sin kθ, θ the table angle
    /// (k from 2; 0 and 1 stay zero).
    pub cos_m: [f64; FORM_MAX_LOBE + 1],
    pub sin_m: [f64; FORM_MAX_LOBE + 1],
}

impl Default for MeasuredForm {
    fn default() -> Self {
        Self { peak_to_valley_m: f64::NAN, cos_m: [0.0; FORM_MAX_LOBE + 1], sin_m: [0.0; FORM_MAX_LOBE + 1] }
    }
}

impl MeasuredForm {
    /// The message of a form measured.
    pub fn of(form: &FormHarmonics) -> Self {
        Self { peak_to_valley_m: form.peak_to_valley_m(), cos_m: form.cos_m, sin_m: form.sin_m }
    }

    pub fn measured(&self) -> bool {
        self.peak_to_valley_m.is_finite()
    }

    pub fn harmonics(&self) -> FormHarmonics {
        FormHarmonics { cos_m: self.cos_m, sin_m: self.sin_m }
    }

    /// The `n` largest lobes, largest first, as (lobes, amplitude).
    pub fn dominant_lobes(&self, n: usize) -> Vec<(usize, f64)> {
        self.harmonics().dominant_lobes(n)
    }
}

/// The cycle's story, as the planner tells it: one event per step.
#[derive(Debug, Clone, Copy, Default, ZeroCopySend, Serialize)]
#[type_name("cell.CycleEvent.v8")]
#[repr(C)]
pub struct CycleEvent {
    pub cycle_id: u64,
    /// [`CycleEventKind`] code.
    pub kind: u32,
    pub strike_number: u32,
    /// [`Strategy`] code.
    pub strategy: u32,
    /// [`CycleEnd`] code (for `Done` and `Rejected`).
    pub end: u32,
    /// [`Reason`] code motion gave, if any.
    pub motion_reason: u32,
    pub max_strikes: u32,
    /// [`ImpulseMode`] code of the strike (for `Strike`).
    pub mode: u32,
    /// `planner.mode` code (`PlannerMode::code`).
    pub planner_mode: u32,
    /// Offset measured before this strike (or the measurement itself for `Measured`).
    pub offset_before_m: f64,
    pub offset_phase_rad: f64,
    /// Offset measured after this strike.
    pub offset_after_m: f64,
    pub commanded_velocity_m_per_s: f64,
    pub velocity_before_contact_m_per_s: f64,
    pub velocity_after_contact_m_per_s: f64,
    pub tolerance_m: f64,
    pub plant_time_ns: u64,
    /// The planner's friction coefficient (μk) and restitution after this strike.
    pub friction_estimate: f64,
    pub restitution_estimate: f64,
    /// Strike: the slide's effective mass in the contact as the identifier now believes it
    /// (the part's momentum over the velocity the slide lost): the slide's own mass for a
    /// free slide, heavier as its drive's loop holds it (`axes.slide_servo_gain_n_s_per_m`).
    pub slide_mass_estimate_kg: f64,
    /// Strike: the part's mass as the identifier now believes it (from the mass ratio).
    pub part_mass_estimate_kg: f64,
    /// The table's velocity at the strike (for `Strike`; 0: stopped).
    pub table_velocity_rad_per_s: f64,
    /// Plant time since the cycle was accepted, and where it went (for `Done`, and so far
    /// for the others).
    pub cycle_time_s: f64,
    pub phase_times: CyclePhaseTimes,
    /// The part's form, from the cycle's last whole-turn measurement (`Measured` and `Done`).
    pub form: MeasuredForm,
    /// Messages of this kind its publisher has sent, this one included (1 for the first;
    /// from 1 again after a restart): a reader's gap in it is messages it lost.
    pub published: u64,
}

impl CycleEvent {
    pub fn event_kind(&self) -> Option<CycleEventKind> {
        CycleEventKind::from_code(self.kind)
    }
}
