//! `am sim`: one scenario simulated with every estimator, its log, figures
//! and summary written, the summary printed.

use std::io::{self, IsTerminal};
use std::path::Path;
use std::time::{Duration, Instant};

use estimator::GeneratedModel;
use sim::params::Overrides;
use sim::{scenario, simulate, summary};

use crate::output;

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
            // The estimators run after the flight: say so rather than sit
            // at the end of the bar.
            if self.bar.length().is_some_and(|n| self.bar.position() >= n) {
                if let Ok(style) = indicatif::ProgressStyle::with_template(
                    "{bar:40} flown; the estimators are running, {elapsed} elapsed",
                ) {
                    self.bar.set_style(style);
                }
            }
        }
    }
}

/// Simulates the scenario of `source` with model `G` and writes its outputs to `out`.
pub fn sim_model<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    source: &scenario::Source,
    file: scenario::ScenarioFile,
    overrides: &Overrides,
    out: &Path,
    formats: &[output::LogFormat],
) -> Result<bool, String> {
    let scenario = scenario::check::<G, NQ, NV, NU, NF>(source, file, overrides)?;
    let mut progress = Progress::new(scenario.duration);
    let specs = sim::estimators::EstimatorSpec::all(scenario.estimators);
    let run = simulate::simulate_with(&scenario, &specs, sim::integrate::Settings::SIMULATION, |t| progress.at(t))
        .map_err(|e| format!("{}: {e}", source.origin))?;
    progress.bar.finish_and_clear();
    let summary = summary::summarize(&scenario.name, &run);
    let written = output::write_all(&scenario, &run, &summary, out, formats)?;
    print!("{}", summary::table(&summary, &G::FORCE_AXES));
    println!(
        "integration: {} steps ({} rejected), {} right-hand sides, {} contact events",
        run.stats.steps, run.stats.rejected, run.stats.rhs_evaluations, run.stats.events
    );
    println!("wrote {}", written.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", "));
    Ok(true)
}
