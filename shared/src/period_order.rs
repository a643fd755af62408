//! The order of a lockstep period, declared once: the lockstep daemons and the in-process
//! lab (`cell_lab::Lab`) take each period's messages in these orders, so a cycle on the
//! daemons and the same cycle in the lab see the same inputs at the same instants (the
//! determinism tests compare them message by message).
//!
//! A period: the plant publishes the sample; motion takes its inputs ([`MOTION`]) and
//! answers with its report, status and then its drive command; the planner waits for that
//! command, takes its inputs ([`PLANNER`]), publishes what it decided and acknowledges the
//! sample; the plant steps once every participant has answered.

/// What motion takes in at a period, in [`MOTION`]'s order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MotionInput {
    /// The control request the sample lets through (abort, reset, shutdown...).
    ReleasedRequest,
    /// The planner's cycle events of the period before.
    CycleEvents,
    /// The planner's impulse commands of the period before (a refusal is reported at once).
    Impulses,
    /// The sample itself, answered with the drive command.
    Sample,
}

/// What the planner takes in at a period, once motion has answered, in [`PLANNER`]'s order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlannerInput {
    /// Motion's status of this period (when one was due).
    MotionStatus,
    /// The control requests the period's samples let through.
    ReleasedRequests,
    /// Motion's impulse reports of this period.
    Reports,
    /// The sample itself, from which the planner decides.
    Samples,
}

pub const MOTION: [MotionInput; 4] =
    [MotionInput::ReleasedRequest, MotionInput::CycleEvents, MotionInput::Impulses, MotionInput::Sample];

pub const PLANNER: [PlannerInput; 4] = [
    PlannerInput::MotionStatus,
    PlannerInput::ReleasedRequests,
    PlannerInput::Reports,
    PlannerInput::Samples,
];
