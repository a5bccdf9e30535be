//! The figures `am sim` and `am study` draw, and what they share: one
//! embedded font, one palette, one style of axes and legends.
//!
//! `run.rs` draws a run (the paper's Fig. 4), its long series thinned by
//! `decimate.rs` to what the pixels show; the study's figures are in
//! `commands/study/report.rs`.

use std::sync::Once;

use plotters::coord::ranged1d::ValueFormatter;
use plotters::prelude::*;
use plotters::style::FontStyle;

mod decimate;
pub mod run;

const FONT: &str = "sans-serif";

pub(crate) fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular())
            .unwrap_or_else(|_| panic!("the embedded DejaVu Sans font is a valid TTF"));
    });
}

/// Colours of the true force and of each method's estimate.
pub(crate) fn method_color(index: usize) -> RGBColor {
    const PALETTE: [RGBColor; 8] = [
        RGBColor(230, 120, 20),  // orange
        RGBColor(30, 100, 200),  // blue
        RGBColor(40, 160, 70),   // green
        RGBColor(170, 50, 160),  // purple
        RGBColor(200, 40, 40),   // red
        RGBColor(110, 110, 110), // grey
        RGBColor(0, 170, 170),   // teal
        RGBColor(140, 90, 40),   // brown
    ];
    PALETTE[index % PALETTE.len()]
}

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
