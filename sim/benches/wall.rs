//! Real-time factor of the paper's study: the 10 s `wall` scenario at
//! 1 kHz with every estimator, logging (CSV into memory) included, figure
//! excluded. `cargo bench -p sim --bench wall` prints criterion's figures,
//! then the real-time factor from the median and the best of repeated runs,
//! for the simulator's Dormand-Prince 5(4) and, as the comparison that
//! chose it, Radau IIA 5 (implicit) from the same crate.

use std::hint::black_box;
use std::time::Instant;

use criterion::Criterion;
use estimator::planar4::Planar4;
use sim::integrate::{Method, Settings};
use sim::methods::EstimatorSpec;
use sim::scenario::{self, Scenario, Source};

const REPEATS: usize = 15;

type Wall = Scenario<Planar4, 7, 7, 4, 2>;

fn run_once(sc: &Wall, settings: Settings) -> usize {
    let run = sim::simulate::simulate_with(sc, &EstimatorSpec::all(sc.estimators), settings, |_| {})
        .expect("the wall scenario runs");
    let mut log = Vec::with_capacity(10 << 20);
    sim::log::write_csv::<Planar4, 7, 7, 4, 2>(&run, &mut log).expect("CSV into memory");
    log.len()
}

fn report(name: &str, sc: &Wall, settings: Settings, repeats: usize) {
    let mut seconds: Vec<f64> = (0..repeats)
        .map(|_| {
            let start = Instant::now();
            black_box(run_once(sc, settings));
            start.elapsed().as_secs_f64()
        })
        .collect();
    seconds.sort_by(f64::total_cmp);
    let (median, best) = (seconds[repeats / 2], seconds[0]);
    println!(
        "{name}: wall scenario, {} s simulated: median {:.1} ms ({:.0}x real time), best {:.1} ms ({:.0}x), over {repeats} runs",
        sc.duration,
        median * 1e3,
        sc.duration / median,
        best * 1e3,
        sc.duration / best
    );
}

fn main() {
    let source = Source::load("wall").unwrap();
    let sc = scenario::check::<Planar4, 7, 7, 4, 2>(&source, source.parse().unwrap(), &Default::default()).unwrap();
    let radau = Settings { method: Method::Radau5, ..Settings::SIMULATION };
    let mut crit = Criterion::default().sample_size(10).configure_from_args();
    crit.bench_function("planar4_wall_10s_simulate_and_log", |b| {
        b.iter(|| black_box(run_once(&sc, Settings::SIMULATION)))
    });
    crit.bench_function("planar4_wall_10s_simulate_and_log_radau5", |b| b.iter(|| black_box(run_once(&sc, radau))));
    crit.final_summary();
    println!();
    report("Dormand-Prince 5(4)", &sc, Settings::SIMULATION, REPEATS);
    report("Radau IIA 5", &sc, radau, 5);
}
