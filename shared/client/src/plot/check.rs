//! Checks of a rendered chart, for this crate's tests and, through the `chart-check`
//! feature, other crates' (the run record's charts): rendered with resvg (no system
//! package), no label overlapping another or leaving the canvas, the legend clear of the
//! data.

/// An axis-aligned box in px: left, top, right, bottom.
#[derive(Debug, Clone, Copy)]
pub struct Bounds(pub f64, pub f64, pub f64, pub f64);

impl Bounds {
    pub fn around((x, y): (f64, f64), half: f64) -> Self {
        Bounds(x - half, y - half, x + half, y + half)
    }

    pub fn intersects(&self, o: &Bounds) -> bool {
        self.0 < o.2 && o.0 < self.2 && self.1 < o.3 && o.1 < self.3
    }

    pub fn union(self, o: Bounds) -> Bounds {
        Bounds(self.0.min(o.0), self.1.min(o.1), self.2.max(o.2), self.3.max(o.3))
    }
}

pub fn attr<'a>(element: &'a str, name: &str) -> Option<&'a str> {
    let start = element.find(&format!(" {name}=\""))? + name.len() + 3;
    element[start..].split('"').next()
}

fn num(element: &str, name: &str) -> f64 {
    attr(element, name).and_then(|v| v.parse().ok()).unwrap_or_else(|| panic!("no {name} in {element}"))
}

/// Every label: its text and its box, from the font size and the characters (0.6 em
/// each, generous for a sans-serif; ascent 0.8 em, descent 0.2 em).
pub fn labels(svg: &str) -> Vec<(String, Bounds)> {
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
pub fn markers(svg: &str, role: &str) -> Vec<(String, String, (f64, f64))> {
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

/// Renders `svg` with resvg to
/// `<temp dir>/supervisor-plots/<name>.png`, kept there to look at, with the system's
/// fonts for the labels; checks the picture has the chart's size and is not blank.
pub fn render(svg: &str, name: &str) {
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
pub fn check_readable(svg: &str, name: &str) {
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
