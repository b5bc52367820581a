//! Drawing primitives on plotters: grids of line panels and of bar panels, written as PNG. They take
//! prepared data and only draw. Text uses DejaVu Sans embedded in the binary (no fontconfig).

use std::path::Path;
use std::sync::Once;

use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::FontStyle;

use crate::results::files::OutputError;

static FONT_REGULAR: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
static FONT_BOLD: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans-Bold.ttf");
static REGISTER: Once = Once::new();

/// Registers the embedded font under the family name plotters' default styles look up.
pub fn register_fonts() {
    REGISTER.call_once(|| {
        // The font bytes are part of the binary and known to parse.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT_REGULAR);
        let _ = plotters::style::register_font("sans-serif", FontStyle::Bold, FONT_BOLD);
    });
}

/// Colours for successive controllers (Tableau 10), command in black.
pub const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
];

pub fn color(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// Line style of a series.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LineStyle {
    Solid,
    Dashed,
}

/// One line in a panel.
#[derive(Debug, Clone)]
pub struct Series {
    pub label: String,
    pub color: RGBColor,
    pub style: LineStyle,
    pub width: u32,
    pub points: Vec<(f64, f64)>,
}

/// A filled band between two curves sampled at the same x.
#[derive(Debug, Clone)]
pub struct Band {
    pub label: String,
    pub color: RGBColor,
    /// Fill opacity in (0, 1].
    pub opacity: f64,
    /// (x, low, high)
    pub points: Vec<(f64, f64, f64)>,
}

/// Marker of a point set.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Marker {
    Dot,
    Cross,
    /// A point beyond the axis, drawn on its edge.
    Triangle,
}

/// Scattered points.
#[derive(Debug, Clone)]
pub struct PointSet {
    pub label: String,
    pub color: RGBColor,
    pub marker: Marker,
    pub size: u32,
    pub points: Vec<(f64, f64)>,
}

/// Points with vertical confidence intervals, joined by a line.
#[derive(Debug, Clone)]
pub struct ErrorBars {
    pub label: String,
    pub color: RGBColor,
    /// (x, estimate, low, high)
    pub points: Vec<(f64, f64, f64, f64)>,
}

/// One panel sharing x and y axes: bands (drawn first), lines, points and error bars.
#[derive(Debug, Clone, Default)]
pub struct LinePanel {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    pub bands: Vec<Band>,
    pub points: Vec<PointSet>,
    pub error_bars: Vec<ErrorBars>,
    /// Draw the line y = x (paired comparisons).
    pub diagonal: bool,
    /// Fixed axis ranges instead of the data's.
    pub x_range: Option<(f64, f64)>,
    pub y_range: Option<(f64, f64)>,
    /// Put the legend in the lower right, where rising curves (ECDFs) leave room.
    pub legend_lower_right: bool,
}

/// One panel of box plots by category.
#[derive(Debug, Clone)]
pub struct BoxPanel {
    pub title: String,
    pub y_label: String,
    /// (label, colour, [whisker low, q1, median, q3, whisker high]); a box with a NaN is skipped,
    /// +inf (diverged runs counted as worst) reaches the top edge with an arrow.
    pub boxes: Vec<(String, RGBColor, [f64; 5])>,
}

/// One panel of labelled bars.
#[derive(Debug, Clone, Default)]
pub struct BarPanel {
    pub title: String,
    pub y_label: String,
    /// (category label, value, colour); NaN values are drawn as "n/a".
    pub bars: Vec<(String, f64, RGBColor)>,
    /// Said in the panel instead of bars when there are none (why there is nothing to show).
    pub note: Option<String>,
}

/// Figure size in pixels for a grid of `rows` x `cols` panels.
fn figure_size(rows: usize, cols: usize) -> (u32, u32) {
    (cols as u32 * 800, rows as u32 * 460 + 70)
}

/// Draws into memory and writes an 8-bit palette PNG atomically (like every output).
fn draw_png(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>) -> Result<(), String>,
) -> Result<(), OutputError> {
    draw_png_as(path, size, false, draw)
}

/// Draws into memory and writes a PNG atomically: 8-bit palette, or RGB when `true_colour` (a
/// figure whose small areas of colour a 256-colour palette would shift to another hue).
fn draw_png_as(
    path: &Path,
    size: (u32, u32),
    true_colour: bool,
    draw: impl FnOnce(&DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>) -> Result<(), String>,
) -> Result<(), OutputError> {
    register_fonts();
    let mut rgb = vec![0u8; size.0 as usize * size.1 as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area();
        root.fill(&WHITE)
            .map_err(|e| e.to_string())
            .and_then(|_| draw(&root))
            .and_then(|_| root.present().map_err(|e| e.to_string()))
            .map_err(|message| OutputError::format(path, message))?;
    }
    let encoded = if true_colour {
        rgb_png(&rgb, size)
    } else {
        palette_png(&rgb, size)
    };
    let bytes = encoded.map_err(|e| OutputError::format(path, e.to_string()))?;
    crate::results::files::write_bytes_atomic(path, &bytes)
}

