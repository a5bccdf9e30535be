//! The estimation methods the simulator runs and `am estimate` replays.

use estimator::nalgebra::SVector;
use estimator::{
    DynamicEstimator, FilteredDynamicEstimator, ForceEstimator, GeneratedModel, Model, MomentumObserver,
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

    /// A fresh estimator of this method for `model`.
    pub fn build<G: GeneratedModel<NQ, NU, NF>, const NQ: usize, const NU: usize, const NF: usize>(
        self,
        model: Model<G, NQ, NU, NF>,
        settings: &EstimatorSettings<NQ>,
    ) -> Result<Box<dyn ForceEstimator<NQ, NU, NF>>, estimator::Error> {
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
pub struct EstimatorSpec<const NQ: usize> {
    pub method: Method,
    pub settings: EstimatorSettings<NQ>,
}

impl<const NQ: usize> EstimatorSpec<NQ> {
    /// Every method with the same settings.
    pub fn all(settings: EstimatorSettings<NQ>) -> Vec<Self> {
        Method::ALL.iter().map(|&method| Self { method, settings }).collect()
    }

    pub fn build<G: GeneratedModel<NQ, NU, NF>, const NU: usize, const NF: usize>(
        &self,
        model: Model<G, NQ, NU, NF>,
    ) -> Result<Box<dyn ForceEstimator<NQ, NU, NF>>, estimator::Error> {
        self.method.build(model, &self.settings)
    }
}

/// Settings of the methods that need them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EstimatorSettings<const NQ: usize> {
    /// Bandwidth of the momentum observer and of the filtered dynamic estimate [Hz].
    pub bandwidth: f64,
    /// Row weights of the weighted estimate; None: [`default_weights`].
    pub weights: Option<SVector<f64, NQ>>,
}

/// The default observer and filter bandwidth [Hz]; `am study` measures the
/// best one per noise level.
pub const DEFAULT_BANDWIDTH: f64 = 10.0;

impl<const NQ: usize> Default for EstimatorSettings<NQ> {
    fn default() -> Self {
        Self { bandwidth: DEFAULT_BANDWIDTH, weights: None }
    }
}

/// Weights that put every row of J_EE^T f = tau in newtons: row i divided
/// by the end effector's lever about coordinate i, |J_EE[:, i]| at q = 0
/// (1 for a base translation, the distance to the EE for an angle), so
/// w_i = 1 / |J_EE[:, i](0)|^2.
pub fn default_weights<G: GeneratedModel<NQ, NU, NF>, const NQ: usize, const NU: usize, const NF: usize>(
    model: &Model<G, NQ, NU, NF>,
) -> Result<SVector<f64, NQ>, estimator::Error> {
    let j = estimator::compute_ee_jacobian(model, &mut Workspace::new(), &SVector::zeros())?;
    Ok(SVector::from_fn(|i, _| {
        let lever = j.column(i).norm();
        if lever > 1e-9 {
            1.0 / (lever * lever)
        } else {
            0.0
        }
    }))
}
