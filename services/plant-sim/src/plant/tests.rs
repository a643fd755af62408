use super::*;
use cell_shared::messages::GroundTruth;

/// Defaults without scatter, with one friction law over an even table, the part stuck
/// rigidly and an ideal drive (so each test's numbers are exact), plus overrides.
fn config(set: &[&str]) -> CellConfig {
    let mut overrides: Vec<String> = [
        "plant.friction_scatter=0.0",
        "plant.restitution_scatter=0.0",
        "plant.friction_map_variation=0.0",
        "plant.friction_lay_ratio=1.0",
        "plant.pressure_centre_share=0.0",
        "plant.static_friction_dwell_gain=0.0",
        "plant.drive_cycle_s=0.0",
        "plant.presliding_stiffness_n_per_m=0.0",
    ]
    .map(String::from)
    .to_vec();
    overrides.extend(set.iter().map(|s| s.to_string()));
    CellConfig::from_toml_with_overrides("", &overrides).unwrap()
}

const COAST: PlantInputs = PlantInputs::torque_on(0.0, 0.0);

fn run(plant: &mut Plant, periods: usize) {
    for _ in 0..periods {
        plant.step_period(Some(&COAST));
    }
}

/// Paper's free impact: 5.07 kg slide at `speed` on a resting 0.8 kg part, ε 0.85,
/// part–table friction off, through the linear contact of a pad.
fn free_impact(speed_m_per_s: f64) -> (f64, f64, GroundTruth) {
    free_impact_with(speed_m_per_s, &["plant.tip_radius_m=0.0"])
}

/// [`free_impact`] with the tip `set` gives.
fn free_impact_with(speed_m_per_s: f64, set: &[&str]) -> (f64, f64, GroundTruth) {
    let base = [
        "plant.friction_kinetic=0.0",
        "plant.friction_static=0.0",
        "plant.friction_viscous_n_s_per_m=0.0",
        "plant.slide_friction_n=0.0",
        "plant.slide_viscous_n_s_per_m=0.0",
        "plant.initial_angle_rad=3.141592653589793",
        "plant.initial_offset_m=0.040",
        // 40 mm off a 30 mm part's centre is beyond the default probe; only the impact counts.
        "axes.probe_range_min_m=-0.1",
        "axes.probe_range_max_m=0.1",
    ];
    let c = config(&[&base[..], set].concat());
    let mut plant = Plant::new(&c);
    // Tip 0.05 mm before the part's edge at x = -0.070.
    plant.set_slide(-0.07005, speed_m_per_s);
    run(&mut plant, 20);
    assert_eq!(plant.contacts(), 1);
    let truth = plant.ground_truth();
    (truth.slide_velocity_m_per_s, truth.part_speed_m_per_s, truth)
}

#[test]
fn free_impact_matches_paper() {
    let (slide, part, truth) = free_impact(0.139);
    assert!((part - 0.222).abs() < 0.002, "part {part}");
    assert!((slide - 0.104).abs() < 0.002, "slide {slide}");
    // Contact duration π·sqrt(m_eff/k) ≈ 0.37 ms for k = 5e7 N/m; a real, finite force.
    assert!((0.2e-3..0.5e-3).contains(&truth.last_contact_duration_s), "{}", truth.last_contact_duration_s);
    assert!(truth.last_contact_peak_force_n > 100.0, "{}", truth.last_contact_peak_force_n);
}

#[test]
fn restitution_holds_across_speeds() {
    for v in [0.010, 0.050, 0.139] {
        let (slide, part, _) = free_impact(v);
        let e = (part - slide) / v;
        assert!((e - 0.85).abs() < 0.01, "v {v}: e {e}");
    }
}

#[test]
fn a_ball_tips_restitution_falls_with_the_impact_speed() {
    // Hertzian: ε = 0.85 at the reference speed (30 mm/s), more below it, less above.
    let e = |v: f64| {
        let (slide, part, _) = free_impact_with(v, &[]);
        (part - slide) / v
    };
    let (slow, reference, fast) = (e(0.005), e(0.03), e(0.139));
    assert!((reference - 0.85).abs() < 0.01, "{reference}");
    assert!(slow > reference + 0.02 && fast < reference - 0.02, "{slow} {reference} {fast}");
}

#[test]
fn the_tips_friction_turns_a_strike_and_spins_the_part() {
    // The part's edge slides across the tip at 0.2 m/s (as on the fly) while the slide
    // strikes: the friction μ·J pushes it sideways by μ of its push and spins it by μ·J·R/I
    // = 2μ·Δv/R, as long as the edge keeps sliding (it slows by 3μ·Δv, from 0.2 m/s).
    let (tip_friction, radius) = (0.2, 0.03);
    let c = config(&[
        "plant.tip_friction=0.2",
        "plant.friction_kinetic=0.0",
        "plant.friction_static=0.0",
        "plant.friction_viscous_n_s_per_m=0.0",
        "plant.slide_friction_n=0.0",
        "plant.slide_viscous_n_s_per_m=0.0",
        // 0.24 mm below the slide's line, so it crosses it as the contact (1 ms away) lasts:
        // the normal then has no sideways share of its own.
        "plant.initial_angle_rad=3.147592653589793",
        "plant.initial_offset_m=0.040",
        "axes.probe_range_min_m=-0.1",
        "axes.probe_range_max_m=0.1",
    ]);
    let mut plant = Plant::new(&c);
    plant.set_part_motion(Vector2::new(0.0, 0.2), 0.0);
    plant.set_slide(-0.07005, 0.05);
    run(&mut plant, 3);
    assert_eq!(plant.contacts(), 1);
    assert!(plant.ground_truth().last_contact_duration_s > 0.0, "the contact is over");
    let (v, spin) = (plant.part_velocity_m_per_s, plant.part_spin_rad_per_s);
    let push = v.x;
    assert!(push > 0.05, "{v:?}");
    let sideways = 0.2 - v.y;
    assert!((sideways - tip_friction * push).abs() < 0.02 * sideways, "sideways {sideways} for {push}");
    let expected_spin = 2.0 * tip_friction * push / radius;
    assert!((spin - expected_spin).abs() < 0.01 * expected_spin, "spin {spin} vs {expected_spin}");
}

