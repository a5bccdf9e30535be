//! On-line and off-line agree: on the same simulated calibration flight
//! (1 kHz, the study's realistic sensor noise, thrust scales 7 % low in
//! the starting model), the Kalman filter's on-line thrust-scale factor s
//! times each rotor's starting scale agrees with `identify`'s estimate of
//! that rotor's scale within their stated deviations combined.
//!
//! Fails on: a thrust scale that means different things in the two (s
//! applied to the tensions too, or to the command before the rotor's own
//! scale), either one biased by its differentiator or discretisation
//! beyond its stated deviation, a deviation that claims more than either
//! delivers.

use crate::common::*;
use estimator::{Fresh, GeneratedModel, KalmanFilter, KalmanSettings, Model, Parameters};
use flightlog::csv_log::LogSample;
use identify::{identify, Settings};

/// The filter's s and its deviation at the end of the log, and
/// `identify`'s fit of every thrust scale, from the same wrong start.
fn agree<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    log: &[LogSample<NQ, NV, NU, NF>],
) {
    let rotors: Vec<&str> =
        G::Params::specs().iter().map(|s| s.name).filter(|n| n.ends_with("_thrust_scale")).collect();
    let mut p = G::Params::default();
    for name in &rotors {
        p.set(name, p.get(name).unwrap() * 0.93).unwrap();
    }
    let start = Model::<G, NQ, NV, NU, NF>::new(p).unwrap();

    let mut settings = KalmanSettings::defaults::<G, NQ, NU, NF>();
    settings.estimate_thrust_scale = true;
    let mut filter = G::Kalman::with_settings(start, settings).unwrap();
    for s in log {
        filter.update_fresh(s.t, &s.q, &s.v, &s.u, None, &Fresh::all(false)).unwrap();
    }
    let (s, s_std) = (filter.thrust_scale(), filter.thrust_scale_std());
    assert!(s_std > 0.0 && s_std < 0.01, "the filter's deviation {s_std}");

    let settings = Settings {
        fit: rotors.iter().map(|n| n.to_string()).collect(),
        windows: vec![(0.05, 9.95)],
        ..Settings::default()
    };
    let fitted = identify(&start, log, &settings).unwrap().fitted;
    for f in &fitted {
        let online = s * f.initial;
        let deviation = (f.std.powi(2) + (s_std * f.initial).powi(2)).sqrt();
        eprintln!(
            "{}: {}: filter {online:.5} +- {:.5}, identify {:.5} +- {:.5}",
            G::NAME,
            f.name,
            s_std * f.initial,
            f.estimate,
            f.std
        );
        assert!(
            (online - f.estimate).abs() < 2.0 * deviation,
            "{}: {}: the filter's {online} against identify's {} +- {} (combined deviation {deviation})",
            G::NAME,
            f.name,
            f.estimate,
            f.std
        );
    }
}

#[test]
fn planar4_filter_and_identify_agree_on_the_thrust_scales() {
    agree::<P4, 7, 7, 4, 2>(&planar_free_flight(PLANAR_NOISE));
}

#[test]
fn spatial4_filter_and_identify_agree_on_the_thrust_scales() {
    agree::<S4, 15, 14, 8, 3>(&spatial_free_flight(&spatial_noise()));
}
