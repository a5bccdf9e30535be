//! Real-time factor of the paper's study: the 10 s `wall` scenario at
//! 1 kHz with both estimators, logging (CSV into memory) included, figure
//! excluded. `cargo bench -p sim --bench wall` prints criterion's figures,
//! then the real-time factor from the median and the best of repeated runs.

use std::hint::black_box;
use std::time::Instant;

use criterion::Criterion;
use estimator::planar4::Planar4;
use sim::scenario::{self, Source};

const REPEATS: usize = 15;

fn run_once(sc: &scenario::Scenario<Planar4, 7, 4, 2>) -> usize {
    let run = sim::simulate::simulate_all(sc).expect("the wall scenario runs");
    let mut log = Vec::with_capacity(10 << 20);
    sim::log::write_csv::<Planar4, 7, 4, 2>(&run, &mut log).expect("CSV into memory");
    log.len()
}

fn main() {
    let source = Source::load("wall").unwrap();
    let sc = scenario::check::<Planar4, 7, 4, 2>(&source, source.parse().unwrap()).unwrap();
    let mut crit = Criterion::default().sample_size(10).configure_from_args();
    crit.bench_function("planar4_wall_10s_simulate_and_log", |b| b.iter(|| black_box(run_once(&sc))));
    crit.final_summary();

    let mut seconds: Vec<f64> = (0..REPEATS)
        .map(|_| {
            let start = Instant::now();
            black_box(run_once(&sc));
            start.elapsed().as_secs_f64()
        })
        .collect();
    seconds.sort_by(f64::total_cmp);
    let (median, best) = (seconds[REPEATS / 2], seconds[0]);
    println!(
        "\nwall scenario, {} s simulated: median {:.1} ms ({:.0}x real time), best {:.1} ms ({:.0}x), over {REPEATS} runs",
        sc.duration,
        median * 1e3,
        sc.duration / median,
        best * 1e3,
        sc.duration / best
    );
}
