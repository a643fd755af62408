//! Minimal SVG charts for run folders: off-centre distance against strike number on a log
//! axis, and the part's path in polar form (log radius). Text is plain SVG `<text>`, so no
//! font has to be shipped or found.

use std::fmt::Write;

const WIDTH: f64 = 720.0;
const HEIGHT: f64 = 480.0;
const MARGIN: f64 = 64.0;
const COLOURS: [&str; 6] = ["#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b"];

pub struct Series {
    pub label: String,
    /// (strike number, offset in µm) or (x µm, y µm).
    pub points: Vec<(f64, f64)>,
}

fn header(title: &str) -> String {
    format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{WIDTH}\" height=\"{HEIGHT}\" viewBox=\"0 0 {WIDTH} {HEIGHT}\" \
         font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n\
         <text x=\"{}\" y=\"24\" text-anchor=\"middle\" font-size=\"15\">{}</text>\n",
        WIDTH / 2.0,
        escape(title)
    )
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

fn legend(svg: &mut String, series: &[Series]) {
    for (i, s) in series.iter().enumerate() {
        let y = MARGIN + 8.0 + 18.0 * i as f64;
        let x = WIDTH - MARGIN - 170.0;
        let colour = COLOURS[i % COLOURS.len()];
        let _ = writeln!(
            svg,
            "<line x1=\"{x}\" y1=\"{y}\" x2=\"{}\" y2=\"{y}\" stroke=\"{colour}\" stroke-width=\"2\"/>",
            x + 20.0
        );
        let _ = writeln!(svg, "<text x=\"{}\" y=\"{}\">{}</text>", x + 26.0, y + 4.0, escape(&s.label));
    }
}

/// Offset (µm, log scale) against strike number, with the tolerance as a dashed line.
pub fn offset_chart(title: &str, series: &[Series], tolerance_um: f64) -> String {
    let all = series.iter().flat_map(|s| s.points.iter());
    let max_x = all.clone().map(|p| p.0).fold(1.0, f64::max);
    let positive = || all.clone().map(|p| p.1).filter(|y| *y > 0.0);
    let lo = positive().fold(tolerance_um, f64::min).log10().floor().min(tolerance_um.log10().floor());
    let hi = positive().fold(tolerance_um, f64::max).log10().ceil().max(lo + 1.0);
    let px = |x: f64| MARGIN + (WIDTH - 2.0 * MARGIN) * x / max_x;
    let py =
        |y: f64| HEIGHT - MARGIN - (HEIGHT - 2.0 * MARGIN) * (y.max(10f64.powf(lo)).log10() - lo) / (hi - lo);
    let mut svg = header(title);
    let (x0, x1, y0, y1) = (MARGIN, WIDTH - MARGIN, HEIGHT - MARGIN, MARGIN);
    let _ = writeln!(
        svg,
        "<rect x=\"{x0}\" y=\"{y1}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"black\"/>",
        x1 - x0,
        y0 - y1
    );
    for decade in lo as i32..=hi as i32 {
        let y = py(10f64.powi(decade));
        let _ = writeln!(svg, "<line x1=\"{x0}\" y1=\"{y}\" x2=\"{x1}\" y2=\"{y}\" stroke=\"#ddd\"/>");
        let _ =
            writeln!(svg, "<text x=\"{}\" y=\"{}\" text-anchor=\"end\">1e{decade}</text>", x0 - 6.0, y + 4.0);
    }
    let step = (max_x / 10.0).ceil().max(1.0);
    let mut x = 0.0;
    while x <= max_x {
        let _ = writeln!(svg, "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{x}</text>", px(x), y0 + 18.0);
        x += step;
    }
    let ty = py(tolerance_um);
    let _ = writeln!(
        svg,
        "<line x1=\"{x0}\" y1=\"{ty}\" x2=\"{x1}\" y2=\"{ty}\" stroke=\"black\" stroke-dasharray=\"6 4\"/>"
    );
    let _ = writeln!(svg, "<text x=\"{}\" y=\"{}\">tolerance {tolerance_um} µm</text>", x0 + 6.0, ty - 6.0);
    let _ = writeln!(
        svg,
        "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">strike number</text>",
        WIDTH / 2.0,
        HEIGHT - 18.0
    );
    let _ = writeln!(
        svg,
        "<text x=\"18\" y=\"{}\" text-anchor=\"middle\" transform=\"rotate(-90 18 {})\">off-centre distance (µm)</text>",
        HEIGHT / 2.0,
        HEIGHT / 2.0
    );
    for (i, s) in series.iter().enumerate() {
        let colour = COLOURS[i % COLOURS.len()];
        let path: Vec<String> = s.points.iter().map(|&(x, y)| format!("{:.1},{:.1}", px(x), py(y))).collect();
        let _ = writeln!(
            svg,
            "<polyline fill=\"none\" stroke=\"{colour}\" stroke-width=\"1.5\" points=\"{}\"/>",
            path.join(" ")
        );
        for &(x, y) in &s.points {
            let _ = writeln!(
                svg,
                "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"2.5\" fill=\"{colour}\"/>",
                px(x),
                py(y)
            );
        }
    }
    legend(&mut svg, series);
    svg.push_str("</svg>\n");
    svg
}