/// An RGB image as an 8-bit palette PNG. A plot has few colours: background, grid, text, a
/// colour per series and their anti-aliased blends. At most 256 of them: the palette is exact.
/// More: the 256 that cover most pixels are kept exactly and every other colour is drawn as the
/// nearest of them (a blend pixel shifts by a shade, a series colour never changes). Counted and
/// mapped once per distinct colour, in a fixed order, so the bytes depend on the pixels alone.
fn palette_png(rgb: &[u8], (w, h): (u32, u32)) -> Result<Vec<u8>, png::EncodingError> {
    let pixels = || rgb.chunks_exact(3).map(|p| u32::from_be_bytes([0, p[0], p[1], p[2]]));
    // Runs of one colour are most of a plot: look a colour up only where it changes.
    let mut counts: std::collections::HashMap<u32, u64> = std::collections::HashMap::new();
    let mut run: Option<(u32, u64)> = None;
    for p in pixels() {
        match &mut run {
            Some((c, n)) if *c == p => *n += 1,
            _ => {
                if let Some((c, n)) = run {
                    *counts.entry(c).or_default() += n;
                }
                run = Some((p, 1));
            }
        }
    }
    if let Some((c, n)) = run {
        *counts.entry(c).or_default() += n;
    }
    let mut by_count: Vec<(u32, u64)> = counts.into_iter().collect();
    by_count.sort_unstable_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
    let kept = by_count.len().min(256);
    let channels = |c: u32| [(c >> 16) as u8, (c >> 8) as u8, c as u8];
    let mut index: std::collections::HashMap<u32, u8> = by_count[..kept]
        .iter()
        .enumerate()
        .map(|(i, &(c, _))| (c, i as u8))
        .collect();
    for &(c, _) in &by_count[kept..] {
        let [r, g, b] = channels(c);
        let nearest = by_count[..kept]
            .iter()
            .enumerate()
            .min_by_key(|(_, (k, _))| {
                let [kr, kg, kb] = channels(*k);
                let d = |a: u8, b: u8| (a as i32 - b as i32).pow(2);
                d(r, kr) + d(g, kg) + d(b, kb)
            })
            .map(|(i, _)| i as u8)
            .expect("a kept colour");
        index.insert(c, nearest);
    }
    let palette: Vec<u8> = by_count[..kept].iter().flat_map(|&(c, _)| channels(c)).collect();
    let mut last = (u32::MAX, 0u8);
    let indices: Vec<u8> = pixels()
        .map(|p| {
            if p != last.0 {
                last = (p, index[&p]);
            }
            last.1
        })
        .collect();
    let mut out = Vec::new();
    {
        let mut encoder = png::Encoder::new(&mut out, w, h);
        encoder.set_color(png::ColorType::Indexed);
        encoder.set_depth(png::BitDepth::Eight);
        encoder.set_palette(palette);
        encoder.set_compression(png::Compression::Default);
        encoder.set_filter(png::FilterType::NoFilter);
        let mut writer = encoder.write_header()?;
        writer.write_image_data(&indices)?;
    }
    Ok(out)
}

/// An RGB image as a true-colour PNG.
fn rgb_png(rgb: &[u8], (w, h): (u32, u32)) -> Result<Vec<u8>, png::EncodingError> {
    let mut out = Vec::new();
    {
        let mut encoder = png::Encoder::new(&mut out, w, h);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        encoder.set_compression(png::Compression::Best);
        encoder.set_filter(png::FilterType::Sub);
        let mut writer = encoder.write_header()?;
        writer.write_image_data(rgb)?;
    }
    Ok(out)
}

fn finite_range(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    (lo <= hi).then_some((lo, hi))
}

/// Pads a range by 5% (and makes a degenerate range visible).
pub fn padded(lo: f64, hi: f64) -> (f64, f64) {
    let span = hi - lo;
    if span <= 1e-12 * hi.abs().max(1.0) {
        let d = if lo.abs() > 0.0 { lo.abs() * 0.1 } else { 1.0 };
        (lo - d, hi + d)
    } else {
        (lo - 0.05 * span, hi + 0.05 * span)
    }
}

/// Tick label with enough decimals to tell the ticks of an axis of this span apart (trailing
/// zeros dropped, so ticks read 0, 2.5, 5, 7.5).
pub fn tick_label(v: f64, span: f64) -> String {
    let step = (span / 10.0).abs().max(1e-12);
    let decimals = (1.0 - step.log10().floor()).clamp(0.0, 8.0) as usize;
    let mut s = format!("{v:.decimals$}");
    if s.contains('.') {
        s = s.trim_end_matches('0').trim_end_matches('.').to_string();
    }
    if s == "-0" { "0".to_string() } else { s }
}

/// A figure of line panels in a grid with `cols` columns and a figure title.
pub fn line_grid(path: &Path, title: &str, panels: &[LinePanel], cols: usize) -> Result<(), OutputError> {
    let cols = cols.max(1);
    let rows = panels.len().div_ceil(cols);
    draw_png(path, figure_size(rows, cols), |root| {
        let (top, body) = root.split_vertically(60);
        top.titled(title, ("sans-serif", 30).into_font().style(FontStyle::Bold))
            .map_err(|e| e.to_string())?;
        let areas = body.split_evenly((rows, cols));
        for (panel, area) in panels.iter().zip(areas.iter()) {
            draw_line_panel(area, panel)?;
        }
        Ok(())
    })
}

/// The chart of one line panel on its drawing area.
type Chart<'a, 'b> = ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

fn draw_line_panel(
    area: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
    panel: &LinePanel,
) -> Result<(), String> {
    let (x0, x1, y0, y1) = line_panel_ranges(panel);
    let mut chart = ChartBuilder::on(area)
        .margin(14)
        .caption(&panel.title, ("sans-serif", 24))
        .x_label_area_size(48)
        .y_label_area_size(78)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| e.to_string())?;
    let (xspan, yspan) = (x1 - x0, y1 - y0);
    chart
        .configure_mesh()
        .x_desc(&panel.x_label)
        .y_desc(&panel.y_label)
        .axis_desc_style(("sans-serif", 20))
        .label_style(("sans-serif", 17))
        .x_label_formatter(&|v| tick_label(*v, xspan))
        .y_label_formatter(&|v| tick_label(*v, yspan))
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(210, 210, 210))
        .draw()
        .map_err(|e| e.to_string())?;
    let clip_y = |y: f64| y.clamp(y0, y1);
    draw_bands(&mut chart, &panel.bands, &clip_y)?;
    if panel.diagonal {
        draw_diagonal(&mut chart, x0, x1)?;
    }
    draw_point_sets(&mut chart, &panel.points)?;
    draw_series(&mut chart, &panel.series)?;
    draw_error_bars(&mut chart, &panel.error_bars, &clip_y)?;
    let has_legend =
        !(panel.series.is_empty() && panel.bands.is_empty() && panel.points.is_empty() && panel.error_bars.is_empty());
    if has_legend {
        let (w, h) = chart.plotting_area().dim_in_pixel();
        let corner = legend_corner(panel, (x0, x1, y0, y1), (w as f64, h as f64));
        chart
            .configure_series_labels()
            .position(corner)
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(180, 180, 180))
            .label_font(("sans-serif", 17))
            .draw()
            .map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// The corner (or middle of a side) of the plotting area whose legend box covers the fewest drawn points (vertices
