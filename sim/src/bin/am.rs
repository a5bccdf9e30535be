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
        /// Log with columns t, the coordinates, their rates and the inputs (by name); `-` for stdin.
        #[arg(long)]
        input: std::path::PathBuf,
        /// Output CSV: t, the force components, sigma_min.
        #[arg(long)]
        out: std::path::PathBuf,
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
    let run = simulate::simulate(&scenario, &Method::ALL).map_err(|e| format!("{}: {e}", source.origin))?;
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
    input: &std::path::Path,
    out: &std::path::Path,
) -> Result<bool, String> {
    let origin = input.display().to_string();
    let reader: Box<dyn std::io::Read> = if origin == "-" {
        Box::new(io::stdin().lock())
    } else {
        Box::new(std::fs::File::open(input).map_err(|e| format!("{origin}: cannot open: {e}"))?)
    };
    let rows = match sim::replay::replay(
        estimator::Model::<G, NQ, NU, NF>::with_defaults(),
        method,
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
        Command::Estimate { model, method, input, out } => {
            estimator::with_model!(model.as_str(), estimate_model(method, &input, &out))
                .ok_or_else(|| unknown(&model))?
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
