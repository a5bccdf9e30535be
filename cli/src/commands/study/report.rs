//! What `am study` writes: the records as CSV, a markdown summary (the
//! README embeds it) and three figures, each file atomically.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use plotters::prelude::*;

use estimator::Method;
use flightlog::format::Numbers;
use flightlog::output as atomic;

use super::cases::{
    at_default_lag, best_bandwidth, mean, selects, Record, BANDWIDTHS, LAGS, LEARNED, MODEL_ERRORS, NOISE_LEVELS,
    REALISTIC, ROTOR_LAG,
};
use crate::figures::{legend, mesh, method_color, register_font, style};

const WIDTH: u32 = 1800;

/// One figure of a record, for plotting.
type Metric = fn(&Record) -> f64;
const LINE: u32 = 3;

/// `axes`: the force axis names (`fx`, `fy`), for the bias columns.
pub fn write_csv(records: &[Record], axes: &[&str], path: &Path) -> Result<(), String> {
    atomic::publish(path, |tmp| {
        let mut w = csv::Writer::from_path(tmp)?;
        let mut header: Vec<String> = [
            "group",
            "condition",
            "noise_level",
            "rotor_lag",
            "thrust_error",
            "link_mass_error",
            "base_mass_error",
            "seed",
            "accelerometer",
            "method",
            "bandwidth",
            "lag",
            "rmse_free_flight",
            "rmse_impact",
            "rmse_steady",
            "rmse_total",
            "steady_bias",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        header.extend(axes.iter().map(|a| format!("steady_bias_{a}")));
        header.extend(
            ["time_to_90", "settling_time", "free_flight_peak_after_1s", "rmse_free_flight_after_2s"]
                .iter()
                .map(|s| s.to_string()),
        );
        w.write_record(&header)?;
        let mut numbers = Numbers::default();
        for r in records {
            let c = &r.case;
            let mut fields = vec![c.group.to_string(), c.condition.clone()];
            for v in [c.noise_level, c.rotor_lag, c.thrust_error, c.link_mass_error, c.base_mass_error] {
                fields.push(numbers.format(v).to_string());
            }
            fields.push(c.seed.to_string());
            fields.push(u8::from(c.accelerometer).to_string());
            fields.push(r.method.to_string());
            let optional =
                |v: Option<f64>, numbers: &mut Numbers| v.map_or(String::new(), |v| numbers.format(v).to_string());
            fields.push(optional(r.bandwidth, &mut numbers));
            fields.push(optional(r.lag, &mut numbers));
            for v in [r.rmse_free_flight, r.rmse_impact, r.rmse_steady, r.rmse_total, r.steady_bias] {
                fields.push(numbers.format(v).to_string());
            }
            for v in &r.steady_bias_components {
                fields.push(numbers.format(*v).to_string());
            }
            fields.push(optional(r.time_to_90, &mut numbers));
            fields.push(optional(r.settling_time, &mut numbers));
            fields.push(numbers.format(r.free_flight_peak_after_1s).to_string());
            fields.push(numbers.format(r.rmse_free_flight_after_2s).to_string());
            w.write_record(&fields)?;
        }
        w.flush()?;
        Ok(())
    })
    .map_err(|e: csv::Error| format!("{}: {e}", path.display()))
}

/// Mean `metric` of `method` at a noise level; the methods with a bandwidth
/// at the observer's best one for that level, the filtered dynamic estimate
/// too (a fair comparison).
fn noise_metric(records: &[Record], level: f64, method: Method, metric: impl Fn(&Record) -> f64) -> f64 {
    let bw = best_bandwidth(records, level);
    mean(records, |r| selects(r, "noise", level, method.name(), bw), metric)
}

fn label(method: Method, bandwidth: f64) -> String {
    if method.has_bandwidth() {
        format!("{} ({} Hz)", method.name(), bandwidth)
    } else {
        method.name().to_string()
    }
}

/// The markdown summary.
pub fn markdown(records: &[Record], seeds: usize) -> String {
    let mut s = String::new();
    let best: Vec<f64> = NOISE_LEVELS.iter().map(|&l| best_bandwidth(records, l)).collect();
    writeln!(s, "Whole-run RMSE [N] of each method against the noise level (multiples of the realistic sensor set), mean over {seeds} seeds; the observer and the filtered dynamic estimate at the observer's best bandwidth for that level (in parentheses, Hz).\n").unwrap();
    write!(s, "| method |").unwrap();
    for (level, bw) in NOISE_LEVELS.iter().zip(&best) {
        write!(s, " {level}x ({bw} Hz) |").unwrap();
    }
    writeln!(s).unwrap();
    writeln!(s, "|---|{}", "---:|".repeat(NOISE_LEVELS.len())).unwrap();
    for method in Method::ALL {
        write!(s, "| {} |", method.name()).unwrap();
        for &level in &NOISE_LEVELS {
            write!(s, " {:.3e} |", noise_metric(records, level, method, |r| r.rmse_total)).unwrap();
        }
        writeln!(s).unwrap();
    }

    let bw = best_bandwidth(records, REALISTIC);
    writeln!(s, "\nAt realistic noise ({REALISTIC}x), per phase, mean over {seeds} seeds:\n").unwrap();
    writeln!(s, "| method | RMSE free flight [N] | RMSE impact [N] | RMSE steady [N] | RMSE all [N] | steady bias [N] | time to 90 % [ms] | settling [ms] |").unwrap();
    writeln!(s, "|---|---:|---:|---:|---:|---:|---:|---:|").unwrap();
    for method in Method::ALL {
        let m = |f: &dyn Fn(&Record) -> f64| noise_metric(records, REALISTIC, method, f);
        writeln!(
            s,
            "| {} | {:.3e} | {:.3e} | {:.3e} | {:.3e} | {:.3e} | {:.1} | {} |",
            label(method, bw),
            m(&|r| r.rmse_free_flight),
            m(&|r| r.rmse_impact),
            m(&|r| r.rmse_steady),
            m(&|r| r.rmse_total),
            m(&|r| r.steady_bias),
            m(&|r| r.time_to_90.unwrap_or(f64::NAN)) * 1e3,
            settling(records, |r| selects(r, "noise", REALISTIC, method.name(), bw)),
        )
        .unwrap();
    }
    writeln!(s, "\n(Settling: the first time after first contact from which the error stays within 10 % of the steady force for 0.2 s, mean over the seeds that settle; \"never\" when none does. The Kalman filter and the smoother estimate the thrust scale and are told the sensors' noise.)").unwrap();

    writeln!(s, "\nWhat the base accelerometer buys (TDK ICM-42688-P noise density, 20 mg bias per axis, estimated by the filter), realistic noise, mean over {seeds} seeds:\n").unwrap();
    writeln!(s, "| method | RMSE free flight [N] | RMSE impact [N] | RMSE steady [N] | RMSE all [N] | settling [ms] |")
        .unwrap();
    writeln!(s, "|---|---:|---:|---:|---:|---:|").unwrap();
    for method in [Method::Kalman, Method::Smoother] {
        for (group, what) in [("noise", "without"), ("accelerometer", "with")] {
            let keep = |r: &Record| selects(r, group, REALISTIC, method.name(), bw);
            phase_row(&mut s, &format!("{}, {what} accelerometer", method.name()), records, keep);
        }
    }

    writeln!(s, "\nThe fixed-lag smoother against its lag (each estimate made that long after its sample), realistic noise, mean over {seeds} seeds, between the filter and the offline smoother:\n").unwrap();
    writeln!(s, "| method | RMSE free flight [N] | RMSE impact [N] | RMSE steady [N] | RMSE all [N] | settling [ms] |")
        .unwrap();
    writeln!(s, "|---|---:|---:|---:|---:|---:|").unwrap();
    let lag_rows = core::iter::once((Method::Kalman, None))
        .chain(LAGS.iter().map(|&l| (Method::FixedLag, Some(l))))
        .chain(core::iter::once((Method::Smoother, None)));
    for (method, lag) in lag_rows {
        let keep = |r: &Record| {
            r.case.group == "noise" && r.case.noise_level == REALISTIC && r.method == method.name() && r.lag == lag
        };
        let name = match lag {
            Some(l) => format!("fixed-lag, {} ms", l * 1e3),
            None => method.name().to_string(),
        };
        phase_row(&mut s, &name, records, keep);
    }

    // One row per method, one column per model error of the truth.
    let bw0 = best_bandwidth(records, 0.0);
    let model_error_table = |s: &mut String, caption: &str, metric: Metric| {
        writeln!(s, "\n{caption}\n").unwrap();
        write!(s, "| method |").unwrap();
        for (name, ..) in MODEL_ERRORS {
            write!(s, " {name} |").unwrap();
        }
        writeln!(s).unwrap();
        writeln!(s, "|---|{}", "---:|".repeat(MODEL_ERRORS.len())).unwrap();
        for method in Method::ALL {
            write!(s, "| {} |", label(method, bw0)).unwrap();
            for (name, ..) in MODEL_ERRORS {
                let keep = |r: &Record| {
                    r.case.condition == name
                        && r.method == method.name()
                        && r.bandwidth.is_none_or(|b| b == bw0)
                        && at_default_lag(r)
                };
                write!(s, " {:.2e} |", mean(records, keep, metric)).unwrap();
            }
            writeln!(s).unwrap();
        }
    };
    model_error_table(&mut s, "Steady-contact bias |mean estimate - mean true force| [N] (the true force is about 0.15 N) when the simulated truth differs from the model the estimators use (noise-free, one seed):", |r| r.steady_bias);
    model_error_table(&mut s, &format!("Free-flight RMSE [N] from {LEARNED} s to first contact under the same model errors (what is left once the Kalman filter has learned the thrust scale):"), |r| r.rmse_free_flight_after_2s);

    let lag_ms = ROTOR_LAG * 1e3;
    writeln!(s, "\nWhole-run RMSE [N] without and with a {lag_ms} ms first-order rotor lag (the estimators see the commanded thrust), mean over {seeds} seeds, bandwidths as above:\n").unwrap();
    writeln!(s, "| method | no noise | no noise, lag | {REALISTIC}x noise | {REALISTIC}x noise, lag |").unwrap();
    writeln!(s, "|---|---:|---:|---:|---:|").unwrap();
    for method in Method::ALL {
        write!(s, "| {} |", method.name()).unwrap();
        for level in [0.0, REALISTIC] {
            let bw = best_bandwidth(records, level);
            for group in ["noise", "rotor lag"] {
                write!(
                    s,
                    " {:.3e} |",
                    mean(records, |r| selects(r, group, level, method.name(), bw), |r| r.rmse_total)
                )
                .unwrap();
            }
        }
        writeln!(s).unwrap();
    }
    s
}

/// A table row `| name | RMSE free flight | impact | steady | all | settling |`,
/// each the mean over the records `keep` selects.
fn phase_row(s: &mut String, name: &str, records: &[Record], keep: impl Fn(&Record) -> bool + Copy) {
    let m = |f: &dyn Fn(&Record) -> f64| mean(records, keep, f);
    writeln!(
        s,
        "| {name} | {:.3e} | {:.3e} | {:.3e} | {:.3e} | {} |",
        m(&|r| r.rmse_free_flight),
        m(&|r| r.rmse_impact),
        m(&|r| r.rmse_steady),
        m(&|r| r.rmse_total),
        settling(records, keep),
    )
    .unwrap();
}

/// Mean settling time [ms] of the records `keep` selects that settle, or "never".
fn settling(records: &[Record], keep: impl Fn(&Record) -> bool) -> String {
    let times: Vec<f64> = records.iter().filter(|r| keep(r)).filter_map(|r| r.settling_time).collect();
    if times.is_empty() {
        "never".to_string()
    } else {
        format!("{:.0}", times.iter().sum::<f64>() / times.len() as f64 * 1e3)
    }
}

fn noise_label(i: usize) -> String {
    NOISE_LEVELS.get(i).map_or(String::new(), |l| format!("{l}x"))
}

fn save(
    path: &Path,
    height: u32,
    draw: impl Fn(&DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>) -> Result<(), String>,
    draw_svg: impl Fn(&DrawingArea<SVGBackend<'_>, plotters::coord::Shift>) -> Result<(), String>,
) -> Result<Vec<PathBuf>, String> {
    register_font();
    let png = path.with_extension("png");
    atomic::publish(&png, |tmp| {
        let root = BitMapBackend::new(tmp, (WIDTH, height)).into_drawing_area();
        draw(&root).map_err(std::io::Error::other)?;
        root.present().map_err(|e| std::io::Error::other(e.to_string()))
    })
    .map_err(|e: std::io::Error| format!("{}: {e}", png.display()))?;
    let svg = path.with_extension("svg");
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, (WIDTH, height)).into_drawing_area();
        draw_svg(&root)?;
        root.present().map_err(|e| e.to_string())?;
    }
    atomic::write(&svg, text.as_bytes()).map_err(|e| format!("{}: {e}", svg.display()))?;
    Ok(vec![png, svg])
}

