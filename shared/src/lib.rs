//! The cell's one contract: message layouts, service definitions (name, pattern, QoS),
//! configuration and the few process-level helpers every daemon shares.
//!
//! Every payload is `#[repr(C)]` plain data with a pinned, versioned iceoryx2 type name, so
//! a process built from another commit refuses to connect instead of misreading memory.

pub mod config;
pub mod daemon;
pub mod exit;
pub mod geometry;
pub mod messages;
pub mod process;
pub mod realtime;
pub mod services;
pub mod stream;
