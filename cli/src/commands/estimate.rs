//! `am estimate`: a flight log replayed through one estimator, the
//! estimates written as CSV.

use std::io;
use std::path::Path;

use estimator::{GeneratedModel, Method, Resolution};
use sim::params::Overrides;

use flightlog::replay::EstimateWriter;

use crate::args::KalmanArgs;

/// Warnings printed before the rest are only counted.
const MAX_WARNINGS_SHOWN: usize = 50;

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
    let reader: Box<dyn std::io::Read> = if origin == "-" {
        Box::new(io::stdin().lock())
    } else {
        Box::new(std::fs::File::open(args.input).map_err(|e| format!("{origin}: cannot open: {e}"))?)
    };
    // Decided before anything is read: the output never replaces the log.
    let mut out = flightlog::output::Stream::open(args.out, &[args.input])?;
    let mut writer =
        EstimateWriter::new(out.writer(), &G::FORCE_AXES).map_err(|e| format!("{}: {e}", args.out.display()))?;
    let mut warnings = 0usize;
    let replayed = flightlog::replay::replay_into(
        model,
        args.method,
        &settings,
        &flightlog::replay::Limits::default(),
        io::BufReader::new(reader),
        &mut |row| writer.row(row).map_err(io::Error::other),
        &mut |w| {
            warnings += 1;
            if warnings <= MAX_WARNINGS_SHOWN {
                eprintln!("{origin}: warning: {w}");
            }
        },
    );
    let rows = match replayed {
        Ok(rows) => rows,
        Err(problems) => {
            for p in &problems {
                eprintln!("{origin}: {p}");
            }
            drop(writer);
            drop(out);
            return Err(format!("{origin}: {} problem(s); {} was not written", problems.len(), args.out.display()));
        }
    };
    if warnings > MAX_WARNINGS_SHOWN {
        eprintln!("{origin}: {} more warning(s) not shown", warnings - MAX_WARNINGS_SHOWN);
    }
    writer.flush().map_err(|e| format!("{}: {e}", args.out.display()))?;
    drop(writer);
    out.commit().map_err(|e| format!("{}: {e}", args.out.display()))?;
    eprintln!("{origin}: {rows} rows, {} estimate, written to {}", args.method.name(), args.out.display());
    Ok(true)
}
