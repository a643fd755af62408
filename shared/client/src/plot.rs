//! Minimal SVG charts for run folders: off-centre distance against impulse number on a log
//! axis, and the part's path in the table frame in polar form (log radius), one panel per
//! run. Text is plain SVG `<text>`, so no font has to be shipped or found. The legend and
//! the notes live in a strip beside the plots, so they never cover data.

use std::f64::consts::PI;
use std::fmt::Write;

const COLOURS: [&str; 6] = ["#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b"];
/// Room above the plots for the title and its subtitle.
const TOP: f64 = 64.0;
/// The strip right of the plots that holds the legend.
const KEY_WIDTH: f64 = 240.0;
/// Smallest offset the polar chart resolves (µm, as a power of ten): its centre.
const POLAR_LO_DECADE: i32 = -1;
/// What a run with no measured offset shows instead of a point: a frozen probe or a part out
/// of the probe's range leaves nothing to plot, and nothing is not "centred".
pub const NOT_MEASURED: &str = "no offset measured — not centred";

/// What happened just before a point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mark {
    /// The start, before any impulse.
    Start,
    /// After a strike or a drive: the slide hits the part and it slides free.
    Strike,
    /// After a push: the slide creeps into the part and carries it in contact.
    Push,
}

impl Mark {
    pub fn after(pushed: bool) -> Self {
        if pushed {
            Mark::Push
        } else {
            Mark::Strike
        }
    }

    fn name(self) -> &'static str {
        match self {
            Mark::Start => "start",
            Mark::Strike => "strike",
            Mark::Push => "push",
        }
    }
}

#[derive(Debug, Clone, Copy)]
pub struct Point {
    pub x: f64,
    pub y: f64,
    pub mark: Mark,
}

pub struct Series {
    pub label: String,
    /// (impulse number, offset in µm) or (x µm, y µm) in the table frame; NaN where nothing
    /// was measured.
    pub points: Vec<Point>,
}

impl Series {
    /// The points to draw: a NaN is an offset nobody measured, so it has no place on a chart.
    fn measured(&self) -> impl Iterator<Item = &Point> + Clone {
        self.points.iter().filter(|p| p.x.is_finite() && p.y.is_finite())
    }
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

/// One label, with a white halo so a line under it does not cut it. All text but the rotated
/// axis title goes through here, in one format the tests read back.
fn text(svg: &mut String, (x, y): (f64, f64), size: f64, anchor: &str, fill: &str, content: &str) {
    let _ = writeln!(
        svg,
        "<text x=\"{x:.1}\" y=\"{y:.1}\" font-size=\"{size}\" text-anchor=\"{anchor}\" fill=\"{fill}\" \
         stroke=\"white\" stroke-width=\"3\" stroke-linejoin=\"round\" paint-order=\"stroke\">{}</text>",
        escape(content)
    );
}

fn header(width: f64, height: f64, title: &str, subtitle: &str) -> String {
    let mut svg = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{width}\" height=\"{height}\" viewBox=\"0 0 {width} {height}\" \
         font-family=\"sans-serif\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n\
         <defs><marker id=\"arrow\" viewBox=\"0 0 10 10\" refX=\"8\" refY=\"5\" markerWidth=\"6\" markerHeight=\"6\" \
         orient=\"auto\"><path d=\"M0,0 L10,5 L0,10 z\" fill=\"#333\"/></marker></defs>\n"
    );
    text(&mut svg, (width / 2.0, 26.0), 16.0, "middle", "black", title);
    text(&mut svg, (width / 2.0, 46.0), 11.0, "middle", "#555", subtitle);
    svg
}

/// A point's marker: a ring at the start, a dot after a strike or a drive, a triangle after a
/// push.
/// `role` is "mark" on a chart and "key" in the legend.
fn marker(svg: &mut String, (x, y): (f64, f64), mark: Mark, colour: &str, role: &str) {
    let class = format!("{role} {}", mark.name());
    let _ = match mark {
        Mark::Start => writeln!(
            svg,
            "<circle class=\"{class}\" cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"4\" fill=\"white\" stroke=\"{colour}\" stroke-width=\"1.5\"/>"
        ),
        Mark::Strike => {
            writeln!(svg, "<circle class=\"{class}\" cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"2.8\" fill=\"{colour}\"/>")
        }
        Mark::Push => writeln!(
            svg,
            "<path class=\"{class}\" transform=\"translate({x:.1},{y:.1})\" d=\"M0,-5.5 L5,3.5 L-5,3.5 Z\" fill=\"{colour}\"/>"
        ),
    };
}

