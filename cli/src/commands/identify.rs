//! `am identify`: the model's parameters fitted to a flight log (see the
//! `identify` crate), the report printed, the estimates written as a
//! parameter file that `--params` reads.

use std::fmt::Write as _;
use std::path::Path;

use estimator::{GeneratedModel, Parameters};
use flightlog::csv_log::{CsvLog, LogSample};
use flightlog::logmap::{Channel, CompiledMap, LogIndex};
use flightlog::message::Format;
use flightlog::source::Mapped;
use sim::params::Overrides;

/// The memory the log's rows may take [bytes]: 1 GiB, about 3 h of a
/// spatial4 log at 1 kHz (a fit uses at most 100,000 of its samples).
const MAX_LOG_BYTES: usize = 1 << 30;

/// What `am identify` was asked for, beside the model.
pub struct IdentifyArgs<'a> {
    /// The parameters to fit.
    pub fit: &'a [String],
    /// `--window T0:T1` ranges.
    pub windows: &'a [String],
    /// `--known-force`.
    pub known_force: &'a Option<Vec<f64>>,
    /// Half the differentiator's window [s].
    pub half_window: f64,
    /// The starting parameters.
    pub overrides: Overrides,
    /// The log.
    pub input: &'a Path,
    /// `--map`: a preset's name or a TOML file (flight-stack logs).
    pub map: &'a Option<String>,
    /// The parameter file written.
    pub out: &'a Path,
    /// `--static`: a static arm calibration, with `--static-speed`.
    pub static_speed: Option<f64>,
}

/// `T0:T1` as seconds.
fn window(text: &str) -> Result<(f64, f64), String> {
    let parse = |s: &str| s.trim().parse::<f64>().ok().filter(|x| x.is_finite());
    match text.split_once(':').map(|(a, b)| (parse(a), parse(b))) {
        Some((Some(a), Some(b))) => Ok((a, b)),
        _ => Err(format!("--window {text}: expected T0:T1 in seconds, e.g. 0.5:2.4")),
    }
}

/// Fits the model `G`.
pub fn identify_model<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    args: &IdentifyArgs<'_>,
) -> Result<bool, String> {
    let origin = args.input.display().to_string();
    let model = args.overrides.model::<G, NQ, NV, NU, NF>()?;
    let format = Format::of_file(args.input).map_err(|e| format!("{origin}: cannot open: {e}"))?;
    let windows = args.windows.iter().map(|w| window(w)).collect::<Result<Vec<_>, _>>()?;
    // Decided before anything is read: the output never replaces the log.
    let mut out = flightlog::output::Stream::open(args.out, &[args.input])?;
    let (samples, rows_are_poses) = read_samples(args, &model, format)?;
    let settings = identify::Settings {
        fit: args.fit.to_vec(),
        windows,
        known_force: args.known_force.clone(),
        half_window: args.half_window,
        static_poses: args.static_speed.map(|max_speed| identify::StaticPoses { max_speed, rows_are_poses }),
        ..identify::Settings::default()
    };
    let started = std::time::Instant::now();
    let result = identify::identify(&model, &samples, &settings).map_err(|e| format!("{origin}: {e}"))?;
    print!("{}", report::<G, NQ, NV, NU, NF>(&origin, &result, started.elapsed().as_secs_f64()));
    // Every parameter that differs from the geometry file's: the starting
    // overrides and the estimates, so that `--params` rebuilds this model.
    let defaults = G::Params::default();
    let mut text = format!("# am identify --model {} --input {origin} --fit {}\n", G::NAME, args.fit.join(","));
    for (spec, (value, default)) in
        G::Params::specs().iter().zip(result.params.as_slice().iter().zip(defaults.as_slice()))
    {
        if value != default {
            let _ = writeln!(text, "{} = {value:?}", spec.name);
        }
    }
    let io = |e: std::io::Error| format!("{}: {e}", args.out.display());
    out.writer().write_all(text.as_bytes()).map_err(io)?;
    out.commit().map_err(io)?;
    println!("wrote {}", args.out.display());
    Ok(true)
}

