//! Process exit codes, shared by every binary and documented in the README.

/// Everything worked (for `run`/`start`: the part was centred).
pub const OK: i32 = 0;
/// The cycle ended without centring the part (strike limit, fault, abort).
pub const CYCLE_FAILED: i32 = 1;
/// Bad command line, configuration or value.
pub const USAGE: i32 = 2;
/// The cell's daemons are not running on this prefix.
pub const NOT_RUNNING: i32 = 3;
/// The cell is busy: a cycle is already running, or the cell is already up.
pub const BUSY: i32 = 4;
/// A daemon did not answer in time.
pub const TIMEOUT: i32 = 5;
/// Internal or IPC failure.
pub const INTERNAL: i32 = 6;
/// Motion is latched in error-stop: `supervisor reset` first (a refused `start`).
pub const ERROR_STOP: i32 = 7;