/// Slides a part from rest-on-a-still-table with `v0` along +x; returns (distance, time).
fn free_slide(c: &CellConfig, v0: f64) -> (f64, f64) {
    let mut plant = Plant::new(c);
    plant.set_part_motion(Vector2::new(v0, 0.0), 0.0);
    let mut periods = 0;
    while !plant.part_stuck() {
        plant.step_period(Some(&COAST));
        periods += 1;
        assert!(periods < 10_000, "never stopped");
    }
    (plant.ground_truth().part_x_m, periods as f64 * c.servo_period_s())
}

#[test]
fn coulomb_free_slide_matches_analytic() {
    // v0 = 0.1 m/s, μk 0.14: d = v²/(2μg) = 3.641 mm in t = v/(μg) = 72.8 ms.
    let c = config(&[
        "plant.initial_offset_m=0.0",
        "plant.friction_static=0.14",
        "plant.friction_viscous_n_s_per_m=0.0",
    ]);
    let (d, t) = free_slide(&c, 0.1);
    let expected_d = 0.1f64.powi(2) / (2.0 * 0.14 * GRAVITY_M_PER_S2);
    assert!((d - expected_d).abs() / expected_d < 0.005, "d {d} vs {expected_d}");
    let expected_t = 0.1 / (0.14 * GRAVITY_M_PER_S2);
    assert!((t - expected_t).abs() / expected_t < 0.01, "t {t} vs {expected_t}");
}

#[test]
fn stribeck_and_viscous_free_slide_matches_the_integral() {
    // d = ∫ v dv / a(v), a(v) = g [μk + (μs − μk) exp(−(v/vs)²)] + (c/m) v, by Simpson.
    let c = config(&["plant.initial_offset_m=0.0"]);
    let pl = &c.plant;
    let m = c.part.mass_kg;
    let a = |v: f64| {
        GRAVITY_M_PER_S2
            * (pl.friction_kinetic
                + (pl.friction_static - pl.friction_kinetic)
                    * (-(v / pl.stribeck_velocity_m_per_s).powi(2)).exp())
            + pl.friction_viscous_n_s_per_m / m * v
    };
    for v0 in [2.6e-3, 50e-3] {
        let n = 20_000;
        let h = v0 / n as f64;
        let f = |v: f64| v / a(v);
        let expected = (1..n).map(|i| f(i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 }).sum::<f64>() * h
            / 3.0
            + (f(0.0) + f(v0)) * h / 3.0;
        let (d, _) = free_slide(&c, v0);
        assert!((d - expected).abs() / expected < 0.01, "v0 {v0}: d {d} vs {expected}");
    }
}

#[test]
fn sliding_and_spinning_disc_stops_both_together() {
    let c = config(&[
        "plant.initial_offset_m=0.0",
        "plant.friction_static=0.14",
        "plant.friction_viscous_n_s_per_m=0.0",
        "plant.patch_rings=12",
        "plant.patch_sectors=24",
    ]);
    let radius = c.part.radius_m;
    let mut plant = Plant::new(&c);
    plant.set_part_motion(Vector2::new(0.1, 0.0), 0.1 / radius);
    let mut last_ratio = f64::NAN;
    let mut periods = 0;
    while !plant.part_stuck() {
        let t = plant.ground_truth();
        if t.part_speed_m_per_s > 1e-3 {
            last_ratio = t.part_speed_m_per_s / (t.part_spin_rad_per_s * radius);
        }
        plant.step_period(Some(&COAST));
        periods += 1;
        assert!(periods < 10_000);
    }
    // Uniform-pressure disc: v/(ωR) tends to 0.653 as it stops (a thin ring: 1.0).
    assert!((last_ratio - 0.653).abs() < 0.02, "v/(ωR) = {last_ratio}");
    // Both reach zero in the same instant: the stop found both slip and spin in the band.
    let t = plant.ground_truth();
    assert_eq!(t.part_speed_m_per_s, 0.0);
    assert_eq!(t.part_spin_rad_per_s, 0.0);
}

#[test]
fn strike_on_a_turning_table_curves() {
    // Table at 1.047 rad/s, the part 1 mm from the axis on −x, turning with it; a strike
    // gives it the radial speed that slides 1 mm: it misses the axis sideways by ≈ Ω·v0³/(3a²).
    let c = config(&[
        "plant.initial_offset_m=0.001",
        "plant.initial_angle_rad=3.141592653589793",
        "plant.friction_static=0.14",
        "plant.friction_viscous_n_s_per_m=0.0",
    ]);
    let omega = 1.047;
    let mut plant = Plant::new(&c);
    plant.set_table_rate(omega);
    let p = Vector2::new(-0.001, 0.0);
    let a = c.plant.friction_kinetic * GRAVITY_M_PER_S2;
    let v0 = (2.0 * a * 0.001).sqrt();
    plant.set_part_motion(Vector2::new(v0, 0.0) + Vector2::new(-p.y, p.x) * omega, omega);
    let spin = PlantInputs { table_velocity_rad_per_s: omega, ..COAST };
    let mut periods = 0;
    while !plant.part_stuck() {
        plant.step_period(Some(&spin));
        periods += 1;
        assert!(periods < 10_000);
    }
    let miss = plant.ground_truth().offset_m();
    let expected = omega * v0.powi(3) / (3.0 * a * a);
    assert!((miss - 27e-6).abs() < 0.2 * 27e-6, "miss {miss} (estimate {expected})");
}

/// The default part on the slide's side, the tip touching its edge (x = −0.050), the
/// slide's bearings frictionless so the tip's force is all the part feels (and `set`).
fn tip_on_the_part(set: &[&str]) -> (CellConfig, Plant) {
    // A stiff linear pad: the stick is judged with the tip's force following the command
    // within a period (a ball's Hertzian contact is soft at a newton, and rings longer).
    let push_from_the_slide = [
        "plant.tip_radius_m=0.0",
        "plant.initial_angle_rad=3.141592653589793",
        "plant.slide_friction_n=0.0",
        "plant.slide_viscous_n_s_per_m=0.0",
    ];
    let c = config(&[&push_from_the_slide[..], set].concat());
    let mut plant = Plant::new(&c);
    plant.set_slide(-0.050, 0.0);
    (c, plant)
}

