//! Contact-force estimation for aerial manipulators, from state measurements
//! alone, on code generated symbolically by CasADi (`codegen/`).
//!
//! A model is an immutable [`Model`] (validated parameters) plus a
//! [`Workspace`] (CasADi's work arrays); algorithms are free functions
//! `f(&model, &mut workspace, inputs...)`. Every estimate path allocates
//! nothing and reports bad input as an [`Error`], never a panic.
//!
//! ```
//! use estimator::planar4::{Model, Workspace};
//! use nalgebra::SVector;
//!
//! let model = Model::with_defaults();
//! let mut ws = Workspace::new();
//! let q = SVector::<f64, 7>::zeros();
//! let u = SVector::<f64, 4>::new(2.65, 2.65, 0.0, 0.0);
//! let estimate = estimator::static_estimate(&model, &mut ws, &q, &u)?;
//! println!("f = {:?} N, sigma_min(J_EE^T) = {}", estimate.force, estimate.sigma_min());
//! # Ok::<(), estimator::Error>(())
//! ```
#![cfg_attr(not(feature = "std"), no_std)]

mod error;
mod estimate;
mod filter;
pub mod generated;
mod model;
mod observer;
mod pinv;
pub mod spec;
mod terms;
mod validate;

pub use error::Error;
pub use estimate::{
    arm_only_estimate, dynamic_estimate, static_estimate, weighted_estimate, DynamicEstimator,
    FilteredDynamicEstimator, ForceEstimator, Rows, StaticEstimator,
};
pub use model::{
    Constraint, GeneratedModel, InputKind, InputSpec, Model, ParameterSpec, Parameters, Workspace, DEFAULT_PINV_RCOND,
};
pub use observer::MomentumObserver;
pub use pinv::Estimate;
pub use terms::{
    compute_beta, compute_coriolis, compute_coriolis_matrix, compute_damping_matrix, compute_dynamics,
    compute_ee_jacobian, compute_ee_position, compute_ee_state, compute_forward_dynamics, compute_generalized_gravity,
    compute_gravity_potential, compute_input_matrix, compute_kinetic_energy, compute_mass_matrix, compute_momentum,
    compute_spring_forces, compute_spring_potential, DynamicsTerms,
};

pub use nalgebra;

include!(concat!(env!("OUT_DIR"), "/models.rs"));
