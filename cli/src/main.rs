//! `am`: the aerial-manipulator contact-force tool.
//!
//! Subcommand names, flags, column names and JSON keys are a contract with
//! tools outside this repository; change them only with a migration note.

use std::path::PathBuf;
use std::process::ExitCode;

use am_cli::args::{method_arg, model_arg, KalmanArgs, ParamArgs};
use am_cli::commands::estimate::{estimate_model, EstimateArgs};
use am_cli::commands::identify::{identify_model, IdentifyArgs};
use am_cli::commands::simulate::sim_model;
use am_cli::commands::study::study_model;
use am_cli::commands::terms::terms_model;
use am_cli::commands::verify::verify_model;
use am_cli::output;
use clap::{Parser, Subcommand};
use estimator::{Method, Resolution};
use sim::scenario;

#[derive(Parser)]
#[command(name = "am", version, about = "End-effector contact-force estimation for aerial manipulators")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Check every generated term against independent finite differences and a Newton-Euler oracle.
    Verify {
        /// Model to check (default: every generated model).
        #[arg(long, value_parser = model_arg())]
        model: Option<String>,
        /// Random states per model (at least 1: no state, no check).
        #[arg(long, default_value_t = 50, value_parser = clap::value_parser!(u64).range(1..=1_000_000))]
        samples: u64,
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
        /// The log: a CSV with columns t, the coordinates, the speeds and the inputs (by name;
        /// `-` for stdin), a PX4 ULog or a rosbag2 MCAP (the format is read from the file's first bytes).
        #[arg(long)]
        input: PathBuf,
        /// How a ULog or MCAP log feeds the model: a preset (px4, px4-ros2) or a TOML map file
        /// (docs/logs.md); default px4 for a ULog, px4-ros2 for an MCAP.
        #[arg(long)]
        map: Option<String>,
        /// Output rate of a ULog or MCAP replay [Hz] (default: the fastest state channel's samples).
        #[arg(long)]
        rate: Option<f64>,
        /// Output CSV: t, the force components, sigma_min, resolved.
        #[arg(long)]
        out: PathBuf,
    },
    /// Fit model parameters to a flight log (CSV, ULog, MCAP) by the equations of motion's residual, with
    /// their uncertainty and what the log cannot separate; writes them as a --params file.
    Identify {
        #[arg(long, value_parser = model_arg())]
        model: String,
        /// The log: any log `am estimate` reads (a CSV with the model's column names, a PX4
        /// ULog, a rosbag2 MCAP bag, a CSV through a map).
        #[arg(long)]
        input: PathBuf,
        /// The log map: a preset (px4, px4-ros2) or a TOML file; default the format's preset.
        #[arg(long)]
        map: Option<String>,
        /// The parameters to fit, comma-separated manifest names (e.g. base_mass,u1_thrust_scale).
        #[arg(long, value_delimiter = ',', required = true)]
        fit: Vec<String>,
        /// A time range T0:T1 [s] where the contact force is zero or --known-force (repeatable;
        /// default: the whole log).
        #[arg(long)]
        window: Vec<String>,
        /// The contact force in the windows [N], world frame, comma-separated (e.g. a calibration
        /// weight hung at the end effector: 0,-0.49); default zero.
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        known_force: Option<Vec<f64>>,
        /// Half the differentiator's window [s] (with --static: of the stillness test).
        #[arg(long, default_value_t = identify::Settings::default().half_window)]
        half_window: f64,
        /// Static arm calibration: the arm's joint rows of the quasi-static poses (every speed's
        /// mean within --static-speed) under their known tensions, the base's rows left out; the
        /// log may be a CSV table of poses (no t or no speeds: one still pose per row).
        #[arg(long = "static")]
        static_poses: bool,
        /// With --static: the largest mean speed that counts as still [m/s, rad/s].
        #[arg(long, default_value_t = identify::StaticPoses::default().max_speed, requires = "static_poses")]
        static_speed: f64,
        #[command(flatten)]
        params: ParamArgs,
        /// The parameter file written (`name = value` lines, read by --params).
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
        /// Also write the log as a PX4 ULog or a rosbag2 MCAP, each sensor at the scenario's
        /// [rates] (comma-separated; the CSV is always written).
        #[arg(long, value_enum, value_delimiter = ',', default_value = "csv")]
        format: Vec<output::LogFormat>,
        #[command(flatten)]
        params: ParamArgs,
    },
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
                ok &= estimator::with_model!(m.as_str(), verify_model(samples as usize, seed))
                    .ok_or_else(|| unknown(m))??;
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
            map,
            rate,
            out,
        } => {
            let resolution = Resolution { generalized_force_noise, force_noise };
            flightlog::settings::positive("--generalized-force-noise", generalized_force_noise)?;
            flightlog::settings::positive("--force-noise", force_noise)?;
            let args = EstimateArgs {
                method,
                bandwidth,
                kalman: &kalman,
                weights: &weights,
                resolution,
                overrides: params.overrides()?,
                input: &input,
                map: &map,
                rate,
                out: &out,
            };
            estimator::with_model!(model.as_str(), estimate_model(&args)).ok_or_else(|| unknown(&model))?
        }
        Command::Identify {
            model,
            input,
            map,
            fit,
            window,
            known_force,
            half_window,
            static_poses,
            static_speed,
            params,
            out,
        } => {
            flightlog::settings::positive("--half-window", half_window)?;
            if static_poses {
                flightlog::settings::positive("--static-speed", static_speed)?;
            }
            let args = IdentifyArgs {
                fit: &fit,
                windows: &window,
                known_force: &known_force,
                half_window,
                overrides: params.overrides()?,
                input: &input,
                map: &map,
                out: &out,
                static_speed: static_poses.then_some(static_speed),
            };
            estimator::with_model!(model.as_str(), identify_model(&args)).ok_or_else(|| unknown(&model))?
        }
        Command::Study { scenario, out, seeds, params } => {
            let overrides = params.overrides()?;
            let source = scenario::Source::load(&scenario)?;
            let file = source.parse()?;
            let model = file.model.clone();
            estimator::with_model!(model.as_str(), study_model(&source, file, &overrides, seeds as usize, &out))
                .ok_or_else(|| format!("{}: model: {}", source.origin, unknown(&model)))?
        }
        Command::Sim { scenario, out, format, params } => {
            let overrides = params.overrides()?;
            let source = scenario::Source::load(&scenario)?;
            let file = source.parse()?;
            let model = file.model.clone();
            estimator::with_model!(model.as_str(), sim_model(&source, file, &overrides, &out, &format))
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
