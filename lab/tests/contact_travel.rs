//! The part's travel during the tip's contact, against the simulator: a strike moves the part
//! its travel during the contact plus the free slide from the speed it leaves with
//! (`cell_models::contact_travel`), and the friction identified from slow strikes is the plant's.

use cell_lab::{start_request, truth_as_believed, ClosedLoop, Lab};
use cell_models::contact_travel::strike_travel_m;
use cell_models::strike_model::StrikeModel;
use cell_shared::config::{BeliefUncertainty, CellConfig};
use cell_shared::messages::{AxisState, CycleEvent, CycleEventKind, ImpulseCommand, ImpulseReport};
use planner::identify::{predicted_ratio, Identifier, StrikeObservation};

const MM_PER_MIN: f64 = 1.0 / 60_000.0;

/// A stopped strike at `v` on the part 20 mm off-centre on the slide's line, the plant
/// exactly what the cell believes and without scatter: motion's report, the plant's true
/// slide velocities before and after the contact, and the part's true travel once it rests.
fn strike(c: &CellConfig, v: f64) -> (ImpulseReport, (f64, f64), f64) {
    let mut l = ClosedLoop::new(c);
    for _ in 0..50 {
        l.step();
    }
    assert_eq!(l.axis.state(), AxisState::Standstill);
    let accepted = CycleEvent { cycle_id: 7, kind: CycleEventKind::Accepted.code(), ..Default::default() };
    l.axis.handle_cycle_event(&accepted);
    let cmd = ImpulseCommand {
        cycle_id: 7,
        strike_number: 1,
        table_angle_rad: 0.0,
        expected_contact_m: -c.plant.initial_offset_m - c.part.radius_m,
        strike_velocity_m_per_s: v,
        ..Default::default()
    };
    assert!(l.axis.handle_impulse(&cmd).is_none());
    let before_m = l.plant.ground_truth().offset_m();
    let report = (0..20_000).find_map(|_| {
        l.step();
        l.out.report
    });
    // The part rests well within half a second; the table then turns it about the axis.
    for _ in 0..500 {
        l.step();
    }
    assert_eq!(l.plant.contacts(), 1, "one strike, one contact");
    let t = l.plant.ground_truth();
    let velocities =
        (t.last_contact_slide_velocity_before_m_per_s, t.last_contact_slide_velocity_after_m_per_s);
    (report.expect("a report"), velocities, before_m - t.offset_m())
}

fn believed(set: &[&str]) -> CellConfig {
    let mut set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
    set.push("plant.initial_angle_rad=3.141592653589793".into());
    truth_as_believed(&set)
}

#[test]
fn a_strike_moves_the_part_its_contact_travel_and_free_slide() {
    for (stiffness, speeds) in [("5e7", &[120.0, 200.0, 500.0, 1000.0, 2000.0][..]), ("2e8", &[120.0, 500.0])]
    {
        let c = believed(&[&format!("plant.contact_stiffness_n_per_m={stiffness}")]);
        let truth = StrikeModel::plant_truth(&c);
        for &mm_per_min in speeds {
            let (_, _, travel_m) = strike(&c, mm_per_min * MM_PER_MIN);
            let vp = truth.part_velocity_from_slide(mm_per_min * MM_PER_MIN);
            let free_m = truth.slide_distance_stribeck(vp);
            let model_m = strike_travel_m(&truth, vp);
            println!(
                "{stiffness} N/m, {mm_per_min} mm/min: travel {:.3} um, model {:.3} um ({:+.2} %), free slide alone {:.3} um ({:+.2} %)",
                travel_m * 1e6,
                model_m * 1e6,
                100.0 * (model_m / travel_m - 1.0),
                free_m * 1e6,
                100.0 * (free_m / travel_m - 1.0)
            );
            // The plant's own integration of the part's slide is within 1 % of the model's.
            assert!((model_m / travel_m - 1.0).abs() < 0.01, "{stiffness} N/m, {mm_per_min} mm/min");
        }
    }
}

