//! The fixed-lag smoother against the two estimators it lies between, on
//! every generated model, on the constant-force flight of `kalman.rs`:
//! with a lag longer than the log it must give the offline smoother's
//! estimates exactly, with a lag of 0 the filter's (at the smoother's
//! force rate), and in between each sample's estimate must come out
//! exactly `lag` later, once, in order.
//!
//! Fails on: a backward pass that starts from the wrong sample or pairs a
//! sample with the gain of the wrong interval, a sample emitted before the
//! samples after it were used (or twice, or never), a window that is not
//! drained at the end, a refused sample that still enters the window, a
//! break at a jump in one smoother and not the other.

use estimator::{
    Error, FixedLag, GeneratedModel, KalmanFilter, KalmanSettings, KalmanSmoother, Model, Smoothed, SmootherSample,
    SMOOTHER_FORCE_RATE_RATIO,
};

use property_tests::test_every_model;

use super::kalman::{flight, force_for, settings};

type Log<const NQ: usize, const NV: usize, const NU: usize, const NF: usize> = Vec<SmootherSample<NQ, NV, NU, NF>>;

fn log<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    model: &Model<G, NQ, NV, NU, NF>,
) -> Log<NQ, NV, NU, NF> {
    flight(model, force_for::<NF>())
        .into_iter()
        .map(|(t, q, v, u, _)| SmootherSample { t, q, v, u, acc: None })
        .collect()
}

/// Every sample through the fixed-lag smoother, then `finish`: what it handed on, and when
/// (the index of the update during which each came out; the log's length for `finish`).
fn run<
    F: FixedLag<G, NQ, NV, NU, NF>,
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    smoother: &mut F,
    log: &[SmootherSample<NQ, NV, NU, NF>],
) -> Vec<(usize, Smoothed<NF>)> {
    let mut out = Vec::new();
    for (k, s) in log.iter().enumerate() {
        smoother
            .update_fresh(s.t, &s.q, &s.v, &s.u, None, &estimator::Fresh::all(false), &mut |e| out.push((k, e)))
            .unwrap();
    }
    smoother.finish(&mut |e| out.push((log.len(), e)));
    out
}

pub(crate) fn lies_between_the_filter_and_the_offline_smoother<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>() {
    type Lag<G, const NQ: usize, const NV: usize, const NU: usize, const NF: usize> =
        <<G as GeneratedModel<NQ, NV, NU, NF>>::Kalman as KalmanSmoother<G, NQ, NV, NU, NF>>::FixedLag;
    let model = Model::<G, NQ, NV, NU, NF>::with_defaults();
    let log = log(&model);
    // The test's fast force model, and the defaults (their jump detection on).
    for settings in [settings::<G, NQ, NV, NU, NF>(false), KalmanSettings::defaults::<G, NQ, NU, NF>()] {
        let offline = G::Kalman::smooth(model, settings, &log).unwrap();

        let mut long = Lag::<G, NQ, NV, NU, NF>::new(model, settings, 10.0, log.len()).unwrap();
        let out = run(&mut long, &log);
        assert_eq!(out.len(), log.len());
        assert!(out.iter().all(|(k, _)| *k == log.len()), "{}: a sample left before the end", G::NAME);
        for (i, ((_, s), e)) in out.iter().zip(&offline).enumerate() {
            assert_eq!(s.t, log[i].t);
            assert_eq!(s.estimate, *e, "{}: sample {i}", G::NAME);
        }

        // Lag 0: the filter at the smoother's force rate, each sample at once.
        let mut none = Lag::<G, NQ, NV, NU, NF>::with_lag(model, settings, 0.0).unwrap();
        let out = run(&mut none, &log);
        let filter_settings =
            KalmanSettings { force_rate: settings.force_rate * SMOOTHER_FORCE_RATE_RATIO, ..settings };
        let mut filter = G::Kalman::with_settings(model, filter_settings).unwrap();
        assert_eq!(out.len(), log.len());
        for (i, (k, s)) in out.iter().enumerate() {
            assert_eq!(*k, i, "{}: lag 0 held sample {i}", G::NAME);
            let e = estimator::ForceEstimator::update(&mut filter, log[i].t, &log[i].q, &log[i].v, &log[i].u).unwrap();
            assert_eq!(s.estimate.as_ref(), e, "{}: sample {i}", G::NAME);
        }

        // 19.5 ms at 1 kHz: each sample comes out with the 20th after it
        // (the first at least 19.5 ms younger), the last 20 at the end.
        let mut mid = Lag::<G, NQ, NV, NU, NF>::with_lag(model, settings, 0.0195).unwrap();
        let out = run(&mut mid, &log);
        assert_eq!(out.len(), log.len());
        for (i, (k, s)) in out.iter().enumerate() {
            assert_eq!(s.t, log[i].t, "{}: out of order", G::NAME);
            assert_eq!(*k, (i + 20).min(log.len()), "{}: sample {i} came out at update {k}", G::NAME);
        }
        let differs = out.iter().zip(&offline).any(|((_, s), e)| s.estimate != *e);
        assert!(differs, "{}: a 20 ms lag gave the offline smoother's estimates", G::NAME);
        assert_eq!(mid.shortened(), 0);
        // The last 20 are smoothed with the whole log: the offline estimates.
        for i in log.len() - 20..log.len() {
            assert_eq!(out[i].1.estimate, offline[i], "{}: sample {i} at the end", G::NAME);
        }
    }
}