/// and segment midpoints of lines, band edges and fills, markers, error bars), so the legend
/// hides as little data as possible; ties go to the panel's preferred corner (upper right, or
/// lower right for rising curves). The box is estimated from the labels: `size` is the plotting
/// area in pixels, at the legend's 17 px font.
fn legend_corner(panel: &LinePanel, (x0, x1, y0, y1): (f64, f64, f64, f64), size: (f64, f64)) -> SeriesLabelPosition {
    let labels: Vec<&str> = panel
        .bands
        .iter()
        .map(|b| b.label.as_str())
        .chain(panel.series.iter().map(|s| s.label.as_str()))
        .chain(panel.points.iter().map(|p| p.label.as_str()))
        .chain(panel.error_bars.iter().map(|e| e.label.as_str()))
        .collect();
    let longest = labels.iter().map(|l| l.chars().count()).max().unwrap_or(0) as f64;
    // Label width at about 9 px a character, plus the sample, padding and margin.
    let (bw, bh) = (
        ((longest * 9.0 + 60.0) / size.0).min(1.0),
        ((labels.len() as f64 * 24.0 + 16.0) / size.1).min(1.0),
    );
    // Every drawn point in plotting-area fractions (0..1 from the left and from the bottom).
    let mut at: Vec<(f64, f64, f64)> = Vec::new();
    let mut weight = 1.0;
    let mut add = |x: f64, y: f64, w: f64| {
        if x.is_finite() && y.is_finite() {
            at.push(((x - x0) / (x1 - x0), (y.clamp(y0, y1) - y0) / (y1 - y0), w));
        }
    };
    for s in &panel.series {
        for (i, &(x, y)) in s.points.iter().enumerate() {
            add(x, y, weight);
            if let Some(&(xn, yn)) = s.points.get(i + 1) {
                add(0.5 * (x + xn), 0.5 * (y + yn), weight);
            }
        }
    }
    for b in &panel.bands {
        for &(x, lo, hi) in &b.points {
            add(x, lo, weight);
            add(x, hi, weight);
            add(x, 0.5 * (lo + hi), weight);
        }
    }
    // A marker set weighs as much as the largest one, however few its points: the 3 diverged
    // vehicles among 2 000 are what a reader looks for, not a detail to cover.
    let largest = panel.points.iter().map(|p| p.points.len()).max().unwrap_or(1).max(1);
    for p in &panel.points {
        weight = largest as f64 / p.points.len().max(1) as f64;
        for &(x, y) in &p.points {
            add(x, y, weight);
        }
    }
    weight = 1.0;
    for e in &panel.error_bars {
        for &(x, est, lo, hi) in &e.points {
            add(x, est, weight);
            // Along the whole bar, not only its ends: a long interval crossing the box is hidden too.
            for k in 0..=8 {
                add(x, lo + (hi - lo) * k as f64 / 8.0, weight);
            }
        }
    }
    // Vertical place of a candidate box: 1 top, 0 middle, -1 bottom.
    let covered = |left: bool, place: i8| {
        at.iter()
            .filter(|(u, v, _)| {
                let in_x = if left { *u <= bw } else { *u >= 1.0 - bw };
                let in_y = match place {
                    1 => *v >= 1.0 - bh,
                    -1 => *v <= bh,
                    _ => (*v - 0.5).abs() <= 0.5 * bh,
                };
                in_x && in_y
            })
            .map(|(_, _, w)| w)
            .sum::<f64>()
    };
    use SeriesLabelPosition::*;
    let first = if panel.legend_lower_right {
        (LowerRight, false, -1)
    } else {
        (UpperRight, false, 1)
    };
    let others = [
        (UpperRight, false, 1),
        (UpperLeft, true, 1),
        (LowerRight, false, -1),
        (LowerLeft, true, -1),
        (MiddleRight, false, 0),
        (MiddleLeft, true, 0),
    ];
    let mut best = (f64::INFINITY, UpperRight);
    for (corner, left, place) in std::iter::once(first).chain(others) {
        let n = covered(left, place);
        if n < best.0 {
            best = (n, corner);
        }
    }
    best.1
}

/// The axes of a line panel, (x0, x1, y0, y1): the data's finite range (padded, but a time series
/// keeps its exact x range), one square range for a diagonal, or the panel's own ranges.
fn line_panel_ranges(panel: &LinePanel) -> (f64, f64, f64, f64) {
    let xs_all = panel
        .series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.0))
        .chain(panel.bands.iter().flat_map(|b| b.points.iter().map(|p| p.0)))
        .chain(panel.points.iter().flat_map(|s| s.points.iter().map(|p| p.0)))
        .chain(panel.error_bars.iter().flat_map(|s| s.points.iter().map(|p| p.0)));
    let ys_all = panel
        .series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.1))
        .chain(
            panel
                .bands
                .iter()
                .flat_map(|b| b.points.iter().flat_map(|p| [p.1, p.2])),
        )
        .chain(panel.points.iter().flat_map(|s| s.points.iter().map(|p| p.1)))
        .chain(
            panel
                .error_bars
                .iter()
                .flat_map(|s| s.points.iter().flat_map(|p| [p.2, p.3])),
        );
    let xs = finite_range(xs_all).unwrap_or((0.0, 1.0));
    let ys = finite_range(ys_all).unwrap_or((0.0, 1.0));
    // Time series use their exact x range; scatters get the same margin as y.
    let scatter = !panel.points.is_empty() && panel.series.is_empty();
    let (mut x0, mut x1) = if xs.1 > xs.0 && !scatter {
        xs
    } else {
        padded(xs.0, xs.1)
    };
    let (mut y0, mut y1) = padded(ys.0, ys.1);
    if panel.diagonal {
        // The same range on both axes so y = x is the diagonal.
        let (lo, hi) = (x0.min(y0), x1.max(y1));
        (x0, x1, y0, y1) = (lo, hi, lo, hi);
    }
    if let Some(r) = panel.x_range {
        (x0, x1) = r;
    }
    if let Some(r) = panel.y_range {
        (y0, y1) = r;
    }
    (x0, x1, y0, y1)
}

fn draw_bands(chart: &mut Chart<'_, '_>, bands: &[Band], clip_y: &dyn Fn(f64) -> f64) -> Result<(), String> {
    for b in bands {
        let pts: Vec<&(f64, f64, f64)> = b
            .points
            .iter()
            .filter(|p| p.0.is_finite() && p.1.is_finite() && p.2.is_finite())
            .collect();
        if pts.len() < 2 {
            continue;
        }
        let mut poly: Vec<(f64, f64)> = pts.iter().map(|p| (p.0, clip_y(p.2))).collect();
        poly.extend(pts.iter().rev().map(|p| (p.0, clip_y(p.1))));
        let color = b.color.mix(b.opacity);
        let legend_color = b.color.mix(b.opacity);
        chart
            .draw_series(std::iter::once(Polygon::new(poly, color.filled())))
            .map_err(|e| e.to_string())?
            .label(&b.label)
            .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 24, y + 6)], legend_color.filled()));
    }
    Ok(())
}