/// A series' measured points joined in order, each with its marker.
fn draw_series(svg: &mut String, series: &Series, colour: &str, to_px: impl Fn(&Point) -> (f64, f64)) {
    let path: Vec<String> = series.measured().map(&to_px).map(|(x, y)| format!("{x:.1},{y:.1}")).collect();
    let _ = writeln!(
        svg,
        "<polyline fill=\"none\" stroke=\"{colour}\" stroke-width=\"1.2\" stroke-opacity=\"0.7\" points=\"{}\"/>",
        path.join(" ")
    );
    for p in series.measured() {
        marker(svg, to_px(p), p.mark, colour, "mark");
    }
}

/// The key, top-down from (x, y) in the strip beside the plots: a line per series (saying so
/// when it has nothing measured), what each marker means, then `notes`.
fn legend(svg: &mut String, (x, mut y): (f64, f64), series: &[Series], notes: &[&str]) {
    svg.push_str("<g class=\"legend\">\n");
    for (i, s) in series.iter().enumerate() {
        let colour = COLOURS[i % COLOURS.len()];
        let _ = writeln!(
            svg,
            "<line x1=\"{x}\" y1=\"{y}\" x2=\"{}\" y2=\"{y}\" stroke=\"{colour}\" stroke-width=\"2\"/>",
            x + 20.0
        );
        text(svg, (x + 26.0, y + 4.0), 12.0, "start", "black", &s.label);
        if s.measured().next().is_none() {
            y += 15.0;
            text(svg, (x, y + 4.0), 11.0, "start", "#b00", NOT_MEASURED);
        }
        y += 20.0;
    }
    y += 6.0;
    let kinds = [
        (Mark::Start, "start"),
        (Mark::Strike, "after a strike or a drive"),
        (Mark::Push, "after a push (in contact)"),
    ];
    for (mark, meaning) in kinds {
        marker(svg, (x + 10.0, y), mark, "#444", "key");
        text(svg, (x + 26.0, y + 4.0), 11.0, "start", "black", meaning);
        y += 18.0;
    }
    y += 10.0;
    for line in notes {
        text(svg, (x, y), 11.0, "start", "#444", line);
        y += 15.0;
    }
    svg.push_str("</g>\n");
}

/// An offset on the charts' log scales: "0.1 µm", "10 µm", "1 mm".
fn decade_label(decade: i32) -> String {
    if decade >= 3 {
        format!("{} mm", 10f64.powi(decade - 3))
    } else {
        format!("{} µm", 10f64.powi(decade))
    }
}

/// Every how many decades a label fits, `spacing_px` apart, in text of `size`.
fn label_step(spacing_px: f64, size: f64) -> usize {
    ((1.4 * size / spacing_px).ceil() as usize).max(1)
}

/// A tick spacing of 1, 2 or 5 times a power of ten, about a tenth of `span` and at least 1
/// (impulses are counted whole).
fn tick_step(span: f64) -> f64 {
    let raw = (span / 10.0).max(1.0);
    let power = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0].into_iter().map(|m| m * power).find(|s| *s >= raw).unwrap_or(10.0 * power)
}

/// Offset (µm, log scale) against impulse number, with the tolerance as a dashed line.
pub fn offset_chart(title: &str, subtitle: &str, series: &[Series], tolerance_um: f64) -> String {
    let (width, height) = (880.0, 500.0);
    let (x0, x1, y0, y1) = (80.0, width - KEY_WIDTH - 20.0, height - 56.0, TOP + 10.0);
    let all = series.iter().flat_map(Series::measured);
    let max_x = all.clone().map(|p| p.x).fold(1.0, f64::max);
    let positive = || all.clone().map(|p| p.y).filter(|y| *y > 0.0);
    let lo = positive().fold(tolerance_um, f64::min).log10().floor();
    let hi = positive().fold(tolerance_um, f64::max).log10().ceil().max(lo + 1.0);
    // Inset from the frame, so a point on the axes' ends is not drawn over the frame.
    let inset = 8.0;
    let px = |x: f64| x0 + inset + (x1 - x0 - 2.0 * inset) * x / max_x;
    let py = |y: f64| y0 - inset - (y0 - y1 - 2.0 * inset) * (y.max(10f64.powf(lo)).log10() - lo) / (hi - lo);
    let mut svg = header(width, height, title, subtitle);
    let _ = writeln!(
        svg,
        "<rect x=\"{x0}\" y=\"{y1}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"black\"/>",
        x1 - x0,
        y0 - y1
    );
    let step = label_step((y0 - y1) / (hi - lo), 11.0);
    for decade in (lo as i32..=hi as i32).step_by(step) {
        let y = py(10f64.powi(decade));
        let _ = writeln!(svg, "<line x1=\"{x0}\" y1=\"{y}\" x2=\"{x1}\" y2=\"{y}\" stroke=\"#ddd\"/>");
        text(&mut svg, (x0 - 6.0, y + 4.0), 11.0, "end", "black", &decade_label(decade));
    }
    let step = tick_step(max_x);
    let mut x = 0.0;
    while x <= max_x {
        text(&mut svg, (px(x), y0 + 18.0), 11.0, "middle", "black", &x.to_string());
        x += step;
    }
    let ty = py(tolerance_um);
    let _ = writeln!(
        svg,
        "<line x1=\"{x0}\" y1=\"{ty}\" x2=\"{x1}\" y2=\"{ty}\" stroke=\"black\" stroke-dasharray=\"6 4\"/>"
    );
    text(&mut svg, (x0 + 6.0, ty - 6.0), 11.0, "start", "black", &format!("tolerance {tolerance_um} µm"));
    text(&mut svg, ((x0 + x1) / 2.0, height - 14.0), 12.0, "middle", "black", "impulse number (0: start)");
    let _ = writeln!(
        svg,
        "<text x=\"18\" y=\"{0}\" font-size=\"12\" text-anchor=\"middle\" transform=\"rotate(-90 18 {0})\">off-centre distance (log scale)</text>",
        (y0 + y1) / 2.0
    );
    if series.iter().all(|s| s.measured().next().is_none()) {
        text(&mut svg, ((x0 + x1) / 2.0, (y0 + y1) / 2.0), 16.0, "middle", "#b00", NOT_MEASURED);
    }
    for (i, s) in series.iter().enumerate() {
        draw_series(&mut svg, s, COLOURS[i % COLOURS.len()], |p| (px(p.x), py(p.y)));
    }
    legend(&mut svg, (width - KEY_WIDTH + 10.0, TOP + 20.0), series, &[]);
    svg.push_str("</svg>\n");
    svg
}

