//! An abort at any point of a cycle: once motion says it moves the slide toward nothing
//! (standing still, going home, disabled: what `supervisor abort` waits for), the
//! simulator's truth counts no further contact of the tip with the part. Aborts at and just
//! after each change of motion's state in an undisturbed cycle, and at a stride between,
//! on the fly from a far part and stopped (a push) on a near one, each cycle run anew to
//! its abort. The four-process version is
//! `tests/abort_order.rs`; this one reaches every phase, period by period, deterministically.

use cell_lab::{start_request, Lab, SETTLE_PERIODS};
use cell_shared::config::CellConfig;
use cell_shared::messages::{AxisState, ControlKind, ControlRequest, CycleEventKind, PlannerPhase};

/// Runs one undisturbed cycle and, at each period where motion's state changes, a few
/// after it and every `stride` periods, hands a copy of the cell to `abort_copy` with the
/// period it is at.
fn at_abort_points(config: &CellConfig, stride: u64, mut abort_copy: impl FnMut(Lab, u64)) {
    let mut lab = Lab::new(config);
    let mut last = lab.servo.axis.state();
    let mut changed_at = 0;
    let mut ended = false;
    for period in 0..200_000u64 {
        if period == SETTLE_PERIODS {
            lab.control(start_request(config));
        }
        let state = lab.servo.axis.state();
        if state != last {
            (changed_at, last) = (period, state);
        }
        let after_change = [0, 1, 2, 5, 11].contains(&(period - changed_at));
        if period > SETTLE_PERIODS && (after_change || period % stride == 0) {
            abort_copy(lab.clone(), period);
        }
        if ended {
            return;
        }
        lab.step(|event, _| ended |= event.event_kind() == Some(CycleEventKind::Done));
    }
    panic!("the undisturbed cycle did not end");
}

/// Lets an abort through with `lab`'s next period; returns the contacts counted after
/// motion first moved toward nothing, once the cell is at rest at home.
fn contacts_after_done(mut lab: Lab) -> u64 {
    lab.control(ControlRequest { request_id: 2, kind: ControlKind::Abort.code(), ..Default::default() });
    let mut done: Option<(u64, u64)> = None;
    for period in 0..60_000u64 {
        lab.step(|_, _| {});
        let contacts = lab.servo.plant.ground_truth().contacts;
        let state = lab.servo.axis.state();
        if done.is_none() && lab.servo.axis.status(false).moves_toward_nothing() {
            done = Some((period, contacts));
        }
        let idle = lab.planner.status().phase == PlannerPhase::Idle.code();
        if let Some((at, counted)) = done {
            if period > at + 100 && idle && state == AxisState::Standstill {
                return contacts - counted;
            }
        }
    }
    panic!("the cell did not come to rest at home after the abort");
}

fn aborts_through_a_cycle(set: &[&str], near_the_part: &[&str]) {
    let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
    let config = CellConfig::from_toml_with_overrides("", &set).expect("a valid configuration");
    let mut aborted_in = std::collections::BTreeSet::new();
    at_abort_points(&config, 50, |lab, period| {
        let state = lab.servo.axis.state();
        aborted_in.insert(format!("{state:?}"));
        let contacts = contacts_after_done(lab);
        assert_eq!(contacts, 0, "{set:?}: aborted at period {period} in {state:?}");
    });
    // The aborts reached the phases where the tip is near the part.
    for near in near_the_part {
        assert!(aborted_in.contains(*near), "{set:?}: no abort in {near} ({aborted_in:?})");
    }
}

#[test]
fn no_contact_after_an_abort_is_done_on_the_fly() {
    let near = ["AwaitingAngle", "Strike", "Brake", "Retract"];
    // At 3.9 rad an abort in the run-up (period 2200) once stopped the tip in the turning
    // part's path, and the part came round into it after the abort said done.
    for angle in [0.52, 2.6, 3.9] {
        let angle = format!("plant.initial_angle_rad={angle}");
        aborts_through_a_cycle(&["plant.initial_offset_m=0.015", &angle], &near);
    }
}

#[test]
fn no_contact_after_an_abort_is_done_pushing_a_near_part() {
    aborts_through_a_cycle(&["plant.initial_offset_m=3e-6"], &["Approach", "Push", "Brake", "Retract"]);
}
