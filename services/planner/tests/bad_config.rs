//! The daemon refuses a bad configuration before touching any shared memory.

#[test]
fn bad_config_exits_2_naming_the_value() {
    cell_runtime::daemon::assert_refuses_bad_config(env!("CARGO_BIN_EXE_planner"));
}
