//! Real-time factor of the wall studies: 10 s of simulated time at 1 kHz
//! with the estimators attached and the log kept in memory (CSV into a
//! buffer), figures excluded. `cargo bench -p sim --bench wall` runs, in
//! one process and interleaved (so machine load hits all alike), the
//! default integrator (Rosenbrock-W) with the estimators in parallel
//! (rayon's pool, this machine's cores), the same on one thread, and the
//! reference integrator it replaced (Dormand-Prince 5(4)), on planar4's
//! `wall` and spatial4's `wall3d`, and prints medians, the real-time
//! factors and their ratios, with the simulation alone and with the CSV
//! log. Each runs three times: with all nine estimators, with the eight
//! that run on board (the offline smoother left out: the six closed-form
//! ones, the Kalman filter and the fixed-lag smoother), and with the six
//! closed-form ones, so a method's cost is a difference of two rows of
//! the same run.
//!
//! A harness, not criterion: one spatial reference run takes over a
//! second, and what matters is the ratio of variants run side by side.

use std::hint::black_box;
use std::time::Instant;

use estimator::planar4::Planar4;
use estimator::spatial4::Spatial4;
use estimator::GeneratedModel;
use sim::estimators::EstimatorSpec;
use sim::integrate::Settings;
use sim::scenario::{self, Scenario, Source};

/// Timings of one integrator on one scenario [s].
#[derive(Default)]
struct Timings {
    simulate: Vec<f64>,
    with_log: Vec<f64>,
    steps: usize,
}

fn median(x: &mut [f64]) -> f64 {
    x.sort_by(f64::total_cmp);
    x[x.len() / 2]
}

/// One run, timed without and with the CSV log.
fn time_once<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    sc: &Scenario<G, NQ, NV, NU, NF>,
    settings: Settings,
    estimators: &[EstimatorSpec<NV>],
    timings: &mut Timings,
) {
    let start = Instant::now();
    let run = sim::simulate::simulate_with(sc, estimators, settings, |_| {}).expect("the scenario runs");
    let simulated = start.elapsed().as_secs_f64();
    let mut log = Vec::with_capacity(32 << 20);
    sim::log::write_csv::<G, NQ, NV, NU, NF>(&run, &mut log).expect("CSV into memory");
    black_box(log.len());
    timings.simulate.push(simulated);
    timings.with_log.push(start.elapsed().as_secs_f64());
    timings.steps = run.stats.steps;
}

fn bench<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    name: &str,
    rounds: usize,
) {
    let source = Source::load(name).unwrap();
    let sc = scenario::check::<G, NQ, NV, NU, NF>(&source, source.parse().unwrap(), &Default::default()).unwrap();
    let every = EstimatorSpec::all(sc.estimators);
    let on_board: Vec<_> = every.iter().copied().filter(|e| e.method != estimator::Method::Smoother).collect();
    let closed_form: Vec<_> = every.iter().copied().filter(|e| !e.method.is_kalman()).collect();
    let one_thread = rayon::ThreadPoolBuilder::new().num_threads(1).build().expect("a one-thread pool");
    for estimators in [&every, &on_board, &closed_form] {
        let (mut fast, mut serial, mut reference) = (Timings::default(), Timings::default(), Timings::default());
        for _ in 0..rounds {
            time_once(&sc, Settings::SIMULATION, estimators, &mut fast);
            one_thread.install(|| time_once(&sc, Settings::SIMULATION, estimators, &mut serial));
            time_once(&sc, Settings::REFERENCE, estimators, &mut reference);
        }
        rows::<G, NQ, NV, NU, NF>(name, estimators.len(), sc.duration, [&mut fast, &mut serial, &mut reference]);
    }
}

/// The variants' rows and the default's speed-up over the other two.
fn rows<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    name: &str,
    set: usize,
    duration: f64,
    [fast, serial, reference]: [&mut Timings; 3],
) {
    let row = |label: &str, t: &mut Timings| {
        let (s, l) = (median(&mut t.simulate), median(&mut t.with_log));
        println!(
            "{name:<7} {:<9} {set:>4} {label:<26} {:>7} {:>9.1} {:>7.0}x {:>9.1} {:>7.0}x",
            G::NAME,
            t.steps,
            s * 1e3,
            duration / s,
            l * 1e3,
            duration / l
        );
        (s, l)
    };
    let (fs, fl) = row("Rosenbrock-W (default)", fast);
    let (ss, sl) = row("Rosenbrock-W, one thread", serial);
    let (rs, rl) = row("Dormand-Prince 5(4)", reference);
    for (label, s, l) in [("speed-up over one thread", ss, sl), ("speed-up over DP 5(4)", rs, rl)] {
        println!(
            "{name:<7} {:<9} {set:>4} {label:<26} {:>7} {:>9} {:>7.2}x {:>9} {:>7.2}x",
            G::NAME,
            "",
            "",
            s / fs,
            "",
            l / fl
        );
    }
}

fn main() {
    // `cargo bench` passes --bench; a filter argument is ignored.
    println!(
        "median of interleaved runs; {} s simulated, 1 kHz log; est: 9 (all), 8 (on board) or 6 (closed-form)",
        10
    );
    println!(
        "{:<7} {:<9} {:>4} {:<26} {:>7} {:>9} {:>8} {:>9} {:>8}",
        "scenario", "model", "est", "integrator", "steps", "sim ms", "x real", "+CSV ms", "x real"
    );
    bench::<Planar4, 7, 7, 4, 2>("wall", 11);
    bench::<Spatial4, 15, 14, 8, 3>("wall3d", 5);
}