/// Pushes a resting part with a steady tip force (the config's defaults but for `set`)
/// and reports its displacement after 1 s, and how far it moved in the next 9 s.
fn push_with(force_fraction_of_static: f64, set: &[&str]) -> (f64, f64) {
    let (c, mut plant) = tip_on_the_part(set);
    let weight = c.part.mass_kg * GRAVITY_M_PER_S2;
    let push =
        PlantInputs { slide_force_n: force_fraction_of_static * c.plant.friction_static * weight, ..COAST };
    // Ramp the load over 0.5 s: a step would ring the stiff contact above the target.
    for k in 0..1000 {
        let ramp = (k as f64 / 500.0).min(1.0);
        plant.step_period(Some(&PlantInputs { slide_force_n: push.slide_force_n * ramp, ..push }));
    }
    let after_1s = plant.ground_truth().part_x_m;
    for _ in 0..9000 {
        plant.step_period(Some(&push));
    }
    (after_1s - (-0.020), plant.ground_truth().part_x_m - after_1s)
}

#[test]
fn stick_holds_below_static_friction_without_creep() {
    let (first, creep) = push_with(0.9, &[]);
    assert!(first.abs() < 50e-9, "moved {first} m");
    assert!(creep.abs() < 50e-9, "crept {creep} m over 9 s");
    let (broke, _) = push_with(1.1, &[]);
    assert!(broke > 1e-3, "above μs·W the part must slide, moved {broke}");
}

#[test]
fn presliding_gives_way_by_force_over_stiffness_below_breakaway() {
    let c = config(&[]);
    let static_n = c.plant.friction_static * c.part.mass_kg * GRAVITY_M_PER_S2;
    let (rigid, _) = push_with(0.9, &[]);
    assert_eq!(rigid, 0.0, "the law off: stuck rigidly");
    for stiffness in [1e6, 1e8] {
        let set = format!("plant.presliding_stiffness_n_per_m={stiffness}");
        let (given, creep) = push_with(0.9, &[&set]);
        let expected = 0.9 * static_n / stiffness;
        assert!((given - expected).abs() < 1e-6 * expected, "σ0 {stiffness}: {given} m vs {expected} m");
        assert!(creep.abs() < 1e-6 * expected, "σ0 {stiffness}: crept {creep} m");
        let (broke, _) = push_with(1.1, &[&set]);
        assert!(broke > 1e-3, "σ0 {stiffness}: breakaway where it is without the law, moved {broke}");
    }
}

#[test]
fn presliding_springs_back_when_the_load_goes() {
    // A stuck part on a table turning at a steady rate gives way outward by m·ω²·r/σ0, and
    // returns to the point it stuck to when the table stops.
    let stiffness = 1e6;
    let c = config(&[&format!("plant.presliding_stiffness_n_per_m={stiffness}"), "plant.probe_noise_m=0.0"]);
    let mut plant = Plant::new(&c);
    let start = plant.ground_truth().offset_m();
    let omega = 2.0;
    for _ in 0..2000 {
        plant.step_period(Some(&PlantInputs { table_velocity_rad_per_s: omega, ..COAST }));
    }
    assert!(plant.part_stuck());
    let outward = plant.ground_truth().offset_m() - start;
    let expected = c.part.mass_kg * omega * omega * start / stiffness;
    assert!((outward - expected).abs() < 1e-3 * expected, "{outward} m vs {expected} m");
    for _ in 0..2000 {
        plant.step_period(Some(&COAST));
    }
    let back = plant.ground_truth().offset_m() - start;
    assert!(plant.part_stuck() && back.abs() < 1e-3 * expected, "{back} m from where it stuck");
}

/// A slow push from rest by the tip (the config's defaults but for `set`; the slide free
/// of its own friction): its force ramped to 1.2 μs·W over 20 ms tears the part loose,
/// then eased to 0.5 μs·W (below kinetic friction too), which slows the part and the
/// slide behind it to rest together, the tip still pressing. Run for 2 s of that: the
/// plant, the period the part stuck in, how often it changed between stuck and slipping,
/// how far it moved from where it was in that period, and the contact force that held it.
fn push_to_rest(set: &[&str]) -> (Plant, usize, u32, f64, f64) {
    let (c, mut plant) = tip_on_the_part(set);
    let static_n = c.plant.friction_static * c.part.mass_kg * GRAVITY_M_PER_S2;
    let force = |slide_force_n| PlantInputs { slide_force_n, ..COAST };
    for k in 0..40 {
        plant.step_period(Some(&force(1.2 * static_n * (k as f64 / 20.0).min(1.0))));
    }
    let pushed = plant.ground_truth();
    assert!(!plant.part_stuck() && pushed.part_speed_m_per_s > 0.1e-3, "{pushed:?}");
    let hold = force(0.5 * static_n);
    let (mut stuck_at, mut transitions, mut was_stuck, mut moved) = (None, 0, false, 0.0f64);
    for period in 0..2000 {
        plant.step_period(Some(&hold));
        let t = plant.ground_truth();
        transitions += (plant.part_stuck() != was_stuck) as u32;
        was_stuck = plant.part_stuck();
        assert!((t.contact_force_n - 0.5 * static_n).abs() < 0.5 * static_n, "the tip left: {t:?}");
        if plant.part_stuck() && stuck_at.is_none() {
            stuck_at = Some((period, t.part_x_m));
        }
        if let Some((_, x)) = stuck_at {
            moved = moved.max((t.part_x_m - x).abs());
        }
    }
    let t = plant.ground_truth();
    assert!(t.part_x_m - (-0.020) > 1e-6, "the push moved the part {} m", t.part_x_m + 0.020);
    assert!((t.contact_force_n - 0.5 * static_n).abs() < 1e-3 * static_n, "{}", t.contact_force_n);
    let (period, _) = stuck_at.expect("the pushed part never stuck");
    (plant, period, transitions, moved, t.contact_force_n)
}

