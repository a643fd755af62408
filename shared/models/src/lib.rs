//! What the cell believes a strike does, as pure functions of the configuration: the planner
//! plans with these models, and the supervisor bounds a cycle's time with them (so the
//! operator's binary links the models, not the planner).
//!
//! - [`strike_model`]: the friction, masses and contact the planner believes in;
//! - [`contact_law`]: the tip–part contact as a damped spring;
//! - [`servo_impact`]: a strike's impact with the drive's velocity loop holding the slide;
//! - [`contact_travel`]: how far a strike moves the part, the contact's own travel included;
//! - [`cycle_time`]: the fastest a cycle can be, from the axis limits alone.

pub mod contact_law;
pub mod contact_travel;
pub mod cycle_time;
pub mod servo_impact;
pub mod strike_model;

#[cfg(any(test, feature = "fixtures"))]
pub mod fixtures;
