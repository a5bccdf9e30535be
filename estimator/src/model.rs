//! What a generated model is (the [`GeneratedModel`] trait), its parameters,
//! and the split between the immutable [`Model`] and the mutable
//! [`Workspace`].

use core::marker::PhantomData;

use crate::generated::{CasadiFunction, WorkArrays};
use crate::spec::FunctionId;
use crate::Error;

/// What a parameter's value must satisfy.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Constraint {
    Positive,
    NonNegative,
    Finite,
}

impl Constraint {
    pub fn admits(self, value: f64) -> bool {
        value.is_finite()
            && match self {
                Constraint::Positive => value > 0.0,
                Constraint::NonNegative => value >= 0.0,
                Constraint::Finite => true,
            }
    }

    pub fn requirement(self) -> &'static str {
        match self {
            Constraint::Positive => "finite and positive",
            Constraint::NonNegative => "finite and non-negative",
            Constraint::Finite => "finite",
        }
    }
}

/// One runtime parameter, as listed in the manifest.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParameterSpec {
    pub name: &'static str,
    /// The value in the geometry file.
    pub default: f64,
    pub constraint: Constraint,
    pub unit: &'static str,
    pub description: &'static str,
}

/// A model's parameter struct (generated): named `f64` fields in the order
/// of the parameter vector `p` every generated function takes.
pub trait Parameters: Copy + Clone + Default + PartialEq + core::fmt::Debug + Send + Sync + 'static {
    fn specs() -> &'static [ParameterSpec];
    /// The parameter vector `p` (dim NP).
    fn as_slice(&self) -> &[f64];
    fn as_mut_slice(&mut self) -> &mut [f64];

    /// Index of the parameter called `name` in `p`.
    fn index_of(name: &str) -> Option<usize> {
        Self::specs().iter().position(|s| s.name == name)
    }

    fn get(&self, name: &str) -> Option<f64> {
        Self::index_of(name).map(|i| self.as_slice()[i])
    }

    /// Sets a parameter by name (for overrides read from files). The value is
    /// checked when the parameters are turned into a [`Model`].
    fn set(&mut self, name: &str, value: f64) -> Result<(), Error> {
        let i = Self::index_of(name).ok_or(Error::UnknownParameter)?;
        self.as_mut_slice()[i] = value;
        Ok(())
    }
}

/// What an input is physically.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InputKind {
    /// Rotor thrust [N] along the base's up axis.
    Thrust,
    /// Tendon tension [N]; a tendon only pulls.
    Tension,
}

/// One input of the model (an element of `u`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InputSpec {
    /// Name, also the log column (`u1`, `tau_t1`).
    pub name: &'static str,
    pub kind: InputKind,
    /// Physical limits [N]; `max` is infinite for tensions.
    pub min: f64,
    pub max: f64,
}

