//! The paper's Fig. 4, from a run, for planar and spatial models alike.
//! Planar: (a) base and end-effector paths in the plane with the walls and
//! the contact force, (b) end-effector coordinates over time with the wall.
//! Spatial: (a) the paths in three views (x-y, x-z, y-z), each with the
//! walls seen edge-on and the force projected. Then, one row per force
//! component, the true force against every estimate over the run (left)
//! and around the impact (right), with the first contact marked. Samples
//! where an estimate could not resolve every force direction at the stated
//! noise (`resolved_<method>` = 0 in the log) are drawn faded: the figure
//! never shows an unresolved estimate as if it were valid. Drawn with
//! plotters into PNG and SVG, with the DejaVu font embedded so that the
//! output does not depend on installed fonts.

use std::ops::Range;
use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use sim::simulate::Run;

use super::{decimate, legend, mesh, method_color, register_font, style};
const WIDTH: u32 = 1800;
/// Height of one row of panels.
const ROW_HEIGHT: u32 = 700;
const TITLE_SIZE: u32 = 34;
const LABEL_SIZE: u32 = 28;
const TICK_SIZE: u32 = 24;
const LEGEND_SIZE: u32 = 24;
const LINE: u32 = 3;
/// Half-width of the impact zoom before and after first contact [s].
const ZOOM_BEFORE: f64 = 0.005;
const ZOOM_AFTER: f64 = 0.04;
/// Number of force arrows drawn along the contact.
const ARROWS: usize = 12;
/// Opacity of an estimate's unresolved samples.
const UNRESOLVED_OPACITY: f64 = 0.25;
const BASE_COLOR: RGBColor = RGBColor(30, 100, 200);
const EE_COLOR: RGBColor = RGBColor(200, 40, 40);
const ARROW_COLOR: RGBColor = RGBColor(40, 160, 70);

/// A wall n . x = offset, in the run's axes (n padded to 3 with zeros).
#[derive(Clone, Copy, Debug)]
pub struct WallPlane {
    /// Unit normal.
    pub normal: [f64; 3],
    /// Offset [m].
    pub offset: f64,
}

/// One method's estimates over the run.
pub struct EstimateSeries {
    /// The method's name.
    pub method: String,
    /// Per sample; NaN while the method warms up.
    pub force: Vec<[f64; 3]>,
    /// Per sample: whether the estimate resolved every force direction.
    pub resolved: Vec<bool>,
}

/// Everything the figure shows; vectors hold `dim` (2 or 3) components,
/// padded to 3 with zeros.
pub struct Figure {
    /// The figure's title.
    pub title: String,
    /// Space dimension (2 or 3).
    pub dim: usize,
    /// Axis names, e.g. ["x", "y", "z"].
    pub axes: Vec<String>,
    /// Sample times [s].
    pub time: Vec<f64>,
    /// Base position per sample [m].
    pub base: Vec<[f64; 3]>,
    /// End-effector position per sample [m].
    pub ee: Vec<[f64; 3]>,
    /// True contact force per sample [N].
    pub force: Vec<[f64; 3]>,
    /// Every method's estimates.
    pub estimates: Vec<EstimateSeries>,
    /// The walls.
    pub walls: Vec<WallPlane>,
    /// First contact onset [s].
    pub first_contact: Option<f64>,
}

fn padded3<const N: usize>(v: &estimator::nalgebra::SVector<f64, N>) -> [f64; 3] {
    std::array::from_fn(|i| if i < N { v[i] } else { 0.0 })
}

impl Figure {
    /// `axes`: the NF axis names (`flightlog::format::axes`).
    pub fn from_run<const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
        title: &str,
        axes: Vec<String>,
        run: &Run<NQ, NV, NU, NF>,
        walls: &[sim::plant::contact::Wall<NF>],
    ) -> Figure {
        Figure {
            title: title.to_string(),
            dim: NF,
            axes,
            time: run.samples.iter().map(|s| s.t).collect(),
            // The base position is the first NF coordinates (x, y[, z]).
            base: run.samples.iter().map(|s| std::array::from_fn(|i| if i < NF { s.q[i] } else { 0.0 })).collect(),
            ee: run.samples.iter().map(|s| padded3(&s.ee_position)).collect(),
            force: run.samples.iter().map(|s| padded3(&s.force)).collect(),
            estimates: run
                .estimators
                .iter()
                .zip(&run.estimates)
                .map(|(spec, column)| EstimateSeries {
                    method: spec.method.name().to_string(),
                    force: column.iter().map(|e| e.map_or([f64::NAN; 3], |e| padded3(&e.force))).collect(),
                    resolved: column.iter().map(|e| e.is_some_and(|e| e.resolved())).collect(),
                })
                .collect(),
            walls: walls.iter().map(|w| WallPlane { normal: padded3(&w.normal), offset: w.offset }).collect(),
            first_contact: run.first_contact(),
        }
    }

    fn height(&self) -> u32 {
        ROW_HEIGHT * (1 + self.dim as u32)
    }
}

