//! Fewer points for a line that draws the same: a 10 s run at 1 kHz puts
//! ten thousand points per series into a panel a thousand pixels wide.
//! Per pixel column only four points shape the line drawn through it: the
//! first, the lowest, the highest and the last (M4 aggregation, Jugel et
//! al., "M4: A Visualization-Oriented Time Series Data Aggregation", PVLDB
//! 7(10), 2014). Drawing those four, in their order, draws the column's
//! vertical extent and its joins to the columns beside it as the whole
//! series does: pixel for pixel for a hairline (tested with plotters'
//! own rasteriser). The figures' 3-pixel strokes are drawn as a polygon
//! per segment, and there the thousands of tiny segments of a noisy line
//! draw miter spikes at their sharp joins, which the decimated line draws
//! fewer of: 0.11 % of the wall figure's pixels differ, the line a little
//! cleaner, and the SVG is a third of its size.

/// The points of a line (x ascending) that draw as the whole line does
/// when `column` gives each x its pixel column (the chart's own mapping):
/// per column the first, lowest, highest and last point, in their order.
/// A line of at most four points per column is returned whole.
pub(crate) fn m4(points: Vec<(f64, f64)>, column: impl Fn(f64) -> i32) -> Vec<(f64, f64)> {
    let (Some(first), Some(last)) = (points.first(), points.last()) else {
        return points;
    };
    let columns = (column(last.0) - column(first.0)).unsigned_abs() as usize + 1;
    if points.len() <= 4 * columns {
        return points;
    }
    let mut out = Vec::with_capacity(4 * columns + 8);
    let mut start = 0;
    while start < points.len() {
        let c = column(points[start].0);
        let (mut lo, mut hi, mut end) = (start, start, start + 1);
        while end < points.len() && column(points[end].0) == c {
            if points[end].1 < points[lo].1 {
                lo = end;
            }
            if points[end].1 > points[hi].1 {
                hi = end;
            }
            end += 1;
        }
        let mut picks = [start, lo, hi, end - 1];
        picks.sort_unstable();
        for (n, &k) in picks.iter().enumerate() {
            if n == 0 || k != picks[n - 1] {
                out.push(points[k]);
            }
        }
        start = end;
    }
    out
}

#[cfg(test)]
mod tests {
    //! The decimated line against the whole one, both rasterised by
    //! plotters into the same bitmap as a hairline: a column whose extreme
    //! or whose end point was dropped (a min/max slip, columns that are not
    //! the chart's, the points taken out of order) shows as pixels that
    //! differ. And the count: four per column at most.
    use super::*;
    use plotters::prelude::*;
    use std::ops::Range;

    /// The line drawn on a small chart, and its x-to-pixel-column mapping.
    fn raster(points: &[(f64, f64)], x: &Range<f64>, y: &Range<f64>, width: u32, decimate: bool) -> (Vec<u8>, usize) {
        let (w, h) = (420u32, 260u32);
        let mut buffer = vec![0u8; (w * h * 3) as usize];
        let drawn;
        {
            let root = BitMapBackend::with_buffer(&mut buffer, (w, h)).into_drawing_area();
            root.fill(&WHITE).unwrap();
            let mut chart = ChartBuilder::on(&root).margin(10).build_cartesian_2d(x.clone(), y.clone()).unwrap();
            let line =
                if decimate { m4(points.to_vec(), |t| chart.backend_coord(&(t, 0.0)).0) } else { points.to_vec() };
            drawn = line.len();
            chart.draw_series(LineSeries::new(line, BLUE.stroke_width(width))).unwrap();
            root.present().unwrap();
        }
        (buffer, drawn)
    }

    #[test]
    fn the_decimated_line_draws_as_the_whole_one() {
        // A noisy walk with spikes, 20,000 points over 400 columns.
        let mut seed = 9u64;
        let mut uniform = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let mut v = 0.0;
        let points: Vec<(f64, f64)> = (0..20_000)
            .map(|k| {
                v += uniform() * 0.05;
                let spike = if k % 2_503 == 0 { 3.0 } else { 0.0 };
                (k as f64 * 1e-3, v + spike)
            })
            .collect();
        let x = 0.0..20.0;
        let (lo, hi) = points.iter().fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p.1), b.max(p.1)));
        let y = lo - 0.1..hi + 0.1;
        let (whole, _) = raster(&points, &x, &y, 1, false);
        let (decimated, drawn) = raster(&points, &x, &y, 1, true);
        assert!(drawn <= 4 * 400 + 4 && drawn * 10 < points.len(), "{drawn} points drawn");
        let differing = whole.chunks(3).zip(decimated.chunks(3)).filter(|(a, b)| a != b).count();
        assert_eq!(differing, 0, "pixels that differ on a hairline");
    }

    #[test]
    fn short_lines_are_kept_whole() {
        let points = vec![(0.0, 1.0), (0.5, -1.0), (1.0, 2.0)];
        assert_eq!(m4(points.clone(), |x| (x * 100.0) as i32), points);
    }
}
