//! The report's figures, drawn once per backend so the PNG and the SVG show the same thing: the
//! drawing code is generic over plotters' backend, and each figure is rendered into memory and
//! then written atomically.

use super::stats::{GroupStats, Welch};
use crate::CliError;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use std::sync::OnceLock;

/// The font every label is drawn with, bundled so a figure needs no system fonts and looks the
/// same on every machine (DejaVu Sans; licence in assets/fonts/LICENSE).
const FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// Size of a samples-to-goal figure, in pixels (PNG) and user units (SVG).
pub const SAMPLES_SIZE: (u32, u32) = (900, 540);
/// Size of a Welch t-test matrix figure.
pub const WELCH_SIZE: (u32, u32) = (680, 620);
/// Size of a search-tree figure.
pub const TREE_SIZE: (u32, u32) = (900, 540);
/// A tree figure draws at most one point per (column, depth) over this many columns, so a tree of
/// a million nodes stays a figure of a few thousand marks (the same ones every time).
const TREE_COLUMNS: usize = 1800;

/// One bar of the samples figure: a configuration's summary and its trials.
pub struct Bar<'a> {
    /// Configuration name, the bar's label.
    pub algo: &'a str,
    /// The group's summary (the bar is the geometric mean).
    pub stats: &'a GroupStats,
    /// Each trial as (samples at cap, solved), in seed order.
    pub points: Vec<(f64, bool)>,
}

fn register_font() -> Result<(), CliError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| plotters::style::register_font("sans-serif", FontStyle::Normal, FONT).is_ok());
    if ok { Ok(()) } else { Err(CliError::Input("the bundled font does not load".into())) }
}

/// A figure that can draw itself on any plotters backend.
trait Figure {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String>;
}

/// Draws `fig` into `<stem>.svg` and `<stem>.png` of `size`, each rendered in memory and then
/// written atomically.
fn render(stem: &Path, size: (u32, u32), fig: &impl Figure) -> Result<(), CliError> {
    register_font()?;
    let fail = |what: &str, e: String| CliError::Input(format!("cannot draw '{}.{what}': {e}", stem.display()));
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        fig.draw(&root).map_err(|e| fail("svg", e))?;
        root.present().map_err(|e| fail("svg", e.to_string()))?;
    }
    let mut rgb = vec![0u8; size.0 as usize * size.1 as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area();
        fig.draw(&root).map_err(|e| fail("png", e))?;
        root.present().map_err(|e| fail("png", e.to_string()))?;
    }
    let png = encode_png(&rgb, size).map_err(|e| fail("png", e))?;
    crate::atomic::write_atomic(&stem.with_extension("svg"), svg.as_bytes())?;
    crate::atomic::write_atomic(&stem.with_extension("png"), &png)
}

/// PNG bytes of an RGB image (`w × h × 3` bytes, row-major).
pub(crate) fn encode_png(rgb: &[u8], (w, h): (u32, u32)) -> Result<Vec<u8>, String> {
    let mut out = Vec::new();
    let mut enc = png::Encoder::new(&mut out, w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut writer = enc.write_header().map_err(|e| e.to_string())?;
    writer.write_image_data(rgb).map_err(|e| e.to_string())?;
    writer.finish().map_err(|e| e.to_string())?;
    Ok(out)
}

/// Labels integer positions of a categorical axis with `names`, and nothing elsewhere.
fn category(names: &[&str], x: f64) -> String {
    let i = x.round();
    if (x - i).abs() > 1e-6 || i < 0.0 {
        return String::new();
    }
    names.get(i as usize).map_or(String::new(), |n| n.to_string())
}

/// The samples-to-goal figure of one task into `<stem>.png` / `.svg`: per configuration a bar at
/// the geometric mean on a log axis, error bars ×/÷ exp(SEM of ln samples), each trial as a point
/// (solved: a dot; unsolved: a red cross at its cap).
pub fn samples_figure(stem: &Path, title: &str, bars: &[Bar]) -> Result<(), CliError> {
    render(stem, SAMPLES_SIZE, &Samples { title, bars })
}

struct Samples<'a> {
    title: &'a str,
    bars: &'a [Bar<'a>],
}