fn padded(lo: f64, hi: f64, fraction: f64) -> Range<f64> {
    let (lo, hi) = if hi - lo < 1e-9 { (lo - 0.5, hi + 0.5) } else { (lo, hi) };
    let pad = (hi - lo) * fraction;
    lo - pad..hi + pad
}

fn bounds(values: impl Iterator<Item = f64>) -> (f64, f64) {
    values.filter(|v| v.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)))
}

/// Range that shows the bulk of the values, clipping rare spikes (the
/// impact lasts about a millisecond): the 0.5th to 99.5th percentile.
fn robust_range(values: &[f64]) -> (f64, f64) {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return (-1.0, 1.0);
    }
    v.sort_by(f64::total_cmp);
    let at = |p: f64| v[((v.len() - 1) as f64 * p).round() as usize];
    (at(0.005), at(0.995))
}

type Area<'a, DB> = DrawingArea<DB, Shift>;

fn draw<DB: DrawingBackend>(root: &Area<'_, DB>, fig: &Figure) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    root.fill(&WHITE)?;
    let root = root.titled(&fig.title, style(TITLE_SIZE + 4))?;
    let rows = root.split_evenly((1 + fig.dim, 1));
    if fig.dim == 3 {
        let views = rows[0].split_evenly((1, 3));
        for (area, ((i, j), letter)) in views.iter().zip([((0, 1), "a"), ((0, 2), "b"), ((1, 2), "c")]) {
            path_view(area, fig, (i, j), &format!("({letter}) paths, {}-{} view", fig.axes[i], fig.axes[j]))?;
        }
    } else {
        let top = rows[0].split_evenly((1, 2));
        path_view(&top[0], fig, (0, 1), "(a) base and end-effector paths")?;
        ee_coordinates(&top[1], fig, "(b) end-effector coordinates")?;
    }
    let t_end = fig.time.last().copied().unwrap_or(1.0);
    // Panels are lettered on from the path row, row by row.
    let mut letter = (b'a' + if fig.dim == 3 { 3 } else { 2 }) as char;
    let mut next_letter = || {
        let l = letter;
        letter = (letter as u8 + 1) as char;
        l
    };
    for component in 0..fig.dim {
        let cells = rows[1 + component].split_evenly((1, 2));
        let name = format!("f{}", fig.axes[component]);
        // One legend, on the first component's row: every row draws the same series.
        let with_legend = component == 0;
        let caption = format!("({}) {name} over the run", next_letter());
        force_panel(&cells[0], fig, component, &caption, &name, 0.0..t_end, true, with_legend)?;
        let caption = format!("({}) {name} at impact", next_letter());
        if let Some(t_c) = fig.first_contact {
            let window = (t_c - ZOOM_BEFORE).max(0.0)..(t_c + ZOOM_AFTER).min(t_end);
            force_panel(&cells[1], fig, component, &caption, &name, window, false, with_legend)?;
        }
    }
    Ok(())
}

