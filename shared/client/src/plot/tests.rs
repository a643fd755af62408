use super::check::*;
use super::*;

fn point(x: f64, y: f64, mark: Mark) -> Point {
    Point { x, y, mark }
}

/// Off-centre distances (µm) like the paper's: three constant-velocity runs that hover
/// up to 1 mm for 60 impulses (up in the corner the legend used to take), and two
/// energy-balance runs, one ending in two pushes.
fn paper_like_offsets() -> Vec<(String, Vec<(f64, Mark)>)> {
    let constant = |i: i32| {
        let size = 1000.0 / 4f64.powi(i);
        (1..=60).map(move |k| (size * if k % 2 == 0 { 1.0 } else { 0.2 }, Mark::Strike))
    };
    let mut runs: Vec<(String, Vec<(f64, Mark)>)> =
        (0..3).map(|i| (format!("constant {} mm/min", 2000 >> i), constant(i).collect())).collect();
    runs.push(("energy-eq13".into(), vec![(70.0, Mark::Strike), (0.9, Mark::Strike)]));
    let adaptive = vec![(100.0, Mark::Strike), (2.7, Mark::Strike), (2.4, Mark::Push), (0.2, Mark::Push)];
    runs.push(("adaptive".into(), adaptive));
    runs.into_iter()
        .map(|(l, after)| (l, [(2000.0, Mark::Start)].into_iter().chain(after).collect()))
        .collect()
}

fn paper_like_offset_series() -> Vec<Series> {
    paper_like_offsets()
        .into_iter()
        .map(|(label, offsets)| Series {
            label,
            points: offsets.iter().enumerate().map(|(k, &(y, mark))| point(k as f64, y, mark)).collect(),
        })
        .collect()
}

/// The same runs in the table frame: every one from one start at 1 rad, each impulse
/// carrying the part across the centre, so all of them lie on one line.
fn paper_like_paths() -> Vec<Series> {
    paper_like_offsets()
        .into_iter()
        .map(|(label, offsets)| Series {
            label,
            points: offsets
                .iter()
                .enumerate()
                .map(|(k, &(r, mark))| {
                    let a = 1.0 + PI * k as f64;
                    point(r * a.cos(), r * a.sin(), mark)
                })
                .collect(),
        })
        .collect()
}

fn nothing_measured() -> Vec<Series> {
    vec![Series { label: "adaptive".into(), points: vec![point(0.0, f64::NAN, Mark::Start)] }]
}

fn one_run_from_20_mm() -> Vec<Series> {
    let points = [20000.0, 9000.0, 1500.0, 130.0, 1.7].iter().enumerate();
    let mark = |k: usize| if k == 0 { Mark::Start } else { Mark::Strike };
    vec![Series { label: "measured".into(), points: points.map(|(k, &r)| point(r, -r, mark(k))).collect() }]
}

const PROBE_RAD: f64 = PI / 2.0;

#[test]
fn offset_charts_render_with_no_label_overlapping_and_the_legend_clear_of_the_data() {
    check_readable(&offset_chart("Offsets", "five runs", &paper_like_offset_series(), 2.5), "offset-paper");
    check_readable(&offset_chart("Offsets", "one run", &nothing_measured(), 2.5), "offset-nothing");
}

#[test]
fn polar_charts_render_with_no_label_overlapping_and_the_legend_clear_of_the_data() {
    check_readable(&polar_chart("Path", "one run", &one_run_from_20_mm(), 2.5, PROBE_RAD), "polar-run");
    check_readable(&polar_chart("Path", "five runs", &paper_like_paths(), 2.5, PROBE_RAD), "polar-paper");
    check_readable(&polar_chart("Path", "one run", &nothing_measured(), 2.5, PROBE_RAD), "polar-nothing");
}

#[test]
fn polar_charts_label_the_angles_the_slide_and_the_probe() {
    let svg = polar_chart("Path", "one run", &one_run_from_20_mm(), 2.5, PROBE_RAD);
    let texts: Vec<String> = labels(&svg).into_iter().map(|l| l.0).collect();
    for expected in ["0°", "90°", "180°", "270°", "slide", "probe", "1 µm", "10 mm"] {
        assert!(texts.iter().any(|t| t == expected), "no {expected:?} in {texts:?}");
    }
    assert!(
        texts.iter().any(|t| t.contains("counter-clockwise"))
            && texts.iter().any(|t| t.starts_with("Table frame"))
    );
}

