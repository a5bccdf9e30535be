//! Everything `am sim` writes for a run, each file atomically: the CSV
//! log, Fig. 4 as PNG and SVG, and the summary as JSON.

use std::fs;
use std::io;
use std::path::{Path, PathBuf};

use estimator::GeneratedModel;

use flightlog::output as atomic;
use sim::log;
use sim::scenario::Scenario;
use sim::simulate::Run;
use sim::summary::Summary;

use crate::figures::run as plot;

/// Writes `<out>/<name>.csv`, `.png`, `.svg` and `<name>_summary.json`;
/// returns their paths.
pub fn write_all<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    scenario: &Scenario<G, NQ, NV, NU, NF>,
    run: &Run<NQ, NV, NU, NF>,
    summary: &Summary,
    out: &Path,
) -> Result<Vec<PathBuf>, String> {
    fs::create_dir_all(out).map_err(|e| format!("{}: cannot create: {e}", out.display()))?;
    let stem = out.join(&scenario.name);
    let csv_path = stem.with_extension("csv");
    atomic::publish(&csv_path, |tmp| {
        let file = fs::File::create(tmp)?;
        log::write_csv::<G, NQ, NV, NU, NF>(run, file)
    })
    .map_err(|e: io::Error| format!("{}: {e}", csv_path.display()))?;

    let axes = flightlog::format::axes(&G::FORCE_AXES);
    let title = if scenario.description.is_empty() {
        scenario.name.clone()
    } else {
        format!("{}: {}", scenario.name, scenario.description)
    };
    let figure = plot::Figure::from_run(&title, axes, run, &scenario.walls);
    plot::write(&figure, &stem)?;

    let json_path = out.join(format!("{}_summary.json", scenario.name));
    let json = serde_json::to_string_pretty(summary).map_err(|e| e.to_string())? + "\n";
    atomic::write(&json_path, json.as_bytes()).map_err(|e| format!("{}: {e}", json_path.display()))?;
    Ok(vec![csv_path, stem.with_extension("png"), stem.with_extension("svg"), json_path])
}
