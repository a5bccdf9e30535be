//! `am`: the aerial-manipulator contact-force tool.
//!
//! Subcommand names, flags, column names and JSON keys are a contract with
//! tools outside this repository; change them only with a migration note.

use std::io::{self, IsTerminal};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

use clap::{builder::PossibleValuesParser, Args, Parser, Subcommand};
use estimator::nalgebra::SVector;
use estimator::Method;
use estimator::{GeneratedModel, Resolution};
use sim::params::Overrides;
use sim::{output, scenario, simulate, summary, terms, verify};

#[derive(Parser)]
#[command(name = "am", version, about = "End-effector contact-force estimation for aerial manipulators")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

fn model_arg() -> PossibleValuesParser {
    PossibleValuesParser::new(estimator::MODEL_NAMES)
}

/// `--method`: a method's name, each listed with its summary in `--help`.
fn method_arg() -> impl clap::builder::TypedValueParser<Value = Method> {
    use clap::builder::{PossibleValue, TypedValueParser};
    PossibleValuesParser::new(Method::ALL.map(|m| PossibleValue::new(m.name()).help(m.summary())))
        .try_map(|name| Method::from_name(&name).ok_or_else(|| format!("unknown method {name:?}")))
}

/// Model parameters at run time.
#[derive(Args, Clone, Debug, Default)]
struct ParamArgs {
    /// A model parameter, `name=value` (repeatable; names from the model's manifest).
    #[arg(long = "param", value_name = "NAME=VALUE")]
    param: Vec<String>,
    /// A TOML file of `name = value` parameters (repeatable; applied before --param).
    #[arg(long = "params", value_name = "FILE")]
    params: Vec<PathBuf>,
}

impl ParamArgs {
    fn overrides(&self) -> Result<Overrides, String> {
        Overrides::parse(&self.params, &self.param)
    }
}

/// The Kalman filter's and the smoother's settings on the command line.
#[derive(clap::Args)]
struct KalmanArgs {
    /// Kalman: standard deviation of the measured configuration [m, rad], one value for every
    /// coordinate or one per speed (the attitude as a rotation vector); default: the realistic
    /// set of the study (0.5 mm, 2 mrad, 0.44 mrad per joint).
    #[arg(long, value_delimiter = ',')]
    sigma_q: Option<Vec<f64>>,
    /// Kalman: standard deviation of the measured speeds [m/s, rad/s], one value or one per speed;
    /// default: 10 mm/s, 5 mrad/s, 50 mrad/s per joint.
    #[arg(long, value_delimiter = ',')]
    sigma_v: Option<Vec<f64>>,
    /// Kalman: accelerometer noise per sample [m/s^2], used when the log has acc_* columns
    /// (default: the TDK ICM-42688-P's 70 ug/sqrt(Hz) over the log's Nyquist band).
    #[arg(long)]
    sigma_acc: Option<f64>,
    /// Kalman: estimate a common thrust-scale factor (thrust produced per unit commanded).
    #[arg(long)]
    estimate_thrust_scale: bool,
    /// Kalman: the force's random-walk intensity [N/sqrt(s)]; larger follows contact faster and reads more noise.
    #[arg(long, default_value_t = 0.05)]
    force_rate: f64,
}

impl KalmanArgs {
    /// The options for a model with `nv` speeds named `names`.
    fn options<const NV: usize>(&self, names: &[&str]) -> Result<estimator::KalmanOptions<NV>, String> {
        let vector = |flag: &str, values: &Option<Vec<f64>>| -> Result<Option<SVector<f64, NV>>, String> {
            let Some(values) = values else { return Ok(None) };
            let v: SVector<f64, NV> = match values.len() {
                1 => SVector::repeat(values[0]),
                n if n == NV => SVector::from_column_slice(values),
                n => {
                    return Err(format!("{flag}: {n} values given; give one, or one per speed ({})", names.join(", ")))
                }
            };
            if let Some(bad) = v.iter().find(|x| !(x.is_finite() && **x > 0.0)) {
                return Err(format!("{flag}: every value must be finite and positive, got {bad}"));
            }
            Ok(Some(v))
        };
        for (flag, value) in [("--sigma-acc", self.sigma_acc.unwrap_or(1.0)), ("--force-rate", self.force_rate)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(format!("{flag}: must be finite and positive, got {value}"));
            }
        }
        Ok(estimator::KalmanOptions {
            sigma_q: vector("--sigma-q", &self.sigma_q)?,
            sigma_v: vector("--sigma-v", &self.sigma_v)?,
            sigma_acc: self.sigma_acc,
            estimate_thrust_scale: self.estimate_thrust_scale,
            force_rate: Some(self.force_rate),
        })
    }
}

