//! The simulated cell: slide, rotary table, part, contact, encoders and probe, and the
//! daemon's period ([`runner`]). Pure logic; `main.rs` wires it to iceoryx2.

pub mod barrier;
pub mod contact;
pub mod drive;
pub mod friction;
pub mod friction_hold;
pub mod limit_surface;
pub mod plant;
pub mod presliding;
pub mod profile;
pub mod rng;
pub mod runner;
pub mod stream_fault;
pub mod surface;

pub use plant::{Placement, Plant, PlantInputs};
