//! The estimators a simulation runs: a method and its settings.

use estimator::nalgebra::SVector;
use estimator::{AnyEstimator, EstimatorSettings, GeneratedModel, Method, Model};

/// One estimator to run: a method and its settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EstimatorSpec<const NV: usize> {
    /// The method.
    pub method: Method,
    /// Its settings.
    pub settings: EstimatorSettings<NV>,
}

impl<const NV: usize> EstimatorSpec<NV> {
    /// Every method with the same settings.
    pub fn all(settings: EstimatorSettings<NV>) -> Vec<Self> {
        Method::ALL.iter().map(|&method| Self { method, settings }).collect()
    }

    /// A fresh estimator of a causal method (the smoother is refused).
    pub fn build<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NU: usize, const NF: usize>(
        &self,
        model: Model<G, NQ, NV, NU, NF>,
    ) -> Result<AnyEstimator<G, NQ, NV, NU, NF>, estimator::Error> {
        AnyEstimator::with_settings(self.method, model, &self.settings)
    }
}

/// Every coordinate zero, except a unit quaternion's scalar part: the
/// identity attitude, the arm hanging.
pub fn zero_configuration<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>() -> SVector<f64, NQ> {
    let mut q = SVector::zeros();
    if let Some(i) = G::QUATERNION {
        q[i] = 1.0;
    }
    q
}

/// The zero configuration with every joint at its spring's rest angle (a
/// servo at its command): where the arm comes to rest without gravity.
pub fn rest_configuration<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    model: &Model<G, NQ, NV, NU, NF>,
) -> SVector<f64, NQ> {
    use estimator::Parameters;
    let mut q = zero_configuration::<G, NQ, NV, NU, NF>();
    let p = model.params().as_slice();
    for axis in G::STRUCTURE.links.iter().flat_map(|l| l.axes) {
        q[axis.coordinate] = p[axis.rest];
    }
    q
}