#[derive(Subcommand)]
enum Command {
    /// Check every generated term against independent finite differences and a Newton-Euler oracle.
    Verify {
        /// Model to check (default: every generated model).
        #[arg(long, value_parser = model_arg())]
        model: Option<String>,
        /// Random states per model.
        #[arg(long, default_value_t = 50)]
        samples: usize,
        #[arg(long, default_value_t = 1)]
        seed: u64,
    },
    /// Evaluate every term of the equations of motion at states read as JSON lines on stdin.
    Terms {
        #[arg(long, value_parser = model_arg())]
        model: String,
    },
    /// Replay a flight log (CSV) through an estimator.
    Estimate {
        #[arg(long, value_parser = model_arg())]
        model: String,
        #[arg(long, value_parser = method_arg())]
        method: Method,
        /// Bandwidth of the momentum observer and the filtered dynamic estimate [Hz].
        #[arg(long, default_value_t = estimator::DEFAULT_BANDWIDTH)]
        bandwidth: f64,
        /// Row weights of the weighted estimate, one per speed, comma-separated
        /// (default: each row in newtons, divided by the EE's lever about its speed).
        #[arg(long, value_delimiter = ',')]
        weights: Option<Vec<f64>>,
        /// Generalised-force noise [N, N m] behind the `resolved` flag: a force
        /// direction is resolved when this noise moves it by at most --force-noise.
        #[arg(long, default_value_t = Resolution::DEFAULT.generalized_force_noise)]
        generalized_force_noise: f64,
        /// The largest force error [N] a resolved direction may carry.
        #[arg(long, default_value_t = Resolution::DEFAULT.force_noise)]
        force_noise: f64,
        #[command(flatten)]
        kalman: KalmanArgs,
        #[command(flatten)]
        params: ParamArgs,
        /// Log with columns t, the coordinates, the speeds and the inputs (by name); `-` for stdin.
        #[arg(long)]
        input: PathBuf,
        /// Output CSV: t, the force components, sigma_min, resolved.
        #[arg(long)]
        out: PathBuf,
    },
    /// Every estimator over sensor noise, rotor lag and model error, several seeds, in parallel.
    Study {
        /// The base scenario (built-in name or .toml file).
        #[arg(long, default_value = "wall")]
        scenario: String,
        /// Directory for study.csv, study.md and the figures.
        #[arg(long, default_value = "out/study")]
        out: PathBuf,
        /// Seeds per noise level (1 to 4).
        #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u64).range(1..=4))]
        seeds: u64,
        #[command(flatten)]
        params: ParamArgs,
    },
    /// Simulate a scenario (built-in name such as `wall`, or a .toml file).
    Sim {
        scenario: String,
        /// Directory for the log, figures and summary.
        #[arg(long, default_value = "out")]
        out: PathBuf,
        #[command(flatten)]
        params: ParamArgs,
    },
}

fn verify_model<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    samples: usize,
    seed: u64,
) -> Result<bool, String> {
    let checks = verify::verify::<G, NQ, NV, NU, NF>(samples, seed).map_err(|e| format!("{}: {e}", G::NAME))?;
    print!("{}", verify::table(G::NAME, samples, seed, &checks));
    let failed: Vec<_> = checks.iter().filter(|c| !c.passed).collect();
    if failed.is_empty() {
        println!("all {} checks passed\n", checks.len());
    } else {
        println!("{} of {} checks FAILED\n", failed.len(), checks.len());
    }
    Ok(failed.is_empty())
}

