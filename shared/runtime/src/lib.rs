//! What every cell process does the same way at run time, beside the contract
//! (`cell-shared`): daemon start-up (command line, configuration, logging, signals, exit
//! codes), real-time set-up of a time-critical thread, systemd notification and the
//! heartbeat files in the cell's state folder. Kept apart so the contract's consumers do not
//! pull in clap or tracing-subscriber.

pub mod daemon;
pub mod lockstep;
pub mod process;
pub mod realtime;
