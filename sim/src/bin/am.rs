//! `am`: the aerial-manipulator contact-force tool.
//!
//! Subcommand names, flags, column names and JSON keys are a contract with
//! tools outside this repository; change them only with a migration note.

use std::io;
use std::process::ExitCode;

use clap::{builder::PossibleValuesParser, Parser, Subcommand};
use estimator::GeneratedModel;
use sim::methods::Method;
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

#[derive(Subcommand)]
enum Command {
    /// Check every generated term against independent finite differences.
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
    /// Evaluate every Euler-Lagrange term at states read as JSON lines on stdin.
    Terms {
        #[arg(long, value_parser = model_arg())]
        model: String,
    },
    /// Replay a flight log (CSV) through an estimator.
    Estimate {
        #[arg(long, value_parser = model_arg())]
        model: String,
        #[arg(long, value_enum)]
        method: Method,
        /// Bandwidth of the momentum observer and the filtered dynamic estimate [Hz].
        #[arg(long, default_value_t = sim::methods::DEFAULT_BANDWIDTH)]
        bandwidth: f64,
        /// Row weights of the weighted estimate, one per coordinate, comma-separated
        /// (default: each row in newtons, divided by the EE's lever about its coordinate).
        #[arg(long, value_delimiter = ',')]
        weights: Option<Vec<f64>>,
        /// Log with columns t, the coordinates, their rates and the inputs (by name); `-` for stdin.
        #[arg(long)]
        input: std::path::PathBuf,
        /// Output CSV: t, the force components, sigma_min.
        #[arg(long)]
        out: std::path::PathBuf,
    },
    /// Every estimator over sensor noise, rotor lag and model error, several seeds, in parallel.
    Study {
        /// The base scenario (built-in name or .toml file).
        #[arg(long, default_value = "wall")]
        scenario: String,
        /// Directory for study.csv, study.md and the figures.
        #[arg(long, default_value = "out/study")]
        out: std::path::PathBuf,
        /// Seeds per noise level (1 to 4).
        #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u64).range(1..=4))]
        seeds: u64,
    },
    /// Simulate a scenario (built-in name such as `wall`, or a .toml file).
    Sim {
        scenario: String,
        /// Directory for the log, figures and summary.
        #[arg(long, default_value = "out")]
        out: std::path::PathBuf,
    },
}

fn verify_model<G: GeneratedModel<NQ, NU, NF>, const NQ: usize, const NU: usize, const NF: usize>(
    samples: usize,
    seed: u64,
) -> Result<bool, String> {
    let checks = verify::verify::<G, NQ, NU, NF>(samples, seed).map_err(|e| format!("{}: {e}", G::NAME))?;
    print!("{}", verify::table(G::NAME, samples, seed, &checks));
    let failed: Vec<_> = checks.iter().filter(|c| !c.passed).collect();
    if failed.is_empty() {
        println!("all {} checks passed\n", checks.len());
    } else {
        println!("{} of {} checks FAILED\n", failed.len(), checks.len());
    }
    Ok(failed.is_empty())
}

fn terms_model<G: GeneratedModel<NQ, NU, NF>, const NQ: usize, const NU: usize, const NF: usize>(
) -> Result<bool, String> {
    let failed = terms::run::<G, NQ, NU, NF>(io::stdin().lock(), io::stdout().lock(), io::stderr().lock())
        .map_err(|e| format!("I/O error: {e}"))?;
    if failed > 0 {
        eprintln!("{failed} line(s) could not be answered");
    }
    Ok(failed == 0)
}