#[test]
fn a_pushed_part_sticks() {
    let (plant, stuck_at, transitions, moved, _) = push_to_rest(&[]);
    assert!(stuck_at < 200, "stuck only after {stuck_at} ms");
    assert_eq!(transitions, 1, "stick/slip chatter");
    // Not even a slip inside a period: stuck, it does not move on the still table.
    assert!(plant.part_stuck() && moved == 0.0, "moved {moved} m once stuck");
}

#[test]
fn a_pushed_part_springs_back_by_its_load_over_the_presliding_stiffness() {
    let stiffness = 1e6;
    let (mut plant, stuck_at, transitions, moved, held_n) =
        push_to_rest(&[&format!("plant.presliding_stiffness_n_per_m={stiffness}")]);
    assert!(stuck_at < 200 && transitions == 1, "stuck at {stuck_at} ms, {transitions} transitions");
    // Stuck, it gives way only as the load on it settles (the slide's momentum spent):
    // less than static friction's worth of bristle.
    let c = config(&[]);
    let static_n = c.plant.friction_static * c.part.mass_kg * GRAVITY_M_PER_S2;
    assert!(moved < static_n / stiffness, "moved {moved} m once stuck");
    let held_at = plant.ground_truth().part_x_m;
    // The tip pulled away: the bristle lets go of the load it held.
    for _ in 0..200 {
        plant.step_period(Some(&PlantInputs { slide_force_n: -5.0, ..COAST }));
    }
    let t = plant.ground_truth();
    assert!(plant.part_stuck() && t.contact_force_n == 0.0, "{t:?}");
    let back = held_at - t.part_x_m;
    let expected = held_n / stiffness;
    assert!((back - expected).abs() < 1e-3 * expected, "sprang back {back} m, expected {expected} m");
}

#[test]
fn a_part_sliding_to_rest_springs_back_from_the_friction_its_bristle_carried() {
    // LuGre through sliding: the bristle carries the friction as the part slides, so a part
    // that slows to rest on its own sticks with the bristle deflected by that friction
    // (between μk·W and μs·W: 1.10 and 1.33 N) and springs back by it over σ0 (1.3 µm at
    // 1e6 N/m), most of it after the period it stuck in. Stuck rigidly, it stays put.
    let c = config(&["plant.initial_offset_m=0.0"]);
    let weight = c.part.mass_kg * GRAVITY_M_PER_S2;
    let slide_to_rest = |stiffness: f64| {
        let c = config(&[
            "plant.initial_offset_m=0.0",
            &format!("plant.presliding_stiffness_n_per_m={stiffness}"),
        ]);
        let mut plant = Plant::new(&c);
        plant.set_part_motion(Vector2::new(5e-3, 0.0), 0.0);
        let mut periods = 0;
        while !plant.part_stuck() {
            plant.step_period(Some(&COAST));
            periods += 1;
            assert!(periods < 1000, "never stopped");
        }
        let (stuck_x, carried_n) = (plant.ground_truth().part_x_m, plant.sliding_friction_n);
        run(&mut plant, 200);
        assert!(plant.part_stuck());
        (stuck_x - plant.ground_truth().part_x_m, carried_n)
    };
    assert_eq!(slide_to_rest(0.0).0, 0.0);
    let stiffness = 1e6;
    let (back, carried) = slide_to_rest(stiffness);
    let carried_n = carried.expect("the bristle carried the friction").norm();
    let (kinetic_n, static_n) = (c.plant.friction_kinetic * weight, c.plant.friction_static * weight);
    assert!((kinetic_n..=static_n * 1.001).contains(&carried_n), "carried {carried_n} N");
    let expected = carried_n / stiffness;
    assert!(back > 0.5 * expected && back <= 1.001 * expected, "sprang back {back} m of {expected}");
}

fn scripted_trace(seed: u64) -> Vec<(SensorSample, GroundTruth)> {
    let c = config(&[
        &format!("plant.seed={seed}"),
        "plant.friction_scatter=0.03",
        "plant.restitution_scatter=0.02",
        "plant.initial_angle_rad=3.141592653589793",
    ]);
    let mut plant = Plant::new(&c);
    let mut trace = Vec::new();
    for k in 0..400 {
        // Accelerate into the part, then coast: two strikes' worth of contact draws.
        let force = if k < 200 { 40.0 } else { 0.0 };
        plant.step_period(Some(&PlantInputs::torque_on(force, 1.0)));
        trace.push((plant.sample(), plant.ground_truth()));
    }
    trace
}

fn same(a: &[(SensorSample, GroundTruth)], b: &[(SensorSample, GroundTruth)]) -> bool {
    a.iter().zip(b).all(|((sa, ta), (sb, tb))| {
        sa.probe_runout_m.to_bits() == sb.probe_runout_m.to_bits()
            && sa.slide_encoder_counts == sb.slide_encoder_counts
            && ta.part_x_m.to_bits() == tb.part_x_m.to_bits()
            && ta.part_y_m.to_bits() == tb.part_y_m.to_bits()
            && ta.friction_scale.to_bits() == tb.friction_scale.to_bits()
    })
}

#[test]
fn same_seed_is_bit_identical_and_another_seed_differs() {
    let a = scripted_trace(11);
    assert!(a.last().unwrap().1.contacts >= 1, "the script must strike the part");
    assert!(same(&a, &scripted_trace(11)));
    assert!(!same(&a, &scripted_trace(12)));
}

/// The slide cruising at `v` under motion's command, with the force of an acceleration
/// that would run it away if the drive held it.
fn cruising(c: &CellConfig, v: f64) -> Plant {
    let mut plant = Plant::new(c);
    run(&mut plant, 2);
    plant.set_slide(-0.090, v);
    let accelerate = PlantInputs {
        slide_velocity_setpoint_m_per_s: v,
        slide_hold_limit_m: 0.0,
        ..PlantInputs::torque_on(1000.0, 0.0)
    };
    plant.step_period(Some(&accelerate));
    plant.set_slide(-0.090, v);
    plant
}