macro_rules! both_backends {
    ($f:ident, $($arg:expr),*) => {
        (|root: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>| $f(root, $($arg),*),
         |root: &DrawingArea<SVGBackend<'_>, plotters::coord::Shift>| $f(root, $($arg),*))
    };
}

fn log_range(values: impl Iterator<Item = f64>) -> std::ops::Range<f64> {
    let (lo, hi) = values
        .filter(|v| v.is_finite() && *v > 0.0)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if !lo.is_finite() {
        return 1e-6..1.0;
    }
    lo / 2.0..hi * 2.0
}

fn draw_noise<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    records: &[Record],
) -> Result<(), String> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(err)?;
    let root = root
        .titled("RMSE against sensor noise (mean over seeds; bandwidths: the observer's best)", style(34))
        .map_err(err)?;
    let panels = root.split_evenly((2, 2));
    let metrics: [(&str, Metric); 4] = [
        ("free flight", |r| r.rmse_free_flight),
        ("impact (first 0.5 s of contact)", |r| r.rmse_impact),
        ("steady contact (last 2 s)", |r| r.rmse_steady),
        ("whole run", |r| r.rmse_total),
    ];
    for (panel, (name, metric)) in panels.iter().zip(metrics) {
        let series: Vec<(Method, Vec<f64>)> = Method::ALL
            .iter()
            .map(|&m| (m, NOISE_LEVELS.iter().map(|&l| noise_metric(records, l, m, metric)).collect()))
            .collect();
        let range = log_range(series.iter().flat_map(|(_, v)| v.iter().copied()));
        let mut chart = ChartBuilder::on(panel)
            .caption(format!("RMSE {name}"), style(30))
            .margin(20)
            .x_label_area_size(70)
            .y_label_area_size(110)
            .build_cartesian_2d(-0.3f64..(NOISE_LEVELS.len() as f64 - 0.7), range.log_scale())
            .map_err(err)?;
        mesh(&mut chart, "sensor noise (x realistic)", "RMSE [N]", 22, 26)
            .x_labels(NOISE_LEVELS.len())
            .x_label_formatter(&|x| noise_label(x.round() as usize))
            .y_label_formatter(&|y| format!("{y:.0e}"))
            .draw()
            .map_err(err)?;
        for (i, (method, values)) in series.iter().enumerate() {
            let color = method_color(i);
            let points: Vec<(f64, f64)> =
                values.iter().enumerate().map(|(k, v)| (k as f64, *v)).filter(|(_, v)| *v > 0.0).collect();
            chart
                .draw_series(LineSeries::new(points.clone(), color.stroke_width(LINE)))
                .map_err(err)?
                .label(method.name())
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 40, y)], color.stroke_width(LINE)));
            chart.draw_series(points.iter().map(|p| Circle::new(*p, 6, color.filled()))).map_err(err)?;
        }
        legend(&mut chart, SeriesLabelPosition::LowerRight, 22).map_err(err)?;
    }
    Ok(())
}

