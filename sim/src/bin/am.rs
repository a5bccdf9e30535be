//! `am`: the aerial-manipulator contact-force tool.
//!
//! Subcommand names, flags, column names and JSON keys are a contract with
//! tools outside this repository; change them only with a migration note.

use std::io;
use std::process::ExitCode;

use clap::{builder::PossibleValuesParser, Parser, Subcommand};
use estimator::GeneratedModel;
use sim::{terms, verify};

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
