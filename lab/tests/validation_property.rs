//! Whatever the planner (or anyone) sends — NaN, infinities, absurd velocities, positions
//! off the machine, wrong cycles, repeats, stale or future measurements, unknown control
//! codes — motion executes nothing outside the limits: every accepted impulse passes the
//! limit check, and the slide (by the simulator's truth) never leaves its soft travel or
//! exceeds its velocity limit.

use cell_lab::ClosedLoop;
use cell_shared::config::CellConfig;
use cell_shared::messages::{ControlRequest, CycleEvent, CycleEventKind, ImpulseCommand};
use motion::validate::{check_impulse, ImpulseLimits};
use proptest::prelude::*;

fn wild_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        any::<f64>(),
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        -0.2..0.2f64,
        -0.06..-0.02f64,
        0.0..0.2f64,
    ]
}

#[derive(Debug, Clone)]
struct Wild {
    cmd: ImpulseCommand,
    fresh_measurement: bool,
    control_kind: Option<u32>,
    periods_after: u32,
}

/// A command motion should take: a strike in range for the active cycle, from a fresh
/// measurement, stopped or on the fly within the table's limit, parked at home.
fn plausible() -> impl Strategy<Value = Wild> {
    (
        1u32..6,
        -4.0..4.0f64,
        -0.07..-0.04f64,
        0.0025..0.08f64,
        prop_oneof![Just(0.0), -6.0..6.0f64],
        0u32..4000,
    )
        .prop_map(
            |(
                strike_number,
                table_angle_rad,
                expected_contact_m,
                v,
                table_velocity_rad_per_s,
                periods_after,
            )| {
                Wild {
                    cmd: ImpulseCommand {
                        cycle_id: 7,
                        strike_number,
                        table_angle_rad,
                        expected_contact_m,
                        strike_velocity_m_per_s: v,
                        table_velocity_rad_per_s,
                        ..Default::default()
                    },
                    fresh_measurement: true,
                    control_kind: None,
                    periods_after,
                }
            },
        )
}

fn wild() -> impl Strategy<Value = Wild> {
    // Each field mostly plausible, the rest wild: most of these are refused, for one reason
    // or several.
    (
        prop_oneof![3 => Just(7u64), 1 => any::<u64>()],
        prop_oneof![3 => 1u32..6, 1 => any::<u32>()],
        prop_oneof![3 => -4.0..4.0f64, 1 => wild_f64()],
        prop_oneof![3 => -0.07..-0.025f64, 1 => wild_f64()],
        prop_oneof![3 => 0.0..0.1f64, 1 => 0.0..0.003f64, 1 => wild_f64()],
        prop_oneof![3 => Just(true), 1 => Just(false)],
        prop::option::of(prop_oneof![1u32..5, any::<u32>()]),
        0u32..4000,
        // Strike, push, or an unknown mode; push distances mostly plausible.
        prop_oneof![3 => Just(0u32), 2 => Just(1u32), 1 => any::<u32>()],
        (
            prop_oneof![3 => 0.0..60e-6f64, 1 => wild_f64()],
            // Stopped or on the fly (some beyond the table's limit), parked plausibly or not.
            prop_oneof![2 => Just(0.0), 2 => -7.0..7.0f64, 1 => wild_f64()],
            prop_oneof![3 => -0.08..-0.03f64, 1 => wild_f64()],
        ),
    )
        .prop_map(
            |(
                cycle_id,
                strike_number,
                table_angle_rad,
                expected_contact_m,
                v,
                fresh,
                control_kind,
                periods_after,
                mode,
                (push_distance_m, table_velocity_rad_per_s, park_position_m),
            )| {
                Wild {
                    cmd: ImpulseCommand {
                        cycle_id,
                        strike_number,
                        table_angle_rad,
                        expected_contact_m,
                        strike_velocity_m_per_s: v,
                        measured_at_ns: 0,
                        mode,
                        push_distance_m,
                        table_velocity_rad_per_s,
                        park_position_m,
                    },
                    fresh_measurement: fresh,
                    control_kind,
                    periods_after,
                }
            },
        )
}

/// Commands accepted over all cases (checked below, so the property is not vacuous).
static ACCEPTED: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    /// The property; run by the test below, which also checks it was not vacuous.
    fn nothing_outside_the_limits_is_executed(messages in prop::collection::vec(prop_oneof![plausible(), wild()], 1..6)) {
        let config = CellConfig::default();
        let limits = ImpulseLimits::new(&config);
        let mut cell = ClosedLoop::new(&config);
        let a = &config.axes;
        let step = |cell: &mut ClosedLoop| -> Result<(), TestCaseError> {
            cell.step();
            let t = cell.plant.ground_truth();
            prop_assert!(t.slide_position_m <= a.slide_travel_max_m && t.slide_position_m >= a.slide_travel_min_m,
                "slide at {} m", t.slide_position_m);
            prop_assert!(t.slide_velocity_m_per_s.abs() <= 1.1 * a.slide_max_velocity_m_per_s,
                "slide at {} m/s", t.slide_velocity_m_per_s);
            Ok(())
        };
        for _ in 0..50 {
            step(&mut cell)?;
        }
        cell.axis.handle_cycle_event(&CycleEvent { cycle_id: 7, kind: CycleEventKind::Accepted.code(), ..Default::default() });
        for (k, m) in messages.into_iter().enumerate() {
            let mut cmd = m.cmd;
            if (1..6).contains(&cmd.strike_number) {
                cmd.strike_number = k as u32 + 1; // plausible: the next strike
            }
            if m.fresh_measurement {
                cmd.measured_at_ns = cell.plant.ground_truth().time_ns;
            }
            if let Some(kind) = m.control_kind {
                cell.axis.handle_control(&ControlRequest { request_id: 99, kind, ..Default::default() });
            }
            if cell.axis.handle_impulse(&cmd).is_none() {
                ACCEPTED.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                prop_assert!(check_impulse(&cmd, &limits).is_ok(), "executed {cmd:?}");
                prop_assert!(cmd.strike_velocity_m_per_s <= a.slide_max_velocity_m_per_s * (1.0 + 1e-9));
            }
            for _ in 0..m.periods_after {
                step(&mut cell)?;
            }
        }
        for _ in 0..3000 {
            step(&mut cell)?;
        }
    }
}

#[test]
fn nothing_outside_the_limits_is_executed_whatever_is_sent() {
    nothing_outside_the_limits_is_executed();
    // The property must have watched real, accepted strikes, not only refusals. Half the
    // messages are plausible, and about 73 of a run's ~200 are taken (the rest are refused as
    // busy, or wild). When every message was drawn field by field, wild a quarter of the
    // time, few were whole: 3 to 11 were taken per run, and once in CI only 1.
    let accepted = ACCEPTED.load(std::sync::atomic::Ordering::Relaxed);
    assert!(accepted >= 24, "only {accepted} commands accepted over 64 cases (expected about 73)");
}