fn draw_bandwidth<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    records: &[Record],
) -> Result<(), String> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(err)?;
    let curve = |method: &str, level: f64| -> Vec<(f64, f64)> {
        BANDWIDTHS
            .iter()
            .map(|&bw| {
                (
                    bw,
                    mean(
                        records,
                        |r| selects(r, "noise", level, method, bw) && r.bandwidth.is_some(),
                        |r| r.rmse_total,
                    ),
                )
            })
            .collect()
    };
    let all: Vec<f64> = NOISE_LEVELS
        .iter()
        .flat_map(|&l| curve("momentum", l).into_iter().chain(curve("dynamic-filtered", l)).map(|p| p.1))
        .collect();
    let mut chart = ChartBuilder::on(root)
        .caption(
            "Whole-run RMSE against bandwidth: momentum observer (solid), filtered dynamic estimate (dashed)",
            style(30),
        )
        .margin(25)
        .x_label_area_size(80)
        .y_label_area_size(120)
        .build_cartesian_2d(
            (BANDWIDTHS[0] * 0.8..BANDWIDTHS[BANDWIDTHS.len() - 1] * 1.25).log_scale(),
            log_range(all.into_iter()).log_scale(),
        )
        .map_err(err)?;
    mesh(&mut chart, "bandwidth [Hz]", "RMSE over the whole run [N]", 24, 28)
        .y_label_formatter(&|y| format!("{y:.0e}"))
        .draw()
        .map_err(err)?;
    for (i, &level) in NOISE_LEVELS.iter().enumerate() {
        let color = method_color(i);
        chart
            .draw_series(LineSeries::new(curve("momentum", level), color.stroke_width(LINE)))
            .map_err(err)?
            .label(format!("noise {level}x"))
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 40, y)], color.stroke_width(LINE)));
        chart
            .draw_series(DashedLineSeries::new(curve("dynamic-filtered", level), 12, 8, color.stroke_width(LINE)))
            .map_err(err)?;
        let best = best_bandwidth(records, level);
        if let Some(p) = curve("momentum", level).into_iter().find(|p| p.0 == best) {
            chart.draw_series(std::iter::once(Circle::new(p, 9, color.filled()))).map_err(err)?;
        }
    }
    legend(&mut chart, SeriesLabelPosition::UpperRight, 24).map_err(err)?;
    Ok(())
}