/// The drive's velocity loop pulls the slide to motion's set-point on top of motion's
/// force (gain × shortfall), and the sample reports the force the drive applied: with
/// no loop, motion's force exactly; with one, its mean over the period.
#[test]
fn the_drives_velocity_loop_adds_to_motions_force_and_the_sample_reports_it() {
    for gain in [0.0, 2000.0] {
        let c = config(&[&format!("axes.slide_servo_gain_n_s_per_m={gain}")]);
        let mut plant = Plant::new(&c);
        run(&mut plant, 2);
        // Coasting at 50 mm/s, told 40 mm/s with 10 N: the loop brakes toward 40.
        let command = PlantInputs {
            slide_velocity_setpoint_m_per_s: 0.04,
            slide_hold_limit_m: 0.0,
            ..PlantInputs::torque_on(10.0, 0.0)
        };
        // A period on the set-point first (the drive ramps from the last one).
        plant.step_period(Some(&command));
        plant.set_slide(-0.090, 0.05);
        plant.step_period(Some(&command));
        let sample = plant.sample();
        assert_ne!(sample.drive_flags & DRIVE_FORCE_REPORTED, 0);
        let v_after = plant.ground_truth().slide_velocity_m_per_s;
        if gain == 0.0 {
            assert_eq!(sample.slide_drive_force_n, 10.0);
        } else {
            // Over the period the shortfall decays from −10 mm/s (−20 N) toward the
            // balance of 10 N, the bearings and the loop: the mean lies between.
            assert!((-10.0..0.0).contains(&sample.slide_drive_force_n), "{}", sample.slide_drive_force_n);
            assert!(v_after < 0.048, "the loop slowed the slide: {v_after} m/s");
        }
    }
}

/// The drive ramps its velocity set-point through the period, as motion's reference
/// does: a slide accelerated by motion's feed-forward alone leaves a stiff loop idle,
/// where a set-point stepped at the period's start would have it jerk the slide ahead.
#[test]
fn a_ramped_set_point_and_its_feed_forward_leave_the_loop_idle() {
    let c = config(&[
        "axes.slide_servo_gain_n_s_per_m=50000",
        "plant.slide_friction_n=0.0",
        "plant.slide_viscous_n_s_per_m=0.0",
    ]);
    let mut plant = Plant::new(&c);
    run(&mut plant, 2);
    let (v0, a) = (0.04, 2.0);
    let mass = c.true_slide_mass_kg();
    let hold = |v: f64, force_n: f64| PlantInputs {
        slide_velocity_setpoint_m_per_s: v,
        slide_hold_limit_m: 0.0,
        ..PlantInputs::torque_on(force_n, 0.0)
    };
    plant.set_slide(-0.090, v0);
    plant.step_period(Some(&hold(v0, 0.0)));
    plant.set_slide(-0.090, v0);
    plant.step_period(Some(&hold(v0, 0.0)));
    let period_s = c.servo_period_s();
    for k in 1..=5 {
        let feed_forward_n = mass * a;
        plant.step_period(Some(&hold(v0 + a * period_s * k as f64, feed_forward_n)));
        let loop_n = plant.sample().slide_drive_force_n - feed_forward_n;
        assert!(loop_n.abs() < 0.05 * mass * a, "period {k}: the loop added {loop_n} N");
    }
    let v = plant.ground_truth().slide_velocity_m_per_s;
    assert!((v - (v0 + 5.0 * a * period_s)).abs() < 1e-4, "{v} m/s");
}

#[test]
fn a_missed_command_holds_the_velocity_not_the_force() {
    let c = config(&["plant.watchdog_periods=7"]);
    let v = 0.05;
    let mut plant = cruising(&c, v);
    for missed in 1..7 {
        plant.step_period(None);
        let t = plant.ground_truth();
        // 1000 N held for a period would add 0.2 m/s to the 5.07 kg slide.
        assert!(
            (t.slide_velocity_m_per_s - v).abs() < 1e-3,
            "missed {missed}: {} m/s",
            t.slide_velocity_m_per_s
        );
        assert_ne!(plant.sample().drive_flags & DRIVE_ENABLED, 0);
        assert!(!plant.watchdog_tripped());
    }
}

#[test]
fn a_held_velocity_stops_at_the_hold_limit() {
    let c = config(&["plant.drive_quick_stop_deceleration_m_per_s2=100"]);
    let mut plant = cruising(&c, 0.05);
    let limit = -0.089;
    let hold = PlantInputs { slide_velocity_setpoint_m_per_s: 0.05, slide_hold_limit_m: limit, ..COAST };
    let mut plant_limited = plant.clone();
    plant_limited.step_period(Some(&hold));
    for _ in 0..40 {
        plant_limited.step_period(None);
        plant.step_period(None);
    }
    let t = plant_limited.ground_truth();
    // Within the drive velocity loop's lag (0.5 ms at the speed it brakes from).
    assert!((t.slide_position_m - limit).abs() < 30e-6, "at {} m", t.slide_position_m);
    assert!(t.slide_velocity_m_per_s.abs() < 1e-3, "still at {} m/s", t.slide_velocity_m_per_s);
    // With a limit far ahead the same hold cruises on: 40 ms at 50 mm/s.
    let cruised = plant.ground_truth().slide_position_m - (-0.090);
    assert!((cruised - 2.0e-3).abs() < 0.1e-3, "cruised {cruised} m");
}

#[test]
fn each_published_truth_carries_the_peak_speed_since_the_previous_one() {
    let c = config(&[]);
    let mut plant = cruising(&c, 0.08);
    plant.publish_ground_truth();
    // A quick stop through three unpublished periods (a stall), then at rest.
    plant.step_period(Some(&PlantInputs { quick_stop: true, ..COAST }));
    plant.step_period(None);
    plant.step_period(None);
    let through_the_gap = plant.publish_ground_truth();
    assert!(through_the_gap.recent_peak_slide_speed_m_per_s > 0.079, "{through_the_gap:?}");
    assert_eq!(through_the_gap.slide_velocity_m_per_s, 0.0);
    plant.step_period(None);
    let next = plant.publish_ground_truth();
    assert_eq!(next.recent_peak_slide_speed_m_per_s, 0.0, "a new window starts at each sample");
    assert!(next.peak_slide_speed_m_per_s > 0.079, "the lifetime peak stays");
}