#[test]
fn the_friction_identified_from_a_slow_strike_is_the_plants() {
    // Each strike's observation taken again and again: the identifier converges on what that
    // one strike says of the friction (prior = truth, so anything else is the observation's
    // bias). The part's true travel, with the plant's true slide velocities (the model's
    // error alone) and with motion's measured ones (what the planner gets).
    let c = believed(&[]);
    let truth = StrikeModel::plant_truth(&c);
    let identified = |(before, after): (f64, f64), travel_m: f64| {
        let o = StrikeObservation {
            velocity_before_m_per_s: before,
            velocity_after_m_per_s: after,
            travel_m,
            travel_std_m: 1e-8,
        };
        let mut id = Identifier::new(
            &truth,
            &BeliefUncertainty::of(&c),
            c.axes.slide_encoder_resolution_m / c.servo_period_s(),
        );
        for _ in 0..30 {
            id.observe(&truth, &o);
        }
        id.model(&truth).friction_kinetic / c.plant.friction_kinetic
    };
    for mm_per_min in [120.0, 200.0, 500.0, 2000.0] {
        let (report, true_velocities, travel_m) = strike(&c, mm_per_min * MM_PER_MIN);
        let by_truth = identified(true_velocities, travel_m);
        let measured = (report.velocity_before_contact_m_per_s, report.velocity_after_contact_m_per_s);
        let by_motion = identified(measured, travel_m);
        // What the travel says when all of it is taken for the free slide (before the
        // contact's travel was modelled).
        let free_slide_only =
            truth.slide_distance_stribeck(truth.part_velocity_from_slide(true_velocities.0)) / travel_m;
        println!(
            "{mm_per_min} mm/min: friction / true {by_truth:.4} (true velocities), {by_motion:.4} (motion's); travel read as free slide alone {free_slide_only:.4}"
        );
        // Within 0.2 %, but at 200 mm/min, where the plant's own slide comes out 0.8 % short
        // of the model's (and of an exact integration of the same law): 2.3 %.
        assert!((by_truth - 1.0).abs() < 0.025, "{mm_per_min} mm/min: {by_truth}");
        assert!((by_motion - 1.0).abs() < 0.025, "{mm_per_min} mm/min: {by_motion}");
    }
}

#[test]
fn slow_strikes_in_a_cycle_identify_the_plants_friction() {
    // Whole cycles from small offsets (a first strike of 170 to 480 mm/min), the planner
    // believing the truth: the friction estimate after that strike (the prior's weight
    // left in it, about an eighth).
    for mode in ["stopped", "on-the-fly"] {
        for offset_um in [8.0, 15.0, 30.0, 60.0] {
            for seed in 1..=3u64 {
                let c = truth_as_believed(&[
                    format!("plant.initial_offset_m={}", offset_um * 1e-6),
                    format!("plant.seed={seed}"),
                    format!("plant.initial_angle_rad={}", seed as f64 * 2.4),
                    format!("planner.mode={mode}"),
                    // A round part: out of round, what the whole turns leave of its form
                    // (0.1–0.2 µm at 8 µm) is a share of this test's travel.
                    "plant.form_peak_to_valley_m=0".into(),
                ]);
                let mut first = None;
                Lab::new(&c).run_cycle(&start_request(&c), 400_000, |e, _| {
                    if e.event_kind() == Some(CycleEventKind::Strike) && first.is_none() {
                        first = Some((e.commanded_velocity_m_per_s, e.friction_estimate));
                    }
                });
                let (v, mu) = first.expect("a strike");
                let ratio = mu / c.plant.friction_kinetic;
                println!(
                    "{mode}, {offset_um} um, seed {seed}: {:.0} mm/min, friction / true {ratio:.4}",
                    v / MM_PER_MIN
                );
                // Before the contact's travel was modelled: 0.94 to 0.98.
                assert!((ratio - 1.0).abs() < 0.025, "{mode}, {offset_um} um, seed {seed}: {ratio}");
            }
        }
    }
}

#[test]
fn motion_measures_the_impact_whatever_the_drives_loop() {
    // Motion takes the force the drive reports out of the slide's motion, so it reads the
    // contact's impulse over the free mass, 1 − ρ·G of the velocity, whatever the drive's
    // loop gave back meanwhile. Before the drive ramped its set-point through a period and
    // the detector took the velocity before the contact from the last sample before it,
    // the paper's gain read 22 % fast before the contact and a ratio of 0.636.
    for gain in [0.0, 3e3, 1e4, 3e4, 1e5] {
        let c = believed(&[&format!("axes.slide_servo_gain_n_s_per_m={gain}")]);
        let truth = StrikeModel::plant_truth(&c);
        let v = 1000.0 * MM_PER_MIN;
        let (report, (before, after), _) = strike(&c, v);
        let measured = report.velocity_after_contact_m_per_s / report.velocity_before_contact_m_per_s;
        let rho = truth.part_mass_kg / truth.slide_mass_kg;
        let model = predicted_ratio(&truth, rho, truth.restitution);
        println!(
            "gain {gain:e} N·s/m: before {:.3} mm/s (true {:.3}), ratio {measured:.4} (model {model:.4}); true slide ratio at separation {:.4} (model {:.4})",
            report.velocity_before_contact_m_per_s * 1e3,
            before * 1e3,
            after / before,
            truth.impact().slide_speed_ratio
        );
        assert!(
            (report.velocity_before_contact_m_per_s / before - 1.0).abs() < 0.003,
            "gain {gain}: {report:?}"
        );
        // The table's friction through the contact takes another 0.006 (added back by the
        // identifier).
        assert!((measured - model).abs() < 0.015, "gain {gain}: {measured} against {model}");
        assert!(
            (after / before - truth.impact().slide_speed_ratio).abs() < 0.01,
            "gain {gain}: {}",
            after / before
        );
    }
}