fn draw_model_error<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    records: &[Record],
) -> Result<(), String> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(err)?;
    let bw = best_bandwidth(records, 0.0);
    let series: Vec<(Method, Vec<f64>)> = Method::ALL
        .iter()
        .map(|&m| {
            let values = MODEL_ERRORS
                .iter()
                .map(|(name, ..)| {
                    mean(
                        records,
                        |r| {
                            r.case.condition == *name
                                && r.method == m.name()
                                && r.bandwidth.is_none_or(|b| b == bw)
                                && at_default_lag(r)
                        },
                        |r| r.steady_bias,
                    )
                })
                .collect();
            (m, values)
        })
        .collect();
    let (lo, hi) =
        series.iter().flat_map(|(_, v)| v.iter().copied()).fold((0.0f64, 0.0f64), |(lo, hi), v| (lo.min(v), hi.max(v)));
    let pad = (hi - lo).max(1e-6) * 0.15;
    let mut chart = ChartBuilder::on(root)
        .caption("Steady-contact bias |mean estimate - mean true force| under model error (noise-free)", style(32))
        .margin(25)
        .x_label_area_size(80)
        .y_label_area_size(120)
        .build_cartesian_2d(-0.5f64..(MODEL_ERRORS.len() as f64 - 0.5), (lo - pad)..(hi + pad))
        .map_err(err)?;
    mesh(&mut chart, "model error of the simulated truth", "bias [N]", 22, 28)
        .x_labels(MODEL_ERRORS.len())
        .x_label_formatter(&|x| MODEL_ERRORS.get(x.round() as usize).map_or(String::new(), |m| m.0.to_string()))
        .draw()
        .map_err(err)?;
    let n = series.len() as f64;
    for (i, (method, values)) in series.iter().enumerate() {
        let color = method_color(i);
        // Side by side within each case, so that equal biases stay visible.
        let offset = (i as f64 - (n - 1.0) / 2.0) * 0.1;
        let points: Vec<(f64, f64)> = values.iter().enumerate().map(|(k, v)| (k as f64 + offset, *v)).collect();
        chart
            .draw_series(
                points.iter().map(|&(x, y)| PathElement::new([(x, 0.0), (x, y)], color.stroke_width(LINE + 3))),
            )
            .map_err(err)?
            .label(label(*method, bw))
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 40, y)], color.stroke_width(LINE + 3)));
    }
    chart
        .draw_series(LineSeries::new([(-0.5, 0.0), (MODEL_ERRORS.len() as f64 - 0.5, 0.0)], BLACK.stroke_width(1)))
        .map_err(err)?;
    legend(&mut chart, SeriesLabelPosition::LowerLeft, 22).map_err(err)?;
    Ok(())
}

/// Writes study.csv, study.md and the three figures into `out`; returns the paths.
pub fn write_all(records: &[Record], axes: &[&str], seeds: usize, out: &Path) -> Result<Vec<PathBuf>, String> {
    std::fs::create_dir_all(out).map_err(|e| format!("{}: cannot create: {e}", out.display()))?;
    let mut written = Vec::new();
    let csv_path = out.join("study.csv");
    write_csv(records, axes, &csv_path)?;
    written.push(csv_path);
    let md = out.join("study.md");
    atomic::write(&md, markdown(records, seeds).as_bytes()).map_err(|e| format!("{}: {e}", md.display()))?;
    written.push(md);
    let (a, b) = both_backends!(draw_noise, records);
    written.extend(save(&out.join("study_noise"), 1500, a, b)?);
    let (a, b) = both_backends!(draw_bandwidth, records);
    written.extend(save(&out.join("study_bandwidth"), 1000, a, b)?);
    let (a, b) = both_backends!(draw_model_error, records);
    written.extend(save(&out.join("study_model_error"), 1000, a, b)?);
    Ok(written)
}
