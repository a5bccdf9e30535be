//! The estimation methods the simulator runs and `am estimate` replays.

use estimator::nalgebra::SVector;
use estimator::{AnyEstimator, DynamicEstimator, ForceEstimator, GeneratedModel, Model, Resolution};

/// A force-estimation method, named as on the command line and in log columns.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, clap::ValueEnum)]
pub enum Method {
    /// Paper eq. 3: velocities and accelerations taken as zero.
    Static,
    /// Paper eq. 2: every term, qdd by backward difference of qd.
    Dynamic,
    /// The dynamic estimate through a first-order low-pass of the observer's bandwidth.
    DynamicFiltered,
    /// Generalised-momentum observer: no acceleration needed.
    Momentum,
    /// Paper eq. 2 on the arm's joint rows alone: independent of the thrust model.
    ArmOnly,
    /// Paper eq. 2, weighted least squares over every row.
    Weighted,
}

impl Method {
    /// Every method, in log-column order.
    pub const ALL: [Method; 6] =
        [Method::Static, Method::Dynamic, Method::DynamicFiltered, Method::Momentum, Method::ArmOnly, Method::Weighted];

    /// The method's name in log columns: `fx_<column>` (hyphens become underscores).
    pub fn column(self) -> String {
        self.name().replace('-', "_")
    }

    pub fn name(self) -> &'static str {
        self.method().name()
    }

    /// Whether the method filters with the observer bandwidth.
    pub fn has_bandwidth(self) -> bool {
        self.method().has_bandwidth()
    }

    /// The estimator crate's method.
    pub fn method(self) -> estimator::Method {
        match self {
            Method::Static => estimator::Method::Static,
            Method::Dynamic => estimator::Method::Dynamic,
            Method::DynamicFiltered => estimator::Method::DynamicFiltered,
            Method::Momentum => estimator::Method::Momentum,
            Method::ArmOnly => estimator::Method::ArmOnly,
            Method::Weighted => estimator::Method::Weighted,
        }
    }

    /// A fresh estimator of this method for `model`, with the settings'
    /// resolution threshold.
    pub fn build<
        G: GeneratedModel<NQ, NV, NU, NF>,
        const NQ: usize,
        const NV: usize,
        const NU: usize,
        const NF: usize,
    >(
        self,
        model: Model<G, NQ, NV, NU, NF>,
        settings: &EstimatorSettings<NV>,
    ) -> Result<Box<dyn ForceEstimator<NQ, NV, NU, NF>>, estimator::Error> {
        let model = model.with_resolution(settings.resolution)?;
        Ok(match (self, settings.weights) {
            (Method::Weighted, Some(w)) => Box::new(DynamicEstimator::weighted(model, w)?),
            _ => Box::new(AnyEstimator::new(self.method(), model, settings.bandwidth)?),
        })
    }
}

/// One estimator to run: a method and its settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EstimatorSpec<const NV: usize> {
    pub method: Method,
    pub settings: EstimatorSettings<NV>,
}

impl<const NV: usize> EstimatorSpec<NV> {
    /// Every method with the same settings.
    pub fn all(settings: EstimatorSettings<NV>) -> Vec<Self> {
        Method::ALL.iter().map(|&method| Self { method, settings }).collect()
    }

    pub fn build<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NU: usize, const NF: usize>(
        &self,
        model: Model<G, NQ, NV, NU, NF>,
    ) -> Result<Box<dyn ForceEstimator<NQ, NV, NU, NF>>, estimator::Error> {
        self.method.build(model, &self.settings)
    }
}

/// Settings of the methods that need them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EstimatorSettings<const NV: usize> {
    /// Bandwidth of the momentum observer and of the filtered dynamic estimate [Hz].
    pub bandwidth: f64,
    /// Row weights of the weighted estimate; None: [`estimator::default_weights`].
    pub weights: Option<SVector<f64, NV>>,
    /// When an estimate resolves the force (every method).
    pub resolution: Resolution,
}

/// The default observer and filter bandwidth [Hz]; `am study` measures the
/// best one per noise level.
pub const DEFAULT_BANDWIDTH: f64 = 10.0;

impl<const NV: usize> Default for EstimatorSettings<NV> {
    fn default() -> Self {
        Self { bandwidth: DEFAULT_BANDWIDTH, weights: None, resolution: Resolution::DEFAULT }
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