#[test]
fn a_slide_its_drive_holds_strikes_harder_and_is_identified_heavier() {
    // The paper's servo (1e5 N·s/m): the part leaves 11.6 % faster than off a free slide,
    // which acts as 78 kg in the contact.
    let c = believed(&["axes.slide_servo_gain_n_s_per_m=1e5"]);
    let truth = StrikeModel::plant_truth(&c);
    let free = StrikeModel { slide_servo_gain_n_s_per_m: 0.0, ..truth };
    let mut observations = Vec::new();
    for mm_per_min in [500.0, 1000.0, 2000.0] {
        let v = mm_per_min * MM_PER_MIN;
        let (report, _, travel_m) = strike(&c, v);
        let held_m = strike_travel_m(&truth, truth.part_velocity_from_slide(v));
        let free_m = strike_travel_m(&free, free.part_velocity_from_slide(v));
        println!(
            "{mm_per_min} mm/min: travel {:.2} um; held slide's model {:+.2} %, free law {:+.2} %",
            travel_m * 1e6,
            100.0 * (held_m / travel_m - 1.0),
            100.0 * (free_m / travel_m - 1.0)
        );
        assert!((held_m / travel_m - 1.0).abs() < 0.015, "{mm_per_min} mm/min");
        assert!(free_m / travel_m - 1.0 < -0.15, "{mm_per_min} mm/min: the free law is not short");
        observations.push(StrikeObservation {
            velocity_before_m_per_s: report.velocity_before_contact_m_per_s,
            velocity_after_m_per_s: report.velocity_after_contact_m_per_s,
            travel_m,
            travel_std_m: 1e-8,
        });
    }
    let true_effective_kg = truth.impact().effective_slide_mass_kg();
    // The identifier from the part's mass right and 25 % off, and a restitution 18 % low:
    // the ratio pins only a line through mass and restitution, so the effective mass is as
    // good as the priors along it; the plan's travel is right whatever they are.
    for (part_kg, restitution, within) in
        [(0.8, 0.85, 0.05), (0.6, 0.85, 0.2), (1.0, 0.85, 0.2), (0.8, 0.7, 0.2)]
    {
        let prior = StrikeModel { part_mass_kg: part_kg, restitution, ..truth };
        let mut id = Identifier::new(
            &prior,
            &BeliefUncertainty::of(&c),
            c.axes.slide_encoder_resolution_m / c.servo_period_s(),
        );
        for o in observations.iter().cycle().take(12) {
            id.observe(&prior, o);
        }
        let m = id.model(&prior);
        let effective_kg = m.impact().effective_slide_mass_kg();
        println!(
            "prior {part_kg} kg, ε {restitution}: part {:.3} kg, ε {:.3}, effective slide {effective_kg:.1} kg (truth {true_effective_kg:.1}), friction {:.3} of the truth",
            m.part_mass_kg,
            m.restitution,
            m.friction_kinetic / truth.friction_kinetic
        );
        assert!(
            (effective_kg / true_effective_kg - 1.0).abs() < within,
            "prior {part_kg} kg, ε {restitution}"
        );
        for (v, o) in [500.0, 1000.0, 2000.0].iter().zip(&observations) {
            let planned_m = strike_travel_m(&m, m.part_velocity_from_slide(v * MM_PER_MIN));
            assert!(
                (planned_m / o.travel_m - 1.0).abs() < 0.03,
                "prior {part_kg} kg, ε {restitution}, {v} mm/min"
            );
        }
    }
    // Believing a free slide, the same strikes read as a part 23 % heavier than it is.
    let mut id = Identifier::new(
        &free,
        &BeliefUncertainty::of(&c),
        c.axes.slide_encoder_resolution_m / c.servo_period_s(),
    );
    for o in observations.iter().cycle().take(12) {
        id.observe(&free, o);
    }
    println!(
        "believing a free slide: part {:.3} kg, ε {:.3}",
        id.model(&free).part_mass_kg,
        id.model(&free).restitution
    );
}
