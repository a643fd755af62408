//! Impulse planning, a pure function ([`plan`]): from the cycle's settings, the model its
//! strategy plans with, the offset estimate and the table's angle, the impulse command
//! motion gets and the strike in flight the cycle keeps until the next measurement.

use core::f64::consts::PI;

use cell_models::strike_model::StrikeModel;
use cell_shared::config::{CellConfig, PlannerMode};
use cell_shared::geometry::{wrap_pi, GRAVITY_M_PER_S2};
use cell_shared::messages::{ImpulseCommand, ImpulseMode, ImpulseReport, Strategy};
use nalgebra::Vector2;

use crate::estimate::OffsetEstimate;
use crate::on_the_fly::{FlyingStrike, FlyingStrikeRequest};
use crate::start::Settings;
use crate::strategy::{plan_impulse, Impulse};
use crate::strike_geometry::StrikeGeometry;

/// On the fly, the table turns no faster than lets this share of the believed kinetic
/// friction hold the part against its centripetal acceleration (priors may be 50 % high).
const HOLD_FRICTION_SHARE: f64 = 0.5;
/// Parked after a strike, the slide keeps outside the circle the part may sweep if it
/// travels up to this many times the predicted distance (past the axis), plus
/// [`PARK_SIDEWAYS_SHARE`] of it sideways.
const PARK_TRAVEL_RATIO: f64 = 2.5;
const PARK_SIDEWAYS_SHARE: f64 = 0.3;

/// What impulse planning takes from the configuration, derived once.
#[derive(Debug, Clone, Copy)]
pub struct PlanLimits {
    mode: PlannerMode,
    push_velocity_m_per_s: f64,
    /// `planner.strike_table_velocity_rad_per_s`, within the table's limit.
    strike_table_velocity_rad_per_s: f64,
    part_radius_m: f64,
    park_clearance_m: f64,
    travel_min_m: f64,
}

impl PlanLimits {
    pub fn new(config: &CellConfig) -> Self {
        Self {
            mode: config.planner.mode,
            push_velocity_m_per_s: config.planner.push_velocity_m_per_s,
            strike_table_velocity_rad_per_s: config
                .planner
                .strike_table_velocity_rad_per_s
                .min(config.axes.table_max_velocity_rad_per_s),
            part_radius_m: config.part.radius_m,
            park_clearance_m: config.motion.park_clearance_m,
            travel_min_m: config.axes.slide_travel_min_m,
        }
    }
}

/// The next impulse's inputs: besides the settings and the model, where the part is and
/// what the cycle knows of the tip's contact.
#[derive(Debug, Clone, Copy)]
pub struct PlanRequest<'a> {
    pub settings: &'a Settings,
    pub model: &'a StrikeModel,
    pub estimate: OffsetEstimate,
    /// The table's angle when the estimate was taken.
    pub table_rad: f64,
    pub measured_at_ns: u64,
    pub strike_number: u32,
    /// Where the tip meets this part, against the believed radius and calibration.
    pub contact_bias_m: f64,
    /// On the fly: how far a strike turns the part off its direction (see
    /// [`crate::deflection`]).
    pub deflection_rad: f64,
}

/// A strike sent to motion: what was asked, from which estimate, and motion's report once
/// it arrives.
#[derive(Debug, Clone, Copy)]
pub struct ImpulseInFlight {
    pub cmd: ImpulseCommand,
    /// The contact bias the command's expected contact includes.
    pub bias_m: f64,
    pub offset_before: OffsetEstimate,
    pub report: Option<ImpulseReport>,
    /// The part's predicted free slide (on the fly: on the turning table).
    pub slide_s: f64,
    /// Its path length over the chord from start to rest (1 when straight): a curved slide
    /// lands short of its length, which is what friction sees.
    pub path_over_chord: f64,
    /// On the fly: the contact it was planned for, and where the aim predicted the part to
    /// land (table frame).
    pub geometry: Option<StrikeGeometry>,
    pub landing_m: Option<Vector2<f64>>,
    /// The turn off its direction the aim counted on.
    pub deflection_rad: f64,
}