pub(crate) fn a_full_window_or_a_bad_sample_loses_nothing<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>() {
    type Lag<G, const NQ: usize, const NV: usize, const NU: usize, const NF: usize> =
        <<G as GeneratedModel<NQ, NV, NU, NF>>::Kalman as KalmanSmoother<G, NQ, NV, NU, NF>>::FixedLag;
    let model = Model::<G, NQ, NV, NU, NF>::with_defaults();
    let log = log(&model);
    let settings = settings::<G, NQ, NV, NU, NF>(false);
    // A window of 5 samples for a 50 ms lag: each sample leaves early, counted.
    println!(
        "{}: {} bytes per sample, {} samples for the default lag",
        G::NAME,
        <Lag<G, NQ, NV, NU, NF> as FixedLag<G, NQ, NV, NU, NF>>::BYTES_PER_SAMPLE,
        Lag::<G, NQ, NV, NU, NF>::with_lag(model, settings, estimator::DEFAULT_LAG).unwrap().capacity()
    );
    let mut small = Lag::<G, NQ, NV, NU, NF>::new(model, settings, 0.05, 5).unwrap();
    let out = run(&mut small, &log);
    assert_eq!(out.len(), log.len());
    assert!(out.iter().enumerate().all(|(i, (_, s))| s.t == log[i].t));
    assert_eq!(small.shortened(), log.len() - 5);

    // A NaN in the middle is refused, hands nothing on, and leaves the run
    // as if it had never come.
    let mut clean = Lag::<G, NQ, NV, NU, NF>::with_lag(model, settings, 0.01).unwrap();
    let expected = run(&mut clean, &log);
    let mut dirty = Lag::<G, NQ, NV, NU, NF>::with_lag(model, settings, 0.01).unwrap();
    let mut out = Vec::new();
    for (k, s) in log.iter().enumerate() {
        if k == 150 {
            let mut q = s.q;
            q[0] = f64::NAN;
            let r =
                dirty.update_fresh(s.t, &q, &s.v, &s.u, None, &estimator::Fresh::all(false), &mut |e| out.push((k, e)));
            assert!(matches!(r, Err(Error::NonFinite { .. })), "{}: {r:?}", G::NAME);
        }
        dirty
            .update_fresh(s.t, &s.q, &s.v, &s.u, None, &estimator::Fresh::all(false), &mut |e| out.push((k, e)))
            .unwrap();
    }
    dirty.finish(&mut |e| out.push((log.len(), e)));
    assert_eq!(out, expected, "{}", G::NAME);

    // Settings out of range are refused by name.
    for lag in [f64::NAN, -0.01, f64::INFINITY] {
        let r = Lag::<G, NQ, NV, NU, NF>::with_lag(model, settings, lag);
        assert!(matches!(r, Err(Error::InvalidSetting { name: "lag", .. })), "lag {lag}");
    }
    let r = Lag::<G, NQ, NV, NU, NF>::new(model, settings, 0.05, 0);
    assert!(matches!(r, Err(Error::InvalidSetting { name: "capacity", .. })));
}

test_every_model!(lies_between_the_filter_and_the_offline_smoother, a_full_window_or_a_bad_sample_loses_nothing);