impl Figure for Samples<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        draw_samples(root, self.title, self.bars)
    }
}

fn draw_samples<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, title: &str, bars: &[Bar]) -> Result<(), String> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(err)?;
    let values = bars.iter().flat_map(|b| b.points.iter().map(|p| p.0).chain([b.stats.geo_mean]));
    let (lo, hi) = values.fold((f64::INFINITY, 0.0f64), |(lo, hi), v| (lo.min(v), hi.max(v)));
    let (lo, hi) = (10f64.powf((lo / 2.0).max(1.0).log10().floor()), 10f64.powf((hi * 2.0).log10().ceil()));
    let k = bars.len();
    let names: Vec<&str> = bars.iter().map(|b| b.algo).collect();
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 20))
        .margin(14)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(-0.5..(k as f64 - 0.5), (lo..hi).log_scale())
        .map_err(err)?;
    let label = |x: &f64| category(&names, *x);
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(2 * k + 1)
        .x_label_formatter(&label)
        .y_desc("samples to goal (log)")
        .y_label_formatter(&|y| format!("{y:.0}"))
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(err)?;
    let bar_colour = RGBColor(158, 202, 225);
    for (i, b) in bars.iter().enumerate() {
        let x = i as f64;
        let g = b.stats.geo_mean;
        let spread = b.stats.ln_sem.exp();
        chart.draw_series([Rectangle::new([(x - 0.35, lo), (x + 0.35, g)], bar_colour.filled())]).map_err(err)?;
        chart.draw_series([Rectangle::new([(x - 0.35, lo), (x + 0.35, g)], BLACK.stroke_width(1))]).map_err(err)?;
        let (down, up) = (g / spread, g * spread);
        let whisker = [vec![(x, down), (x, up)], vec![(x - 0.1, down), (x + 0.1, down)], vec![(x - 0.1, up), (x + 0.1, up)]];
        chart.draw_series(whisker.into_iter().map(|p| PathElement::new(p, BLACK.stroke_width(2)))).map_err(err)?;
        let m = b.points.len().max(1) as f64;
        let at = |j: usize| x - 0.25 + 0.5 * (j as f64 + 0.5) / m;
        chart
            .draw_series(b.points.iter().enumerate().filter(|(_, p)| p.1).map(|(j, p)| Circle::new((at(j), p.0), 3, BLACK.filled())))
            .map_err(err)?;
        chart
            .draw_series(b.points.iter().enumerate().filter(|(_, p)| !p.1).map(|(j, p)| Cross::new((at(j), p.0), 5, RED.stroke_width(2))))
            .map_err(err)?;
    }
    root.draw(&Text::new(
        "bar: geometric mean, whiskers ×/÷ exp(SEM of ln samples); dot: solved trial; red cross: unsolved, at its cap",
        (80, SAMPLES_SIZE.1 as i32 - 18),
        ("sans-serif", 13),
    ))
    .map_err(err)?;
    Ok(())
}

/// A p-value as the figure and the report print it.
pub fn fmt_p(p: f64) -> String {
    if p < 0.001 { format!("{p:.1e}") } else { format!("{p:.3}") }
}

/// The Welch t-test matrix of one task into `<stem>.png` / `.svg`: cell (row i, column j) holds
/// the two-sided p-value of configuration i against j on ln samples, shaded by −log10 p.
pub fn welch_figure(stem: &Path, title: &str, names: &[&str], matrix: &[Vec<Option<Welch>>]) -> Result<(), CliError> {
    render(stem, WELCH_SIZE, &Matrix { title, names, matrix })
}

struct Matrix<'a> {
    title: &'a str,
    names: &'a [&'a str],
    matrix: &'a [Vec<Option<Welch>>],
}

impl Figure for Matrix<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        draw_welch(root, self.title, self.names, self.matrix)
    }
}

