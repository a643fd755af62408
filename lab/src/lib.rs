//! The in-process lockstep cell: the same libraries the daemons run (plant-sim's [`Plant`],
//! motion's [`Axis`], the [`Planner`]), handed each period's messages directly instead of
//! over iceoryx2. Deterministic (a seed gives a bit-identical run) and hundreds of times
//! faster than the four-process cell, which is what experiments, closed-loop tests and
//! benches need.
//!
//! - [`ClosedLoop`]: plant and axis, one sample and its drive command per period;
//! - [`Lab`]: the closed loop plus the planner, with its impulses, reports and cycle events
//!   routed as the daemons would exchange them.

mod closed_loop;
mod lab;

pub use closed_loop::ClosedLoop;
pub use lab::{smallest_strike_distance_m, start_request, Lab, SETTLE_PERIODS};
pub use motion::{Axis, AxisOutput};
pub use planner::cycle::Planner;
pub use plant_sim::{Plant, PlantInputs};
