//! Whole cycles on the in-process cell with motion stalled through every contact of the tip
//! with the part (as this VM stalls a process for milliseconds now and then), the drive
//! holding on its own meanwhile: judged by the simulator's truth. A slow strike's contact
//! in such a gap can leave no trace motion can feel (`motion::axis::contact::contact_in_gap`);
//! the planner's next measurement then shows whether the part moved, and the cycle goes on.
//! Found by a real-time cycle of `tests/records.rs` that ended "the tip met no part within
//! the search distance" after a strike that had moved the part from 1386 to 172 µm.

use cell_lab::{start_request, Lab, SETTLE_PERIODS};
use cell_shared::config::CellConfig;
use cell_shared::messages::{CycleEnd, CycleEventKind};

/// How one cycle went.
struct Cycle {
    end: Option<CycleEnd>,
    true_offset_m: f64,
    strikes: u32,
    /// Strikes whose contact motion did not feel (the planner's event says NaN).
    unfelt: u32,
    contacts: u64,
}

/// One cycle from the default start with motion stalled for `stall_periods` from the
/// period the `nth` contact began in (below the drive's watchdog: the drive holds, no
/// fault).
fn cycle_stalled_at_contact(set: &[&str], nth: u64, stall_periods: u32) -> Cycle {
    let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
    let config = CellConfig::from_toml_with_overrides("", &set).expect("a valid configuration");
    assert!(stall_periods < config.plant.watchdog_periods, "a stall the drive's watchdog would end");
    let mut lab = Lab::new(&config);
    let (mut end, mut strikes, mut unfelt) = (None, 0, 0);
    let mut contacts_seen = 0;
    for period in 0..400_000u64 {
        if period == SETTLE_PERIODS {
            lab.control(start_request(&config));
        }
        lab.step(|event, _| match event.event_kind() {
            Some(CycleEventKind::Strike) => {
                strikes += 1;
                unfelt += event.velocity_before_contact_m_per_s.is_nan() as u32;
            }
            Some(CycleEventKind::Done) if end.is_none() => end = CycleEnd::from_code(event.end),
            _ => {}
        });
        if end.is_some() {
            break;
        }
        let contacts = lab.servo.plant.ground_truth().contacts;
        if contacts_seen < nth && contacts == nth {
            for _ in 0..stall_periods {
                lab.step_motion_stalled();
            }
        }
        contacts_seen = contacts;
    }
    let truth = lab.servo.plant.ground_truth();
    Cycle { end, true_offset_m: truth.offset_m(), strikes, unfelt, contacts: truth.contacts }
}

/// Each of the first four contacts stalled through, in turn, for 2 to 20 periods: the cycle
/// converges, truly, and at least one contact was hidden from motion.
fn converges_through_a_stall_at_any_contact(mode: &str, set: &[&str]) {
    let tolerance_m = CellConfig::default().tolerance_m();
    let mut unfelt = 0;
    for (nth, stall_periods) in (1..=4).flat_map(|n| [2, 5, 10, 20].map(|p| (n, p))) {
        let c = cycle_stalled_at_contact(set, nth, stall_periods);
        let case = format!("{mode}, {stall_periods} periods stalled at contact {nth}");
        println!(
            "{case}: {:?}, {} strikes ({} not felt), {} contacts, truly {:.3} µm off",
            c.end,
            c.strikes,
            c.unfelt,
            c.contacts,
            c.true_offset_m * 1e6
        );
        assert_eq!(c.end, Some(CycleEnd::Converged), "{case}");
        assert!(c.true_offset_m < tolerance_m, "{case}: truly {:.3} µm off", c.true_offset_m * 1e6);
        unfelt += c.unfelt;
    }
    // Without a contact the stall hid, this test would show nothing new.
    assert!(unfelt > 0, "{mode}: no stall hid a contact from motion");
}

#[test]
fn on_the_fly_a_cycle_goes_on_through_a_contact_motion_was_stalled_through() {
    converges_through_a_stall_at_any_contact("on the fly", &[]);
}

#[test]
fn stopped_a_cycle_goes_on_through_a_contact_motion_was_stalled_through() {
    converges_through_a_stall_at_any_contact("stopped", &["planner.mode=stopped"]);
}