fn draw_welch<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    names: &[&str],
    matrix: &[Vec<Option<Welch>>],
) -> Result<(), String> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(err)?;
    let k = names.len();
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 20))
        .margin(14)
        .x_label_area_size(40)
        .y_label_area_size(120)
        .build_cartesian_2d(-0.5..(k as f64 - 0.5), -0.5..(k as f64 - 0.5))
        .map_err(err)?;
    // Row i is drawn at y = k − 1 − i so the first configuration is the top row, as in a table.
    let row_y = |i: usize| (k - 1 - i) as f64;
    let label = |x: &f64| category(names, *x);
    let row_label = |y: &f64| category(names, (k as f64 - 1.0) - *y);
    chart
        .configure_mesh()
        .disable_mesh()
        .x_labels(2 * k + 1)
        .y_labels(2 * k + 1)
        .x_label_formatter(&label)
        .y_label_formatter(&row_label)
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(err)?;
    for (i, row) in matrix.iter().enumerate() {
        for (j, cell) in row.iter().enumerate() {
            let (x, y) = (j as f64, row_y(i));
            let (fill, text, dark) = match cell {
                Some(w) if i != j => {
                    // Shade from white (p = 1) to deep blue (p ≤ 1e-4).
                    let s = (-w.p.max(1e-300).log10() / 4.0).clamp(0.0, 1.0);
                    let mix = |a: f64, b: f64| (a + (b - a) * s).round() as u8;
                    (RGBColor(mix(255.0, 8.0), mix(255.0, 48.0), mix(255.0, 107.0)), fmt_p(w.p), s > 0.55)
                }
                _ => (RGBColor(225, 225, 225), "—".to_string(), false),
            };
            chart.draw_series([Rectangle::new([(x - 0.5, y - 0.5), (x + 0.5, y + 0.5)], fill.filled())]).map_err(err)?;
            let colour = if dark { WHITE } else { BLACK };
            let style = TextStyle::from(("sans-serif", 16).into_font()).color(&colour).pos(plotters::style::text_anchor::Pos::new(
                plotters::style::text_anchor::HPos::Center,
                plotters::style::text_anchor::VPos::Center,
            ));
            chart.draw_series([Text::new(text, (x, y), style)]).map_err(err)?;
        }
    }
    root.draw(&Text::new(
        "two-sided Welch t-test p-values on ln samples (unsolved at the cap); — : undefined",
        (20, WELCH_SIZE.1 as i32 - 18),
        ("sans-serif", 13),
    ))
    .map_err(err)?;
    Ok(())
}

/// The search tree of a run (the paper's Fig. 4a) into `<stem>.png` / `.svg`: each node's depth
/// against its insertion order (its id), with the deepest node so far as a line; with `heights`
/// (one per node), each dot coloured by it from blue (lowest) to yellow (highest), with the range
/// in the legend.
pub fn tree_figure(stem: &Path, title: &str, depths: &[u32], heights: Option<&[f32]>) -> Result<(), CliError> {
    render(stem, TREE_SIZE, &TreeFig { title, depths, heights })
}

struct TreeFig<'a> {
    title: &'a str,
    depths: &'a [u32],
    heights: Option<&'a [f32]>,
}

impl Figure for TreeFig<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        draw_tree(root, self.title, self.depths, self.heights)
    }
}

