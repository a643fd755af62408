//! The daemon refuses a bad configuration before touching any shared memory. (An
//! integration test of this crate also makes `cargo test` build the binary, which the
//! supervisor starts and the integration tests spawn.)

#[test]
fn bad_config_exits_2_naming_the_value() {
    cell_runtime::daemon::assert_refuses_bad_config(env!("CARGO_BIN_EXE_recorder"));
}
