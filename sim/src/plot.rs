//! The paper's Fig. 4, from a run: (a) base and end-effector paths in the
//! plane with the walls and the contact force, (b) end-effector coordinates
//! over time with the wall, (c) the true force against every estimate over
//! time, both components, with the first contact marked, and (d) the same
//! around the impact. Drawn with plotters into PNG and SVG, with the DejaVu
//! font embedded so that the output does not depend on installed fonts.

use std::ops::Range;
use std::path::Path;
use std::sync::Once;

use plotters::coord::ranged1d::ValueFormatter;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;

use crate::atomic;
use crate::simulate::Run;

const FONT: &str = "sans-serif";
const WIDTH: u32 = 1800;
const HEIGHT: u32 = 2100;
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

pub(crate) fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular())
            .unwrap_or_else(|_| panic!("the embedded DejaVu Sans font is a valid TTF"));
    });
}

/// Colours of the true force and of each method's estimate.
pub(crate) fn method_color(index: usize) -> RGBColor {
    const PALETTE: [RGBColor; 6] = [
        RGBColor(230, 120, 20),  // orange
        RGBColor(30, 100, 200),  // blue
        RGBColor(40, 160, 70),   // green
        RGBColor(170, 50, 160),  // purple
        RGBColor(200, 40, 40),   // red
        RGBColor(110, 110, 110), // grey
    ];
    PALETTE[index % PALETTE.len()]
}

/// A plane drawn as a line: normal (nx, ny) and offset p, in the plot's two axes.
#[derive(Clone, Copy, Debug)]
pub struct WallLine {
    pub normal: (f64, f64),
    pub offset: f64,
}

/// Everything the figure shows, in the plane of the first two axes.
pub struct Figure {
    pub title: String,
    pub axes: [String; 2],
    pub time: Vec<f64>,
    pub base: Vec<(f64, f64)>,
    pub ee: Vec<(f64, f64)>,
    pub force: Vec<(f64, f64)>,
    /// (method name, estimates; NaN while warming up)
    pub estimates: Vec<(String, Vec<(f64, f64)>)>,
    pub walls: Vec<WallLine>,
    pub first_contact: Option<f64>,
}

impl Figure {
    pub fn from_run<const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
        title: &str,
        axes: [String; 2],
        run: &Run<NQ, NV, NU, NF>,
        walls: &[crate::contact::Wall<NF>],
    ) -> Figure {
        let pair = |v: &estimator::nalgebra::SVector<f64, NF>| (v[0], v[NF - 1]);
        Figure {
            title: title.to_string(),
            axes,
            time: run.samples.iter().map(|s| s.t).collect(),
            base: run.samples.iter().map(|s| (s.q[0], s.q[NF - 1])).collect(),
            ee: run.samples.iter().map(|s| pair(&s.ee_position)).collect(),
            force: run.samples.iter().map(|s| pair(&s.force)).collect(),
            estimates: run
                .estimators
                .iter()
                .zip(&run.estimates)
                .map(|(spec, column)| {
                    let values = column.iter().map(|e| e.map_or((f64::NAN, f64::NAN), |e| pair(&e.force))).collect();
                    (spec.method.name().to_string(), values)
                })
                .collect(),
            walls: walls
                .iter()
                .map(|w| WallLine { normal: (w.normal[0], w.normal[NF - 1]), offset: w.offset })
                .collect(),
            first_contact: run.first_contact(),
        }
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

/// Axis descriptions and the house style of every chart's mesh; the caller
/// adds label formatters and draws.
pub(crate) fn mesh<'a, 'b, DB, XT, YT, X, Y>(
    chart: &'b mut ChartContext<'a, DB, Cartesian2d<X, Y>>,
    x_desc: &str,
    y_desc: &str,
    tick: u32,
    label: u32,
) -> plotters::chart::MeshStyle<'a, 'b, X, Y, DB>
where
    DB: DrawingBackend,
    X: Ranged<ValueType = XT> + ValueFormatter<XT>,
    Y: Ranged<ValueType = YT> + ValueFormatter<YT>,
{
    let mut m = chart.configure_mesh();
    m.x_desc(x_desc).y_desc(y_desc).label_style(style(tick)).axis_desc_style(style(label)).light_line_style(WHITE);
    m
}

/// Every chart's legend: boxed, half-transparent, at `position`.
pub(crate) fn legend<'a, DB: DrawingBackend + 'a, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
    position: SeriesLabelPosition,
    size: u32,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    chart
        .configure_series_labels()
        .position(position)
        .label_font(style(size))
        .legend_area_size(55)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
}

pub(crate) fn style(size: u32) -> TextStyle<'static> {
    (FONT, size).into_font().into()
}