#[test]
fn runs_from_one_start_get_a_polar_panel_each() {
    let svg = polar_chart("Path", "five runs", &paper_like_paths(), 2.5, PROBE_RAD);
    let mut extents: Vec<(String, Bounds)> = Vec::new();
    for (_, colour, centre) in markers(&svg, "mark") {
        let b = Bounds::around(centre, 3.0);
        match extents.iter_mut().find(|(c, _)| *c == colour) {
            Some((_, e)) => *e = e.union(b),
            None => extents.push((colour, b)),
        }
    }
    assert_eq!(extents.len(), 5, "{extents:?}");
    for (i, (a, ea)) in extents.iter().enumerate() {
        for (b, eb) in &extents[i + 1..] {
            assert!(!ea.intersects(eb), "the runs in {a} and {b} share ground: {ea:?} {eb:?}");
        }
    }
}

#[test]
fn a_run_with_nothing_measured_says_not_centred_and_draws_no_point() {
    for svg in [
        offset_chart("Offsets", "one run", &nothing_measured(), 2.5),
        polar_chart("Path", "one run", &nothing_measured(), 2.5, PROBE_RAD),
    ] {
        assert!(markers(&svg, "mark").is_empty(), "{svg}");
        let texts: Vec<String> = labels(&svg).into_iter().map(|l| l.0).collect();
        assert!(texts.iter().any(|t| t == NOT_MEASURED), "{texts:?}");
    }
}

#[test]
fn pushes_are_drawn_apart_from_strikes_and_the_legend_says_which_is_which() {
    let series = paper_like_offset_series();
    for svg in [
        offset_chart("Offsets", "five runs", &series, 2.5),
        polar_chart("Path", "five runs", &paper_like_paths(), 2.5, PROBE_RAD),
    ] {
        let shape = |kind: &str| {
            let line = svg.lines().find(|l| attr(l, "class") == Some(&format!("mark {kind}"))).unwrap();
            line.split(' ').next().unwrap().to_string()
        };
        assert_eq!((shape("strike"), shape("push")), ("<circle".to_string(), "<path".to_string()));
        let pushes = markers(&svg, "mark").into_iter().filter(|m| m.0 == "push").count();
        assert_eq!(pushes, 2);
        let key = markers(&svg, "key").into_iter().find(|m| m.0 == "push").expect("a push in the legend").2;
        let beside = labels(&svg).into_iter().find(|(_, b)| b.1 < key.1 && key.1 < b.3 && b.0 > key.0);
        assert!(beside.is_some_and(|(t, _)| t.contains("push")), "the legend's push marker is not named");
    }
}

/// A measured oval with a trilobe on it: readable, its profile between the two dashed
/// circles, which stand the peak-to-valley apart at the stated magnification.
#[test]
fn the_form_chart_draws_the_profile_between_its_extreme_circles() {
    use cell_shared::messages::MeasuredForm;
    // A stated peak-to-valley the chart does not use: it measures the profile it draws.
    let mut form = MeasuredForm { peak_to_valley_m: 1.5e-6, ..Default::default() };
    form.cos_m[2] = 0.6e-6;
    form.sin_m[3] = -0.25e-6;
    let svg = form_chart("Form", "one run", &form, PROBE_RAD);
    check_readable(&svg, "form-oval");
    let radii: Vec<f64> = svg
        .lines()
        .filter(|l| l.starts_with("<circle"))
        .map(|l| attr(l, "r").unwrap().parse().unwrap())
        .collect();
    assert_eq!(radii.len(), 3, "{svg}");
    let profile = svg.lines().find(|l| l.contains("class=\"profile\"")).expect("a profile");
    let centre = (230.0, 64.0 + 230.0);
    let r_of = |p: &str| {
        let (x, y) = p.split_once(',').unwrap();
        let (x, y): (f64, f64) = (x.parse().unwrap(), y.parse().unwrap());
        (x - centre.0).hypot(y - centre.1)
    };
    let drawn: Vec<f64> = attr(profile, "points").unwrap().split(' ').map(r_of).collect();
    let (lo, hi) =
        drawn.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &r| (lo.min(r), hi.max(r)));
    assert!((lo - radii[2]).abs() < 0.2 && (hi - radii[1]).abs() < 0.2, "{lo} {hi} {radii:?}");
    let pv_label = labels(&svg).into_iter().find(|(t, _)| t.starts_with("peak-to-valley")).unwrap().0;
    let pv_um: f64 = pv_label.split(' ').nth(1).unwrap().parse().unwrap();
    assert!(pv_um > 1.2 && pv_um < 1.7, "{pv_label}");
    // 0.5 µm per 35 px: the circles stand the peak-to-valley apart.
    assert!(((radii[1] - radii[2]) / 70.0 - pv_um).abs() < 0.01, "{radii:?} {pv_um}");
    let unmeasured = form_chart("Form", "one run", &MeasuredForm::default(), PROBE_RAD);
    check_readable(&unmeasured, "form-unmeasured");
    assert!(unmeasured.contains("form not measured"));
}
