//! The figures of a run: first contact, steady contact force, and per
//! method the steady-state error and the RMSE in three phases.
//!
//! Phases: free flight is [0, first contact), impact the first 0.5 s after
//! first contact, steady contact the last 2 s of the run. The error of an
//! estimate at one sample is the norm of (estimate - true force); RMSE is
//! the root of its mean square over the phase's samples. The steady-state
//! error is the norm of the difference between the mean estimate and the
//! mean true force over the steady-contact phase.

use estimator::nalgebra::SVector;
use serde::Serialize;

use crate::simulate::Run;

/// Length of the impact phase after first contact [s].
pub const IMPACT_WINDOW: f64 = 0.5;
/// Length of the steady-contact phase at the end of the run [s].
pub const STEADY_WINDOW: f64 = 2.0;
/// The settling band, relative to the steady force.
pub const SETTLING_FRACTION: f64 = 0.1;
/// How long the error must stay in the band [s].
pub const SETTLING_HOLD: f64 = 0.2;

/// A time window [start, end), or [start, end] when it closes the run.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct Phase {
    /// Its name (`free flight`, `impact`, `steady contact`, `all`).
    pub name: &'static str,
    /// Start [s].
    pub start: f64,
    /// End [s].
    pub end: f64,
    #[serde(skip)]
    closed: bool,
}

impl Phase {
    fn contains(&self, t: f64) -> bool {
        t >= self.start && (t < self.end || (self.closed && t == self.end))
    }
}

#[derive(Clone, Debug, Serialize, PartialEq)]
/// One method's figures.
pub struct MethodSummary {
    /// The method's name.
    pub method: &'static str,
    /// Observer or filter bandwidth [Hz], for the methods that have one.
    pub bandwidth: Option<f64>,
    /// Mean estimate minus mean true force over steady contact [N], per component.
    pub steady_bias: Vec<f64>,
    /// Time from first contact until the estimate first reaches 90 % of the
    /// steady true force (projected on its direction) [s].
    pub time_to_90: Option<f64>,
    /// Settling time after first contact [s]: the first time from which
    /// the error stays within [`SETTLING_FRACTION`] of the steady force for
    /// [`SETTLING_HOLD`] (a response metric the impact spike does not
    /// dominate); None if it never does.
    pub settling_time: Option<f64>,
    /// |mean estimate - mean true force| over steady contact [N].
    pub steady_error: f64,
    /// The same, relative to |mean true force| [%].
    pub steady_error_percent: f64,
    /// RMSE per phase [N], in the order of `Summary::phases` (NaN for an empty phase).
    pub rmse: Vec<f64>,
    /// RMSE over the whole run [N].
    pub rmse_total: f64,
    /// How often the estimator diverged and was reset (the Kalman filter).
    pub resets: usize,
}

#[derive(Clone, Debug, Serialize, PartialEq)]
/// The figures of a run.
pub struct Summary {
    /// The scenario's name.
    pub scenario: String,
    /// First contact onset [s], located by the integrator.
    pub first_contact: Option<f64>,
    /// Mean true force over steady contact [N], per component.
    pub steady_force: Vec<f64>,
    /// The phases the RMSE is taken over.
    pub phases: Vec<Phase>,
    /// Per method.
    pub methods: Vec<MethodSummary>,
    /// What the run did that its reader should know (a method skipped).
    pub notes: Vec<String>,
    /// Simulated seconds per wall-clock second.
    pub real_time_factor: f64,
}

