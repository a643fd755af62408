//! The recorder daemon (`src/main.rs`): every cycle's record, whoever started it.
//!
//! - [`keeper`]: the daemon's loop, from a cycle's start request to both axes at rest;
//! - [`recording`]: the MCAP recording of every service's traffic ([`recording::typed`]:
//!   each message's JSON form and schema);
//! - [`record`]: the run record's folder (summary, strike table, charts), written whole or
//!   marked incomplete;
//! - [`running_config`]: the configuration the daemons say they run.
//!
//! What it writes is read back through `cell_client::records`.

pub mod keeper;
pub mod record;
pub mod recording;
pub mod running_config;
