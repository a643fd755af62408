//! The planner's logic, free of IPC: offset estimation from probe runout, strike planning,
//! and the cycle that strings measurements and strikes together.

pub mod aim;
pub mod contact_bias;
pub mod cycle;
pub mod deflection;
pub mod estimate;
pub mod form;
pub mod identify;
pub mod impulse_plan;
pub mod on_the_fly;
pub mod start;
pub mod strategy;
pub mod strike_geometry;
