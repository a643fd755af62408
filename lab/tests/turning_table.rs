//! The planner's model of a strike on a turning table ([`planner::aim`]) against the
//! simulator, with the truth equal to the belief (the plant's friction is the planner's, no
//! scatter): the part rests on the table, turning with it, and is given the aim's part
//! velocity along the aim's direction; where it truly stops is compared with where the
//! model said it would, and with the axis.

use cell_lab::{Plant, PlantInputs};
use cell_models::strike_model::StrikeModel;
use cell_shared::config::CellConfig;
use cell_shared::messages::Strategy;
use nalgebra::Vector2;
use planner::aim::{aim, uncompensated, Aim};
use planner::strategy::strike_velocity;

/// Table rates measured: the brief's 0.5, 1 and 3 rad/s, and one turn a second.
const RATES_RAD_PER_S: [f64; 4] = [0.5, 1.0, 3.0, core::f64::consts::TAU];
/// Where the part starts (world frame, before the table has turned).
const START_ANGLE_RAD: f64 = 2.5;
/// Periods the table turns the resting part before the strike, so the strike's table frame
/// is not the world frame (the conversion is part of what is checked).
const TURN_BEFORE_PERIODS: usize = 333;

fn config(offset_m: f64) -> CellConfig {
    cell_lab::truth_as_believed(&[
        format!("plant.initial_offset_m={offset_m}"),
        format!("plant.initial_angle_rad={START_ANGLE_RAD}"),
    ])
}

fn rotate(v: Vector2<f64>, angle_rad: f64) -> Vector2<f64> {
    let (s, c) = angle_rad.sin_cos();
    Vector2::new(c * v.x - s * v.y, s * v.x + c * v.y)
}

/// Distance of `landing_m` from the radial line through `part_m` and the axis (positive to
/// the left of the strike toward the axis).
fn sideways_m(part_m: Vector2<f64>, landing_m: Vector2<f64>) -> f64 {
    let radial = -part_m / part_m.norm();
    radial.perp(&landing_m)
}

/// One strike in the plant: the plan's and the truth's landing, both in the table frame,
/// and the part's table-frame start.
struct Outcome {
    part_m: Vector2<f64>,
    plan: Aim,
    truth_m: Vector2<f64>,
}

fn strike(omega: f64, offset_m: f64, capped: bool, compensated: bool) -> Outcome {
    let c = config(offset_m);
    let model = StrikeModel::prior(&c);
    let mut plant = Plant::new(&c);
    plant.set_table_rate(omega);
    let turning = PlantInputs::torque_on(0.0, omega);
    for _ in 0..TURN_BEFORE_PERIODS {
        plant.step_period(Some(&turning));
    }
    assert!(plant.part_stuck());
    let before = plant.ground_truth();
    let table_angle = before.table_angle_rad;
    let world_m = Vector2::new(before.part_x_m, before.part_y_m);
    let part_m = rotate(world_m, -table_angle);

    let v_cap = model.part_velocity_from_slide(model.max_velocity_m_per_s);
    let velocity_for = |d: f64, _| {
        if capped {
            let v = model.part_velocity_from_slide(strike_velocity(Strategy::Adaptive, &model, d, 0.0));
            (v, v >= v_cap)
        } else {
            (model.part_velocity_for_stribeck(d), false)
        }
    };
    let plan = if compensated {
        aim(&model, omega, part_m, velocity_for)
    } else {
        uncompensated(&model, omega, part_m, velocity_for)
    };
    // The strike adds the part velocity along the aim; the part already moves with the
    // surface under it and spins with the table.
    let direction = rotate(Vector2::x(), plan.direction_table_frame_rad(part_m) + table_angle);
    let surface = Vector2::new(-world_m.y, world_m.x) * omega;
    plant.set_part_motion(direction * plan.part_velocity_m_per_s + surface, omega);
    let mut periods = 0;
    while !plant.part_stuck() {
        plant.step_period(Some(&turning));
        periods += 1;
        assert!(periods < 10_000, "the part never stopped");
    }
    let after = plant.ground_truth();
    let truth_m = rotate(Vector2::new(after.part_x_m, after.part_y_m), -after.table_angle_rad);
    Outcome { part_m, plan, truth_m }
}

fn um(m: f64) -> f64 {
    m * 1e6
}

