//! The supervisor: the operator's CLI and the keeper of the cell's daemons. It links the
//! contract (`cell-shared`), the runtime and the client (`cell-client`) only: the daemons,
//! the recorder among them, are binaries it starts, and `experiment` hands over to the
//! binary of crate `cell-experiments`.
//!
//! - [`cli`]: the command line;
//! - [`daemons`]: finding, spawning, watching and stopping plant-sim, motion, planner and
//!   the recorder;
//! - [`commands`]: one function per subcommand;
//! - [`replay`]: two recordings of a lockstep cycle compared message by message.

pub mod cli;
pub mod commands;
pub mod daemons;
pub mod replay;

pub use cell_client::{exit_with, start_cli, CliError, CliResult};