#[test]
fn the_hold_brakes_at_the_commanded_deceleration() {
    let c = config(&["plant.drive_quick_stop_deceleration_m_per_s2=100"]);
    let (v, limit, decel) = (0.05, -0.089, 10.0);
    let mut plant = cruising(&c, v);
    let hold = PlantInputs {
        slide_velocity_setpoint_m_per_s: v,
        slide_hold_limit_m: limit,
        slide_hold_deceleration_m_per_s2: decel,
        ..COAST
    };
    plant.step_period(Some(&hold));
    let mut previous = plant.ground_truth().slide_velocity_m_per_s;
    let mut hardest = 0.0f64;
    for _ in 0..40 {
        plant.step_period(None);
        let t = plant.ground_truth();
        // Cruising until v²/2a = 125 µm before the limit, then braking at 10 m/s².
        if t.slide_position_m < limit - 130e-6 {
            assert!((t.slide_velocity_m_per_s - v).abs() < 1e-3, "braked early at {}", t.slide_position_m);
        }
        hardest = hardest.max((previous - t.slide_velocity_m_per_s) / c.servo_period_s());
        previous = t.slide_velocity_m_per_s;
    }
    let t = plant.ground_truth();
    // Within the velocity loop's lag of where motion's model of the hold stops.
    assert!((t.slide_position_m - limit).abs() < 10e-6, "at {} m", t.slide_position_m);
    assert!(t.slide_velocity_m_per_s.abs() < 1e-3, "still at {} m/s", t.slide_velocity_m_per_s);
    // Not the drive's own quick-stop ramp (100 m/s²); the velocity loop's lag on the
    // braking curve adds a little at the end.
    assert!(hardest < 1.5 * decel, "braked at {hardest} m/s² (commanded {decel})");
}

#[test]
fn the_watchdog_quick_stops_then_takes_torque_off_and_latches() {
    let c = config(&["plant.watchdog_periods=3", "plant.drive_quick_stop_deceleration_m_per_s2=50"]);
    let v = 0.08;
    let mut plant = cruising(&c, v);
    for _ in 0..2 {
        plant.step_period(None);
    }
    let tripped_at = plant.ground_truth().slide_position_m;
    plant.step_period(None);
    assert!(plant.watchdog_tripped());
    // v²/2a = 64 µm at 50 m/s² (a ramp of 1.6 ms), then torque off.
    for _ in 0..5 {
        plant.step_period(None);
    }
    let t = plant.ground_truth();
    let distance = t.slide_position_m - tripped_at;
    let ramp = v * v / (2.0 * 50.0);
    assert!(t.slide_velocity_m_per_s == 0.0, "at rest: {} m/s", t.slide_velocity_m_per_s);
    assert!((distance - ramp).abs() < 5e-6, "{distance} m for a ramp of {ramp} m");
    let s = plant.sample();
    assert_eq!(s.drive_flags & DRIVE_ENABLED, 0, "torque off after the quick stop");
    assert_ne!(s.drive_flags & DRIVE_FAULT, 0, "the fault stays latched");
    // Commands with torque on are ignored until motion acknowledges with torque off.
    run(&mut plant, 3);
    assert!(plant.watchdog_tripped() && plant.sample().drive_flags & DRIVE_ENABLED == 0);
    let off = PlantInputs { enabled: false, ..COAST };
    plant.step_period(Some(&off));
    assert!(!plant.watchdog_tripped(), "acknowledged");
    run(&mut plant, 1);
    assert_ne!(plant.sample().drive_flags & DRIVE_ENABLED, 0, "re-enabled");
}

#[test]
fn a_commanded_quick_stop_ramps_from_the_drives_own_encoder() {
    let c = config(&["plant.drive_quick_stop_deceleration_m_per_s2=100"]);
    let v = 0.08;
    let mut plant = cruising(&c, v);
    let start = plant.ground_truth().slide_position_m;
    let stop = PlantInputs { quick_stop: true, enabled: false, ..COAST };
    for _ in 0..4 {
        plant.step_period(Some(&stop));
    }
    let t = plant.ground_truth();
    let ramp = v * v / (2.0 * 100.0);
    assert_eq!(t.slide_velocity_m_per_s, 0.0);
    assert!(
        (t.slide_position_m - start - ramp).abs() < 3e-6,
        "{} m, ramp {ramp} m",
        t.slide_position_m - start
    );
    assert_eq!(plant.sample().drive_flags & (DRIVE_ENABLED | DRIVE_FAULT), 0, "torque off, no fault");
}

#[test]
fn a_command_that_is_not_finite_takes_torque_off() {
    let c = config(&[]);
    let mut plant = cruising(&c, 0.01);
    plant.step_period(Some(&PlantInputs { slide_force_n: f64::NAN, ..COAST }));
    assert_eq!(plant.sample().drive_flags & DRIVE_ENABLED, 0);
}

#[test]
fn resting_part_turns_with_the_table() {
    let c = config(&["plant.probe_noise_m=0.0"]);
    let mut plant = Plant::new(&c);
    let start = plant.ground_truth();
    let turn = PlantInputs { table_velocity_rad_per_s: 1.0, ..COAST };
    for _ in 0..2000 {
        plant.step_period(Some(&turn));
    }
    let end = plant.ground_truth();
    assert!(plant.part_stuck());
    assert!((start.offset_m() - end.offset_m()).abs() < 1e-9, "offset changed");
    let turned = end.part_y_m.atan2(end.part_x_m) - start.part_y_m.atan2(start.part_x_m);
    assert!((cell_shared::geometry::wrap_pi(turned - end.table_angle_rad)).abs() < 1e-6);
}

#[test]
fn part_too_far_out_for_the_table_speed_slides_outward() {
    // μs g / Ω² = 0.17 · 9.81 / 4π² ≈ 42 mm: at 2π rad/s a part 50 mm out cannot stay.
    // (A part this far out is beyond the default probe's range: a wider one, to allow it.)
    let c = config(&[
        "plant.initial_offset_m=0.050",
        "axes.probe_range_min_m=-0.1",
        "axes.probe_range_max_m=0.1",
    ]);
    let mut plant = Plant::new(&c);
    let fast = PlantInputs { table_velocity_rad_per_s: core::f64::consts::TAU, ..COAST };
    let mut flagged = false;
    for _ in 0..2000 {
        plant.step_period(Some(&fast));
        flagged |= plant.ground_truth().flags & TRUTH_PART_SLIPPING_UNPUSHED != 0;
    }
    assert!(flagged, "the slip was not reported");
    assert!(plant.ground_truth().offset_m() > 0.055, "{}", plant.ground_truth().offset_m());
}

