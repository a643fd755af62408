use super::*;

/// An axis-aligned box in px: left, top, right, bottom.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Bounds(f64, f64, f64, f64);

impl Bounds {
    fn around((x, y): (f64, f64), half: f64) -> Self {
        Bounds(x - half, y - half, x + half, y + half)
    }

    fn intersects(&self, o: &Bounds) -> bool {
        self.0 < o.2 && o.0 < self.2 && self.1 < o.3 && o.1 < self.3
    }

    fn union(self, o: Bounds) -> Bounds {
        Bounds(self.0.min(o.0), self.1.min(o.1), self.2.max(o.2), self.3.max(o.3))
    }
}

fn attr<'a>(element: &'a str, name: &str) -> Option<&'a str> {
    let start = element.find(&format!(" {name}=\""))? + name.len() + 3;
    element[start..].split('"').next()
}

fn num(element: &str, name: &str) -> f64 {
    attr(element, name).and_then(|v| v.parse().ok()).unwrap_or_else(|| panic!("no {name} in {element}"))
}

/// Every label: its text and its box, from the font size and the characters (0.6 em
/// each, generous for a sans-serif; ascent 0.8 em, descent 0.2 em).
pub(crate) fn labels(svg: &str) -> Vec<(String, Bounds)> {
    let labels = svg.lines().filter(|l| l.starts_with("<text "));
    labels
        .map(|l| {
            let content = &l[l.find('>').unwrap() + 1..l.rfind("</text>").unwrap()];
            let content = content.replace("&lt;", "<").replace("&gt;", ">").replace("&amp;", "&");
            let (x, y, size) = (num(l, "x"), num(l, "y"), num(l, "font-size"));
            let w = content.chars().count() as f64 * 0.6 * size;
            let left = match attr(l, "text-anchor") {
                Some("middle") => x - w / 2.0,
                Some("end") => x - w,
                _ => x,
            };
            let bounds = match attr(l, "transform") {
                // The axis title, turned a quarter about its anchor (which is its middle).
                Some(_) => Bounds(x - 0.8 * size, y - w / 2.0, x + 0.2 * size, y + w / 2.0),
                None => Bounds(left, y - 0.8 * size, left + w, y + 0.2 * size),
            };
            (content, bounds)
        })
        .collect()
}

/// Every marker of `role` ("mark" on a chart, "key" in the legend): kind, colour, centre.
pub(crate) fn markers(svg: &str, role: &str) -> Vec<(String, String, (f64, f64))> {
    svg.lines()
        .filter_map(|l| {
            let kind = attr(l, "class")?.strip_prefix(role)?.strip_prefix(' ')?;
            let colour = attr(l, "stroke").or(attr(l, "fill"))?;
            let centre = match attr(l, "transform") {
                Some(t) => {
                    let (x, y) = t.strip_prefix("translate(")?.strip_suffix(')')?.split_once(',')?;
                    (x.parse().ok()?, y.parse().ok()?)
                }
                None => (num(l, "cx"), num(l, "cy")),
            };
            Some((kind.to_string(), colour.to_string(), centre))
        })
        .collect()
}

fn legend_bounds(svg: &str) -> Bounds {
    let start = svg.find("<g class=\"legend\">").expect("a legend");
    let group = &svg[start..start + svg[start..].find("</g>").unwrap()];
    let keys = markers(group, "key").into_iter().map(|m| Bounds::around(m.2, 6.0));
    labels(group).into_iter().map(|l| l.1).chain(keys).reduce(Bounds::union).expect("a legend with entries")
}

/// Renders `svg` with resvg (a dev-dependency: no system package) to
/// `<temp dir>/supervisor-plots/<name>.png`, kept there to look at, with the system's
/// fonts for the labels; checks the picture has the chart's size and is not blank.
pub(crate) fn render(svg: &str, name: &str) {
    let dir = std::env::temp_dir().join("supervisor-plots");
    std::fs::create_dir_all(&dir).unwrap();
    let (svg_path, png_path) = (dir.join(format!("{name}.svg")), dir.join(format!("{name}.png")));
    std::fs::write(&svg_path, svg).unwrap();
    let mut options = resvg::usvg::Options::default();
    let fonts = options.fontdb_mut();
    fonts.load_system_fonts();
    // The charts ask for `sans-serif`, which fontdb maps to Arial unless told otherwise.
    let sans = fonts
        .faces()
        .flat_map(|face| face.families.iter().map(|(family, _)| family.clone()))
        .find(|family| family.contains("Sans"))
        .unwrap_or_else(|| {
            panic!("no sans-serif font on this machine: the labels cannot be drawn (fonts-dejavu-core)")
        });
    fonts.set_sans_serif_family(sans);
    let tree = resvg::usvg::Tree::from_str(svg, &options)
        .unwrap_or_else(|e| panic!("{name}: not a valid SVG ({e}): {}", svg_path.display()));
    let size = tree.size().to_int_size();
    let mut pixmap = resvg::tiny_skia::Pixmap::new(size.width(), size.height()).expect("a canvas");
    resvg::render(&tree, resvg::tiny_skia::Transform::default(), &mut pixmap.as_mut());
    pixmap.save_png(&png_path).unwrap_or_else(|e| panic!("{}: {e}", png_path.display()));
    let root = svg.lines().next().unwrap();
    assert_eq!(
        (size.width() as f64, size.height() as f64),
        (num(root, "width"), num(root, "height")),
        "{name}: PNG size"
    );
    let inked = pixmap.pixels().iter().filter(|p| p.alpha() > 0).count();
    assert!(inked > pixmap.pixels().len() / 100, "{name}: the picture is blank ({inked} pixels drawn)");
}

/// What every chart must be: renderable, no two labels overlapping, all inside the
/// canvas, and the legend clear of every point.
pub(crate) fn check_readable(svg: &str, name: &str) {
    render(svg, name);
    let root = svg.lines().next().unwrap();
    let canvas = Bounds(0.0, 0.0, num(root, "width"), num(root, "height"));
    let labels = labels(svg);
    for (i, (a, ba)) in labels.iter().enumerate() {
        assert!(
            ba.0 >= canvas.0 && ba.1 >= canvas.1 && ba.2 <= canvas.2 && ba.3 <= canvas.3,
            "{name}: {a:?} {ba:?} leaves the canvas"
        );
        for (b, bb) in &labels[i + 1..] {
            assert!(!ba.intersects(bb), "{name}: labels {a:?} {ba:?} and {b:?} {bb:?} overlap");
        }
    }
    let legend = legend_bounds(svg);
    for (kind, _, centre) in markers(svg, "mark") {
        assert!(
            !legend.intersects(&Bounds::around(centre, 5.0)),
            "{name}: the legend covers a {kind} at {centre:?}"
        );
    }
}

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
