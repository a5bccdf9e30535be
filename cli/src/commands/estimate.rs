//! `am estimate`: a flight log replayed through one estimator, the
//! estimates written as CSV.

use std::io;
use std::path::Path;

use estimator::{GeneratedModel, Method, Resolution};
use sim::params::Overrides;

use flightlog::message::Format;
use flightlog::replay::EstimateWriter;

use super::flight::{unshown_warnings, warn};
use crate::args::KalmanArgs;

/// What `am estimate` was asked for, beside the model.
pub struct EstimateArgs<'a> {
    /// The method.
    pub method: Method,
    /// Bandwidth of the methods that filter [Hz].
    pub bandwidth: f64,
    /// The Kalman filter's flags.
    pub kalman: &'a KalmanArgs,
    /// Row weights of the weighted estimate (`--weights`).
    pub weights: &'a Option<Vec<f64>>,
    /// When an estimate resolves the force.
    pub resolution: Resolution,
    /// Parameter overrides.
    pub overrides: Overrides,
    /// The log (`-`: stdin).
    pub input: &'a Path,
    /// The log map (`--map`): a preset's name or a TOML file.
    pub map: &'a Option<String>,
    /// The output rate of a multi-rate log (`--rate`) [Hz].
    pub rate: Option<f64>,
    /// The output CSV.
    pub out: &'a Path,
}

/// Replays the log for model `G`.
pub fn estimate_model<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    args: &EstimateArgs<'_>,
) -> Result<bool, String> {
    let weights = match args.weights {
        Some(w) if w.len() != NV => {
            return Err(format!(
                "--weights: {} values given, {} has {NV} speeds ({})",
                w.len(),
                G::NAME,
                G::VELOCITIES.join(", ")
            ))
        }
        Some(w) => Some(estimator::nalgebra::SVector::<f64, NV>::from_column_slice(w)),
        None => None,
    };
    let kalman = args.kalman.options::<NV>(&G::VELOCITIES)?;
    let settings =
        estimator::EstimatorSettings { bandwidth: args.bandwidth, weights, resolution: args.resolution, kalman };
    let model = args.overrides.model::<G, NQ, NV, NU, NF>()?;
    let origin = args.input.display().to_string();
    let format = if origin == "-" {
        Format::Csv
    } else {
        Format::of_file(args.input).map_err(|e| format!("{origin}: cannot open: {e}"))?
    };
    if super::flight::is_mapped(&origin, format, args.map.as_deref())? {
        if origin == "-" {
            return Err("--map: a mapped log is read from a file (it is read twice), not stdin".into());
        }
        return flight_log(args, model, &settings, format);
    }
    if args.rate.is_some() {
        return Err(format!("--rate: {origin} is a uniform-rate CSV, estimated at its own rows (or give a --map)"));
    }
    let reader: Box<dyn std::io::Read> = if origin == "-" {
        Box::new(io::stdin().lock())
    } else {
        Box::new(std::fs::File::open(args.input).map_err(|e| format!("{origin}: cannot open: {e}"))?)
    };
    // Decided before anything is read: the output never replaces the log.
    let mut out = flightlog::output::Stream::open(args.out, &[args.input])?;
    // The filter's thrust-scale estimate is a column when it is estimated.
    let thrust_scale = settings.reports_thrust_scale(args.method);
    let extra: Vec<String> = if thrust_scale { vec!["thrust_scale".into()] } else { Vec::new() };
    let mut writer = EstimateWriter::with_extra(out.writer(), &G::FORCE_AXES, &extra)
        .map_err(|e| format!("{}: {e}", args.out.display()))?;
    let mut warnings = 0usize;
    let replayed = flightlog::replay::replay_into(
        model,
        args.method,
        &settings,
        &flightlog::replay::Limits::default(),
        io::BufReader::new(reader),
        &mut |row| {
            let values = [row.thrust_scale];
            writer.row_with(row, if thrust_scale { &values } else { &[] }).map_err(io::Error::other)
        },
        &mut |w| warn(&origin, &mut warnings, w),
    );
    let rows = conclude(args, &origin, replayed, writer, warnings)?;
    out.commit().map_err(|e| format!("{}: {e}", args.out.display()))?;
    eprintln!("{origin}: {rows} rows, {} estimate, written to {}", args.method.name(), args.out.display());
    Ok(true)
}

/// A flight-stack log (ULog, MCAP): indexed, mapped, checked against the
/// model, and replayed sensor by sensor.
fn flight_log<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    args: &EstimateArgs<'_>,
    model: estimator::Model<G, NQ, NV, NU, NF>,
    settings: &estimator::EstimatorSettings<NV>,
    format: Format,
) -> Result<bool, String> {
    let origin = args.input.display().to_string();
    let (flightlog::source::Mapped { index, damaged, map: mut compiled, .. }, messages) =
        super::flight::open(args.input, format, args.map.as_deref(), &model)?;
    let extra = flightlog::multirate::extra_columns(&compiled, args.method, settings);
    let mut out = flightlog::output::Stream::open(args.out, &[args.input])?;
    let mut writer = EstimateWriter::with_extra(out.writer(), &G::FORCE_AXES, &extra)
        .map_err(|e| format!("{}: {e}", args.out.display()))?;
    let mut warnings = 0usize;
    let replayed = flightlog::multirate::replay_stream(
        model,
        args.method,
        settings,
        &flightlog::multirate::StreamOptions { rate: args.rate },
        &mut compiled,
        &index,
        messages,
        &mut |row, extra| writer.row_with(row, extra).map_err(io::Error::other),
        &mut |w| {
            // The second pass meets the damage the first pass reported: say it once.
            if damaged.as_ref() != Some(&w) {
                warn(&origin, &mut warnings, w)
            }
        },
    );
    let rows = conclude(args, &origin, replayed, writer, warnings)?;
    out.commit().map_err(|e| format!("{}: {e}", args.out.display()))?;
    eprintln!("{origin}: {rows} rows, {} estimate, written to {}", args.method.name(), args.out.display());
    Ok(true)
}

/// A replay's end: its problems printed (the output is then not kept) or
/// the rows flushed; the number of rows.
fn conclude<W: io::Write>(
    args: &EstimateArgs<'_>,
    origin: &str,
    replayed: Result<usize, Vec<String>>,
    mut writer: EstimateWriter<W>,
    warnings: usize,
) -> Result<usize, String> {
    let rows = match replayed {
        Ok(rows) => rows,
        Err(problems) => {
            for p in &problems {
                eprintln!("{origin}: {p}");
            }
            return Err(format!("{origin}: {} problem(s); {} was not written", problems.len(), args.out.display()));
        }
    };
    unshown_warnings(origin, warnings);
    writer.flush().map_err(|e| format!("{}: {e}", args.out.display()))?;
    Ok(rows)
}
