//! The estimation methods the simulator runs and `am estimate` replays.

use estimator::nalgebra::SVector;
use estimator::{
    AnyEstimator, DynamicEstimator, ForceEstimator, GeneratedModel, KalmanFilter, KalmanSettings, Model, Resolution,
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
    /// Model-based Kalman filter of the whole state and the force (uses the accelerometer columns when present).
    Kalman,
    /// Offline Rauch-Tung-Striebel smoother over the Kalman filter: the whole log at once, no lag.
    Smoother,
}

impl Method {
    /// Every method, in log-column order.
    pub const ALL: [Method; 8] = [
        Method::Static,
        Method::Dynamic,
        Method::DynamicFiltered,
        Method::Momentum,
        Method::ArmOnly,
        Method::Weighted,
        Method::Kalman,
        Method::Smoother,
    ];

    /// The methods that estimate sample by sample (all but the smoother).
    pub fn is_causal(self) -> bool {
        self != Method::Smoother
    }

    /// The method's name in log columns: `fx_<column>` (hyphens become underscores).
    pub fn column(self) -> String {
        self.name().replace('-', "_")
    }

    pub fn name(self) -> &'static str {
        match self {
            Method::Smoother => "smoother",
            other => other.method().name(),
        }
    }

    /// Whether the method filters with the observer bandwidth.
    pub fn has_bandwidth(self) -> bool {
        self.is_causal() && self.method().has_bandwidth()
    }

    /// Whether the method is the Kalman filter or its smoother.
    pub fn is_kalman(self) -> bool {
        matches!(self, Method::Kalman | Method::Smoother)
    }

    /// The estimator crate's method (the smoother's is its filter's).
    pub fn method(self) -> estimator::Method {
        match self {
            Method::Kalman | Method::Smoother => estimator::Method::Kalman,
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
            (Method::Kalman | Method::Smoother, _) => {
                Box::new(G::Kalman::with_settings(model, settings.kalman.settings::<G, NQ, NU, NF>())?)
            }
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
    /// The Kalman filter's (and smoother's) settings.
    pub kalman: KalmanOptions<NV>,
}

/// What a scenario or the command line changes of the Kalman filter's
/// defaults ([`KalmanSettings::defaults`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct KalmanOptions<const NV: usize> {
    /// Measurement standard deviations of q (per speed) and v.
    pub sigma_q: Option<SVector<f64, NV>>,
    pub sigma_v: Option<SVector<f64, NV>>,
    /// The accelerometer's per-sample standard deviation [m/s^2]; None: not used.
    pub sigma_acc: Option<f64>,
    /// Estimate the common thrust-scale factor.
    pub estimate_thrust_scale: bool,
    /// The force's random-walk intensity [N/sqrt(s)].
    pub force_rate: Option<f64>,
}

impl<const NV: usize> KalmanOptions<NV> {
    /// The estimator crate's settings for model `G`.
    pub fn settings<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NU: usize, const NF: usize>(
        &self,
    ) -> KalmanSettings<NV> {
        let mut s = KalmanSettings::defaults::<G, NQ, NU, NF>();
        if let Some(q) = self.sigma_q {
            s.sigma_q = q;
        }
        if let Some(v) = self.sigma_v {
            s.sigma_v = v;
        }
        s.sigma_acc = self.sigma_acc;
        s.estimate_thrust_scale = self.estimate_thrust_scale;
        if let Some(r) = self.force_rate {
            s.force_rate = r;
        }
        s
    }
}

/// The default observer and filter bandwidth [Hz]; `am study` measures the
/// best one per noise level.
pub const DEFAULT_BANDWIDTH: f64 = 10.0;

impl<const NV: usize> Default for EstimatorSettings<NV> {
    fn default() -> Self {
        Self {
            bandwidth: DEFAULT_BANDWIDTH,
            weights: None,
            resolution: Resolution::DEFAULT,
            kalman: KalmanOptions::default(),
        }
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