/// An exact disc, a point-like ball on a line through the axis: its runout is the offset
/// along the line; a line off the axis reads the chord's end instead.
#[test]
fn probe_reads_offset_along_its_line() {
    let exact = [
        "plant.probe_noise_m=0.0",
        "plant.initial_angle_rad=1.5707963267948966",
        "plant.form_peak_to_valley_m=0",
    ];
    let on_axis = config(&[&exact[..], &["plant.probe_line_offset_m=0"]].concat());
    // Part centred 20 mm along +y, probe on +y: runout = +20 mm exactly.
    assert!((Plant::new(&on_axis).probe_runout_m() - 0.020).abs() < 1e-12);
    // 1 mm to the side, ball 1 mm: √(31² − 1²) mm beyond the centre, zero at √(31² − 1²).
    let off = config(&[&exact[..], &["plant.probe_line_offset_m=1e-3"]].concat());
    assert!((Plant::new(&off).probe_runout_m() - 0.020).abs() < 1e-12);
    let off_x =
        config(&[&exact[..], &["plant.probe_line_offset_m=1e-3", "plant.initial_angle_rad=0"]].concat());
    let r: f64 = 0.031;
    let expected = ((r * r - (0.020f64 + 1e-3).powi(2)).sqrt()) - (r * r - 1e-6).sqrt();
    assert!((Plant::new(&off_x).probe_runout_m() - expected).abs() < 1e-12, "{expected}");
}

/// The part's form turns with it under the probe: a centred part's runout over a turn is
/// its form, whose peak-to-valley is the configured one; the truth reports it, fitted to
/// the profile's points.
#[test]
fn a_centred_parts_runout_is_its_form_and_the_truth_states_its_roundness() {
    let c =
        config(&["plant.initial_offset_m=0", "plant.form_peak_to_valley_m=3e-6", "plant.probe_noise_m=0"]);
    let mut plant = Plant::new(&c);
    let turn = PlantInputs { table_velocity_rad_per_s: core::f64::consts::PI, ..COAST };
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for _ in 0..2000 {
        let runout = plant.probe_runout_m();
        (lo, hi) = (lo.min(runout), hi.max(runout));
        plant.step_period(Some(&turn));
    }
    assert!((hi - lo - 3e-6).abs() < 0.02e-6, "{}", hi - lo);
    let truth = plant.ground_truth();
    assert!((truth.part_roundness_m - 3e-6).abs() < 0.02e-6, "{truth:?}");
}

/// The gauge lags the edge by 1/(2π·bandwidth): on a part 4 mm off turning at π rad/s its
/// reading trails the runout by that time.
#[test]
fn the_probe_lags_the_edge_by_its_bandwidth() {
    let c = config(&[
        "plant.probe_noise_m=0",
        "plant.form_peak_to_valley_m=0",
        "plant.spindle_form_m=0",
        "plant.spindle_nonrepeatable_m=0",
        "axes.probe_resolution_m=1e-9",
        "plant.initial_offset_m=0.004",
        "plant.probe_bandwidth_hz=50",
    ]);
    let mut plant = Plant::new(&c);
    let turn = PlantInputs { table_velocity_rad_per_s: core::f64::consts::PI, ..COAST };
    let mut history = Vec::new();
    for _ in 0..1500 {
        history.push((plant.sample().probe_runout_m, plant.probe_runout_m()));
        plant.step_period(Some(&turn));
    }
    // 1/(2π·50 Hz) = 3.18 ms: the reading matches the runout 3.18 periods before it.
    let lag_periods = 1.0 / (core::f64::consts::TAU * 50.0) / 1e-3;
    let (whole, part) = (lag_periods.floor() as usize, lag_periods.fract());
    for i in 1000..1500 {
        let earlier = history[i - whole].1 * (1.0 - part) + history[i - whole - 1].1 * part;
        // A delay to first order: the amplitude's loss (ωτ)²/2 is 0.2 µm of 4 mm.
        assert!((history[i].0 - earlier).abs() < 0.3e-6, "{i}: {} vs {earlier}", history[i].0);
    }
    // Not a pure delay of nothing: most readings are tens of µm off the edge of the moment.
    let lagging = history[1000..].iter().filter(|(reading, edge)| (reading - edge).abs() > 10e-6).count();
    assert!(lagging > 300, "{lagging}");
}

#[test]
fn the_probe_reads_to_its_resolution_and_stops_at_its_range() {
    let narrow = [
        "axes.probe_range_min_m=-0.002",
        "axes.probe_range_max_m=0.002",
        "axes.probe_resolution_m=1e-6",
        "plant.probe_bandwidth_hz=1e6",
    ];
    // 4 mm off-centre along +y, the probe on +y: the table turns the runout through ±4 mm.
    let c = config(
        &[&narrow[..], &["plant.initial_offset_m=0.004", "plant.initial_angle_rad=1.5707963267948966"]]
            .concat(),
    );
    let mut plant = Plant::new(&c);
    let turn = PlantInputs { table_velocity_rad_per_s: core::f64::consts::PI, ..COAST };
    let (mut at_max, mut at_min, mut inside) = (0, 0, 0);
    for _ in 0..2000 {
        let reading = plant.sample().probe_runout_m;
        let runout = plant.probe_runout_m();
        let counts = reading / 1e-6;
        assert!((counts - counts.round()).abs() < 1e-6, "{reading} is not a multiple of 1 µm");
        if runout >= 0.002 {
            assert_eq!(reading, 0.002, "above the range the gauge reads its end stop");
            at_max += 1;
        } else if runout <= -0.002 {
            assert_eq!(reading, -0.002);
            at_min += 1;
        } else {
            // Rounding (0.5 µm) and the default noise (0.25 µm rms).
            assert!((reading - runout).abs() < 2e-6, "{reading} vs {runout}");
            inside += 1;
        }
        plant.step_period(Some(&turn));
    }
    assert!(at_max > 300 && at_min > 300 && inside > 600, "{at_max} {at_min} {inside}");
}