/// The base and end-effector paths projected on axes (i, j), the walls
/// whose normal lies in that plane (seen edge-on, a line), and arrows of
/// the true force over the contact.
fn path_view<DB: DrawingBackend>(
    area: &Area<'_, DB>,
    fig: &Figure,
    (i, j): (usize, usize),
    caption: &str,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let project = |p: &[f64; 3]| (p[i], p[j]);
    let (x_lo, x_hi) = bounds(fig.base.iter().chain(&fig.ee).map(|p| p[i]));
    let (y_lo, y_hi) = bounds(fig.base.iter().chain(&fig.ee).map(|p| p[j]));
    let mut chart = ChartBuilder::on(area)
        .caption(caption, style(TITLE_SIZE))
        .margin(20)
        .x_label_area_size(70)
        .y_label_area_size(90)
        .build_cartesian_2d(padded(x_lo, x_hi + 0.3, 0.08), padded(y_lo, y_hi, 0.15))?;
    let (ax, ay) = (&fig.axes[i], &fig.axes[j]);
    mesh(&mut chart, &format!("{ax} [m]"), &format!("{ay} [m]"), TICK_SIZE, LABEL_SIZE).draw()?;
    let x_range = chart.x_range();
    let y_range = chart.y_range();
    let mut labelled = false;
    for w in &fig.walls {
        // A wall is a line in this view when its normal has no component
        // out of the view's plane.
        let out_of_plane: f64 = (0..fig.dim).filter(|&k| k != i && k != j).map(|k| w.normal[k].abs()).sum();
        if out_of_plane > 1e-9 {
            continue;
        }
        let points = wall_segment((w.normal[i], w.normal[j]), w.offset, &x_range, &y_range);
        let s = chart.draw_series(LineSeries::new(points, BLACK.stroke_width(LINE + 2)))?;
        if !labelled {
            s.label("wall").legend(|(x, y)| PathElement::new([(x, y), (x + 40, y)], BLACK.stroke_width(LINE + 2)));
            labelled = true;
        }
    }
    chart
        .draw_series(LineSeries::new(fig.base.iter().map(project), BASE_COLOR.stroke_width(LINE)))?
        .label("base")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 40, y)], BASE_COLOR.stroke_width(LINE)));
    chart
        .draw_series(LineSeries::new(fig.ee.iter().map(project), EE_COLOR.stroke_width(LINE)))?
        .label("end effector")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 40, y)], EE_COLOR.stroke_width(LINE)));
    // Arrows of the true force at the end effector over the contact,
    // scaled so that the typical (median) force is a fifth of the plot
    // high; the impact spike, many times larger, is left out here and
    // shown in the force panels.
    let magnitude = |f: &[f64; 3]| f.iter().map(|c| c * c).sum::<f64>().sqrt();
    let in_contact: Vec<usize> = (0..fig.force.len()).filter(|&k| magnitude(&fig.force[k]) > 0.0).collect();
    let mut magnitudes: Vec<f64> = in_contact.iter().map(|&k| magnitude(&fig.force[k])).collect();
    magnitudes.sort_by(f64::total_cmp);
    if let Some(&typical) = magnitudes.get(magnitudes.len() / 2) {
        let scale = 0.2 * (y_range.end - y_range.start) / typical;
        let shown: Vec<usize> =
            in_contact.iter().copied().filter(|&k| magnitude(&fig.force[k]) <= 3.0 * typical).collect();
        for a in 0..ARROWS.min(shown.len()) {
            let k = shown[a * (shown.len() - 1) / (ARROWS - 1).max(1)];
            let (x, y) = project(&fig.ee[k]);
            let (fx, fy) = project(&fig.force[k]);
            let tip = (x + fx * scale, y + fy * scale);
            chart.draw_series(std::iter::once(PathElement::new([(x, y), tip], ARROW_COLOR.stroke_width(LINE))))?;
            chart.draw_series(std::iter::once(Circle::new(tip, 5, ARROW_COLOR.filled())))?;
        }
        chart
            .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())?
            .label(format!("contact force, {scale:.2} m per N"))
            .legend(|(x, y)| PathElement::new([(x, y), (x + 40, y)], ARROW_COLOR.stroke_width(LINE)));
    }
    legend(&mut chart, SeriesLabelPosition::LowerRight, LEGEND_SIZE)
}