fn sim_model<G: GeneratedModel<NQ, NU, NF>, const NQ: usize, const NU: usize, const NF: usize>(
    source: &scenario::Source,
    file: scenario::ScenarioFile,
    out: &std::path::Path,
) -> Result<bool, String> {
    let scenario = scenario::check::<G, NQ, NU, NF>(source, file)?;
    let run = simulate::simulate_all(&scenario).map_err(|e| format!("{}: {e}", source.origin))?;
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

fn estimate_model<G: GeneratedModel<NQ, NU, NF>, const NQ: usize, const NU: usize, const NF: usize>(
    method: Method,
    bandwidth: f64,
    weights: &Option<Vec<f64>>,
    input: &std::path::Path,
    out: &std::path::Path,
) -> Result<bool, String> {
    let weights = match weights {
        Some(w) if w.len() != NQ => {
            return Err(format!(
                "--weights: {} values given, {} has {NQ} coordinates ({})",
                w.len(),
                G::NAME,
                G::COORDINATES.join(", ")
            ))
        }
        Some(w) => Some(estimator::nalgebra::SVector::<f64, NQ>::from_column_slice(w)),
        None => None,
    };
    let settings = sim::methods::EstimatorSettings { bandwidth, weights };
    let origin = input.display().to_string();
    let reader: Box<dyn std::io::Read> = if origin == "-" {
        Box::new(io::stdin().lock())
    } else {
        Box::new(std::fs::File::open(input).map_err(|e| format!("{origin}: cannot open: {e}"))?)
    };
    let rows = match sim::replay::replay(
        estimator::Model::<G, NQ, NU, NF>::with_defaults(),
        method,
        &settings,
        io::BufReader::new(reader),
    ) {
        Ok(rows) => rows,
        Err(problems) => {
            for p in &problems {
                eprintln!("{origin}: {p}");
            }
            return Err(format!("{origin}: {} problem(s); {} was not written", problems.len(), out.display()));
        }
    };
    sim::atomic::publish(out, |tmp| {
        let file = std::fs::File::create(tmp)?;
        sim::replay::write(&rows, &G::FORCE_AXES, io::BufWriter::new(file)).map_err(io::Error::other)
    })
    .map_err(|e: io::Error| format!("{}: {e}", out.display()))?;
    eprintln!("{}: {} rows, {} estimate, written to {}", origin, rows.len(), method.name(), out.display());
    Ok(true)
}

fn study_model<G: GeneratedModel<NQ, NU, NF>, const NQ: usize, const NU: usize, const NF: usize>(
    source: &scenario::Source,
    file: scenario::ScenarioFile,
    seeds: usize,
    out: &std::path::Path,
) -> Result<bool, String> {
    let base = scenario::check::<G, NQ, NU, NF>(source, file)?;
    let cases = sim::study::cases(&sim::study::SEEDS[..seeds]);
    let bar = indicatif::ProgressBar::new(cases.len() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} simulations, {elapsed} elapsed, eta {eta}")
            .expect("a valid progress template"),
    );
    let started = std::time::Instant::now();
    let records = sim::study::run(&base, &cases, || bar.inc(1)).map_err(|e| format!("{}: {e}", source.origin))?;
    bar.finish_and_clear();
    let written = sim::study_report::write_all(&records, &G::FORCE_AXES, seeds, out)?;
    print!("{}", sim::study_report::markdown(&records, seeds));
    println!(
        "\n{} simulations x {} estimators in {:.1} s on {} threads",
        cases.len(),
        sim::study::specs::<NQ>(None).len(),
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
        Command::Estimate { model, method, bandwidth, weights, input, out } => {
            estimator::with_model!(model.as_str(), estimate_model(method, bandwidth, &weights, &input, &out))
                .ok_or_else(|| unknown(&model))?
        }
        Command::Study { scenario, out, seeds } => {
            let source = scenario::Source::load(&scenario)?;
            let file = source.parse()?;
            let model = file.model.clone();
            estimator::with_model!(model.as_str(), study_model(&source, file, seeds as usize, &out))
                .ok_or_else(|| format!("{}: model: {}", source.origin, unknown(&model)))?
        }
        Command::Sim { scenario, out } => {
            let source = scenario::Source::load(&scenario)?;
            let file = source.parse()?;
            let model = file.model.clone();
            estimator::with_model!(model.as_str(), sim_model(&source, file, &out))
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
