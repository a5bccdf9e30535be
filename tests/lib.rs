//! Shared pieces of the property tests: seeded runners, state strategies
//! for any generated model, and the macro that instantiates a generic test
//! once per model in `generated/`.

use estimator::nalgebra::SVector;
use estimator::GeneratedModel;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};

/// Every property test draws from this seed: failures reproduce exactly.
pub const SEED: [u8; 32] = *b"aerial-manipulator-properties-01";

/// Half-width of the sampled base positions [m].
pub const POSITION_RANGE: f64 = 3.0;
/// Half-width of the sampled angles [rad]: the arm folds far, but no
/// configuration is special to these models.
pub const ANGLE_RANGE: f64 = 1.2;
/// Half-width of the sampled rates [m/s, rad/s].
pub const RATE_RANGE: f64 = 2.0;
/// Half-width of the sampled accelerations [m/s^2, rad/s^2].
pub const ACCELERATION_RANGE: f64 = 5.0;
/// Largest sampled tendon tension [N].
pub const TENSION_MAX: f64 = 5.0;

pub fn runner(cases: u32) -> TestRunner {
    let config = Config { cases, failure_persistence: None, ..Config::default() };
    TestRunner::new_with_rng(config, TestRng::from_seed(RngAlgorithm::ChaCha, &SEED))
}

fn vector<const N: usize>(ranges: [(f64, f64); N]) -> impl Strategy<Value = SVector<f64, N>> {
    let parts: Vec<BoxedStrategy<f64>> = ranges.iter().map(|&(lo, hi)| (lo..=hi).boxed()).collect();
    parts.prop_map(|v| SVector::from_column_slice(&v))
}

/// Configurations: base positions within +-POSITION_RANGE, angles within +-ANGLE_RANGE.
pub fn configuration<G: GeneratedModel<NQ, NU, NF>, const NQ: usize, const NU: usize, const NF: usize>(
) -> impl Strategy<Value = SVector<f64, NQ>> {
    // Position coordinates have one-letter names (x, y, z); the rest are angles.
    vector(std::array::from_fn(|i| {
        let r = if G::COORDINATES[i].len() == 1 { POSITION_RANGE } else { ANGLE_RANGE };
        (-r, r)
    }))
}

pub fn rates<const NQ: usize>(range: f64) -> impl Strategy<Value = SVector<f64, NQ>> {
    vector([(-range, range); NQ])
}

/// Inputs within their physical limits: thrusts within the rotor limits,
/// tensions within 0..TENSION_MAX.
pub fn inputs<G: GeneratedModel<NQ, NU, NF>, const NQ: usize, const NU: usize, const NF: usize>(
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

/// Instantiates `$test::<Type, NQ, NU, NF>()` as one `#[test]` per generated
/// model, in a module named after the test.
#[macro_export]
macro_rules! test_every_model {
    ($($test:ident),* $(,)?) => {
        macro_rules! __model_case {
            ($t:ident, $name:ident, $ty:ty, $nq:literal, $nu:literal, $nf:literal) => {
                #[test]
                fn $name() {
                    super::$t::<$ty, $nq, $nu, $nf>();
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