/// The figures of `run` (see the module documentation).
pub fn summarize<const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    scenario: &str,
    run: &Run<NQ, NV, NU, NF>,
) -> Summary {
    let end = run.samples.last().map_or(0.0, |s| s.t);
    let contact = run.first_contact();
    let t_c = contact.unwrap_or(f64::INFINITY);
    let phases = vec![
        Phase { name: "free flight", start: 0.0, end: t_c.min(end), closed: contact.is_none() },
        Phase { name: "impact", start: t_c, end: (t_c + IMPACT_WINDOW).min(end), closed: false },
        Phase { name: "steady contact", start: (end - STEADY_WINDOW).max(0.0), end, closed: true },
    ];
    let steady = &phases[2];
    let mean = |values: &mut dyn Iterator<Item = SVector<f64, NF>>| {
        let (sum, n) = values.fold((SVector::<f64, NF>::zeros(), 0usize), |(s, n), v| (s + v, n + 1));
        if n == 0 {
            SVector::from_element(f64::NAN)
        } else {
            sum / n as f64
        }
    };
    let steady_force = mean(&mut run.samples.iter().filter(|s| steady.contains(s.t)).map(|s| s.force));
    let methods = run
        .estimators
        .iter()
        .zip(&run.estimates)
        .zip(&run.resets)
        .map(|((spec, column), &resets)| {
            let pairs = || run.samples.iter().zip(column).filter_map(|(s, e)| e.map(|e| (s.t, e.force, s.force)));
            let rmse_over = |keep: &dyn Fn(f64) -> bool| {
                let (sum, n) = pairs()
                    .filter(|(t, _, _)| keep(*t))
                    .fold((0.0, 0usize), |(sum, n), (_, est, truth)| (sum + (est - truth).norm_squared(), n + 1));
                if n == 0 {
                    f64::NAN
                } else {
                    (sum / n as f64).sqrt()
                }
            };
            let steady_estimate = mean(&mut pairs().filter(|(t, _, _)| steady.contains(*t)).map(|(_, e, _)| e));
            let bias = steady_estimate - steady_force;
            let steady_error = bias.norm();
            let direction = steady_force / steady_force.norm();
            let time_to_90 = contact.and_then(|t_c| {
                pairs()
                    .find(|(t, e, _)| *t >= t_c && e.dot(&direction) >= 0.9 * steady_force.norm())
                    .map(|(t, _, _)| t - t_c)
            });
            let band = SETTLING_FRACTION * steady_force.norm();
            let settling_time = contact.and_then(|t_c| {
                // The start of the first run of in-band samples that lasts SETTLING_HOLD.
                let mut start: Option<f64> = None;
                for (t, e, truth) in pairs().filter(|(t, _, _)| *t >= t_c) {
                    if (e - truth).norm() <= band {
                        let s = *start.get_or_insert(t);
                        if t - s >= SETTLING_HOLD {
                            return Some(s - t_c);
                        }
                    } else {
                        start = None;
                    }
                }
                None
            });
            MethodSummary {
                method: spec.method.name(),
                settling_time,
                bandwidth: spec.method.has_bandwidth().then_some(spec.settings.bandwidth),
                steady_bias: bias.iter().copied().collect(),
                time_to_90,
                steady_error,
                steady_error_percent: 100.0 * steady_error / steady_force.norm(),
                rmse: phases.iter().map(|p| rmse_over(&|t| p.contains(t))).collect(),
                rmse_total: rmse_over(&|_| true),
                resets,
            }
        })
        .collect();
    Summary {
        scenario: scenario.to_string(),
        first_contact: contact,
        steady_force: steady_force.iter().copied().collect(),
        phases,
        methods,
        notes: run.notes.clone(),
        real_time_factor: end / run.elapsed.as_secs_f64(),
    }
}

/// The summary table printed after a run.
pub fn table(summary: &Summary, axes: &[&str]) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    match summary.first_contact {
        Some(0.0) => writeln!(s, "first contact: t = 0 s (the run starts in contact)").unwrap(),
        Some(t) => writeln!(s, "first contact: t = {t:.4} s").unwrap(),
        None => writeln!(s, "no contact").unwrap(),
    }
    let parts: Vec<String> = axes.iter().zip(&summary.steady_force).map(|(a, v)| format!("{a} = {v:.4} N")).collect();
    let norm = summary.steady_force.iter().map(|v| v * v).sum::<f64>().sqrt();
    writeln!(s, "steady contact force (last {STEADY_WINDOW} s): {} (|f| = {norm:.4} N)", parts.join(", ")).unwrap();
    write!(s, "{:<18} {:>16} {:>11}", "method", "steady error [N]", "[% of |f|]").unwrap();
    for p in &summary.phases {
        write!(s, " {:>22}", format!("RMSE {} [N]", p.name)).unwrap();
    }
    writeln!(s, " {:>16}", "RMSE all [N]").unwrap();
    for m in &summary.methods {
        write!(s, "{:<18} {:>16.3e} {:>11.3}", m.method, m.steady_error, m.steady_error_percent).unwrap();
        for r in &m.rmse {
            write!(s, " {r:>22.3e}").unwrap();
        }
        writeln!(s, " {:>16.3e}", m.rmse_total).unwrap();
    }
    for note in &summary.notes {
        writeln!(s, "note: {note}").unwrap();
    }
    for m in summary.methods.iter().filter(|m| m.resets > 0) {
        writeln!(s, "{}: diverged and was reset {} time(s) (those samples have no estimate)", m.method, m.resets)
            .unwrap();
    }
    writeln!(s, "real-time factor: {:.0}x", summary.real_time_factor).unwrap();
    s
}
