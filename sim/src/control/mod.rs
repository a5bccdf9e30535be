//! The controllers the simulator flies: the paper's planar cascade
//! (`planar.rs`) and its lift to three dimensions (`spatial.rs`), chosen by
//! the model's base kind. Leaves of the folder, which depend on nothing
//! else here: `settings.rs` (the shared error and checks), `lqr.rs` (gains
//! from the Riccati equation), `allocation.rs` (rotor allocation); the
//! cascades depend on the leaves, this module on everything.

pub mod allocation;
pub mod lqr;
pub mod planar;
mod settings;
pub mod spatial;

use estimator::nalgebra::SVector;
use estimator::structure::BaseKind;
use estimator::{GeneratedModel, Model};

pub use planar::{PlanarCascade, PlanarSettings};
use settings::settings_from;
pub use settings::ControllerError;
pub use spatial::{SpatialCascade, SpatialSettings};

/// A scenario's controller settings, by base kind.
#[derive(Clone, Debug, PartialEq)]
pub enum ControllerSettings {
    /// The paper's planar cascade.
    Planar(PlanarSettings),
    /// The cascade lifted to 3-D.
    Spatial(SpatialSettings),
}

impl ControllerSettings {
    /// The settings of a scenario's `[controller]` table for model `G`
    /// (defaults for every key it leaves out); (key, problem) on error.
    pub fn from_table<
        G: GeneratedModel<NQ, NV, NU, NF>,
        const NQ: usize,
        const NV: usize,
        const NU: usize,
        const NF: usize,
    >(
        table: Option<&toml::Table>,
    ) -> Result<Self, (String, String)> {
        match G::STRUCTURE.base {
            BaseKind::Planar => {
                let settings: PlanarSettings = settings_from(table)?;
                settings.check()?;
                Ok(ControllerSettings::Planar(settings))
            }
            BaseKind::Spatial => {
                let settings: SpatialSettings = settings_from(table)?;
                settings.check()?;
                Ok(ControllerSettings::Spatial(settings))
            }
        }
    }
}

/// The controller a scenario flies with.
pub enum Controller<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
> {
    /// The paper's planar cascade.
    Planar(Box<PlanarCascade<G, NQ, NV, NU, NF>>),
    /// The 3-D cascade.
    Spatial(Box<SpatialCascade<G, NQ, NV, NU, NF>>),
}

impl<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>
    Controller<G, NQ, NV, NU, NF>
{
    /// The controller for `settings`; `q0`: the starting configuration
    /// (gains); `tensions`: the tendon inputs' values (thrust entries
    /// ignored); `rate`: control rate [Hz].
    pub fn new(
        model: Model<G, NQ, NV, NU, NF>,
        settings: &ControllerSettings,
        q0: &SVector<f64, NQ>,
        tensions: SVector<f64, NU>,
        rate: f64,
    ) -> Result<Self, ControllerError> {
        match settings {
            ControllerSettings::Planar(s) => {
                Ok(Controller::Planar(Box::new(PlanarCascade::new(model, s.clone(), tensions, rate)?)))
            }
            ControllerSettings::Spatial(s) => {
                Ok(Controller::Spatial(Box::new(SpatialCascade::new(model, s.clone(), q0, tensions, rate)?)))
            }
        }
    }

    /// The commanded input at state (q, v) for the base position
    /// `reference` and heading `yaw` [rad] (spatial bases).
    pub fn update(
        &mut self,
        q: &SVector<f64, NQ>,
        v: &SVector<f64, NV>,
        reference: &SVector<f64, NF>,
        yaw: f64,
    ) -> Result<SVector<f64, NU>, ControllerError> {
        match self {
            Controller::Planar(c) => c.update(q, v, reference),
            Controller::Spatial(c) => c.update(q, v, reference, yaw),
        }
    }
}
