//! The estimation methods the simulator runs and `am estimate` replays.

use estimator::{DynamicEstimator, ForceEstimator, GeneratedModel, Model, StaticEstimator};

/// A force-estimation method, named as on the command line and in log columns.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, clap::ValueEnum)]
pub enum Method {
    /// Paper eq. 3: velocities and accelerations taken as zero.
    Static,
    /// Paper eq. 2: every term, qdd by backward difference of qd.
    Dynamic,
}

impl Method {
    /// Every method, in log-column order.
    pub const ALL: [Method; 2] = [Method::Static, Method::Dynamic];

    pub fn name(self) -> &'static str {
        match self {
            Method::Static => "static",
            Method::Dynamic => "dynamic",
        }
    }

    /// A fresh estimator of this method for `model`.
    pub fn build<G: GeneratedModel<NQ, NU, NF>, const NQ: usize, const NU: usize, const NF: usize>(
        self,
        model: Model<G, NQ, NU, NF>,
    ) -> Box<dyn ForceEstimator<NQ, NU, NF>> {
        match self {
            Method::Static => Box::new(StaticEstimator::new(model)),
            Method::Dynamic => Box::new(DynamicEstimator::new(model)),
        }
    }
}
