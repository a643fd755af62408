#![no_main]
//! Any text as a configuration file (see `tests/fuzz_bodies.rs`).

#[path = "../../tests/fuzz_bodies.rs"]
#[allow(dead_code)] // each target uses one of the checks
mod bodies;

libfuzzer_sys::fuzz_target!(|data: &[u8]| bodies::config_text(data));
