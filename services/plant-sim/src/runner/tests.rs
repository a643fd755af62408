use super::*;

fn runner() -> Runner {
    Runner::new(&CellConfig::default(), 42)
}

fn hold() -> PlantInputs {
    PlantInputs::torque_on(0.0, 0.0)
}

/// Runs `periods` periods answered with `hold` (or not at all); returns the statuses due.
fn run(r: &mut Runner, periods: u64, answered: bool) -> Vec<PlantStatus> {
    (0..periods)
        .filter_map(|_| {
            r.begin_period((0, 0), || 0);
            r.apply_answer(answered.then(hold).as_ref());
            r.end_period()
        })
        .collect()
}

#[test]
fn pacer_ticks_one_period_apart() {
    let mut p = Pacer::new(1_000, 5_000);
    assert_eq!(p.next_tick_ns(), 6_000);
    assert_eq!(p.next_tick_ns(), 7_000);
}

#[test]
fn pacer_skips_the_periods_overslept_without_making_them_up() {
    let mut p = Pacer::new(1_000, 0);
    assert_eq!(p.next_tick_ns(), 1_000);
    assert_eq!(p.overslept(1_999), 0, "less than a period late is no stall");
    assert_eq!(p.overslept(3_500), 2);
    // The next deadline follows the skipped ones instead of catching up on them.
    assert_eq!(p.next_tick_ns(), 4_000);
    assert_eq!(p.overslept(4_000), 0);
}

#[test]
fn the_awaited_answer_is_to_the_sample_published() {
    let mut r = runner();
    let first = r.begin_period((0, 0), || 7)[0];
    assert_eq!(first.published_ns, 7);
    assert_eq!(r.awaited_sequence(), first.sequence);
    r.apply_answer(Some(&hold()));
    let second = r.begin_period((0, 0), || 8)[0];
    assert_eq!(second.sequence, first.sequence + 1);
    assert_eq!(r.awaited_sequence(), second.sequence);
}

#[test]
fn only_periods_without_an_answer_count_as_late() {
    let mut r = runner();
    run(&mut r, 5, true);
    assert_eq!(r.late_commands(), 0);
    run(&mut r, 3, false);
    assert_eq!(r.late_commands(), 3);
}

/// A late command leaves the next sample one sequence number on, as ever: the drive's held
/// count is what tells motion it held (a command it was told to hold for counts too; the
/// periods after its watchdog has fired are a quick stop, not a hold).
#[test]
fn the_sample_after_a_missing_command_reports_the_hold() {
    let mut r = runner();
    let held = |r: &mut Runner, answer: Option<PlantInputs>| {
        let sample = r.begin_period((0, 0), || 0)[0];
        r.apply_answer(answer.as_ref());
        (sample.sequence, sample.drive_held_periods)
    };
    let (sequence, before) = held(&mut r, Some(hold()));
    assert_eq!(held(&mut r, None), (sequence + 1, before), "the answered period held nothing");
    assert_eq!(held(&mut r, Some(hold())), (sequence + 2, before + 1), "the late one is reported");
    let told_to_hold = PlantInputs { hold: true, ..hold() };
    assert_eq!(held(&mut r, Some(told_to_hold)).1, before + 1);
    assert_eq!(held(&mut r, Some(hold())).1, before + 2, "a commanded hold is a hold");
    assert_eq!(held(&mut r, None).1, before + 2);
    // A stall as long as the watchdog: held until it fires, then stopped.
    let watchdog = CellConfig::default().plant.watchdog_periods;
    r.run_through_stall(2 * watchdog as u64);
    let (_, after) = held(&mut r, None);
    assert_eq!(after, before + 2 + (watchdog - 1), "held through the misses before the watchdog fired");
}

#[test]
fn a_stall_runs_the_plant_through_the_skipped_periods_and_is_counted() {
    let mut r = runner();
    r.begin_period((0, 0), || 0);
    r.apply_answer(Some(&hold()));
    r.run_through_stall(4);
    assert_eq!(r.plant().ground_truth().sequence, 5, "the answered period and the 4 overslept");
    r.begin_period((0, 0), || 0);
    r.apply_answer(Some(&hold()));
    r.run_through_stall(0);
    r.begin_period((0, 0), || 0);
    r.apply_answer(None);
    r.run_through_stall(12);
    assert_eq!(r.stalls(), Stalls { episodes: 2, periods: 16 });
    assert_eq!(r.late_commands(), 1, "skipped periods had no sample, so none was late");
}

#[test]
fn status_is_due_every_status_period() {
    let mut r = runner();
    let statuses = run(&mut r, 2 * STATUS_EVERY_PERIODS + 1, true);
    let periods: Vec<u64> = statuses.iter().map(|s| s.periods).collect();
    assert_eq!(periods, [0, STATUS_EVERY_PERIODS, 2 * STATUS_EVERY_PERIODS]);
    let last = statuses[2];
    assert_eq!(last.process_id, 42);
    assert_eq!(last.lockstep, 0, "the default clock is real time");
    assert_eq!(last.time_ns, r.plant().time_ns());
    assert_eq!(last.late_commands, 0);
}

#[test]
fn a_placement_is_answered_in_the_next_status() {
    let mut r = runner();
    run(&mut r, 3, true);
    let place = |id: u64, offset_m: f64| ControlRequest {
        request_id: id,
        kind: ControlKind::PlacePart.code(),
        part_offset_m: offset_m,
        part_angle_rad: 0.5,
        ..Default::default()
    };
    r.on_control(&place(9, 0.004));
    let status = run(&mut r, 1, true).pop().expect("status published at once");
    assert_eq!((status.last_place_request_id, status.last_place_result), (9, PlaceResult::Placed.code()));
    assert!((r.plant().ground_truth().offset_m() - 0.004).abs() < 1e-9);
    assert!(run(&mut r, 1, true).is_empty(), "then back to the status period");

    r.on_control(&place(10, 1.0));
    let status = run(&mut r, 1, true).pop().expect("status published at once");
    assert_eq!(
        (status.last_place_request_id, status.last_place_result),
        (10, PlaceResult::OutOfReach.code())
    );
}

#[test]
fn other_control_requests_are_not_the_simulators() {
    let mut r = runner();
    r.on_control(&ControlRequest {
        request_id: 3,
        kind: ControlKind::StartCycle.code(),
        ..Default::default()
    });
    assert!(run(&mut r, 2, true).iter().all(|s| s.periods == 0), "no status outside the period");
}
