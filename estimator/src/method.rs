//! The estimation methods, one list for every front end (the `am` command,
//! the C ABI, the simulator, the study), and the settings that configure
//! them.

use nalgebra::SVector;

use crate::{GeneratedModel, KalmanSettings, Resolution};

/// A force-estimation method; the names are those of `am estimate
/// --method` and of the log columns (`fx_<column>`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Method {
    /// Paper eq. 3: velocities and accelerations taken as zero.
    Static,
    /// Paper eq. 2: every term, v' by backward difference of v.
    Dynamic,
    /// The dynamic estimate through a first-order low-pass of the observer's bandwidth.
    DynamicFiltered,
    /// The generalised-momentum observer: no acceleration needed.
    Momentum,
    /// Paper eq. 2 on the arm's joint rows alone: independent of the thrust model.
    ArmOnly,
    /// Paper eq. 2, weighted least squares over every row ([`crate::default_weights`]).
    Weighted,
    /// The model-based Kalman filter of the whole state and the force (`crate::kalman`).
    Kalman,
    /// The offline Rauch-Tung-Striebel smoother over the Kalman filter: the
    /// whole log at once, no lag (std only; `KalmanSmoother::smooth`).
    Smoother,
    /// The fixed-lag smoother: each sample's estimate from the samples up
    /// to a lag after it, sample by sample in bounded memory (std only;
    /// `FixedLagSmoother`).
    FixedLag,
}

impl Method {
    /// Every method, in log-column order.
    pub const ALL: [Method; 9] = [
        Method::Static,
        Method::Dynamic,
        Method::DynamicFiltered,
        Method::Momentum,
        Method::ArmOnly,
        Method::Weighted,
        Method::Kalman,
        Method::Smoother,
        Method::FixedLag,
    ];

    /// The method's name (`static`, `dynamic-filtered`, ...).
    pub const fn name(self) -> &'static str {
        match self {
            Method::Static => "static",
            Method::Dynamic => "dynamic",
            Method::DynamicFiltered => "dynamic-filtered",
            Method::Momentum => "momentum",
            Method::ArmOnly => "arm-only",
            Method::Weighted => "weighted",
            Method::Kalman => "kalman",
            Method::Smoother => "smoother",
            Method::FixedLag => "fixed-lag",
        }
    }

    /// One line about the method, for help texts.
    pub const fn summary(self) -> &'static str {
        match self {
            Method::Static => "Paper eq. 3: velocities and accelerations taken as zero",
            Method::Dynamic => "Paper eq. 2: every term, v' by backward difference of v",
            Method::DynamicFiltered => "The dynamic estimate through a first-order low-pass of the observer's bandwidth",
            Method::Momentum => "Generalised-momentum observer: no acceleration needed",
            Method::ArmOnly => "Paper eq. 2 on the arm's joint rows alone: independent of the thrust model",
            Method::Weighted => "Paper eq. 2, weighted least squares over every row",
            Method::Kalman => {
                "Model-based Kalman filter of the whole state and the force (uses the accelerometer columns when present)"
            }
            Method::Smoother => "Offline Rauch-Tung-Striebel smoother over the Kalman filter: the whole log at once, no lag",
            Method::FixedLag => {
                "Fixed-lag smoother over the Kalman filter: each estimate from the samples up to --lag after it, in bounded memory"
            }
        }
    }

    /// The method called `name`, as [`Method::name`] spells it.
    pub fn from_name(name: &str) -> Option<Method> {
        Method::ALL.into_iter().find(|m| m.name() == name)
    }

    /// The method's name in log columns: `fx_<column>` (hyphens become underscores).
    #[cfg(feature = "std")]
    pub fn column(self) -> std::string::String {
        self.name().replace('-', "_")
    }

    /// Whether a sample's estimate uses only the samples up to it (all but
    /// the two smoothers), so that [`crate::AnyEstimator`] can hold it.
    pub const fn is_causal(self) -> bool {
        !matches!(self, Method::Smoother | Method::FixedLag)
    }

    /// Whether the method filters with a bandwidth.
    pub const fn has_bandwidth(self) -> bool {
        matches!(self, Method::DynamicFiltered | Method::Momentum)
    }

    /// Whether the method is the Kalman filter or one of its smoothers.
    pub const fn is_kalman(self) -> bool {
        matches!(self, Method::Kalman | Method::Smoother | Method::FixedLag)
    }
}

/// The default observer and filter bandwidth [Hz]; `am study` measures the
/// best one per noise level.
pub const DEFAULT_BANDWIDTH: f64 = 10.0;

/// Settings of the methods that need them; every method takes the whole set.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EstimatorSettings<const NV: usize> {
    /// Bandwidth of the momentum observer and of the filtered dynamic estimate [Hz].
    pub bandwidth: f64,
    /// Row weights of the weighted estimate; None: [`crate::default_weights`].
    pub weights: Option<SVector<f64, NV>>,
    /// When an estimate resolves the force (every method).
    pub resolution: Resolution,
    /// The Kalman filter's (and smoother's) settings.
    pub kalman: KalmanOptions<NV>,
}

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

impl<const NV: usize> EstimatorSettings<NV> {
    /// Whether `method` estimates a thrust scale with these settings (the
    /// `thrust_scale` column of its output).
    pub fn reports_thrust_scale(&self, method: Method) -> bool {
        method == Method::Kalman && self.kalman.estimate_thrust_scale
    }

    /// The fixed-lag smoother these settings describe for `model`: the
    /// filter's settings ([`KalmanOptions::settings`]) and the lag (or
    /// [`crate::DEFAULT_LAG`]), its window sized by
    /// [`crate::FixedLagSmoother::with_lag`] (std only).
    #[cfg(feature = "std")]
    pub fn fixed_lag<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NU: usize, const NF: usize>(
        &self,
        model: crate::Model<G, NQ, NV, NU, NF>,
    ) -> Result<<G::Kalman as crate::KalmanSmoother<G, NQ, NV, NU, NF>>::FixedLag, crate::Error> {
        use crate::FixedLag;
        let lag = self.kalman.lag.unwrap_or(crate::DEFAULT_LAG);
        <G::Kalman as crate::KalmanSmoother<G, NQ, NV, NU, NF>>::FixedLag::with_lag(
            model,
            self.kalman.settings::<G, NQ, NU, NF>(),
            lag,
        )
    }
}

/// What a scenario or the command line changes of the Kalman filter's
/// defaults ([`KalmanSettings::defaults`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct KalmanOptions<const NV: usize> {
    /// Measurement standard deviations of q (per speed).
    pub sigma_q: Option<SVector<f64, NV>>,
    /// Measurement standard deviations of v.
    pub sigma_v: Option<SVector<f64, NV>>,
    /// The accelerometer's per-sample standard deviation [m/s^2]; None: not used.
    pub sigma_acc: Option<f64>,
    /// Estimate the common thrust-scale factor.
    pub estimate_thrust_scale: bool,
    /// The force's random-walk intensity [N/sqrt(s)].
    pub force_rate: Option<f64>,
    /// The fixed-lag smoother's lag [s]; None: [`crate::DEFAULT_LAG`].
    pub lag: Option<f64>,
}

impl<const NV: usize> KalmanOptions<NV> {
    /// The filter's settings for model `G`: its defaults with these changes.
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_method_is_found_by_its_name() {
        for m in Method::ALL {
            assert_eq!(Method::from_name(m.name()), Some(m));
        }
        assert_eq!(Method::from_name("Kalman"), None);
        assert_eq!(Method::ALL.iter().filter(|m| !m.is_causal()).count(), 2);
    }
}
