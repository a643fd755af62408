//! Closed loop on the turning table: motion times a strike to the part's angle and the
//! simulated plant carries it out (the tip's contact with the part moving along its normal,
//! the curved slide over the turning table). The plan is the planner's own
//! ([`FlyingStrike`]), aimed for the curved path or straight at the axis, from the part's
//! true position (the measurement is not what is tested here) with the truth equal to the
//! belief and no scatter. Where the part truly comes to rest is compared with the aim: the
//! axis.

use cell_lab::ClosedLoop;
use cell_models::strike_model::StrikeModel;
use cell_shared::config::CellConfig;
use cell_shared::messages::{
    CycleEvent, CycleEventKind, ImpulseCommand, ImpulseMode, ImpulseOutcome, Strategy,
};
use nalgebra::Vector2;
use planner::on_the_fly::{FlyingStrike, FlyingStrikeRequest};

/// The table rates the issue asks about.
const RATES_RAD_PER_S: [f64; 3] = [0.5, 1.0, 3.0];
const OFFSETS_M: [f64; 2] = [1e-3, 5e-3];

fn config(omega: f64, offset_m: f64) -> CellConfig {
    cell_lab::truth_as_believed(&[
        format!("plant.initial_offset_m={offset_m}"),
        "plant.initial_angle_rad=2.0".to_string(),
        // Already turning at the strike's speed while standing still.
        format!("motion.measure_table_velocity_rad_per_s={omega}"),
    ])
}

fn to_table_frame(x_m: f64, y_m: f64, table_rad: f64) -> Vector2<f64> {
    let (s, c) = (-table_rad).sin_cos();
    Vector2::new(c * x_m - s * y_m, s * x_m + c * y_m)
}

/// Where one strike truly left the part, and where its contact came (table angle error).
struct Landing {
    part_m: Vector2<f64>,
    truth_m: Vector2<f64>,
    angle_error_rad: f64,
}

impl Landing {
    /// Off the radial line through the part and the axis (the curved path's miss).
    fn sideways_m(&self) -> f64 {
        (-self.part_m / self.part_m.norm()).perp(&self.truth_m).abs()
    }
}

fn strike(omega: f64, offset_m: f64, compensated: bool) -> Landing {
    let c = config(omega, offset_m);
    let mut l = ClosedLoop::new(&c);
    for _ in 0..500 {
        l.step();
    }
    l.axis.handle_cycle_event(&CycleEvent {
        cycle_id: 7,
        kind: CycleEventKind::Accepted.code(),
        ..Default::default()
    });
    let t = l.plant.ground_truth();
    let part_m = to_table_frame(t.part_x_m, t.part_y_m, t.table_angle_rad);
    let model = StrikeModel::prior(&c);
    let request = FlyingStrikeRequest {
        strategy: Strategy::Adaptive,
        model: &model,
        part_m,
        part_radius_m: c.part.radius_m,
        table_rad_per_s: omega,
        constant_velocity_m_per_s: c.planner.constant_velocity_m_per_s,
        deflection_rad: 0.0,
    };
    let plan = FlyingStrike::plan(&request, compensated);

    let g = plan.geometry;
    let psi = part_m.y.atan2(part_m.x);
    let cmd = ImpulseCommand {
        cycle_id: 7,
        strike_number: 1,
        mode: ImpulseMode::Strike.code(),
        measured_at_ns: t.time_ns,
        table_angle_rad: core::f64::consts::PI + g.alpha_rad - psi,
        expected_contact_m: g.contact_m,
        strike_velocity_m_per_s: plan.slide_velocity_m_per_s,
        table_velocity_rad_per_s: omega,
        park_position_m: g.contact_m - 3e-3,
        ..Default::default()
    };
    assert!(l.axis.handle_impulse(&cmd).is_none(), "refused {cmd:?}");
    let mut report = None;
    for _ in 0..40_000 {
        l.step();
        report = report.or(l.out.report);
        if report.is_some() && l.plant.part_stuck() {
            break;
        }
    }
    let report = report.expect("a report");
    assert_eq!(ImpulseOutcome::from_code(report.outcome), Some(ImpulseOutcome::Completed), "{report:?}");
    assert_eq!(l.plant.contacts(), 1);
    let after = l.plant.ground_truth();
    let commanded = cmd.table_angle_rad;
    let angle_error_rad = cell_shared::geometry::wrap_pi(report.table_angle_at_contact_rad - commanded);
    Landing {
        part_m,
        truth_m: to_table_frame(after.part_x_m, after.part_y_m, after.table_angle_rad),
        angle_error_rad,
    }
}

/// Compensated, a strike lands within 1 % of its travel (and 2 µm) of the axis, and within
/// 0.3 % (and 1 µm) of the radial line: what remains is the part speed the contact gives
/// and the timing, to half a period (measured: 6–30 µm from the axis, 0.1–8 µm sideways at
/// 1 and 5 mm). Aimed straight it misses sideways by the curve: 13–825 µm, at least three
/// times the compensated miss at every rate and five times at 3 rad/s.
#[test]
fn strikes_on_the_turning_table_land_on_the_aim_when_compensated() {
    println!("ω rad/s  offset mm | compensated: from aim µm  sideways µm  angle mrad | straight: from aim µm  sideways µm");
    for omega in RATES_RAD_PER_S {
        for offset_m in OFFSETS_M {
            let fly = strike(omega, offset_m, true);
            let straight = strike(omega, offset_m, false);
            println!(
                "{omega:7.1}  {:9.1} | {:22.2} {:12.2} {:11.2} | {:19.2} {:12.2}",
                offset_m * 1e3,
                fly.truth_m.norm() * 1e6,
                fly.sideways_m() * 1e6,
                fly.angle_error_rad * 1e3,
                straight.truth_m.norm() * 1e6,
                straight.sideways_m() * 1e6,
            );
            let at = format!("{omega} rad/s, {offset_m} m");
            assert!(fly.truth_m.norm() < 0.01 * offset_m + 2e-6, "{at}: {:?}", fly.truth_m);
            assert!(fly.sideways_m() < 0.003 * offset_m + 1e-6, "{at}: {}", fly.sideways_m());
            assert!(straight.sideways_m() > 3.0 * fly.sideways_m(), "{at}");
            // Timed to within half a period of the table's turn (and a period's lag).
            assert!(fly.angle_error_rad.abs() < 1.5 * omega * 1e-3, "{at}: {}", fly.angle_error_rad);
            if omega >= 3.0 {
                assert!(straight.sideways_m() > 5.0 * fly.sideways_m(), "{at}");
            }
        }
    }
}
