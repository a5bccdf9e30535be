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
    formats: &[LogFormat],
) -> Result<Vec<PathBuf>, String> {
    fs::create_dir_all(out).map_err(|e| format!("{}: cannot create: {e}", out.display()))?;
    let stem = out.join(&scenario.name);
    let mut flight_logs = Vec::new();
    if formats.iter().any(|f| *f != LogFormat::Csv) {
        flight_logs = flight_stack_logs(scenario, run, &stem, formats)?;
    }
    // The CSV and the figures are independent: written side by side (on
    // `am sim wall`, 40 ms and 75 ms of a 0.4 s run). The CSV's error is
    // reported first, as when they were written one after the other.
    let csv_path = stem.with_extension("csv");
    let (csv, figures) = rayon::join(
        || {
            atomic::publish(&csv_path, |tmp| {
                let file = fs::File::create(tmp)?;
                log::write_csv::<G, NQ, NV, NU, NF>(run, file)
            })
            .map_err(|e: io::Error| format!("{}: {e}", csv_path.display()))
        },
        || {
            let axes = flightlog::format::axes(&G::FORCE_AXES);
            let title = if scenario.description.is_empty() {
                scenario.name.clone()
            } else {
                format!("{}: {}", scenario.name, scenario.description)
            };
            let figure = plot::Figure::from_run(&title, axes, run, &scenario.walls);
            plot::write(&figure, &stem)
        },
    );
    csv?;
    figures?;

    let json_path = out.join(format!("{}_summary.json", scenario.name));
    let json = serde_json::to_string_pretty(summary).map_err(|e| e.to_string())? + "\n";
    atomic::write(&json_path, json.as_bytes()).map_err(|e| format!("{}: {e}", json_path.display()))?;
    let mut written = vec![csv_path, stem.with_extension("png"), stem.with_extension("svg"), json_path];
    written.extend(flight_logs);
    Ok(written)
}

/// A format `am sim --format` writes the log in (the CSV is always written).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum LogFormat {
    /// The CSV with the truth and every estimate.
    Csv,
    /// A PX4 ULog (`<scenario>.ulg`), each sensor at the scenario's `[rates]`.
    Ulog,
    /// A rosbag2 MCAP (`<scenario>.mcap`), the px4_msgs topics under /fmu/out/.
    Mcap,
}

/// The ULog and MCAP logs and the parameters a replay needs
/// (`<scenario>_replay.toml`: each rotor's thrust_scale, its full thrust).
fn flight_stack_logs<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    scenario: &Scenario<G, NQ, NV, NU, NF>,
    run: &Run<NQ, NV, NU, NF>,
    stem: &Path,
    formats: &[LogFormat],
) -> Result<Vec<PathBuf>, String> {
    use sim::export::{self, Odometry};
    let mut written = Vec::new();
    for format in formats {
        let (ext, odometry) = match format {
            LogFormat::Csv => continue,
            LogFormat::Ulog => ("ulg", Odometry::LocalPosition),
            LogFormat::Mcap => ("mcap", Odometry::Odometry),
        };
        let log = export::px4_log(run, &scenario.model, scenario.control_rate, &scenario.rates, odometry)
            .map_err(|e| format!("--format {ext}: {e}"))?;
        let path = stem.with_extension(ext);
        atomic::publish(&path, |tmp| {
            let file = fs::File::create(tmp)?;
            match format {
                LogFormat::Ulog => export::ulog::write(&log, file),
                _ => export::mcap::write(&log, file),
            }
        })
        .map_err(|e: io::Error| format!("{}: {e}", path.display()))?;
        written.push(path);
        if written.len() == 1 {
            let params = stem.with_file_name(format!(
                "{}_replay.toml",
                stem.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default()
            ));
            let mut text = String::from(
                "# The parameters a replay of the ULog or MCAP log needs: actuator_motors.control is each\n\
                 # rotor's command normalised by its full thrust, so thrust_scale is that full thrust [N].\n",
            );
            for (name, value) in &log.thrust_scales {
                text.push_str(&format!("{name} = {value}\n"));
            }
            atomic::write(&params, text.as_bytes()).map_err(|e| format!("{}: {e}", params.display()))?;
            written.push(params);
        }
    }
    Ok(written)
}