/// The log's samples, and whether each is a pose of its own (a table of
/// poses with no times or no speeds, which says nothing of when the arm
/// moved).
fn read_samples<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    args: &IdentifyArgs<'_>,
    model: &estimator::Model<G, NQ, NV, NU, NF>,
    format: Format,
) -> Result<(Vec<LogSample<NQ, NV, NU, NF>>, bool), String> {
    let origin = args.input.display().to_string();
    let max_rows = MAX_LOG_BYTES / std::mem::size_of::<LogSample<NQ, NV, NU, NF>>();
    let too_long = || format!("{origin}: more than {max_rows} samples (1 GiB held); give a shorter log");
    let mut samples = Vec::new();
    let mut rows_are_poses = false;
    if super::flight::is_mapped(&origin, format, args.map.as_deref())? {
        let (Mapped { index, map: mut compiled, .. }, messages) =
            super::flight::open(args.input, format, args.map.as_deref(), model)?;
        for w in slow_inputs(&compiled, &index) {
            eprintln!("{origin}: warning: {w}");
        }
        let mut warnings = 0usize;
        samples = flightlog::multirate::interpolated_samples::<G, NQ, NV, NU, NF>(
            &mut compiled,
            &index,
            messages,
            max_rows,
            &mut |w| super::flight::warn(&origin, &mut warnings, w),
        )
        .map_err(|problems| format!("{origin}: {}", problems.join("; ")))?;
        super::flight::unshown_warnings(&origin, warnings);
        eprintln!(
            "{origin}: {} samples, one at every instant of any sensor, each state interpolated between its own \
             samples, each input held from its own",
            samples.len()
        );
    } else {
        let file = std::fs::File::open(args.input).map_err(|e| format!("{origin}: cannot open: {e}"))?;
        let reader = std::io::BufReader::new(file);
        let mut log = if args.static_speed.is_some() {
            CsvLog::<_, G, NQ, NV, NU, NF>::open_poses(reader)
        } else {
            CsvLog::<_, G, NQ, NV, NU, NF>::open(reader)
        }
        .map_err(|p| format!("{origin}: {}", p.join("; ")))?;
        rows_are_poses = !log.has_times() || !log.has_speeds();
        while let Some(next) = log.next_sample() {
            let sample = next.map_err(|p| format!("{origin}: {}", p.join("; ")))?;
            if samples.len() >= max_rows {
                return Err(too_long());
            }
            samples.push(sample);
        }
    }
    Ok((samples, rows_are_poses))
}

/// The input channels logged slower than the fastest state channel. The
/// fit holds each command from its sample to the next, as a controller
/// applies it; a command logged slower than the controller ran misstates
/// the input in between (measured: motors logged at 10 Hz under a 1 kHz
/// controller put the thrust scales at 17-33 % of the truth).
fn slow_inputs(map: &CompiledMap, index: &LogIndex) -> Vec<String> {
    let rate = |c: Channel| map.topic(c).and_then(|t| index.rate(t));
    let channels = map.channels();
    let Some((fastest, state_rate)) = channels
        .iter()
        .filter(|c| c.is_state())
        .filter_map(|&c| Some((c, rate(c)?)))
        .max_by(|a, b| a.1.total_cmp(&b.1))
    else {
        return Vec::new();
    };
    channels
        .iter()
        .filter(|c| matches!(c, Channel::Motors | Channel::Tendons))
        .filter_map(|&c| Some((c, rate(c)?)))
        .filter(|(_, r)| *r < 0.9 * state_rate)
        .map(|(c, r)| {
            format!(
                "{} ({}) logged at {r:.0} Hz, slower than {} at {state_rate:.0} Hz: each command is held to the next, \
                 which misstates the input if the controller ran faster and biases the fit (thrust scales, masses); \
                 log the commands at the controller's rate for calibration",
                c.name(),
                map.topic(c).unwrap_or("?"),
                fastest.name()
            )
        })
        .collect()
}

/// The report: the estimates, the residuals, what cannot be separated.
fn report<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    origin: &str,
    r: &identify::Identified<G::Params>,
    seconds: f64,
) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{origin}: {} samples in {} windows, {} residual evaluations, {seconds:.2} s",
        r.samples, r.windows, r.evaluations
    );
    let _ = writeln!(s, "\n{:<20} {:>14} {:>14} {:>12}  unit", "parameter", "initial", "estimate", "std");
    for f in &r.fitted {
        let _ = writeln!(s, "{:<20} {:>14.6e} {:>14.6e} {:>12.3e}  {}", f.name, f.initial, f.estimate, f.std, f.unit);
    }
    let _ = writeln!(s, "\nresidual RMS per row of the equations [N or N m, kernel-weighted]:");
    for row in &r.rows {
        let _ = writeln!(s, "  {:<8} {:>12.4e} -> {:>12.4e}", row.speed, row.before, row.after);
    }
    if let Some(note) = &r.stopped {
        let _ = writeln!(s, "\nwarning: {note}");
    }
    if r.inseparable.is_empty() {
        let _ = writeln!(s, "\nevery fitted parameter is separated by this log");
    }
    for c in &r.inseparable {
        let names: Vec<&str> = c.parameters.iter().map(|(n, _)| *n).collect();
        let combination: Vec<String> = c.parameters.iter().map(|(n, w)| format!("{w:+.2} {n}")).collect();
        let how = if c.relative_std.is_finite() {
            format!("determined only to {:.0} %", 100.0 * c.relative_std)
        } else {
            "not determined at all".to_string()
        };
        let _ = writeln!(
            s,
            "\nnot separable: {} from this log ({} moving together, {how}): add a window where they act \
             differently, e.g. a known weight at the end effector (--known-force), or fix all but one with --param",
            names.join(" and "),
            combination.join(" "),
        );
    }
    s
}

#[cfg(test)]
mod tests {
    //! Catches: a window parsed with its ends swapped or accepted half-written.
    use super::window;

    #[test]
    fn windows_parse_and_bad_ones_are_named() {
        assert_eq!(window("0.5:2.4"), Ok((0.5, 2.4)));
        assert_eq!(window(" 1 : 3 "), Ok((1.0, 3.0)));
        assert!(window("1-3").unwrap_err().contains("--window 1-3"));
        assert!(window("1:inf").is_err());
    }
}