/// A model produced by the code generator. build.rs implements it for every
/// model in `generated/`, so estimator code is written once for all models.
///
/// The dimensions are the trait's const parameters (`NQ` coordinates, `NU`
/// inputs, `NF` force components) rather than associated constants, because
/// stable Rust cannot size an array by an associated constant in generic
/// code; each model type also has them as inherent constants
/// (`Planar4::NQ`).
pub trait GeneratedModel<const NQ: usize, const NU: usize, const NF: usize>:
    Copy + Default + core::fmt::Debug + Send + Sync + 'static
{
    /// Model name, also the prefix of every C symbol (`planar4`).
    const NAME: &'static str;
    const DESCRIPTION: &'static str;
    /// CasADi version that generated the code.
    const CASADI_VERSION: &'static str;
    /// Hash of the geometry file the code was generated from.
    const GEOMETRY_SHA256: &'static str;
    /// Names of the generalised coordinates (`x`, `y`, `theta`, `q1`, ...).
    const COORDINATES: [&'static str; NQ];
    /// The first `BASE_COORDINATES` coordinates belong to the flying base.
    const BASE_COORDINATES: usize;
    const INPUTS: [InputSpec; NU];
    /// Names of the force components (`fx`, `fy`).
    const FORCE_AXES: [&'static str; NF];
    type Params: Parameters;
    type Work: WorkArrays;
    /// The generated functions, indexed by [`FunctionId`].
    const FUNCTIONS: &'static [CasadiFunction; FunctionId::ALL.len()];

    #[inline(always)]
    fn function(id: FunctionId) -> &'static CasadiFunction {
        &Self::FUNCTIONS[id as usize]
    }
}

/// Default relative tolerance of the pseudo-inverse: singular values of
/// J_EE^T below `DEFAULT_PINV_RCOND * sigma_max` count as zero.
///
/// The singular values come from the eigenvalues of J_EE J_EE^T (sigma^2),
/// which carry an absolute error of about 1e-16 * sigma_max^2; a singular
/// value below about 1.5e-8 * sigma_max is therefore indistinguishable from
/// zero. 1e-6 keeps a factor of 70 above that floor.
pub const DEFAULT_PINV_RCOND: f64 = 1e-6;

/// The immutable description of one model instance: validated parameters
/// and the pseudo-inverse tolerance (Pinocchio's `Model`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Model<G: GeneratedModel<NQ, NU, NF>, const NQ: usize, const NU: usize, const NF: usize> {
    params: G::Params,
    pinv_rcond: f64,
    _model: PhantomData<G>,
}

impl<G: GeneratedModel<NQ, NU, NF>, const NQ: usize, const NU: usize, const NF: usize> Model<G, NQ, NU, NF> {
    /// Checks every parameter against its constraint.
    pub fn new(params: G::Params) -> Result<Self, Error> {
        for (spec, &value) in G::Params::specs().iter().zip(params.as_slice()) {
            if !spec.constraint.admits(value) {
                return Err(Error::InvalidParameter {
                    name: spec.name,
                    value,
                    requirement: spec.constraint.requirement(),
                });
            }
        }
        Ok(Self { params, pinv_rcond: DEFAULT_PINV_RCOND, _model: PhantomData })
    }

    /// The model with the geometry file's parameters.
    pub fn with_defaults() -> Self {
        Self::new(G::Params::default()).expect("the geometry file's defaults were validated by the code generator")
    }

    /// Sets the relative pseudo-inverse tolerance (see [`DEFAULT_PINV_RCOND`]).
    pub fn with_pinv_rcond(mut self, rcond: f64) -> Result<Self, Error> {
        if !(rcond.is_finite() && (0.0..1.0).contains(&rcond)) {
            return Err(Error::InvalidTolerance { value: rcond });
        }
        self.pinv_rcond = rcond;
        Ok(self)
    }

    pub fn params(&self) -> &G::Params {
        &self.params
    }

    pub fn pinv_rcond(&self) -> f64 {
        self.pinv_rcond
    }
}

/// Preallocated scratch for evaluating a model: CasADi's work arrays, sized
/// from the manifest (Pinocchio's `Data`). One per thread; creating it
/// allocates nothing on the heap.
#[derive(Clone, Debug, Default)]
pub struct Workspace<G: GeneratedModel<NQ, NU, NF>, const NQ: usize, const NU: usize, const NF: usize> {
    pub(crate) work: G::Work,
}

impl<G: GeneratedModel<NQ, NU, NF>, const NQ: usize, const NU: usize, const NF: usize> Workspace<G, NQ, NU, NF> {
    pub fn new() -> Self {
        Self { work: G::Work::default() }
    }

    /// Evaluates generated function `id` on raw buffers (lengths checked).
    #[inline(always)]
    pub fn call<const I: usize, const O: usize>(
        &mut self,
        id: FunctionId,
        inputs: [&[f64]; I],
        outputs: [&mut [f64]; O],
    ) -> Result<(), Error> {
        G::function(id).call(&mut self.work, inputs, outputs)
    }
}