fn terms_model<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>() -> Result<bool, String> {
    let failed = terms::run::<G, NQ, NV, NU, NF>(io::stdin().lock(), io::stdout().lock(), io::stderr().lock())
        .map_err(|e| format!("I/O error: {e}"))?;
    if failed > 0 {
        eprintln!("{failed} line(s) could not be answered");
    }
    Ok(failed == 0)
}

/// A progress bar on stderr, shown only on a terminal and only once the
/// run has taken a second.
struct Progress {
    bar: indicatif::ProgressBar,
    started: Instant,
    shown: bool,
}

impl Progress {
    fn new(total_seconds: f64) -> Self {
        let bar = indicatif::ProgressBar::with_draw_target(
            Some((total_seconds * 1000.0).round() as u64),
            indicatif::ProgressDrawTarget::hidden(),
        );
        if let Ok(style) =
            indicatif::ProgressStyle::with_template("{bar:40} {msg} simulated, {elapsed} elapsed, eta {eta}")
        {
            bar.set_style(style);
        }
        Self { bar, started: Instant::now(), shown: false }
    }

    fn at(&mut self, t: f64) {
        if !self.shown && self.started.elapsed() > Duration::from_secs(1) && io::stderr().is_terminal() {
            self.bar.set_draw_target(indicatif::ProgressDrawTarget::stderr());
            self.shown = true;
        }
        if self.shown {
            self.bar.set_position((t * 1000.0).round() as u64);
            self.bar.set_message(format!("{t:.1} s"));
        }
    }
}

fn sim_model<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    source: &scenario::Source,
    file: scenario::ScenarioFile,
    overrides: &Overrides,
    out: &Path,
) -> Result<bool, String> {
    let scenario = scenario::check::<G, NQ, NV, NU, NF>(source, file, overrides)?;
    let mut progress = Progress::new(scenario.duration);
    let specs = sim::methods::EstimatorSpec::all(scenario.estimators);
    let run = simulate::simulate_with(&scenario, &specs, sim::integrate::Settings::SIMULATION, |t| progress.at(t))
        .map_err(|e| format!("{}: {e}", source.origin))?;
    progress.bar.finish_and_clear();
    let summary = summary::summarize(&scenario.name, &run);
    let written = output::write_all(&scenario, &run, &summary, out)?;
    print!("{}", summary::table(&summary, &G::FORCE_AXES));
    println!(
        "integration: {} steps ({} rejected), {} right-hand sides, {} contact events",
        run.stats.steps, run.stats.rejected, run.stats.rhs_evaluations, run.stats.events
    );
    println!("wrote {}", written.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", "));
    Ok(true)
}

struct EstimateArgs<'a> {
    method: Method,
    bandwidth: f64,
    kalman: &'a KalmanArgs,
    weights: &'a Option<Vec<f64>>,
    resolution: Resolution,
    overrides: Overrides,
    input: &'a Path,
    out: &'a Path,
}

fn estimate_model<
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
    let replayed = match sim::replay::replay(model, args.method, &settings, io::BufReader::new(reader)) {
        Ok(replayed) => replayed,
        Err(problems) => {
            for p in &problems {
                eprintln!("{origin}: {p}");
            }
            return Err(format!("{origin}: {} problem(s); {} was not written", problems.len(), args.out.display()));
        }
    };
    for w in &replayed.warnings {
        eprintln!("{origin}: warning: {w}");
    }
    sim::atomic::publish(args.out, |tmp| {
        let file = std::fs::File::create(tmp)?;
        sim::replay::write(&replayed.rows, &G::FORCE_AXES, io::BufWriter::new(file)).map_err(io::Error::other)
    })
    .map_err(|e: io::Error| format!("{}: {e}", args.out.display()))?;
    eprintln!(
        "{}: {} rows, {} estimate, written to {}",
        origin,
        replayed.rows.len(),
        args.method.name(),
        args.out.display()
    );
    Ok(true)
}