/// The polar chart's radius: log scale, 0.1 µm (and less) at the centre, the decade above the
/// largest offset at the rim.
struct LogRadius {
    hi: i32,
    rim_px: f64,
}

impl LogRadius {
    fn new(series: &[Series], rim_px: f64) -> Self {
        let r_max = series.iter().flat_map(Series::measured).map(|p| p.x.hypot(p.y)).fold(10.0, f64::max);
        Self { hi: r_max.log10().ceil() as i32, rim_px }
    }

    fn px(&self, r_um: f64) -> f64 {
        let lo = POLAR_LO_DECADE as f64;
        self.rim_px * (r_um.max(10f64.powf(lo)).log10() - lo) / (self.hi as f64 - lo)
    }

    /// A table-frame point (µm) on a panel centred at `(cx, cy)`; SVG's y runs down.
    fn to_px(&self, (cx, cy): (f64, f64), p: &Point) -> (f64, f64) {
        let (r, a) = (self.px(p.x.hypot(p.y)), p.y.atan2(p.x));
        (cx + r * a.cos(), cy - r * a.sin())
    }
}

/// The point at `r` px and `angle` (rad, counter-clockwise from +x) about `(cx, cy)`.
fn at((cx, cy): (f64, f64), r: f64, angle: f64) -> (f64, f64) {
    (cx + r * angle.cos(), cy - r * angle.sin())
}

fn line(svg: &mut String, (xa, ya): (f64, f64), (xb, yb): (f64, f64), style: &str) {
    let _ = writeln!(svg, "<line x1=\"{xa:.1}\" y1=\"{ya:.1}\" x2=\"{xb:.1}\" y2=\"{yb:.1}\" {style}/>");
}