/// The impulse command for this request, and the strike in flight it starts.
pub fn plan(limits: &PlanLimits, r: &PlanRequest) -> ImpulseInFlight {
    let estimate = &r.estimate;
    let planned = planned_impulse(limits, r, estimate);
    let (alpha_rad, contact_m) = match planned.geometry {
        Some(g) => (g.alpha_rad, g.contact_m),
        None => (0.0, -(estimate.magnitude_m + limits.part_radius_m)),
    };
    let expected_contact_m = contact_m + r.contact_bias_m;
    let cmd = ImpulseCommand {
        cycle_id: r.settings.cycle_id,
        measured_at_ns: r.measured_at_ns,
        strike_number: r.strike_number,
        mode: planned.mode.code(),
        // Turn the table so the offset points from the slide toward the axis (world −x),
        // or on the fly past that line by the aim's α.
        table_angle_rad: r.table_rad + wrap_pi(PI + alpha_rad - estimate.table_frame_angle_rad - r.table_rad),
        expected_contact_m,
        strike_velocity_m_per_s: planned.velocity_m_per_s,
        push_distance_m: planned.push_distance_m,
        table_velocity_rad_per_s: planned.table_rad_per_s,
        park_position_m: if limits.mode == PlannerMode::OnTheFly {
            park_position_m(
                expected_contact_m,
                estimate.magnitude_m,
                planned.travel_m,
                limits.park_clearance_m,
            )
            .max(limits.travel_min_m)
        } else {
            0.0
        },
    };
    ImpulseInFlight {
        cmd,
        bias_m: r.contact_bias_m,
        offset_before: *estimate,
        report: None,
        slide_s: planned.slide_s,
        path_over_chord: planned.path_over_chord,
        geometry: planned.geometry,
        landing_m: planned.landing_m,
        deflection_rad: r.deflection_rad,
    }
}

/// One impulse as planned, before it becomes a command.
#[derive(Debug, Clone, Copy)]
struct PlannedImpulse {
    mode: ImpulseMode,
    velocity_m_per_s: f64,
    push_distance_m: f64,
    /// 0: stopped.
    table_rad_per_s: f64,
    /// On the fly: how the tip meets the part, turned for the aim (None: head-on, straight
    /// at the axis).
    geometry: Option<StrikeGeometry>,
    landing_m: Option<Vector2<f64>>,
    slide_s: f64,
    path_over_chord: f64,
    /// How far the part is predicted to go.
    travel_m: f64,
}

impl PlannedImpulse {
    const STRAIGHT: PlannedImpulse = PlannedImpulse {
        mode: ImpulseMode::Strike,
        velocity_m_per_s: 0.0,
        push_distance_m: 0.0,
        table_rad_per_s: 0.0,
        geometry: None,
        landing_m: None,
        slide_s: 0.0,
        path_over_chord: 1.0,
        travel_m: 0.0,
    };
}

/// The impulse for this estimate. Stopped, and for a push (it would drag the tip across a
/// turning part): straight at the axis with the table still. On the fly: at the table speed
/// the part's friction allows, aimed for the curved path it takes.
fn planned_impulse(limits: &PlanLimits, r: &PlanRequest, estimate: &OffsetEstimate) -> PlannedImpulse {
    let (s, model) = (r.settings, r.model);
    let d = estimate.magnitude_m;
    let part_velocity = |slide_m_per_s: f64| strategy_part_velocity(s.strategy, model, slide_m_per_s);
    match plan_impulse(s.strategy, model, d, s.constant_velocity_m_per_s) {
        Impulse::Push { distance_m } => PlannedImpulse {
            mode: ImpulseMode::Push,
            velocity_m_per_s: limits.push_velocity_m_per_s,
            push_distance_m: distance_m,
            travel_m: distance_m,
            ..PlannedImpulse::STRAIGHT
        },
        // Through the part with the table still, as a push (stopped or on the fly).
        Impulse::Drive { velocity_m_per_s, distance_m } => PlannedImpulse {
            mode: ImpulseMode::Drive,
            velocity_m_per_s,
            push_distance_m: distance_m,
            travel_m: distance_m,
            ..PlannedImpulse::STRAIGHT
        },
        Impulse::Strike { velocity_m_per_s } if limits.mode == PlannerMode::Stopped => PlannedImpulse {
            velocity_m_per_s,
            travel_m: model.slide_distance_stribeck(part_velocity(velocity_m_per_s)),
            ..PlannedImpulse::STRAIGHT
        },
        Impulse::Strike { .. } => on_the_fly(limits, r, estimate),
    }
}