/// Bound on where the simulated part stops, against the model and against the aim: 0.2 µm
/// plus 5e-4 of the slide's travel. The plant's slide runs short of the model's by about
/// 1.3e-4 of its length even on a still table (its held patch friction, documented in
/// plant-sim's `friction_hold` as about 1e-4 of the slide, and its sub-steps' Euler error,
/// which shrinks with more sub-steps), and the held friction's direction lags the turning
/// slip by about 1e-3 of the sideways deflection. Measured (the table `--nocapture`
/// prints): at most 0.22 µm from the axis at 1 mm, 1.6 µm at 5 mm (2π rad/s), 0.9 µm
/// beside the radial line capped at 20 mm; the bound is 0.7, 2.7 and about 3 µm there.
fn bound_m(travel_m: f64) -> f64 {
    0.2e-6 + 5e-4 * travel_m
}

/// Compensated strikes land within [`bound_m`] of the axis in the simulator (the capped
/// one, which cannot reach it, of the radial line through the part), and at 3 rad/s at
/// least 5× closer than the straight strike; model and truth agree to the same bound for
/// both. Columns: the aim's part velocity and direction offset; the compensated strike's
/// miss (of the axis, or sideways of the radial line when capped) as the model predicts
/// it and as the plant gives it, and the distance between the two landings; the same for
/// the straight strike.
#[test]
fn aimed_strikes_land_on_the_axis_in_the_simulator() {
    println!(
        "{:>6} {:>6} {:>7} | {:>8} {:>9} | {:>10} {:>10} {:>10} | {:>10} {:>10} {:>10}",
        "ω rad/s",
        "P mm",
        "strike",
        "v mm/s",
        "aim mrad",
        "model µm",
        "truth µm",
        "|t−m| µm",
        "straight m",
        "straight t",
        "|t−m| µm"
    );
    for omega in RATES_RAD_PER_S {
        for (offset_m, capped) in [(1e-3, false), (5e-3, false), (20e-3, true)] {
            let aimed = strike(omega, offset_m, capped, true);
            let straight = strike(omega, offset_m, capped, false);
            // Capped, the aim is the radial line: the miss is sideways; else the axis.
            let miss = |o: &Outcome, at: Vector2<f64>| {
                if capped {
                    sideways_m(o.part_m, at).abs()
                } else {
                    at.norm()
                }
            };
            let aimed_model = miss(&aimed, aimed.plan.landing_m);
            let aimed_truth = miss(&aimed, aimed.truth_m);
            let aimed_gap = (aimed.truth_m - aimed.plan.landing_m).norm();
            let straight_model = miss(&straight, straight.plan.landing_m);
            let straight_truth = miss(&straight, straight.truth_m);
            let straight_gap = (straight.truth_m - straight.plan.landing_m).norm();
            println!(
                "{:>7.3} {:>6.1} {:>7} | {:>8.2} {:>9.2} | {:>10.4} {:>10.4} {:>10.4} | {:>10.3} {:>10.3} {:>10.4}",
                omega,
                offset_m * 1e3,
                if capped { "capped" } else { "full" },
                aimed.plan.part_velocity_m_per_s * 1e3,
                aimed.plan.direction_offset_rad * 1e3,
                um(aimed_model),
                um(aimed_truth),
                um(aimed_gap),
                um(straight_model),
                um(straight_truth),
                um(straight_gap),
            );
            let bound = bound_m((aimed.plan.landing_m - aimed.part_m).norm());
            let straight_bound = bound_m((straight.plan.landing_m - straight.part_m).norm());
            let case = format!("ω {omega} rad/s, {} mm", offset_m * 1e3);
            assert!(aimed_truth <= bound, "{case}: lands {:.3} µm off its aim", um(aimed_truth));
            assert!(aimed_gap <= bound, "{case}: truth {:.3} µm from the model", um(aimed_gap));
            assert!(
                straight_gap <= straight_bound,
                "{case}: straight truth {:.3} µm from the model",
                um(straight_gap)
            );
            if omega == 3.0 {
                assert!(
                    5.0 * aimed_truth <= straight_truth,
                    "{case}: aimed {:.3} µm, straight {:.3} µm",
                    um(aimed_truth),
                    um(straight_truth)
                );
            }
        }
    }
}