fn draw_diagonal(chart: &mut Chart<'_, '_>, x0: f64, x1: f64) -> Result<(), String> {
    let style = ShapeStyle {
        color: RGBColor(120, 120, 120).to_rgba(),
        filled: false,
        stroke_width: 1,
    };
    chart
        .draw_series(DashedLineSeries::new(vec![(x0, x0), (x1, x1)], 6, 4, style))
        .map_err(|e| e.to_string())?
        .label("y = x")
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], style));
    Ok(())
}

fn draw_point_sets(chart: &mut Chart<'_, '_>, sets: &[PointSet]) -> Result<(), String> {
    for p in sets.iter().filter(|p| !p.points.is_empty()) {
        let color = p.color;
        let size = p.size;
        let pts = p.points.iter().copied().filter(|q| q.0.is_finite() && q.1.is_finite());
        let cross = ShapeStyle {
            color: color.to_rgba(),
            filled: false,
            stroke_width: 2,
        };
        match p.marker {
            Marker::Dot => {
                chart
                    .draw_series(pts.map(|q| Circle::new(q, size, color.mix(0.55).filled())))
                    .map_err(|e| e.to_string())?
                    .label(&p.label)
                    .legend(move |(x, y)| Circle::new((x + 12, y), 5, color.filled()));
            }
            Marker::Cross => {
                chart
                    .draw_series(pts.map(|q| Cross::new(q, size + 1, cross)))
                    .map_err(|e| e.to_string())?
                    .label(&p.label)
                    .legend(move |(x, y)| Cross::new((x + 12, y), 6, cross));
            }
            Marker::Triangle => {
                chart
                    .draw_series(pts.map(|q| TriangleMarker::new(q, size + 2, color.filled())))
                    .map_err(|e| e.to_string())?
                    .label(&p.label)
                    .legend(move |(x, y)| TriangleMarker::new((x + 12, y), 6, color.filled()));
            }
        }
    }
    Ok(())
}

fn draw_series<'a>(chart: &mut Chart<'a, 'a>, series: &[Series]) -> Result<(), String> {
    for s in series {
        let style = ShapeStyle {
            color: s.color.to_rgba(),
            filled: false,
            stroke_width: s.width,
        };
        let pts = s.points.iter().copied().filter(|p| p.0.is_finite() && p.1.is_finite());
        let legend_color = s.color;
        let legend_width = s.width;
        let anno = match s.style {
            // Wide polylines in plotters are polygons with miter joins, which spike far outside the
            // panel at sharp turns (chattering signals); drawing segments separately avoids joins.
            LineStyle::Solid if s.width > 1 => {
                let pts: Vec<(f64, f64)> = pts.collect();
                chart
                    .draw_series(pts.windows(2).map(|w| PathElement::new(vec![w[0], w[1]], style)))
                    .map_err(|e| e.to_string())?
            }
            LineStyle::Solid => chart
                .draw_series(LineSeries::new(pts, style))
                .map_err(|e| e.to_string())?,
            LineStyle::Dashed => chart
                .draw_series(DashedLineSeries::new(pts, 8, 5, style))
                .map_err(|e| e.to_string())?,
        };
        // The legend sample shows the dash, so a dashed series is not mistaken for its solid twin.
        let (gap_start, gap_end) = match s.style {
            LineStyle::Solid => (12, 12),
            LineStyle::Dashed => (9, 15),
        };
        anno.label(&s.label).legend(move |(x, y)| {
            let legend_style = ShapeStyle {
                color: legend_color.to_rgba(),
                filled: false,
                stroke_width: legend_width.max(2),
            };
            EmptyElement::at((x, y))
                + PathElement::new(vec![(0, 0), (gap_start, 0)], legend_style)
                + PathElement::new(vec![(gap_end, 0), (24, 0)], legend_style)
        });
    }
    Ok(())
}

fn draw_error_bars(chart: &mut Chart<'_, '_>, bars: &[ErrorBars], clip_y: &dyn Fn(f64) -> f64) -> Result<(), String> {
    for e in bars {
        let style = ShapeStyle {
            color: e.color.to_rgba(),
            filled: false,
            stroke_width: 2,
        };
        let pts: Vec<(f64, f64, f64, f64)> = e
            .points
            .iter()
            .copied()
            .filter(|p| p.0.is_finite() && p.1.is_finite())
            .collect();
        chart
            .draw_series(
                pts.iter()
                    .map(|p| ErrorBar::new_vertical(p.0, clip_y(p.2), p.1, clip_y(p.3), style, 8)),
            )
            .map_err(|e| e.to_string())?;
        let legend_color = e.color;
        chart
            .draw_series(LineSeries::new(pts.iter().map(|p| (p.0, p.1)), style))
            .map_err(|e| e.to_string())?
            .label(&e.label)
            .legend(move |(x, y)| {
                PathElement::new(
                    vec![(x, y), (x + 24, y)],
                    ShapeStyle {
                        color: legend_color.to_rgba(),
                        filled: false,
                        stroke_width: 2,
                    },
                )
            });
    }
    Ok(())
}

/// A figure of box-plot panels.
pub fn box_grid(path: &Path, title: &str, panels: &[BoxPanel], cols: usize) -> Result<(), OutputError> {
    let cols = cols.max(1);
    let rows = panels.len().div_ceil(cols);
    draw_png(path, figure_size(rows, cols), |root| {
        let (top, body) = root.split_vertically(60);
        top.titled(title, ("sans-serif", 30).into_font().style(FontStyle::Bold))
            .map_err(|e| e.to_string())?;
        for (panel, area) in panels.iter().zip(body.split_evenly((rows, cols)).iter()) {
            draw_box_panel(area, panel)?;
        }
        Ok(())
    })
}

