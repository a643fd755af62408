//! On the fly the slide waits and parks beside a turning part. By the simulator's truth the
//! tip never enters the circle the part sweeps about the table's axis except to strike:
//! during motion's run-up, contact and brake (a strike aimed off the slide's line meets the
//! part inside that circle: the part turns into the tip's path, on time), and the moments
//! after a contact while the part leaves. Judged with the truth apart from the belief (the
//! part's size, the tip's calibration, friction, restitution and mass wrong), whole cycles.

use cell_lab::{start_request, Lab, SETTLE_PERIODS};
use cell_shared::config::CellConfig;
use cell_shared::messages::{AxisState, CycleEnd, CycleEventKind};

/// A strike may keep the tip inside the circle this long after its onset, or after motion's
/// strike, push or brake: the part leaving the tip behind, or the tip leaving the part it
/// pushed (the table still).
const STRIKE_WINDOW_NS: u64 = 60_000_000;

/// How a cycle went by the truth: its end, the periods the tip spent inside the swept circle
/// outside any strike, and the deepest it went there.
struct Sweep {
    end: Option<CycleEnd>,
    strikes: u32,
    intruding_periods: u32,
    deepest_m: f64,
    final_offset_m: f64,
}

fn sweep(set: &[String]) -> Sweep {
    let config = CellConfig::from_toml_with_overrides("", set).expect("a valid configuration");
    let radius_m = config.true_part_radius_m();
    let mut lab = Lab::new(&config);
    let mut s =
        Sweep { end: None, strikes: 0, intruding_periods: 0, deepest_m: 0.0, final_offset_m: f64::NAN };
    let (mut contacts, mut onset_ns, mut strike_ns) = (0, None, None);
    for period in 0..400_000u64 {
        if period == SETTLE_PERIODS {
            lab.control(start_request(&config));
        }
        let (mut end, mut strikes) = (None, 0);
        lab.step(|event, _| match event.event_kind() {
            Some(CycleEventKind::Done) => end = CycleEnd::from_code(event.end),
            Some(CycleEventKind::Strike) => strikes += 1,
            _ => {}
        });
        s.strikes += strikes;
        let t = lab.servo.plant.ground_truth();
        if t.contacts > contacts {
            contacts = t.contacts;
            onset_ns = Some(t.time_ns);
        }
        let tip_m = t.slide_position_m + config.plant.tip_position_error_m;
        let depth_m = tip_m + (t.offset_m() + radius_m);
        if matches!(lab.servo.axis.state(), AxisState::Strike | AxisState::Push | AxisState::Brake) {
            strike_ns = Some(t.time_ns);
        }
        let recent = |at: Option<u64>| at.is_some_and(|at| t.time_ns.saturating_sub(at) < STRIKE_WINDOW_NS);
        let striking = recent(strike_ns) || recent(onset_ns);
        if depth_m > 0.0 && !striking {
            s.intruding_periods += 1;
            s.deepest_m = s.deepest_m.max(depth_m);
        }
        if end.is_some() {
            s.end = end;
            break;
        }
    }
    s.final_offset_m = lab.servo.plant.ground_truth().offset_m();
    s
}

#[test]
fn the_tip_enters_the_parts_swept_circle_only_to_strike() {
    let radius = CellConfig::default().part.radius_m;
    let cases: Vec<Vec<String>> = vec![
        vec![],
        // The part larger than believed and the tip further in: the circle is nearer the tip.
        vec![format!("plant.part_radius_m={}", radius + 0.2e-3), "plant.tip_position_error_m=1e-4".into()],
        vec![format!("plant.part_radius_m={}", radius - 0.2e-3), "plant.tip_position_error_m=-1e-4".into()],
        // Slipperier, bouncier and lighter than believed: strikes go further than planned.
        vec![
            "plant.friction_kinetic=0.093".into(),
            "plant.friction_static=0.11".into(),
            "plant.restitution=0.95".into(),
            "plant.part_mass_kg=0.6".into(),
        ],
        // Rougher and deader: strikes fall short.
        vec![
            "plant.friction_kinetic=0.21".into(),
            "plant.friction_static=0.25".into(),
            "plant.restitution=0.6".into(),
        ],
        // A near start (the first strike is not capped) and a far one.
        vec!["plant.initial_offset_m=0.003".into(), "plant.initial_angle_rad=-2.0".into()],
        vec!["plant.initial_offset_m=0.027".into(), "plant.initial_angle_rad=2.5".into()],
    ];
    for set in &cases {
        let s = sweep(set);
        assert_eq!(s.end, Some(CycleEnd::Converged), "{set:?}");
        assert!(s.final_offset_m < 2.5e-6, "{set:?}: truly {:.2} µm off-centre", s.final_offset_m * 1e6);
        assert!(s.strikes > 0, "{set:?}");
        assert_eq!(
            s.intruding_periods,
            0,
            "{set:?}: the tip was inside the part's swept circle for {} periods outside a strike, up to {:.1} µm",
            s.intruding_periods,
            s.deepest_m * 1e6
        );
    }
}