/// Rings per decade labelled down a diagonal (where consecutive labels stand clear of each
/// other), spokes every 30°, the angles, the tolerance ring, and the slide and probe.
fn polar_axes(svg: &mut String, centre: (f64, f64), scale: &LogRadius, tolerance_um: f64, probe_rad: f64) {
    let rim = scale.rim_px;
    for k in 0..12 {
        line(svg, centre, at(centre, rim, k as f64 * PI / 6.0), "stroke=\"#eee\"");
    }
    let diagonal = -PI / 3.0;
    let spacing = scale.px(10.0) - scale.px(1.0);
    let step = label_step(spacing * diagonal.sin().abs(), 10.0);
    for decade in POLAR_LO_DECADE + 1..=scale.hi {
        let r = scale.px(10f64.powi(decade));
        let (cx, cy) = centre;
        let _ = writeln!(svg, "<circle cx=\"{cx}\" cy=\"{cy}\" r=\"{r:.1}\" fill=\"none\" stroke=\"#ccc\"/>");
        if ((decade - POLAR_LO_DECADE - 1) as usize).is_multiple_of(step) {
            let (x, y) = at(centre, r, diagonal);
            text(svg, (x + 3.0, y + 4.0), 10.0, "start", "#777", &decade_label(decade));
        }
    }
    let rt = scale.px(tolerance_um);
    let _ = writeln!(
        svg,
        "<circle cx=\"{}\" cy=\"{}\" r=\"{rt:.1}\" fill=\"none\" stroke=\"black\" stroke-dasharray=\"4 3\"/>",
        centre.0, centre.1
    );
    let (cx, cy) = centre;
    text(svg, (cx + rim - 4.0, cy + 4.0), 10.0, "end", "#333", "0°");
    text(svg, (cx, cy - rim + 14.0), 10.0, "middle", "#333", "90°");
    text(svg, (cx - rim + 4.0, cy + 4.0), 10.0, "start", "#333", "180°");
    text(svg, (cx, cy + rim - 6.0), 10.0, "middle", "#333", "270°");
    // Which way angles grow: an arrow along the rim, counter-clockwise (SVG sweep flag 0).
    let ((xa, ya), (xb, yb)) = (at(centre, rim + 9.0, PI / 12.0), at(centre, rim + 9.0, PI / 4.0));
    let _ = writeln!(
        svg,
        "<path d=\"M{xa:.1},{ya:.1} A{0:.1},{0:.1} 0 0 0 {xb:.1},{yb:.1}\" fill=\"none\" stroke=\"#333\" marker-end=\"url(#arrow)\"/>",
        rim + 9.0
    );
    let arrow = "stroke=\"#333\" stroke-width=\"2\" marker-end=\"url(#arrow)\"";
    line(svg, (cx - rim - 46.0, cy), (cx - rim - 6.0, cy), arrow);
    text(svg, (cx - rim - 26.0, cy - 8.0), 11.0, "middle", "#333", "slide");
    let (outer, inner) = (at(centre, rim + 34.0, probe_rad), at(centre, rim + 6.0, probe_rad));
    line(svg, outer, inner, "stroke=\"#333\" stroke-width=\"2\"");
    let _ = writeln!(svg, "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"2.5\" fill=\"#333\"/>", inner.0, inner.1);
    let mid = ((outer.0 + inner.0) / 2.0, (outer.1 + inner.1) / 2.0);
    text(svg, (mid.0 + 6.0, mid.1 + 4.0), 11.0, "start", "#333", "probe");
}

/// What the polar chart's frame and glyphs mean, in lines that fit the key strip.
const POLAR_NOTES: [&str; 10] = [
    "Table frame: turns with the table;",
    "angles counter-clockwise (arrow)",
    "from the table's 0°.",
    "Radius: log, centre ≤ 0.1 µm;",
    "dashed ring: the tolerance.",
    "Slide and probe stand still in the",
    "world; drawn where they are with",
    "the table at 0°. A strike waits",
    "for the offset to face the slide,",
    "so it pushes toward the centre.",
];

/// The part's path in the table frame, polar, radius on a log scale: one panel per series
/// on a shared scale (runs from one start all move along the same line through the centre,
/// so on one panel they would hide each other).
pub fn polar_chart(
    title: &str,
    subtitle: &str,
    series: &[Series],
    tolerance_um: f64,
    probe_rad: f64,
) -> String {
    let n = series.len().max(1);
    let (size, cols) = if n == 1 { (460.0, 1) } else { (330.0, n.min(3)) };
    let width = cols as f64 * size + KEY_WIDTH;
    let height = TOP + n.div_ceil(cols) as f64 * size + 10.0;
    let scale = LogRadius::new(series, size / 2.0 - 64.0);
    let mut svg = header(width, height, title, subtitle);
    for (i, s) in series.iter().enumerate() {
        let colour = COLOURS[i % COLOURS.len()];
        let (left, top) = ((i % cols) as f64 * size, TOP + (i / cols) as f64 * size);
        let centre = (left + size / 2.0, top + size / 2.0);
        polar_axes(&mut svg, centre, &scale, tolerance_um, probe_rad);
        if n > 1 {
            text(&mut svg, (left + 10.0, top + 16.0), 13.0, "start", colour, &s.label);
        }
        if s.measured().next().is_none() {
            // Above the centre, clear of the angle labels beside it and the ring labels below.
            text(&mut svg, (centre.0, centre.1 - 0.35 * scale.rim_px), 13.0, "middle", "#b00", NOT_MEASURED);
        } else {
            draw_series(&mut svg, s, colour, |p| scale.to_px(centre, p));
        }
    }
    legend(&mut svg, (width - KEY_WIDTH + 10.0, TOP + 20.0), series, &POLAR_NOTES);
    svg.push_str("</svg>\n");
    svg
}

mod form;
pub use form::form_chart;

#[cfg(any(test, feature = "chart-check"))]
pub mod check;
#[cfg(test)]
mod tests;