fn draw_box_panel(
    area: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
    panel: &BoxPanel,
) -> Result<(), String> {
    let n = panel.boxes.len().max(1);
    let (lo, hi) = finite_range(panel.boxes.iter().flat_map(|b| b.2)).unwrap_or((0.0, 1.0));
    let (y0, mut y1) = padded(lo, hi);
    let reaches_infinity = panel.boxes.iter().any(|b| b.2.contains(&f64::INFINITY));
    if reaches_infinity {
        // Room above the finite values for what diverged runs put at +inf.
        y1 += 0.12 * (y1 - y0);
    }
    let mut chart = ChartBuilder::on(area)
        .margin(14)
        .caption(&panel.title, ("sans-serif", 22))
        .x_label_area_size(44)
        .y_label_area_size(78)
        .build_cartesian_2d(0f64..n as f64, y0..y1)
        .map_err(|e| e.to_string())?;
    let labels: Vec<String> = panel.boxes.iter().map(|b| b.0.clone()).collect();
    let span = y1 - y0;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(n * 2 + 1)
        .x_label_formatter(&|v| {
            let i = v.floor() as usize;
            if (v - v.floor() - 0.5).abs() < 0.26 && i < labels.len() {
                labels[i].clone()
            } else {
                String::new()
            }
        })
        .y_desc(&panel.y_label)
        .y_label_formatter(&|v| tick_label(*v, span))
        .axis_desc_style(("sans-serif", 18))
        .label_style(("sans-serif", if n > 4 { 13 } else { 16 }))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(|e| e.to_string())?;
    for (i, (_, color, q)) in panel.boxes.iter().enumerate() {
        if q.iter().any(|v| v.is_nan()) {
            continue;
        }
        let q = q.map(|v| v.min(y1));
        let (x0, x1, xm) = (i as f64 + 0.25, i as f64 + 0.75, i as f64 + 0.5);
        let line = ShapeStyle {
            color: color.to_rgba(),
            filled: false,
            stroke_width: 2,
        };
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(x0, q[1]), (x1, q[3])],
                color.mix(0.35).filled(),
            )))
            .map_err(|e| e.to_string())?;
        chart
            .draw_series(std::iter::once(Rectangle::new([(x0, q[1]), (x1, q[3])], line)))
            .map_err(|e| e.to_string())?;
        for seg in [
            vec![(x0, q[2]), (x1, q[2])],
            vec![(xm, q[0]), (xm, q[1])],
            vec![(xm, q[3]), (xm, q[4])],
            vec![(xm - 0.1, q[0]), (xm + 0.1, q[0])],
            vec![(xm - 0.1, q[4]), (xm + 0.1, q[4])],
        ] {
            chart
                .draw_series(std::iter::once(PathElement::new(seg, line)))
                .map_err(|e| e.to_string())?;
        }
        if q[4] >= y1 {
            // Beyond the axis: diverged runs counted as +inf.
            chart
                .draw_series(std::iter::once(TriangleMarker::new((xm, y1), 8, DIVERGED_RED.filled())))
                .map_err(|e| e.to_string())?;
        }
    }
    Ok(())
}

/// The colour of what diverged.
pub const DIVERGED_RED: RGBColor = RGBColor(214, 39, 40);

/// A figure of bar panels (one bar per category, value printed above it).
pub fn bar_grid(path: &Path, title: &str, panels: &[BarPanel], cols: usize) -> Result<(), OutputError> {
    let cols = cols.max(1);
    let rows = panels.len().div_ceil(cols);
    draw_png(path, figure_size(rows, cols), |root| {
        let (top, body) = root.split_vertically(60);
        top.titled(title, ("sans-serif", 30).into_font().style(FontStyle::Bold))
            .map_err(|e| e.to_string())?;
        for (panel, area) in panels.iter().zip(body.split_evenly((rows, cols)).iter()) {
            draw_bar_panel(area, panel)?;
        }
        Ok(())
    })
}

