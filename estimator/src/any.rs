//! Choosing the method at run time without a heap: [`AnyEstimator`] holds
//! any of the sample-by-sample estimators by value (what a flight stack or
//! the C ABI owns when the method comes from a configuration file).

use nalgebra::SVector;

use crate::{
    DynamicEstimator, Error, Estimate, EstimatorSettings, FilteredDynamicEstimator, ForceEstimator, GeneratedModel,
    KalmanFilter, Method, Model, MomentumObserver, StaticEstimator, Workspace,
};

/// Row weights that put every row of J_EE^T f = tau in newtons: row i
/// divided by the end effector's lever about speed i, |J_EE[:, i]| at the
/// zero configuration (identity attitude, arm hanging): 1 for a base
/// translation, the distance to the EE for an angle, so
/// w_i = 1 / |J_EE[:, i]|^2 (0 for a speed that does not move the EE there).
pub fn default_weights<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    model: &Model<G, NQ, NV, NU, NF>,
) -> Result<SVector<f64, NV>, Error> {
    let mut q = SVector::<f64, NQ>::zeros();
    if let Some(i) = G::QUATERNION {
        q[i] = 1.0;
    }
    let j = crate::compute_ee_jacobian(model, &mut Workspace::new(), &q)?;
    Ok(SVector::from_fn(|i, _| {
        let lever = j.column(i).norm();
        if lever > 1e-9 {
            1.0 / (lever * lever)
        } else {
            0.0
        }
    }))
}

/// Any sample-by-sample estimator, by value; allocation-free.
#[derive(Clone, Debug)]
#[allow(clippy::large_enum_variant)]
pub enum AnyEstimator<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
> {
    /// Paper eq. 3.
    Static(StaticEstimator<G, NQ, NV, NU, NF>),
    /// Paper eq. 2 on all rows, the arm's rows or weighted rows.
    Dynamic(DynamicEstimator<G, NQ, NV, NU, NF>),
    /// Paper eq. 2, low-passed.
    DynamicFiltered(FilteredDynamicEstimator<G, NQ, NV, NU, NF>),
    /// The momentum observer.
    Momentum(MomentumObserver<G, NQ, NV, NU, NF>),
    /// The Kalman filter.
    Kalman(G::Kalman),
}

impl<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>
    AnyEstimator<G, NQ, NV, NU, NF>
{
    /// An estimator of `method` for `model`; `bandwidth_hz` [Hz] is used by
    /// the methods that filter and ignored by the others. The weighted
    /// method uses [`default_weights`], the Kalman filter its defaults. The
    /// smoothers are refused ([`Error::OfflineMethod`]): each estimate
    /// needs samples after it.
    pub fn new(method: Method, model: Model<G, NQ, NV, NU, NF>, bandwidth_hz: f64) -> Result<Self, Error> {
        Ok(match method {
            Method::Smoother | Method::FixedLag => return Err(Error::OfflineMethod { method: method.name() }),
            Method::Static => AnyEstimator::Static(StaticEstimator::new(model)),
            Method::Dynamic => AnyEstimator::Dynamic(DynamicEstimator::new(model)),
            Method::DynamicFiltered => {
                AnyEstimator::DynamicFiltered(FilteredDynamicEstimator::new(model, bandwidth_hz)?)
            }
            Method::Momentum => AnyEstimator::Momentum(MomentumObserver::new(model, bandwidth_hz)?),
            Method::ArmOnly => AnyEstimator::Dynamic(DynamicEstimator::arm_only(model)?),
            Method::Weighted => {
                let w = default_weights(&model)?;
                AnyEstimator::Dynamic(DynamicEstimator::weighted(model, w)?)
            }
            Method::Kalman => AnyEstimator::Kalman(G::Kalman::with_settings(
                model,
                crate::KalmanSettings::defaults::<G, NQ, NU, NF>(),
            )?),
        })
    }

    /// An estimator of `method` for `model` with every setting given: the
    /// model takes the settings' resolution threshold, the weighted method
    /// their weights (or [`default_weights`]), the Kalman filter its
    /// defaults with their changes. The smoother is refused as by [`Self::new`].
    pub fn with_settings(
        method: Method,
        model: Model<G, NQ, NV, NU, NF>,
        settings: &EstimatorSettings<NV>,
    ) -> Result<Self, Error> {
        let model = model.with_resolution(settings.resolution)?;
        match (method, settings.weights) {
            (Method::Weighted, Some(w)) => Ok(AnyEstimator::Dynamic(DynamicEstimator::weighted(model, w)?)),
            (Method::Kalman, _) => {
                Ok(AnyEstimator::Kalman(G::Kalman::with_settings(model, settings.kalman.settings::<G, NQ, NU, NF>())?))
            }
            _ => Self::new(method, model, settings.bandwidth),
        }
    }

    /// The model it estimates with.
    pub fn model(&self) -> &Model<G, NQ, NV, NU, NF> {
        match self {
            AnyEstimator::Static(e) => e.model(),
            AnyEstimator::Dynamic(e) => e.model(),
            AnyEstimator::DynamicFiltered(e) => e.model(),
            AnyEstimator::Momentum(e) => e.model(),
            AnyEstimator::Kalman(e) => KalmanFilter::model(e),
        }
    }

    /// Replaces the model (new parameters), keeping the estimator's state.
    pub fn set_model(&mut self, model: Model<G, NQ, NV, NU, NF>) {
        match self {
            AnyEstimator::Static(e) => e.set_model(model),
            AnyEstimator::Dynamic(e) => e.set_model(model),
            AnyEstimator::DynamicFiltered(e) => e.set_model(model),
            AnyEstimator::Momentum(e) => e.set_model(model),
            AnyEstimator::Kalman(e) => KalmanFilter::set_model(e, model),
        }
    }

    /// Replaces the parameters with typed ones, validated; see
    /// [`ForceEstimator::set_parameters`].
    pub fn set_params(&mut self, params: G::Params) -> Result<(), Error> {
        let model = self.model().with_params(params)?;
        self.set_model(model);
        Ok(())
    }
}

