//! The estimation methods the simulator runs and `am estimate` replays.

use estimator::nalgebra::SVector;
use estimator::{
    DynamicEstimator, FilteredDynamicEstimator, ForceEstimator, GeneratedModel, Model, MomentumObserver, Resolution,
    StaticEstimator, Workspace,
};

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
        match self {
            Method::Static => "static",
            Method::Dynamic => "dynamic",
            Method::DynamicFiltered => "dynamic-filtered",
            Method::Momentum => "momentum",
            Method::ArmOnly => "arm-only",
            Method::Weighted => "weighted",
        }
    }

    /// Whether the method filters with the observer bandwidth.
    pub fn has_bandwidth(self) -> bool {
        matches!(self, Method::DynamicFiltered | Method::Momentum)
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
        Ok(match self {
            Method::Static => Box::new(StaticEstimator::new(model)),
            Method::Dynamic => Box::new(DynamicEstimator::new(model)),
            Method::DynamicFiltered => Box::new(FilteredDynamicEstimator::new(model, settings.bandwidth)?),
            Method::Momentum => Box::new(MomentumObserver::new(model, settings.bandwidth)?),
            Method::ArmOnly => Box::new(DynamicEstimator::arm_only(model)),
            Method::Weighted => {
                let w = match settings.weights {
                    Some(w) => w,
                    None => default_weights(&model)?,
                };
                Box::new(DynamicEstimator::weighted(model, w)?)
            }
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
    /// Row weights of the weighted estimate; None: [`default_weights`].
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

/// Weights that put every row of J_EE^T f = tau in newtons: row i divided
/// by the end effector's lever about speed i, |J_EE[:, i]| at the zero
/// configuration (1 for a base translation, the distance to the EE for an
/// angle), so w_i = 1 / |J_EE[:, i]|^2.
pub fn default_weights<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    model: &Model<G, NQ, NV, NU, NF>,
) -> Result<SVector<f64, NV>, estimator::Error> {
    let j = estimator::compute_ee_jacobian(model, &mut Workspace::new(), &zero_configuration::<G, NQ, NV, NU, NF>())?;
    Ok(SVector::from_fn(|i, _| {
        let lever = j.column(i).norm();
        if lever > 1e-9 {
            1.0 / (lever * lever)
        } else {
            0.0
        }
    }))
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
