//! The hard servo loop: command validation, trajectory references, the axis state machine
//! and its controllers (pure logic, no IPC), the loop's timing accounting, and the loop that
//! wires them to iceoryx2 ([`servo`]).

pub mod axis;
pub mod servo;
pub mod timing;
pub mod trajectory;
pub mod validate;

pub use axis::{Axis, AxisOutput};