#[test]
fn the_probe_drifts_by_its_rate_times_plant_time() {
    let rate = 20e-9;
    let c = config(&[
        "plant.probe_noise_m=0.0",
        "axes.probe_resolution_m=1e-9",
        &format!("plant.probe_drift_m_per_s={rate}"),
    ]);
    let still = config(&["plant.probe_noise_m=0.0", "axes.probe_resolution_m=1e-9"]);
    let (mut drifting, mut steady) = (Plant::new(&c), Plant::new(&still));
    run(&mut drifting, 5000);
    run(&mut steady, 5000);
    let drifted = drifting.sample().probe_runout_m - steady.sample().probe_runout_m;
    // 5 s at 20 nm/s: 100 nm, within the gauge's rounding (1 nm).
    assert!((drifted - rate * 5.0).abs() <= 1e-9, "drifted {drifted} m");
    assert_eq!(drifting.probe_runout_m(), steady.probe_runout_m(), "the part itself did not move");
}

#[test]
fn encoder_quantises_to_50_nm() {
    let c = config(&[]);
    let mut plant = Plant::new(&c);
    plant.set_slide(-0.05000002, 0.0);
    assert_eq!(plant.sample().slide_encoder_counts, -1_000_000);
}

#[test]
fn hard_stop_holds_the_slide() {
    let c = config(&[]);
    let mut plant = Plant::new(&c);
    let push_out = PlantInputs { slide_force_n: -500.0, ..COAST };
    for _ in 0..500 {
        plant.step_period(Some(&push_out));
    }
    let t = plant.ground_truth();
    assert!(t.flags & TRUTH_HARD_STOP != 0);
    let stop = c.axes.slide_travel_min_m - c.plant.slide_hard_stop_margin_m;
    assert!((t.slide_position_m - stop).abs() < 1e-12, "{}", t.slide_position_m);
}

/// A struck part sliding and spinning to rest on a turning table, and (`torn_loose`) torn
/// loose again by a table spun up harder than static friction holds it, with the patch
/// friction held for at most `hold_max_substeps`: the truth once it sticks the last time,
/// and the periods it took.
fn slide_to_rest(hold_max_substeps: u32, torn_loose: bool) -> (GroundTruth, usize) {
    // Torque alone (I·Ω̇ ≤ 2/3·μs·W·R) holds the part up to 74 rad/s² of table acceleration.
    let c = config(&["axes.table_max_acceleration_rad_per_s2=200"]);
    let mut plant = Plant::new(&c);
    plant.p.friction_hold_max_substeps = hold_max_substeps;
    let omega = 1.0;
    let turn = PlantInputs { table_velocity_rad_per_s: omega, ..COAST };
    plant.set_table_rate(omega);
    let r = plant.ground_truth();
    let surface = Vector2::new(-r.part_y_m, r.part_x_m) * omega;
    plant.set_part_motion(surface + Vector2::new(0.15, 0.05), omega + 4.0);
    let mut periods = 0;
    while !plant.part_stuck() {
        plant.step_period(Some(&turn));
        periods += 1;
        assert!(periods < 10_000, "never stuck");
    }
    if torn_loose {
        // 200 rad/s² up to 4 rad/s (20 ms), then turning on at that rate.
        let spin_up = PlantInputs { table_velocity_rad_per_s: 4.0, ..COAST };
        plant.step_period(Some(&spin_up));
        assert!(!plant.part_stuck(), "the spin-up must tear the part loose");
        while !plant.part_stuck() {
            plant.step_period(Some(&spin_up));
            periods += 1;
            assert!(periods < 10_000, "never stuck again");
        }
    }
    (plant.ground_truth(), periods)
}

#[test]
fn held_friction_stops_the_part_where_friction_evaluated_every_substep_does() {
    for torn_loose in [false, true] {
        let (every, every_periods) = slide_to_rest(1, torn_loose);
        let (held, held_periods) = slide_to_rest(200, torn_loose);
        // The held force lags by half a hold at most: within 2 µm of a slide of about 9 mm
        // over the table (1.3 µm at most as measured), 0.1 mrad of the part's turn (0.04),
        // and the same period of the stop or the next.
        let moved = (held.part_x_m - every.part_x_m).hypot(held.part_y_m - every.part_y_m);
        assert!(moved < 2e-6, "torn loose {torn_loose}: {moved} m apart");
        let turned = (held.part_angle_rad - every.part_angle_rad).abs();
        assert!(turned < 1e-4, "torn loose {torn_loose}: {turned} rad apart");
        assert!(held_periods.abs_diff(every_periods) <= 1, "{held_periods} vs {every_periods} periods");
    }
}

#[test]
fn a_contact_begins_only_in_a_period_judged_within_reach() {
    // The part on the slide's line, its edge at x = −0.050; the slide from further back
    // at its largest force, the part sliding toward it or away.
    let c = config(&["plant.initial_angle_rad=3.141592653589793", "plant.friction_viscous_n_s_per_m=0.0"]);
    let push = PlantInputs::torque_on(c.axes.slide_max_force_n, 0.0);
    for (slide_x_m, slide_v, part_v) in [(-0.060, 0.0, 0.0), (-0.080, 0.3, -0.2), (-0.055, -0.1, 0.1)] {
        let mut plant = Plant::new(&c);
        plant.set_slide(slide_x_m, slide_v);
        plant.set_part_motion(Vector2::new(part_v, 0.0), 0.0);
        let mut out_of_reach = 0;
        while plant.contacts() == 0 {
            let judged = plant.tip_may_reach_part_within(c.servo_period_s());
            out_of_reach += !judged as u32;
            // Looked for at every sub-step, whatever the judgement.
            plant.run_period(Some(&push), true);
            assert!(plant.contacts() == 0 || judged, "a contact began out of reach");
            assert!(plant.ground_truth().time_ns < 1_000_000_000, "no contact");
        }
        assert!(out_of_reach > 0, "from {slide_x_m} m the tip starts out of reach");
    }
}
