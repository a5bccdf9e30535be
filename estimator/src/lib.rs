//! Contact-force estimation for aerial manipulators, from state measurements
//! alone, on code generated symbolically by CasADi (`codegen/`).
//!
//! The equations of motion of every model, in generalised speeds v
//! (q' = N(q) v; v = q' for a planar model, the base's world velocity, its
//! body angular velocity and the joint rates for a spatial one):
//!
//! ```text
//! M(q) v' + C(q, v) v + D v + G(q) + K(q) = J_EE(q)^T f + A(q) u
//! ```
//!
//! A model is an immutable [`Model`] (validated parameters and numerics)
//! plus a [`Workspace`] (CasADi's work arrays); the one-shot algorithms are
//! free functions `f(&model, &mut workspace, inputs...)`, and the
//! sample-by-sample estimators own what they need. Every estimate path
//! allocates nothing and reports bad input as an [`Error`], never a panic.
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
//!
//! A spatial model, sample by sample (the README's example): hovering at
//! rest with exactly the weight in thrust, the observer reads no force.
//!
//! ```
//! use estimator::spatial4::{Model, MomentumObserver};
//! use nalgebra::SVector;
//!
//! let model = Model::with_defaults();
//! let mut observer = MomentumObserver::new(model, 10.0)?; // bandwidth [Hz]
//! let mut q = SVector::<f64, 15>::zeros(); // x y z, qw qx qy qz, joint angles
//! q[2] = 1.0;
//! q[3] = 1.0;
//! let v = SVector::<f64, 14>::zeros();
//! let mut u = SVector::<f64, 8>::zeros(); // four thrusts, four tensions
//! for i in 0..4 {
//!     u[i] = (0.5 + 4.0 * 0.01) * 9.81 / 4.0;
//! }
//! for k in 0..100 {
//!     let t = k as f64 * 1e-3;
//!     if let Some(e) = observer.update(t, &q, &v, &u)? {
//!         assert!(e.force.norm() < 1e-9 && e.resolved() && e.sigma_min() >= 1.0);
//!     }
//! }
//! # Ok::<(), estimator::Error>(())
//! ```
#![cfg_attr(not(feature = "std"), no_std)]
#![deny(missing_docs)]

mod any;
mod compute;
mod error;
mod estimate;
mod filter;
#[doc(hidden)]
pub mod generated;
mod kalman;
mod limits;
pub mod manifold;
mod method;
mod model;
mod observer;
mod pinv;
mod plausible;
#[doc(hidden)]
pub mod spec;
mod status;
pub mod structure;
pub mod timing;
mod validate;

pub use any::{default_weights, AnyEstimator};
pub use compute::{
    compute_beta, compute_configuration_rate_matrix, compute_coriolis, compute_coriolis_matrix, compute_damping_matrix,
    compute_dynamics, compute_ee_jacobian, compute_ee_position, compute_ee_state, compute_forward_dynamics,
    compute_forward_dynamics_with_mass, compute_generalized_gravity, compute_gravity_potential, compute_input_matrix,
    compute_kinetic_energy, compute_mass_matrix, compute_momentum, compute_spring_forces, compute_spring_potential,
    DynamicsTerms, ForwardDynamics,
};
pub use error::Error;
pub use estimate::{
    arm_only_estimate, dynamic_estimate, static_estimate, weighted_estimate, DynamicEstimator,
    FilteredDynamicEstimator, ForceEstimator, Rows, StaticEstimator,
};
pub use kalman::{
    sample_sigma, specific_force, Fresh, KalmanEstimator, KalmanFilter, KalmanSettings, DIVERGENCE_NIS,
    DIVERGENCE_SAMPLES, ICM42688P_DENSITY, JUMP_CALM_NIS, JUMP_CALM_SAMPLES, JUMP_EVENT_SAMPLES,
    SERVO_ACCELERATION_NOISE,
};
#[cfg(feature = "std")]
pub use kalman::{
    FixedLag, FixedLagSmoother, KalmanSmoother, SampleError, Smoothed, SmootherSample, DEFAULT_LAG, MAX_SAMPLE_RATE,
    SMOOTHER_FORCE_RATE_RATIO,
};
pub use method::{EstimatorSettings, KalmanOptions, Method, DEFAULT_BANDWIDTH};
pub use model::{
    Constraint, GeneratedModel, InputKind, InputSpec, Model, ParameterSpec, Parameters, Resolution, Workspace,
    DEFAULT_PINV_RCOND, MAX_PARAMETER, MIN_POSITIVE_PARAMETER,
};
pub use observer::MomentumObserver;
pub use pinv::Estimate;
pub use plausible::Plausibility;
pub use status::Status;
pub use validate::{check_sample, QUATERNION_TOLERANCE};

pub use nalgebra;

include!(concat!(env!("OUT_DIR"), "/models.rs"));