/// End-effector coordinates over time, with every wall normal to an axis
/// as a constant line on that coordinate.
fn ee_coordinates<DB: DrawingBackend>(
    area: &Area<'_, DB>,
    fig: &Figure,
    caption: &str,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let t_end = fig.time.last().copied().unwrap_or(1.0);
    let (lo, hi) = bounds(fig.ee.iter().flat_map(|p| p[..fig.dim].to_vec()));
    let mut chart = ChartBuilder::on(area)
        .caption(caption, style(TITLE_SIZE))
        .margin(20)
        .x_label_area_size(70)
        .y_label_area_size(90)
        .build_cartesian_2d(0.0..t_end, padded(lo, hi, 0.1))?;
    mesh(&mut chart, "t [s]", "position [m]", TICK_SIZE, LABEL_SIZE).draw()?;
    for w in &fig.walls {
        if let Some(axis) = (0..fig.dim).find(|&k| w.normal[k].abs() > 0.999) {
            let value = w.offset / w.normal[axis];
            chart
                .draw_series(DashedLineSeries::new([(0.0, value), (t_end, value)], 14, 8, BLACK.stroke_width(LINE)))?
                .label(format!("wall {} = {value}", fig.axes[axis]))
                .legend(|(x, y)| PathElement::new([(x, y), (x + 40, y)], BLACK.stroke_width(LINE)));
        }
    }
    for axis in 0..fig.dim {
        let color = [EE_COLOR, BASE_COLOR, ARROW_COLOR][axis];
        let data: Vec<(f64, f64)> = fig.time.iter().zip(&fig.ee).map(|(t, p)| (*t, p[axis])).collect();
        let data = decimate::m4(data, |t| chart.backend_coord(&(t, 0.0)).0);
        chart
            .draw_series(LineSeries::new(data, color.stroke_width(LINE)))?
            .label(format!("{}_EE", fig.axes[axis]))
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 40, y)], color.stroke_width(LINE)));
    }
    mark_contact(&mut chart, fig.first_contact)?;
    legend(&mut chart, SeriesLabelPosition::LowerRight, LEGEND_SIZE)
}

/// The ends of the line n . (x, y) = offset inside the plotted ranges.
fn wall_segment((nx, ny): (f64, f64), offset: f64, x: &Range<f64>, y: &Range<f64>) -> Vec<(f64, f64)> {
    if ny.abs() < nx.abs() {
        vec![((offset - ny * y.start) / nx, y.start), ((offset - ny * y.end) / nx, y.end)]
    } else {
        vec![(x.start, (offset - nx * x.start) / ny), (x.end, (offset - nx * x.end) / ny)]
    }
}

/// Runs of consecutive finite samples with the same resolved flag, as
/// (resolved, points): each drawn as one line.
fn runs(points: impl Iterator<Item = (f64, f64, bool)>) -> Vec<(bool, Vec<(f64, f64)>)> {
    let mut out: Vec<(bool, Vec<(f64, f64)>)> = Vec::new();
    let mut open = false;
    for (t, v, resolved) in points {
        if !v.is_finite() {
            open = false;
            continue;
        }
        match out.last_mut() {
            Some((r, run)) if open && *r == resolved => run.push((t, v)),
            Some((_, run)) if open => {
                // Join the new run to the last point so the line has no gap.
                let last = *run.last().expect("runs are never empty");
                out.push((resolved, vec![last, (t, v)]));
            }
            _ => out.push((resolved, vec![(t, v)])),
        }
        open = true;
    }
    out
}