fn draw<DB: DrawingBackend>(root: &Area<'_, DB>, fig: &Figure) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    root.fill(&WHITE)?;
    let root = root.titled(&fig.title, style(TITLE_SIZE + 4))?;
    let rows = root.split_evenly((3, 2));
    let [ax, ay] = [&fig.axes[0], &fig.axes[1]];

    // (a) paths in the plane, walls, force arrows
    {
        let (x_lo, x_hi) = bounds(fig.base.iter().chain(&fig.ee).map(|p| p.0));
        let (y_lo, y_hi) = bounds(fig.base.iter().chain(&fig.ee).map(|p| p.1));
        let mut chart = ChartBuilder::on(&rows[0])
            .caption("(a) base and end-effector paths", style(TITLE_SIZE))
            .margin(20)
            .x_label_area_size(70)
            .y_label_area_size(90)
            .build_cartesian_2d(padded(x_lo, x_hi + 0.3, 0.08), padded(y_lo, y_hi, 0.15))?;
        mesh(&mut chart, &format!("{ax} [m]"), &format!("{ay} [m]"), TICK_SIZE, LABEL_SIZE).draw()?;
        let x_range = chart.x_range();
        let y_range = chart.y_range();
        for (i, w) in fig.walls.iter().enumerate() {
            let points = wall_segment(w, &x_range, &y_range);
            let s = chart.draw_series(LineSeries::new(points, BLACK.stroke_width(LINE + 2)))?;
            if i == 0 {
                s.label("wall").legend(|(x, y)| PathElement::new([(x, y), (x + 40, y)], BLACK.stroke_width(LINE + 2)));
            }
        }
        chart
            .draw_series(LineSeries::new(fig.base.iter().copied(), RGBColor(30, 100, 200).stroke_width(LINE)))?
            .label("base")
            .legend(|(x, y)| PathElement::new([(x, y), (x + 40, y)], RGBColor(30, 100, 200).stroke_width(LINE)));
        chart
            .draw_series(LineSeries::new(fig.ee.iter().copied(), RGBColor(200, 40, 40).stroke_width(LINE)))?
            .label("end effector")
            .legend(|(x, y)| PathElement::new([(x, y), (x + 40, y)], RGBColor(200, 40, 40).stroke_width(LINE)));
        // Arrows of the true force at the end effector over the contact,
        // scaled so that the typical (median) force is a fifth of the plot
        // high; the impact spike, many times larger, is left out here and
        // shown in panels (c) and (d).
        let in_contact: Vec<usize> =
            (0..fig.force.len()).filter(|&k| fig.force[k].0.hypot(fig.force[k].1) > 0.0).collect();
        let mut magnitudes: Vec<f64> = in_contact.iter().map(|&k| fig.force[k].0.hypot(fig.force[k].1)).collect();
        magnitudes.sort_by(f64::total_cmp);
        if let Some(&typical) = magnitudes.get(magnitudes.len() / 2) {
            let scale = 0.2 * (y_range.end - y_range.start) / typical;
            let arrow_color = RGBColor(40, 160, 70);
            let shown: Vec<usize> =
                in_contact.iter().copied().filter(|&k| fig.force[k].0.hypot(fig.force[k].1) <= 3.0 * typical).collect();
            for j in 0..ARROWS.min(shown.len()) {
                let k = shown[j * (shown.len() - 1) / (ARROWS - 1).max(1)];
                let (x, y) = fig.ee[k];
                let (fx, fy) = fig.force[k];
                let tip = (x + fx * scale, y + fy * scale);
                chart.draw_series(std::iter::once(PathElement::new([(x, y), tip], arrow_color.stroke_width(LINE))))?;
                chart.draw_series(std::iter::once(Circle::new(tip, 5, arrow_color.filled())))?;
            }
            chart
                .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())?
                .label(format!("contact force, {:.2} m per N", scale))
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 40, y)], arrow_color.stroke_width(LINE)));
        }
        legend(&mut chart, SeriesLabelPosition::LowerRight, LEGEND_SIZE)?;
    }

    // (b) end-effector coordinates over time, with the wall
    {
        let t_end = fig.time.last().copied().unwrap_or(1.0);
        let (lo, hi) = bounds(fig.ee.iter().flat_map(|p| [p.0, p.1]));
        let mut chart = ChartBuilder::on(&rows[1])
            .caption("(b) end-effector coordinates", style(TITLE_SIZE))
            .margin(20)
            .x_label_area_size(70)
            .y_label_area_size(90)
            .build_cartesian_2d(0.0..t_end, padded(lo, hi, 0.1))?;
        mesh(&mut chart, "t [s]", "position [m]", TICK_SIZE, LABEL_SIZE).draw()?;
        for w in &fig.walls {
            // A wall normal to an axis is a constant line on that coordinate.
            let (nx, ny) = w.normal;
            if nx.abs() > 0.999 || ny.abs() > 0.999 {
                let (name, value) = if nx.abs() > 0.999 { (ax, w.offset / nx) } else { (ay, w.offset / ny) };
                chart
                    .draw_series(DashedLineSeries::new(
                        [(0.0, value), (t_end, value)],
                        14,
                        8,
                        BLACK.stroke_width(LINE),
                    ))?
                    .label(format!("wall {name} = {value}"))
                    .legend(|(x, y)| PathElement::new([(x, y), (x + 40, y)], BLACK.stroke_width(LINE)));
            }
        }
        for (i, name) in [ax, ay].iter().enumerate() {
            let color = if i == 0 { RGBColor(200, 40, 40) } else { RGBColor(30, 100, 200) };
            let data = fig.time.iter().zip(&fig.ee).map(move |(t, p)| (*t, if i == 0 { p.0 } else { p.1 }));
            chart
                .draw_series(LineSeries::new(data, color.stroke_width(LINE)))?
                .label(format!("{name}_EE"))
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 40, y)], color.stroke_width(LINE)));
        }
        mark_contact(&mut chart, fig.first_contact)?;
        legend(&mut chart, SeriesLabelPosition::LowerRight, LEGEND_SIZE)?;
    }

    // (c) force over the whole run, (d) around the impact; one column per component
    let t_end = fig.time.last().copied().unwrap_or(1.0);
    for component in 0..2 {
        let name = format!("f{}", fig.axes[component]);
        force_panel(
            &rows[2 + component],
            fig,
            component,
            &format!("(c) {name} over the run"),
            &name,
            0.0..t_end,
            true,
        )?;
        if let Some(t_c) = fig.first_contact {
            let window = (t_c - ZOOM_BEFORE).max(0.0)..(t_c + ZOOM_AFTER).min(t_end);
            force_panel(&rows[4 + component], fig, component, &format!("(d) {name} at impact"), &name, window, false)?;
        }
    }
    Ok(())
}

