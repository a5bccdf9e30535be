//! Shared pieces of the property tests: seeded runners, state strategies
//! for any generated model, and the macro that instantiates a generic test
//! once per model in `generated/`.

#![deny(missing_docs)]

use estimator::nalgebra::SVector;
use estimator::GeneratedModel;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};

/// Every property test draws from this seed: failures reproduce exactly.
pub const SEED: [u8; 32] = *b"aerial-manipulator-properties-01";

/// Half-width of the sampled base positions [m].
pub const POSITION_RANGE: f64 = 3.0;
/// Half-width of the sampled angles [rad]: the arm folds far, but stays
/// clear of a universal joint's gimbal singularity at |b| = pi/2.
pub const ANGLE_RANGE: f64 = 1.2;
/// Half-width of the sampled rates [m/s, rad/s].
pub const RATE_RANGE: f64 = 2.0;
/// Half-width of the sampled accelerations [m/s^2, rad/s^2].
pub const ACCELERATION_RANGE: f64 = 5.0;
/// Largest sampled tendon tension [N].
pub const TENSION_MAX: f64 = 5.0;

/// Every property test runs through this: seeded, no persistence files.
pub fn runner(cases: u32) -> TestRunner {
    let config = Config { cases, failure_persistence: None, ..Config::default() };
    TestRunner::new_with_rng(config, TestRng::from_seed(RngAlgorithm::ChaCha, &SEED))
}

fn vector<const N: usize>(ranges: [(f64, f64); N]) -> impl Strategy<Value = SVector<f64, N>> {
    let parts: Vec<BoxedStrategy<f64>> = ranges.iter().map(|&(lo, hi)| (lo..=hi).boxed()).collect();
    parts.prop_map(|v| SVector::from_column_slice(&v))
}

/// Configurations: base positions within +-POSITION_RANGE, angles within
/// +-ANGLE_RANGE, and for a spatial base an attitude drawn from four
/// components in [-1, 1] (normalised; draws of norm below 0.2 are dropped,
/// so every attitude is reachable and none divides by a tiny norm).
pub fn configuration<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>() -> impl Strategy<Value = SVector<f64, NQ>> {
    // Position coordinates have one-letter names (x, y, z); the rest are angles
    // (the quaternion's components are drawn in [-1, 1] and normalised).
    vector(std::array::from_fn(|i| {
        let r = match G::QUATERNION {
            Some(k) if (k..k + 4).contains(&i) => 1.0,
            _ if G::COORDINATES[i].len() == 1 => POSITION_RANGE,
            _ => ANGLE_RANGE,
        };
        (-r, r)
    }))
    .prop_filter("a quaternion of norm at least 0.2", |q: &SVector<f64, NQ>| match G::QUATERNION {
        Some(k) => q.fixed_rows::<4>(k).norm() >= 0.2,
        None => true,
    })
    .prop_map(|mut q: SVector<f64, NQ>| {
        if let Some(k) = G::QUATERNION {
            let unit = q.fixed_rows::<4>(k).normalize();
            q.fixed_rows_mut::<4>(k).copy_from(&unit);
        }
        q
    })
}

/// N values uniformly in [-range, range] (speeds or their rates).
pub fn rates<const N: usize>(range: f64) -> impl Strategy<Value = SVector<f64, N>> {
    vector([(-range, range); N])
}

/// Inputs within their physical limits: thrusts within the rotor limits,
/// tensions within 0..TENSION_MAX.
pub fn inputs<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
) -> impl Strategy<Value = SVector<f64, NU>> {
    vector(std::array::from_fn(|i| {
        let s = G::INPUTS[i];
        (s.min, if s.max.is_finite() { s.max } else { TENSION_MAX })
    }))
}

/// Largest absolute entry, for tolerances relative to a term's size; NaN
/// when any entry is NaN, so a comparison with it fails.
pub fn max_abs(values: &[f64]) -> f64 {
    values.iter().fold(0.0, |m: f64, v| if v.is_nan() || m.is_nan() { f64::NAN } else { m.max(v.abs()) })
}

/// Instantiates `$test::<Type, NQ, NV, NU, NF>()` as one `#[test]` per
/// generated model, in a module named after the test.
#[macro_export]
macro_rules! test_every_model {
    ($($test:ident),* $(,)?) => {
        macro_rules! __model_case {
            ($t:ident, $name:ident, $ty:ty, $nq:literal, $nv:literal, $nu:literal, $nf:literal) => {
                #[test]
                fn $name() {
                    super::$t::<$ty, $nq, $nv, $nu, $nf>();
                }
            };
        }
        $(
            mod $test {
                estimator::for_each_model!(__model_case, $test);
            }
        )*
    };
}