fn draw_bar_panel(
    area: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
    panel: &BarPanel,
) -> Result<(), String> {
    let n = panel.bars.len().max(1);
    let max = panel
        .bars
        .iter()
        .map(|b| b.1)
        .filter(|v| v.is_finite())
        .fold(0.0f64, f64::max);
    let top = if max > 0.0 { max * 1.22 } else { 1.0 };
    let mut chart = ChartBuilder::on(area)
        .margin(14)
        .caption(&panel.title, ("sans-serif", 24))
        .x_label_area_size(44)
        .y_label_area_size(78)
        .build_cartesian_2d(0f64..n as f64, 0f64..top)
        .map_err(|e| e.to_string())?;
    let labels: Vec<String> = panel.bars.iter().map(|b| b.0.clone()).collect();
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(n * 2 + 1)
        .x_label_formatter(&|v| {
            let i = v.floor() as usize;
            if (v - v.floor() - 0.5).abs() < 0.26 && i < labels.len() {
                labels[i].clone()
            } else {
                String::new()
            }
        })
        .y_desc(&panel.y_label)
        .y_label_formatter(&|v| tick_label(*v, top))
        .axis_desc_style(("sans-serif", 20))
        .label_style(("sans-serif", 17))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(|e| e.to_string())?;
    for (i, (_, v, c)) in panel.bars.iter().enumerate() {
        let x0 = i as f64 + 0.18;
        let x1 = i as f64 + 0.82;
        if v.is_finite() {
            chart
                .draw_series(std::iter::once(Rectangle::new([(x0, 0.0), (x1, *v)], c.filled())))
                .map_err(|e| e.to_string())?;
        }
        let text = if v.is_finite() {
            crate::results::format::sig3(*v)
        } else {
            "n/a".to_string()
        };
        let y = if v.is_finite() { *v } else { 0.0 };
        chart
            .draw_series(std::iter::once(Text::new(
                text,
                (i as f64 + 0.5, y + top * 0.02),
                ("sans-serif", 18)
                    .into_font()
                    .color(&BLACK)
                    .pos(plotters::style::text_anchor::Pos::new(
                        plotters::style::text_anchor::HPos::Center,
                        plotters::style::text_anchor::VPos::Bottom,
                    )),
            )))
            .map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// A figure of horizontal bar panels: one bar per category from 0 to its signed value on a fixed
/// x range, the categories down the y axis so long labels never overlap.
pub fn hbar_grid(
    path: &Path,
    title: &str,
    panels: &[BarPanel],
    cols: usize,
    x_range: (f64, f64),
) -> Result<(), OutputError> {
    let cols = cols.max(1);
    let rows = panels.len().div_ceil(cols);
    draw_png(path, figure_size(rows, cols), |root| {
        let (top, body) = root.split_vertically(60);
        top.titled(title, ("sans-serif", 30).into_font().style(FontStyle::Bold))
            .map_err(|e| e.to_string())?;
        for (panel, area) in panels.iter().zip(body.split_evenly((rows, cols)).iter()) {
            draw_hbar_panel(area, panel, x_range)?;
        }
        Ok(())
    })
}

/// The lines of `text` wrapped at words to at most `width` characters (a longer word stands alone).
fn wrap(text: &str, width: usize) -> Vec<String> {
    let width = width.max(20);
    let mut lines = Vec::new();
    for paragraph in text.lines() {
        let mut line = String::new();
        for word in paragraph.split(' ') {
            if !line.is_empty() && line.chars().count() + 1 + word.chars().count() > width {
                lines.push(std::mem::take(&mut line));
            }
            if !line.is_empty() {
                line.push(' ');
            }
            line.push_str(word);
        }
        lines.push(line);
    }
    lines
}

/// A chart of categories down the y axis (the first at the top) over the x range `(x0, x1)`,
/// its mesh and a line at x = 0 drawn: what horizontal bar panels draw on.
fn category_chart<'a, 'b>(
    area: &'a DrawingArea<BitMapBackend<'b>, plotters::coord::Shift>,
    title: &str,
    categories: &[String],
    x_label: &str,
    (x0, x1): (f64, f64),
    desc_size: u32,
) -> Result<Chart<'a, 'b>, String> {
    let n = categories.len();
    let longest = categories.iter().map(|c| c.chars().count()).max().unwrap_or(4);
    let mut chart = ChartBuilder::on(area)
        .margin(14)
        .caption(title, ("sans-serif", 24))
        .x_label_area_size(44)
        .y_label_area_size((longest as u32 * 10 + 20).clamp(60, 260))
        .build_cartesian_2d(x0..x1, 0f64..n as f64)
        .map_err(|e| e.to_string())?;
    let labels: Vec<&String> = categories.iter().rev().collect();
    chart
        .configure_mesh()
        .disable_y_mesh()
        .y_labels(n * 2 + 1)
        .y_label_formatter(&|v| {
            let i = v.floor() as usize;
            if (v - v.floor() - 0.5).abs() < 0.26 && i < labels.len() {
                labels[i].clone()
            } else {
                String::new()
            }
        })
        .x_desc(x_label)
        .x_label_formatter(&|v| tick_label(*v, x1 - x0))
        .axis_desc_style(("sans-serif", desc_size))
        .label_style(("sans-serif", 16))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(|e| e.to_string())?;
    chart
        .draw_series(std::iter::once(PathElement::new(
            vec![(0.0, 0.0), (0.0, n as f64)],
            BLACK.stroke_width(1),
        )))
        .map_err(|e| e.to_string())?;
    Ok(chart)
}

/// A panel that says why it has nothing to draw.
fn draw_note(
    area: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
    title: &str,
    note: &str,
) -> Result<(), String> {
    let (w, h) = area.dim_in_pixel();
    area.draw(&Text::new(
        title.to_string(),
        (w as i32 / 2, 24),
        ("sans-serif", 24)
            .into_font()
            .color(&BLACK)
            .pos(plotters::style::text_anchor::Pos::new(
                plotters::style::text_anchor::HPos::Center,
                plotters::style::text_anchor::VPos::Center,
            )),
    ))
    .map_err(|e| e.to_string())?;
    // One line per line of the note, wrapped at words to the panel's width (about 8 px a
    // character at this size), centred as a block
    // below the title.
    let lines = wrap(note, w as usize / 8);
    let top = (h as i32 / 2 - 13 * (lines.len() as i32 - 1)).max(64);
    for (i, line) in lines.iter().enumerate() {
        area.draw(&Text::new(
            line.clone(),
            (w as i32 / 2, top + 26 * i as i32),
            ("sans-serif", 19)
                .into_font()
                .color(&RGBColor(90, 90, 90))
                .pos(plotters::style::text_anchor::Pos::new(
                    plotters::style::text_anchor::HPos::Center,
                    plotters::style::text_anchor::VPos::Center,
                )),
        ))
        .map_err(|e| e.to_string())?;
    }
    Ok(())
}

fn draw_hbar_panel(
    area: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
    panel: &BarPanel,
    (x0, x1): (f64, f64),
) -> Result<(), String> {
    if panel.bars.is_empty() {
        return draw_note(area, &panel.title, panel.note.as_deref().unwrap_or("nothing to show"));
    }
    let labels: Vec<String> = panel.bars.iter().map(|b| b.0.clone()).collect();
    let mut chart = category_chart(area, &panel.title, &labels, &panel.y_label, (x0, x1), 20)?;
    for (i, (_, v, c)) in panel.bars.iter().rev().enumerate() {
        let (y0, y1) = (i as f64 + 0.2, i as f64 + 0.8);
        let text_anchor = |h| {
            ("sans-serif", 16)
                .into_font()
                .color(&BLACK)
                .pos(plotters::style::text_anchor::Pos::new(
                    h,
                    plotters::style::text_anchor::VPos::Center,
                ))
        };
        if v.is_finite() {
            let v = v.clamp(x0, x1);
            chart
                .draw_series(std::iter::once(Rectangle::new([(0.0, y0), (v, y1)], c.filled())))
                .map_err(|e| e.to_string())?;
            let (x, h) = if v < 0.0 {
                (v - 0.02 * (x1 - x0), plotters::style::text_anchor::HPos::Right)
            } else {
                (v + 0.02 * (x1 - x0), plotters::style::text_anchor::HPos::Left)
            };
            chart
                .draw_series(std::iter::once(Text::new(
                    format!("{v:+.2}"),
                    (x, i as f64 + 0.5),
                    text_anchor(h),
                )))
                .map_err(|e| e.to_string())?;
        } else {
            chart
                .draw_series(std::iter::once(Text::new(
                    "n/a".to_string(),
                    (0.02 * (x1 - x0), i as f64 + 0.5),
                    text_anchor(plotters::style::text_anchor::HPos::Left),
                )))
                .map_err(|e| e.to_string())?;
        }
    }
    Ok(())
}

/// One panel of index bars with intervals: per category (top down) one slot per series, each
/// slot a light bar to its second value over a dark bar to its first, each with its interval.
#[derive(Debug, Clone, Default)]
pub struct IndexPanel {
    pub title: String,
    pub x_label: String,
    pub categories: Vec<String>,
    /// (label, colour) of each series.
    pub series: Vec<(String, RGBColor)>,
    /// `values[category][series]`: [(first, low, high), (second, low, high)], NaN where none.
    pub values: Vec<Vec<[(f64, f64, f64); 2]>>,
    /// Said in the panel instead of bars when no series has values.
    pub note: Option<String>,
}

/// A column of index panels over `x_range`, each as tall as its categories need.
pub fn index_grid(path: &Path, title: &str, panels: &[IndexPanel], x_range: (f64, f64)) -> Result<(), OutputError> {
    let heights: Vec<u32> = panels
        .iter()
        .map(|p| {
            let empty = !p
                .values
                .iter()
                .flatten()
                .any(|v| v[0].0.is_finite() || v[1].0.is_finite());
            let note = 26 * wrap(p.note.as_deref().unwrap_or(""), 100).len() as u32;
            if empty {
                90 + note
            } else {
                // Room for the bars, for the legend beside them, and for the note below.
                let bars = 150 + (p.categories.len() * p.series.len().max(1)) as u32 * 22;
                bars.max(110 + 44 * p.series.len() as u32) + note
            }
        })
        .collect();
    let size = (1000, 60 + heights.iter().sum::<u32>());
    // Small bars in every controller's colour: a palette would turn some into another hue.
    draw_png_as(path, size, true, |root| {
        let (top, mut body) = root.split_vertically(60);
        top.titled(title, ("sans-serif", 30).into_font().style(FontStyle::Bold))
            .map_err(|e| e.to_string())?;
        for (panel, h) in panels.iter().zip(&heights) {
            let (area, rest) = body.split_vertically(*h);
            draw_index_panel(&area, panel, x_range)?;
            body = rest;
        }
        Ok(())
    })
}

fn draw_index_panel(
    area: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
    panel: &IndexPanel,
    (x0, x1): (f64, f64),
) -> Result<(), String> {
    let has_values = panel
        .values
        .iter()
        .flatten()
        .any(|v| v[0].0.is_finite() || v[1].0.is_finite());
    if panel.categories.is_empty() || !has_values {
        return draw_note(area, &panel.title, panel.note.as_deref().unwrap_or("nothing to show"));
    }
    // A note (e.g. why some series have no values) in lines below the chart.
    let note_lines = panel.note.as_deref().map(|n| wrap(n, 100)).unwrap_or_default();
    let (_, h) = area.dim_in_pixel();
    let (area, below) = area.split_vertically(h.saturating_sub(26 * note_lines.len() as u32));
    for (i, line) in note_lines.iter().enumerate() {
        below
            .draw(&Text::new(
                line.clone(),
                (20, 4 + 26 * i as i32),
                ("sans-serif", 17).into_font().color(&RGBColor(90, 90, 90)),
            ))
            .map_err(|e| e.to_string())?;
    }
    let area = &area;
    let n = panel.categories.len();
    // The legend in a strip of its own, so it never covers a bar.
    let (w, _) = area.dim_in_pixel();
    let (area, legend) = area.split_horizontally(w.saturating_sub(300));
    let mut chart = category_chart(&area, &panel.title, &panel.categories, &panel.x_label, (x0, x1), 18)?;
    let e = |e: DrawingAreaErrorKind<_>| e.to_string();
    let slots = panel.series.len().max(1);
    let slot = 0.8 / slots as f64;
    for (c, row) in panel.values.iter().enumerate() {
        let base = (n - 1 - c) as f64 + 0.1;
        for (s, v) in row.iter().enumerate() {
            let color = panel.series.get(s).map_or(BLACK, |x| x.1);
            let light = RGBColor(
                (color.0 as u16 * 2 / 5 + 153) as u8,
                (color.1 as u16 * 2 / 5 + 153) as u8,
                (color.2 as u16 * 2 / 5 + 153) as u8,
            );
            // The slots of a category from the top down, in series order.
            let y = base + (slots - 1 - s) as f64 * slot;
            let (outer, inner) = ((y + 0.06 * slot, y + 0.94 * slot), (y + 0.3 * slot, y + 0.7 * slot));
            // The second value's interval runs in its light band beside the dark bar, the first's
            // through the dark bar, so the two never overlap.
            for (k, ((value, lo, hi), (ya, yb), fill, whisker, ym)) in [
                (v[1], outer, light, RGBColor(90, 90, 90), y + 0.17 * slot),
                (v[0], inner, color, BLACK, y + 0.5 * slot),
            ]
            .into_iter()
            .enumerate()
            {
                if !value.is_finite() {
                    if k == 1 {
                        chart
                            .draw_series(std::iter::once(Text::new(
                                "n/a".to_string(),
                                (0.01 * (x1 - x0), (ya + yb) / 2.0),
                                ("sans-serif", 13).into_font().color(&RGBColor(90, 90, 90)).pos(
                                    plotters::style::text_anchor::Pos::new(
                                        plotters::style::text_anchor::HPos::Left,
                                        plotters::style::text_anchor::VPos::Center,
                                    ),
                                ),
                            )))
                            .map_err(e)?;
                    }
                    continue;
                }
                let clamp = |x: f64| x.clamp(x0, x1);
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [(0.0, ya), (clamp(value), yb)],
                        fill.filled(),
                    )))
                    .map_err(e)?;
                // A bar beyond the axis ends in an arrowhead at its edge.
                if value > x1 || value < x0 {
                    let (edge, back) = if value > x1 { (x1, -0.012) } else { (x0, 0.012) };
                    let back = back * (x1 - x0);
                    chart
                        .draw_series(std::iter::once(Polygon::new(
                            vec![(edge, (ya + yb) / 2.0), (edge + back, ya), (edge + back, yb)],
                            whisker.filled(),
                        )))
                        .map_err(e)?;
                }
                if lo.is_finite() && hi.is_finite() {
                    let tick = 0.1 * slot;
                    chart
                        .draw_series([
                            PathElement::new(vec![(clamp(lo), ym), (clamp(hi), ym)], whisker.stroke_width(2)),
                            PathElement::new(
                                vec![(clamp(lo), ym - tick), (clamp(lo), ym + tick)],
                                whisker.stroke_width(2),
                            ),
                            PathElement::new(
                                vec![(clamp(hi), ym - tick), (clamp(hi), ym + tick)],
                                whisker.stroke_width(2),
                            ),
                        ])
                        .map_err(e)?;
                    // An interval beyond the axis ends in an open arrowhead at the edge.
                    for (end, edge, back) in [(hi, x1, -0.015), (lo, x0, 0.015)] {
                        if (back < 0.0 && end > edge) || (back > 0.0 && end < edge) {
                            let back = back * (x1 - x0);
                            chart
                                .draw_series(std::iter::once(PathElement::new(
                                    vec![
                                        (edge + back, ym - 2.0 * tick),
                                        (edge, ym),
                                        (edge + back, ym + 2.0 * tick),
                                    ],
                                    whisker.stroke_width(2),
                                )))
                                .map_err(e)?;
                        }
                    }
                }
            }
        }
    }
    for (i, (label, color)) in panel.series.iter().enumerate() {
        let y = 70 + 44 * i as i32;
        legend
            .draw(&Rectangle::new([(6, y - 8), (24, y + 8)], color.filled()))
            .map_err(e)?;
        // The label's controller on one line, what follows its first space on the next.
        let (head, tail) = label.split_once(' ').unwrap_or((label.as_str(), ""));
        for (k, text) in [head, tail].into_iter().enumerate() {
            legend
                .draw(&Text::new(
                    text.to_string(),
                    (32, y - 8 + 18 * k as i32),
                    ("sans-serif", 16).into_font().color(&BLACK),
                ))
                .map_err(e)?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 3 failures among 2 000 points spread evenly: the legend goes where it covers none of the
    /// failures, though every corner covers about as many of the others.
    #[test]
    fn the_legend_does_not_cover_a_rare_marker_set() {
        let grid: Vec<(f64, f64)> = (0..2000)
            .map(|i| ((i % 50) as f64 / 49.0, (i / 50) as f64 / 39.0))
            .collect();
        let set = |label: &str, points: Vec<(f64, f64)>| PointSet {
            label: label.into(),
            color: RGBColor(0, 0, 0),
            marker: Marker::Dot,
            size: 3,
            points,
        };
        for rare in [
            vec![(0.97, 0.03), (0.95, 0.05), (0.99, 0.01)],
            vec![(0.97, 0.97), (0.02, 0.98)],
        ] {
            let panel = LinePanel {
                points: vec![set("bounded", grid.clone()), set("diverged", rare.clone())],
                ..Default::default()
            };
            let corner = legend_corner(&panel, (0.0, 1.0, 0.0, 1.0), (600.0, 400.0));
            let covers = |(x, y): (f64, f64)| match corner {
                SeriesLabelPosition::LowerRight => x > 0.6 && y < 0.3,
                SeriesLabelPosition::UpperRight => x > 0.6 && y > 0.7,
                SeriesLabelPosition::UpperLeft => x < 0.4 && y > 0.7,
                SeriesLabelPosition::LowerLeft => x < 0.4 && y < 0.3,
                _ => false,
            };
            assert!(rare.iter().all(|p| !covers(*p)), "{corner:?} covers {rare:?}");
        }
    }

    fn decoded(png_bytes: &[u8]) -> Vec<u8> {
        let mut decoder = png::Decoder::new(png_bytes);
        decoder.set_transformations(png::Transformations::EXPAND);
        let mut reader = decoder.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!(info.color_type, png::ColorType::Rgb);
        buf.truncate(info.buffer_size());
        buf
    }

    /// A deterministic image of `distinct` colours in runs, the first ones covering most pixels.
    fn image(w: u32, h: u32, distinct: u32) -> Vec<u8> {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        (0..w * h)
            .flat_map(|i| {
                state = state
                    .wrapping_mul(6_364_136_223_846_793_005)
                    .wrapping_add(1_442_695_040_888_963_407);
                // Colour k with a weight falling as 1/(k+1); runs of 7 pixels.
                let u = ((state >> 11) as f64 / (1u64 << 53) as f64).max(1e-300);
                let k = if i % 7 == 0 {
                    ((distinct as f64).powf(u) - 1.0) as u32 % distinct
                } else {
                    0
                };
                let c = k.wrapping_mul(2_654_435_761) & 0xff_ffff;
                [(c >> 16) as u8, (c >> 8) as u8, c as u8]
            })
            .collect()
    }

    #[test]
    fn a_figure_of_at_most_256_colours_is_stored_exactly() {
        for distinct in [1, 2, 17, 256] {
            let rgb = image(97, 61, distinct);
            let bytes = palette_png(&rgb, (97, 61)).unwrap();
            assert_eq!(decoded(&bytes), rgb, "{distinct} colours");
            assert_eq!(
                palette_png(&rgb, (97, 61)).unwrap(),
                bytes,
                "the same pixels, the same bytes"
            );
        }
    }

    #[test]
    fn beyond_256_colours_the_most_frequent_are_kept_and_every_other_is_its_nearest() {
        let (w, h) = (320, 200);
        let rgb = image(w, h, 3000);
        let out = decoded(&palette_png(&rgb, (w, h)).unwrap());
        let mut counts: std::collections::HashMap<[u8; 3], usize> = std::collections::HashMap::new();
        for p in rgb.chunks_exact(3) {
            *counts.entry([p[0], p[1], p[2]]).or_default() += 1;
        }
        assert!(counts.len() > 256, "the test image has {} colours", counts.len());
        let mut ranked: Vec<([u8; 3], usize)> = counts.into_iter().collect();
        ranked.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
        let kept: Vec<[u8; 3]> = ranked[..256].iter().map(|r| r.0).collect();
        let distance = |a: [u8; 3], b: [u8; 3]| (0..3).map(|i| (a[i] as i32 - b[i] as i32).pow(2)).sum::<i32>();
        for (p, q) in rgb.chunks_exact(3).zip(out.chunks_exact(3)) {
            let (p, q) = ([p[0], p[1], p[2]], [q[0], q[1], q[2]]);
            if kept.contains(&p) {
                assert_eq!(q, p, "a kept colour is stored exactly");
            } else {
                assert!(kept.contains(&q), "{p:?} is drawn as a palette colour, not {q:?}");
                let best = kept.iter().map(|&k| distance(p, k)).min().unwrap();
                assert_eq!(distance(p, q), best, "{p:?} is drawn as its nearest kept colour");
            }
        }
    }

    #[test]
    fn labels_are_compact() {
        assert_eq!(tick_label(1600.0, 2000.0), "1600");
        assert_eq!(tick_label(-0.0001, 2.0), "0");
        assert_eq!(tick_label(0.0085, 0.0045), "0.0085");
        assert_eq!(tick_label(2.5, 20.0), "2.5");
    }

    #[test]
    fn a_line_grid_renders_to_png() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("f.png");
        let panel = LinePanel {
            title: "t".into(),
            x_label: "time (s)".into(),
            y_label: "y".into(),
            series: vec![Series {
                label: "a".into(),
                color: color(0),
                style: LineStyle::Dashed,
                width: 2,
                points: vec![(0.0, 0.0), (1.0, 1.0)],
            }],
            bands: vec![Band {
                label: "b".into(),
                color: color(1),
                opacity: 0.3,
                points: vec![(0.0, -1.0, 1.0), (1.0, 0.0, 2.0)],
            }],
            points: vec![PointSet {
                label: "p".into(),
                color: color(2),
                marker: Marker::Cross,
                size: 4,
                points: vec![(0.5, 0.5)],
            }],
            error_bars: vec![ErrorBars {
                label: "e".into(),
                color: color(3),
                points: vec![(0.2, 0.1, 0.0, 0.3)],
            }],
            diagonal: true,
            ..Default::default()
        };
        line_grid(&path, "title", &[panel.clone(), panel], 2).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        assert_eq!(
            std::fs::read_dir(dir.path()).unwrap().count(),
            1,
            "no temporary file left"
        );
    }
}
