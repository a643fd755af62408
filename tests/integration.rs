//! The integration tests that spawn the real daemons and CLIs, one binary: each file of
//! this folder is a module, its tests named `<file>::<test>`, e.g. `cargo test --release -p
//! cell-tests --test integration faults::` (build the daemons first: `cargo build --release
//! --workspace`). One link instead of fourteen, and the files' tests share the test threads
//! instead of each file waiting for its slowest. `allocations.rs` is a binary of its own: it
//! counts with a global allocator.

mod abort_order;
mod cli;
mod cycle;
mod deploy;
mod determinism;
mod disturbance;
mod faults;
mod fuzz_replay;
mod isolation;
mod lifecycle;
mod realtime_faults;
mod records;
mod soak;
mod stream_faults;