/// The part's path in the table frame, polar, radius on a log scale from 0.1 µm outward.
pub fn polar_chart(title: &str, series: &[Series], tolerance_um: f64) -> String {
    let r_max = series.iter().flat_map(|s| s.points.iter()).map(|p| p.0.hypot(p.1)).fold(10.0, f64::max);
    let (lo, hi) = (-1.0f64, r_max.log10().ceil());
    let cx = WIDTH / 2.0 - 80.0;
    let cy = HEIGHT / 2.0 + 10.0;
    let radius = HEIGHT / 2.0 - MARGIN + 10.0;
    let scale = |r: f64| radius * ((r.max(10f64.powf(lo)).log10() - lo) / (hi - lo)).max(0.0);
    let mut svg = header(title);
    for decade in lo as i32..=hi as i32 {
        let r = scale(10f64.powi(decade));
        let _ = writeln!(svg, "<circle cx=\"{cx}\" cy=\"{cy}\" r=\"{r:.1}\" fill=\"none\" stroke=\"#ddd\"/>");
        let label = if decade >= 3 {
            format!("{} mm", 10f64.powi(decade - 3))
        } else {
            format!("{} µm", 10f64.powi(decade))
        };
        let _ = writeln!(
            svg,
            "<text x=\"{:.1}\" y=\"{:.1}\" fill=\"#888\">{label}</text>",
            cx + r + 2.0,
            cy - 2.0
        );
    }
    let rt = scale(tolerance_um);
    let _ = writeln!(svg, "<circle cx=\"{cx}\" cy=\"{cy}\" r=\"{rt:.1}\" fill=\"none\" stroke=\"black\" stroke-dasharray=\"4 3\"/>");
    let _ = writeln!(
        svg,
        "<text x=\"{cx}\" y=\"{}\" text-anchor=\"middle\">radius: log scale; dashed: tolerance</text>",
        HEIGHT - 14.0
    );
    for (i, s) in series.iter().enumerate() {
        let colour = COLOURS[i % COLOURS.len()];
        let to_px = |&(x, y): &(f64, f64)| {
            let r = x.hypot(y);
            let a = y.atan2(x);
            (cx + scale(r) * a.cos(), cy - scale(r) * a.sin())
        };
        let path: Vec<String> = s
            .points
            .iter()
            .map(|p| {
                let (x, y) = to_px(p);
                format!("{x:.1},{y:.1}")
            })
            .collect();
        let _ = writeln!(
            svg,
            "<polyline fill=\"none\" stroke=\"{colour}\" stroke-width=\"1.5\" points=\"{}\"/>",
            path.join(" ")
        );
        for p in &s.points {
            let (x, y) = to_px(p);
            let _ = writeln!(svg, "<circle cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"2.5\" fill=\"{colour}\"/>");
        }
    }
    legend(&mut svg, series);
    svg.push_str("</svg>\n");
    svg
}
