//! `am study`: every estimator over sensor noise, rotor lag and model
//! error, several seeds each, in parallel (`cases.rs`), and its table,
//! records and figures (`report.rs`).

pub mod cases;
pub mod report;

use std::path::Path;
use std::time::Instant;

use estimator::GeneratedModel;
use sim::params::Overrides;
use sim::scenario;

/// Runs the study on the scenario of `source` for model `G` and writes its outputs to `out`.
pub fn study_model<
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
    let cases = cases::cases(&cases::SEEDS[..seeds]);
    let bar = indicatif::ProgressBar::new(cases.len() as u64);
    if let Ok(style) =
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} simulations, {elapsed} elapsed, eta {eta}")
    {
        bar.set_style(style);
    }
    let started = Instant::now();
    let records = cases::run(&base, &cases, || bar.inc(1)).map_err(|e| format!("{}: {e}", source.origin))?;
    bar.finish_and_clear();
    let written = report::write_all(&records, &G::FORCE_AXES, seeds, out)?;
    print!("{}", report::markdown(&records, seeds));
    println!(
        "\n{} simulations x {} estimators ({} more at realistic noise: the fixed-lag smoother's lags) in {:.1} s on {} threads",
        cases.len(),
        cases::specs::<NV>(None, Default::default(), &[estimator::DEFAULT_LAG]).len(),
        cases::LAGS.len() - 1,
        started.elapsed().as_secs_f64(),
        rayon::current_num_threads()
    );
    println!("wrote {}", written.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", "));
    Ok(true)
}
