//! What the fuzz targets check, shared by `fuzz/` (cargo fuzz, coverage-guided, nightly) and
//! `tests/fuzz_replay.rs` (stable: the corpus plus seeded mutations, in every test run).

use cell_shared::config::CellConfig;
use cell_shared::messages::{ControlRequest, CycleEvent, CycleEventKind, ImpulseCommand, ImpulseMode};
use motion::validate::{check_impulse, ImpulseLimits};
use motion::{Axis, AxisOutput};

/// Any text as a configuration file: refused with a message naming a key, or accepted
/// and then valid, printable and read back to the same configuration. Never a panic.
pub fn config_text(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else { return };
    match CellConfig::from_toml_with_overrides(text, &[]) {
        Ok(config) => {
            config.validate().expect("an accepted configuration validates");
            let again = CellConfig::from_toml_with_overrides(&config.to_toml(), &[]).expect("round trip");
            assert_eq!(again, config, "the printed configuration reads back the same");
        }
        Err(e) => assert!(!e.to_string().is_empty(), "a refusal says why"),
    }
}

fn take<const N: usize>(data: &[u8], at: &mut usize) -> [u8; N] {
    let mut out = [0u8; N];
    for b in out.iter_mut() {
        *b = data.get(*at).copied().unwrap_or(0);
        *at += 1;
    }
    out
}

/// Any bytes as an impulse command and a control request, as a foreign process could write
/// them into shared memory: motion's validation never panics, and what it accepts is inside
/// the axis limits.
pub fn impulse_bytes(data: &[u8]) {
    let mut at = 0;
    let f = |at: &mut usize| f64::from_le_bytes(take::<8>(data, at));
    let u = |at: &mut usize| u32::from_le_bytes(take::<4>(data, at));
    let cmd = ImpulseCommand {
        cycle_id: 7,
        measured_at_ns: u64::from_le_bytes(take::<8>(data, &mut at)),
        strike_number: u(&mut at),
        mode: u(&mut at),
        table_angle_rad: f(&mut at),
        expected_contact_m: f(&mut at),
        strike_velocity_m_per_s: f(&mut at),
        push_distance_m: f(&mut at),
        table_velocity_rad_per_s: f(&mut at),
        park_position_m: f(&mut at),
    };
    let request =
        ControlRequest { request_id: 1, kind: u(&mut at), strategy: u(&mut at), ..Default::default() };
    let config = CellConfig::default();
    let limits = ImpulseLimits::new(&config);
    if check_impulse(&cmd, &limits).is_ok() {
        let v = cmd.strike_velocity_m_per_s;
        assert!(v > 0.0 && v <= limits.max_velocity_m_per_s * (1.0 + 1e-9), "{cmd:?}");
        assert!(
            cmd.expected_contact_m >= limits.travel_min_m && cmd.expected_contact_m <= limits.travel_max_m
        );
        if cmd.impulse_mode() == Some(ImpulseMode::Push) {
            assert!(cmd.push_distance_m > 0.0 && cmd.push_distance_m <= limits.max_push_distance_m);
        }
    }
    let mut axis = Axis::new(&config);
    let mut out = AxisOutput::default();
    axis.on_sample(&Default::default(), &mut out);
    axis.handle_cycle_event(&CycleEvent {
        cycle_id: 7,
        kind: CycleEventKind::Accepted.code(),
        ..Default::default()
    });
    let _ = axis.handle_impulse(&cmd);
    let _ = axis.handle_control(&request);
    axis.on_sample(&Default::default(), &mut out);
}
