//! The part's measured form as a roundness instrument draws it: the profile about its
//! least-squares circle, magnified, between the two concentric circles through its highest
//! and lowest points (their gap is the peak-to-valley), in the table frame.

use std::f64::consts::TAU;
use std::fmt::Write;

use cell_shared::form::DOMINANT_LOBES;
use cell_shared::messages::MeasuredForm;

use super::{at, header, text, KEY_WIDTH, TOP};

/// The chart's plot square, the reference circle's radius in it, and how far the profile
/// may swing either side of it.
const SIZE: f64 = 460.0;
const REFERENCE_PX: f64 = 120.0;
const SWING_PX: f64 = 70.0;
/// Points of the drawn profile (0.5° apart: a lobe 15 drawn with 48 points).
const PROFILE_POINTS: usize = 720;

/// The chart of `form` measured by a probe at `probe_rad` (world frame): a point of the
/// part at table-frame angle φ is read when the table stands at `probe_rad − φ`.
pub fn form_chart(title: &str, subtitle: &str, form: &MeasuredForm, probe_rad: f64) -> String {
    let width = SIZE + KEY_WIDTH;
    let height = TOP + SIZE + 10.0;
    let mut svg = header(width, height, title, subtitle);
    let centre = (SIZE / 2.0, TOP + SIZE / 2.0);
    if !form.measured() {
        text(&mut svg, centre, 13.0, "middle", "#b00", "form not measured");
        svg.push_str("<g class=\"legend\">\n");
        for (i, line) in ["The form is measured from a whole", "turn of the probe: this cycle", "read none."]
            .iter()
            .enumerate()
        {
            text(
                &mut svg,
                (width - KEY_WIDTH + 10.0, TOP + 24.0 + 15.0 * i as f64),
                11.0,
                "start",
                "#444",
                line,
            );
        }
        svg.push_str("</g>\n</svg>\n");
        return svg;
    }
    let harmonics = form.harmonics();
    let profile: Vec<(f64, f64)> = (0..=PROFILE_POINTS)
        .map(|i| {
            let phi = TAU * i as f64 / PROFILE_POINTS as f64;
            (phi, harmonics.at_m(probe_rad - phi))
        })
        .collect();
    let (lo, hi) =
        profile.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &(_, r)| (lo.min(r), hi.max(r)));
    // A round 1-2-5 magnification that keeps the swing inside its band.
    let swing_um = (hi.abs().max(lo.abs()) * 1e6).max(0.01);
    let um_per_division = [0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0]
        .into_iter()
        .find(|step| swing_um <= 2.0 * step)
        .unwrap_or(100.0);
    let px_per_um = SWING_PX / (2.0 * um_per_division);
    let radius = |r_m: f64| REFERENCE_PX + r_m * 1e6 * px_per_um;
    let circle = |svg: &mut String, r: f64, style: &str| {
        let _ = writeln!(
            svg,
            "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"{r:.1}\" fill=\"none\" {style}/>",
            centre.0, centre.1
        );
    };
    circle(&mut svg, REFERENCE_PX, "stroke=\"#999\" stroke-width=\"1\"");
    circle(&mut svg, radius(hi), "stroke=\"#d62728\" stroke-width=\"1\" stroke-dasharray=\"5 4\"");
    circle(&mut svg, radius(lo), "stroke=\"#d62728\" stroke-width=\"1\" stroke-dasharray=\"5 4\"");
    let path: Vec<String> = profile
        .iter()
        .map(|&(phi, r)| at(centre, radius(r), phi))
        .map(|(x, y)| format!("{x:.1},{y:.1}"))
        .collect();
    let _ = writeln!(
        svg,
        "<polyline class=\"profile\" fill=\"none\" stroke=\"#1f77b4\" stroke-width=\"1.5\" points=\"{}\"/>",
        path.join(" ")
    );
    for (k, label) in ["0°", "90°", "180°", "270°"].iter().enumerate() {
        let (x, y) = at(centre, REFERENCE_PX + SWING_PX + 16.0, k as f64 * TAU / 4.0);
        text(&mut svg, (x, y + 4.0), 11.0, "middle", "#555", label);
    }
    let lobes: Vec<String> = form
        .dominant_lobes(DOMINANT_LOBES)
        .iter()
        .map(|(k, a)| format!("  {k} lobes: {:.3} µm", a * 1e6))
        .collect();
    let mut notes = vec![
        format!("peak-to-valley {:.3} µm", (hi - lo) * 1e6),
        "(between the dashed circles)".to_string(),
        "largest lobes (amplitude):".to_string(),
    ];
    notes.extend(lobes);
    notes.extend([
        String::new(),
        "Grey: the least-squares circle,".into(),
        "ISO 12181's reference.".into(),
        format!("Radial scale: {um_per_division} µm per {:.0} px;", SWING_PX / 2.0),
        "the part's radius not to scale.".into(),
        "Lobes 2 to 15 of one whole turn".into(),
        "in the table frame, as measured".into(),
        "(the spindle's repeatable error".into(),
        "beyond its calibration included).".into(),
    ]);
    let x = width - KEY_WIDTH + 10.0;
    svg.push_str("<g class=\"legend\">\n");
    for (i, line) in notes.iter().enumerate() {
        text(
            &mut svg,
            (x, TOP + 24.0 + 15.0 * i as f64),
            11.0,
            "start",
            if i == 0 { "black" } else { "#444" },
            line,
        );
    }
    svg.push_str("</g>\n</svg>\n");
    svg
}