fn mark_contact<DB: DrawingBackend>(
    chart: &mut ChartContext<
        '_,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    first_contact: Option<f64>,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    if let Some(t_c) = first_contact {
        let y = chart.y_range();
        let grey = RGBColor(110, 110, 110);
        chart
            .draw_series(DashedLineSeries::new([(t_c, y.start), (t_c, y.end)], 10, 8, grey.stroke_width(LINE - 1)))?
            .label(format!("first contact, t = {t_c:.3} s"))
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 40, y)], grey.stroke_width(LINE - 1)));
    }
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn force_panel<DB: DrawingBackend>(
    area: &Area<'_, DB>,
    fig: &Figure,
    component: usize,
    caption: &str,
    name: &str,
    window: Range<f64>,
    robust: bool,
    with_legend: bool,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let pick = |p: &[f64; 3]| p[component];
    let inside: Vec<usize> = (0..fig.time.len()).filter(|&k| window.contains(&fig.time[k])).collect();
    let mut values: Vec<f64> = inside.iter().map(|&k| pick(&fig.force[k])).collect();
    for e in &fig.estimates {
        values.extend(inside.iter().filter(|&&k| e.resolved[k]).map(|&k| pick(&e.force[k])));
    }
    let (lo, hi) = if robust { robust_range(&values) } else { bounds(values.iter().copied()) };
    let (lo, hi) = (lo.min(0.0), hi.max(0.0));
    let range = padded(lo, hi, 0.12);
    let mut chart = ChartBuilder::on(area)
        .caption(caption, style(TITLE_SIZE))
        .margin(20)
        .x_label_area_size(70)
        .y_label_area_size(100)
        .build_cartesian_2d(window.clone(), range.clone())?;
    mesh(&mut chart, "t [s]", &format!("{name} [N]"), TICK_SIZE, LABEL_SIZE).draw()?;
    let clip = |v: f64| v.clamp(range.start, range.end);
    // The truth wide underneath, the estimates narrower on top, so that an
    // estimate lying on the truth stays visible.
    let column = |t: f64| chart.backend_coord(&(t, 0.0)).0;
    let truth: Vec<(f64, f64)> = inside.iter().map(|&k| (fig.time[k], clip(pick(&fig.force[k])))).collect();
    let truth = decimate::m4(truth, column);
    chart
        .draw_series(LineSeries::new(truth, BLACK.stroke_width(2 * LINE + 1)))?
        .label("true force")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 40, y)], BLACK.stroke_width(2 * LINE + 1)));
    let mut any_unresolved = false;
    for (i, e) in fig.estimates.iter().enumerate() {
        let color = method_color(i);
        let samples = inside.iter().map(|&k| (fig.time[k], pick(&e.force[k]), e.resolved[k]));
        for (n, (resolved, points)) in runs(samples).into_iter().enumerate() {
            let points: Vec<(f64, f64)> = points.into_iter().map(|(t, v)| (t, clip(v))).collect();
            let points = decimate::m4(points, |t| chart.backend_coord(&(t, 0.0)).0);
            let style =
                if resolved { color.stroke_width(LINE) } else { color.mix(UNRESOLVED_OPACITY).stroke_width(LINE) };
            any_unresolved |= !resolved;
            let series = chart.draw_series(LineSeries::new(points, style))?;
            if n == 0 {
                series
                    .label(format!("{} estimate", e.method))
                    .legend(move |(x, y)| PathElement::new([(x, y), (x + 40, y)], color.stroke_width(LINE)));
            }
        }
    }
    if any_unresolved {
        let grey = RGBColor(110, 110, 110).mix(UNRESOLVED_OPACITY);
        chart
            .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())?
            .label("faded: unresolved at the stated noise")
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 40, y)], grey.stroke_width(LINE)));
    }
    mark_contact(&mut chart, fig.first_contact)?;
    // Say so when a spike leaves the plotted range.
    let (true_lo, true_hi) = bounds(inside.iter().map(|&k| pick(&fig.force[k])));
    for (extreme, edge, dy) in [(true_lo, range.start, 0.12), (true_hi, range.end, -0.06)] {
        if extreme.is_finite() && (extreme < range.start || extreme > range.end) {
            let t_at = inside
                .iter()
                .map(|&k| (fig.time[k], pick(&fig.force[k])))
                .find(|(_, v)| *v == extreme)
                .map_or(0.0, |p| p.0);
            let x = window.start + 0.55 * (window.end - window.start);
            chart.draw_series(std::iter::once(Text::new(
                format!("true peak {extreme:.2} N at t = {t_at:.3} s (clipped)"),
                (x, edge + dy * (range.end - range.start)),
                style(LEGEND_SIZE),
            )))?;
        }
    }
    // Where the data leave room: over the run fx ends negative and fy near
    // zero; at impact the fx spike is on the left, going down.
    if with_legend {
        let position = match (component == 0, robust) {
            (true, true) | (false, false) => SeriesLabelPosition::UpperRight,
            _ => SeriesLabelPosition::LowerRight,
        };
        legend(&mut chart, position, LEGEND_SIZE)?;
    }
    Ok(())
}

/// Writes `<stem>.png` and `<stem>.svg`, each atomically.
pub fn write(fig: &Figure, stem: &Path) -> Result<(), String> {
    register_font();
    // The two renderings share nothing but the figure: drawn side by side.
    let (png, svg) = rayon::join(
        || {
            let png = stem.with_extension("png");
            flightlog::output::publish(&png, |tmp| {
                let root = BitMapBackend::new(tmp, (WIDTH, fig.height())).into_drawing_area();
                draw(&root, fig).map_err(|e| std::io::Error::other(e.to_string()))?;
                root.present().map_err(|e| std::io::Error::other(e.to_string()))
            })
            .map_err(|e: std::io::Error| format!("{}: {e}", png.display()))
        },
        || {
            let svg = stem.with_extension("svg");
            let mut text = String::new();
            {
                let root = SVGBackend::with_string(&mut text, (WIDTH, fig.height())).into_drawing_area();
                draw(&root, fig).map_err(|e| format!("{}: {e}", svg.display()))?;
                root.present().map_err(|e| format!("{}: {e}", svg.display()))?;
            }
            flightlog::output::write(&svg, text.as_bytes()).map_err(|e| format!("{}: {e}", svg.display()))
        },
    );
    png?;
    svg
}