fn wall_segment(w: &WallLine, x: &Range<f64>, y: &Range<f64>) -> Vec<(f64, f64)> {
    let (nx, ny) = w.normal;
    if ny.abs() < nx.abs() {
        // x = (p - ny y) / nx
        vec![((w.offset - ny * y.start) / nx, y.start), ((w.offset - ny * y.end) / nx, y.end)]
    } else {
        vec![(x.start, (w.offset - nx * x.start) / ny), (x.end, (w.offset - nx * x.end) / ny)]
    }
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

fn force_panel<DB: DrawingBackend>(
    area: &Area<'_, DB>,
    fig: &Figure,
    component: usize,
    caption: &str,
    name: &str,
    window: Range<f64>,
    robust: bool,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let pick = |p: &(f64, f64)| if component == 0 { p.0 } else { p.1 };
    let inside: Vec<usize> = (0..fig.time.len()).filter(|&k| window.contains(&fig.time[k])).collect();
    let mut values: Vec<f64> = inside.iter().map(|&k| pick(&fig.force[k])).collect();
    for (_, e) in &fig.estimates {
        values.extend(inside.iter().map(|&k| pick(&e[k])));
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
    let truth: Vec<(f64, f64)> = inside.iter().map(|&k| (fig.time[k], clip(pick(&fig.force[k])))).collect();
    chart
        .draw_series(LineSeries::new(truth, BLACK.stroke_width(2 * LINE + 1)))?
        .label("true force")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 40, y)], BLACK.stroke_width(2 * LINE + 1)));
    for (i, (method, e)) in fig.estimates.iter().enumerate() {
        let color = method_color(i);
        let data: Vec<(f64, f64)> = inside
            .iter()
            .map(|&k| (fig.time[k], pick(&e[k])))
            .filter(|(_, v)| v.is_finite())
            .map(|(t, v)| (t, clip(v)))
            .collect();
        chart
            .draw_series(LineSeries::new(data, color.stroke_width(LINE)))?
            .label(format!("{method} estimate"))
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 40, y)], color.stroke_width(LINE)));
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
    let position = match (component == 0, robust) {
        (true, true) | (false, false) => SeriesLabelPosition::UpperRight,
        _ => SeriesLabelPosition::LowerRight,
    };
    legend(&mut chart, position, LEGEND_SIZE)?;
    Ok(())
}

/// Writes `<stem>.png` and `<stem>.svg`, each atomically.
pub fn write(fig: &Figure, stem: &Path) -> Result<(), String> {
    register_font();
    let png = stem.with_extension("png");
    atomic::publish(&png, |tmp| {
        let root = BitMapBackend::new(tmp, (WIDTH, HEIGHT)).into_drawing_area();
        draw(&root, fig).map_err(|e| std::io::Error::other(e.to_string()))?;
        root.present().map_err(|e| std::io::Error::other(e.to_string()))
    })
    .map_err(|e: std::io::Error| format!("{}: {e}", png.display()))?;
    let svg = stem.with_extension("svg");
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, (WIDTH, HEIGHT)).into_drawing_area();
        draw(&root, fig).map_err(|e| format!("{}: {e}", svg.display()))?;
        root.present().map_err(|e| format!("{}: {e}", svg.display()))?;
    }
    atomic::write(&svg, text.as_bytes()).map_err(|e| format!("{}: {e}", svg.display()))
}