fn study_model<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    source: &scenario::Source,
    file: scenario::ScenarioFile,
    overrides: &Overrides,
    seeds: usize,
    out: &Path,
) -> Result<bool, String> {
    let base = scenario::check::<G, NQ, NV, NU, NF>(source, file, overrides)?;
    let cases = sim::study::cases(&sim::study::SEEDS[..seeds]);
    let bar = indicatif::ProgressBar::new(cases.len() as u64);
    if let Ok(style) =
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} simulations, {elapsed} elapsed, eta {eta}")
    {
        bar.set_style(style);
    }
    let started = Instant::now();
    let records = sim::study::run(&base, &cases, || bar.inc(1)).map_err(|e| format!("{}: {e}", source.origin))?;
    bar.finish_and_clear();
    let written = sim::study_report::write_all(&records, &G::FORCE_AXES, seeds, out)?;
    print!("{}", sim::study_report::markdown(&records, seeds));
    println!(
        "\n{} simulations x {} estimators in {:.1} s on {} threads",
        cases.len(),
        sim::study::specs::<NV>(None, Default::default()).len(),
        started.elapsed().as_secs_f64(),
        rayon::current_num_threads()
    );
    println!("wrote {}", written.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", "));
    Ok(true)
}

fn unknown(model: &str) -> String {
    format!("unknown model {model:?} (generated models: {})", estimator::MODEL_NAMES.join(", "))
}

fn run(cli: Cli) -> Result<bool, String> {
    match cli.command {
        Command::Verify { model, samples, seed } => {
            let models: Vec<String> = match model {
                Some(m) => vec![m],
                None => estimator::MODEL_NAMES.iter().map(|s| s.to_string()).collect(),
            };
            let mut ok = true;
            for m in &models {
                ok &= estimator::with_model!(m.as_str(), verify_model(samples, seed)).ok_or_else(|| unknown(m))??;
            }
            Ok(ok)
        }
        Command::Terms { model } => {
            estimator::with_model!(model.as_str(), terms_model()).ok_or_else(|| unknown(&model))?
        }
        Command::Estimate {
            model,
            method,
            bandwidth,
            weights,
            generalized_force_noise,
            force_noise,
            kalman,
            params,
            input,
            out,
        } => {
            let resolution = Resolution { generalized_force_noise, force_noise };
            for (flag, value) in
                [("--generalized-force-noise", generalized_force_noise), ("--force-noise", force_noise)]
            {
                if !(value.is_finite() && value > 0.0) {
                    return Err(format!("{flag}: must be finite and positive, got {value}"));
                }
            }
            let args = EstimateArgs {
                method,
                bandwidth,
                kalman: &kalman,
                weights: &weights,
                resolution,
                overrides: params.overrides()?,
                input: &input,
                out: &out,
            };
            estimator::with_model!(model.as_str(), estimate_model(&args)).ok_or_else(|| unknown(&model))?
        }
        Command::Study { scenario, out, seeds, params } => {
            let overrides = params.overrides()?;
            let source = scenario::Source::load(&scenario)?;
            let file = source.parse()?;
            let model = file.model.clone();
            estimator::with_model!(model.as_str(), study_model(&source, file, &overrides, seeds as usize, &out))
                .ok_or_else(|| format!("{}: model: {}", source.origin, unknown(&model)))?
        }
        Command::Sim { scenario, out, params } => {
            let overrides = params.overrides()?;
            let source = scenario::Source::load(&scenario)?;
            let file = source.parse()?;
            let model = file.model.clone();
            estimator::with_model!(model.as_str(), sim_model(&source, file, &overrides, &out))
                .ok_or_else(|| format!("{}: model: {}", source.origin, unknown(&model)))?
        }
    }
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::FAILURE,
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::from(2)
        }
    }
}