/// A strike with the table turning at the speed the part's friction allows, aimed for the
/// curved path the part takes: the aim's direction comes from where the table brings the
/// part's centre to the slide's line (see [`StrikeGeometry`]), and its part speed from a
/// slide velocity that counts the part's own motion along the contact normal.
fn on_the_fly(limits: &PlanLimits, r: &PlanRequest, estimate: &OffsetEstimate) -> PlannedImpulse {
    let (s, model) = (r.settings, r.model);
    let omega = strike_table_velocity(limits, model, estimate.magnitude_m);
    let part_m = estimate.table_frame_m();
    let request = FlyingStrikeRequest {
        strategy: s.strategy,
        model,
        part_m,
        part_radius_m: limits.part_radius_m,
        table_rad_per_s: omega,
        constant_velocity_m_per_s: s.constant_velocity_m_per_s,
        deflection_rad: r.deflection_rad,
    };
    let strike = FlyingStrike::plan(&request, true);
    PlannedImpulse {
        mode: ImpulseMode::Strike,
        velocity_m_per_s: strike.slide_velocity_m_per_s,
        push_distance_m: 0.0,
        table_rad_per_s: omega,
        geometry: Some(strike.geometry),
        landing_m: Some(strike.aim.landing_m),
        slide_s: strike.aim.slide_duration_s,
        path_over_chord: strike.path_over_chord(model, part_m),
        travel_m: (strike.aim.landing_m - part_m).norm(),
    }
}

/// The fastest the table may turn for a strike with the part `offset_m` from the axis: the
/// configured speed, and no faster than a share of the believed friction holds the part.
fn strike_table_velocity(limits: &PlanLimits, model: &StrikeModel, offset_m: f64) -> f64 {
    let hold_m_per_s2 = HOLD_FRICTION_SHARE * model.friction_kinetic * GRAVITY_M_PER_S2;
    limits.strike_table_velocity_rad_per_s.min((hold_m_per_s2 / offset_m.max(1e-9)).sqrt())
}

/// The part's velocity a slide velocity gives, as the strategy believes it (eq. 15 for an
/// infinitely heavy slide, eq. 13 for a free one; the model's impact otherwise).
fn strategy_part_velocity(strategy: Strategy, model: &StrikeModel, slide_m_per_s: f64) -> f64 {
    match strategy {
        Strategy::EnergyEq15 => slide_m_per_s * (1.0 + model.restitution),
        Strategy::EnergyEq13 => slide_m_per_s / model.slide_velocity_eq13(1.0),
        _ => model.part_velocity_from_slide(slide_m_per_s),
    }
}

/// Where the slide parks after a strike from `expected_contact_m` (the part `offset_m` from
/// the axis, predicted to travel `travel_m`): outside the circle the part sweeps wherever it
/// ends, should it travel up to [`PARK_TRAVEL_RATIO`] times as far (past the axis) and a
/// share of that sideways, by the clearance.
fn park_position_m(expected_contact_m: f64, offset_m: f64, travel_m: f64, clearance_m: f64) -> f64 {
    let furthest_m = (PARK_TRAVEL_RATIO * travel_m - offset_m).max(offset_m) + PARK_SIDEWAYS_SHARE * travel_m;
    expected_contact_m - (furthest_m - offset_m) - clearance_m
}