impl<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>
    ForceEstimator<NQ, NV, NU, NF> for AnyEstimator<G, NQ, NV, NU, NF>
{
    fn name(&self) -> &'static str {
        match self {
            AnyEstimator::Static(e) => ForceEstimator::name(e),
            AnyEstimator::Dynamic(e) => ForceEstimator::name(e),
            AnyEstimator::DynamicFiltered(e) => ForceEstimator::name(e),
            AnyEstimator::Momentum(e) => ForceEstimator::name(e),
            AnyEstimator::Kalman(e) => ForceEstimator::name(e),
        }
    }

    #[inline]
    fn update(
        &mut self,
        t: f64,
        q: &SVector<f64, NQ>,
        v: &SVector<f64, NV>,
        u: &SVector<f64, NU>,
    ) -> Result<Option<&Estimate<NF>>, Error> {
        match self {
            AnyEstimator::Static(e) => e.update(t, q, v, u),
            AnyEstimator::Dynamic(e) => e.update(t, q, v, u),
            AnyEstimator::DynamicFiltered(e) => e.update(t, q, v, u),
            AnyEstimator::Momentum(e) => e.update(t, q, v, u),
            AnyEstimator::Kalman(e) => ForceEstimator::update(e, t, q, v, u),
        }
    }

    fn update_with_accelerometer(
        &mut self,
        t: f64,
        q: &SVector<f64, NQ>,
        v: &SVector<f64, NV>,
        u: &SVector<f64, NU>,
        acc: Option<&SVector<f64, NF>>,
    ) -> Result<Option<&Estimate<NF>>, Error> {
        match self {
            AnyEstimator::Kalman(e) => e.update_with_accelerometer(t, q, v, u, acc),
            other => other.update(t, q, v, u),
        }
    }

    fn reset(&mut self) {
        match self {
            AnyEstimator::Static(e) => e.reset(),
            AnyEstimator::Dynamic(e) => e.reset(),
            AnyEstimator::DynamicFiltered(e) => e.reset(),
            AnyEstimator::Momentum(e) => e.reset(),
            AnyEstimator::Kalman(e) => ForceEstimator::reset(e),
        }
    }

    fn restarts(&self) -> usize {
        match self {
            AnyEstimator::Static(e) => e.restarts(),
            AnyEstimator::Dynamic(e) => e.restarts(),
            AnyEstimator::DynamicFiltered(e) => e.restarts(),
            AnyEstimator::Momentum(e) => e.restarts(),
            AnyEstimator::Kalman(e) => ForceEstimator::restarts(e),
        }
    }

    fn set_parameters(&mut self, p: &[f64]) -> Result<(), Error> {
        let model = crate::estimate::model_from_slice(self.model(), p)?;
        self.set_model(model);
        Ok(())
    }
}
