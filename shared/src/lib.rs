//! The cell's one contract: message layouts, service definitions (name, pattern, QoS),
//! configuration, encoder scaling, sensor-stream checks and exit codes. Process runtime
//! (daemon start-up, logging, real-time set-up) lives in `cell-runtime`.
//!
//! Every payload is `#[repr(C)]` plain data with a pinned, versioned iceoryx2 type name, so
//! a process built from another commit refuses to connect instead of misreading memory.

pub mod config;
pub mod exit;
pub mod form;
pub mod geometry;
pub mod messages;
pub mod period_order;
pub mod probe;
pub mod request_order;
pub mod services;
pub mod stream;
