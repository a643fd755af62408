//! The hard servo loop's logic, free of IPC: command validation, trajectory references,
//! the axis state machine and its controllers. `main.rs` feeds it samples and commands and
//! sends what it writes; nothing here allocates, blocks or logs.

pub mod axis;
pub mod trajectory;
pub mod validate;

pub use axis::{Axis, AxisOutput};