/// A blue-to-yellow ramp through teal and green (readable on white, ordered in lightness) at
/// `t` in [0, 1].
fn ramp(t: f64) -> RGBColor {
    const STOPS: [(f64, f64, f64); 4] = [(33.0, 102.0, 172.0), (32.0, 160.0, 160.0), (90.0, 180.0, 60.0), (235.0, 200.0, 20.0)];
    let t = if t.is_finite() { t.clamp(0.0, 1.0) } else { 0.0 } * (STOPS.len() - 1) as f64;
    let i = (t.floor() as usize).min(STOPS.len() - 2);
    let f = t - i as f64;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    let mix = |x: f64, y: f64| (x + (y - x) * f).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// The marks of a tree figure: (insertion index, depth) with at most one per column and depth.
fn tree_marks(depths: &[u32]) -> Vec<(usize, u32)> {
    let per_column = depths.len().div_ceil(TREE_COLUMNS).max(1);
    let mut seen = std::collections::BTreeSet::new();
    depths.iter().enumerate().filter(|(i, d)| seen.insert((i / per_column, **d))).map(|(i, d)| (i, *d)).collect()
}

fn draw_tree<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    depths: &[u32],
    heights: Option<&[f32]>,
) -> Result<(), String> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(err)?;
    let n = depths.len().max(1) as f64;
    let top = depths.iter().copied().max().unwrap_or(0) as f64 + 1.0;
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 20))
        .margin(14)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..n, 0.0..top)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("node (insertion order)")
        .y_desc("depth")
        .x_label_formatter(&|x| format!("{x:.0}"))
        .y_label_formatter(&|y| format!("{y:.0}"))
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(err)?;
    let dot = RGBColor(33, 102, 172);
    let finite = |h: &&f32| h.is_finite();
    let lo = heights.map_or(0.0, |h| h.iter().filter(finite).fold(f32::INFINITY, |a, &b| a.min(b)));
    let hi = heights.map_or(0.0, |h| h.iter().filter(finite).fold(f32::NEG_INFINITY, |a, &b| a.max(b)));
    let colour = |i: usize| match heights.and_then(|h| h.get(i)) {
        Some(&h) if hi > lo => ramp(f64::from((h - lo) / (hi - lo))),
        _ => dot,
    };
    chart
        .draw_series(tree_marks(depths).into_iter().map(|(i, d)| Circle::new((i as f64, d as f64), 2, colour(i).filled())))
        .map_err(err)?;
    if heights.is_some() && hi >= lo {
        // The legend: the two ends of the colour ramp.
        for (t, label) in [(0.0, format!("lowest {lo:.2} m")), (1.0, format!("highest {hi:.2} m"))] {
            chart
                .draw_series([Circle::new((0.0, top), 0, ramp(t).filled())])
                .map_err(err)?
                .label(label)
                .legend(move |(x, y)| Circle::new((x, y), 4, ramp(t).filled()));
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .draw()
            .map_err(err)?;
    }
    let mut deepest = 0;
    let mut front = Vec::new();
    for (i, &d) in depths.iter().enumerate() {
        if d > deepest || i == 0 {
            // A step, not a slope: the depth reached holds until a deeper node is inserted.
            if i > 0 {
                front.push((i as f64, deepest as f64));
            }
            deepest = d;
            front.push((i as f64, d as f64));
        }
    }
    front.push((n, deepest as f64));
    chart.draw_series([PathElement::new(front, RED.stroke_width(2))]).map_err(err)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn categorical_labels_sit_on_integers_only() {
        let names = ["a", "b"];
        assert_eq!(category(&names, 1.0), "b");
        assert_eq!(category(&names, 0.5), "");
        assert_eq!(category(&names, 2.0), "");
        assert_eq!(category(&names, -1.0), "");
        assert_eq!((fmt_p(0.04567), fmt_p(0.00012)), ("0.046".to_string(), "1.2e-4".to_string()));
    }

    #[test]
    fn tree_marks_keep_one_point_per_column_and_depth() {
        assert_eq!(tree_marks(&[0, 1, 1, 2]), [(0, 0), (1, 1), (2, 1), (3, 2)], "small trees keep every node");
        let big: Vec<u32> = (0..TREE_COLUMNS * 10).map(|i| (i % 3) as u32).collect();
        let marks = tree_marks(&big);
        assert_eq!(marks.len(), TREE_COLUMNS * 3);
        assert_eq!(&marks[..6], [(0, 0), (1, 1), (2, 2), (10, 1), (11, 2), (12, 0)], "the first node of each depth in a column of 10");
    }
}
