//! What a generated model is (the [`GeneratedModel`] trait), its parameters,
//! and the split between the immutable [`Model`] and the mutable
//! [`Workspace`].

use core::marker::PhantomData;

use crate::generated::{CasadiFunction, WorkArrays};
use crate::spec::{FunctionId, FUNCTION_COUNT};
use crate::structure::Structure;
use crate::Error;

/// What a parameter's value must satisfy.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Constraint {
    /// Finite and greater than zero (masses, lengths).
    Positive,
    /// Finite and at least zero (stiffness, damping).
    NonNegative,
    /// Any finite number (offsets, rest angles).
    Finite,
}

/// The largest magnitude any parameter may have (SI units: 1000 km, a
/// kilotonne, 1e6 N m/rad): beyond it a value is a unit mistake, and the
/// generated code's squares and products would overflow.
pub const MAX_PARAMETER: f64 = 1e6;
/// The smallest value a positive parameter may have (1 ug, 1 nm, ...):
/// below it the model's matrices are numerically singular.
pub const MIN_POSITIVE_PARAMETER: f64 = 1e-12;

impl Constraint {
    /// Whether `value` satisfies the constraint (and lies within
    /// [`MAX_PARAMETER`] in magnitude).
    pub fn admits(self, value: f64) -> bool {
        value.abs() <= MAX_PARAMETER
            && match self {
                Constraint::Positive => value >= MIN_POSITIVE_PARAMETER,
                Constraint::NonNegative => value >= 0.0,
                Constraint::Finite => true,
            }
    }

    /// The constraint in words, for messages.
    pub fn requirement(self) -> &'static str {
        match self {
            Constraint::Positive => "positive, in [1e-12, 1e6]",
            Constraint::NonNegative => "non-negative, at most 1e6",
            Constraint::Finite => "finite, at most 1e6 in magnitude",
        }
    }
}

/// One runtime parameter, as listed in the manifest.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParameterSpec {
    /// Name, as in scenario files and `--param name=value`.
    pub name: &'static str,
    /// The value in the geometry file.
    pub default: f64,
    /// What the value must satisfy.
    pub constraint: Constraint,
    /// Unit (`kg`, `m`, `N m/rad`).
    pub unit: &'static str,
    /// What the parameter is.
    pub description: &'static str,
}

/// A model's parameter struct (generated): named `f64` fields in the order
/// of the parameter vector `p` every generated function takes.
pub trait Parameters: Copy + Clone + Default + PartialEq + core::fmt::Debug + Send + Sync + 'static {
    /// Every parameter, in vector order.
    fn specs() -> &'static [ParameterSpec];
    /// The parameter vector `p` (dim NP).
    fn as_slice(&self) -> &[f64];
    /// The parameter vector `p`, mutable.
    fn as_mut_slice(&mut self) -> &mut [f64];

    /// Index of the parameter called `name` in `p`.
    fn index_of(name: &str) -> Option<usize> {
        Self::specs().iter().position(|s| s.name == name)
    }

    /// The value of the parameter called `name`.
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
    /// Rotor thrust [N] along the rotor's axis.
    Thrust,
    /// Tendon tension [N]; a tendon only pulls.
    Tension,
}

/// One input of the model (an element of `u`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InputSpec {
    /// Name, also the log column (`u1`, `tau_t1`).
    pub name: &'static str,
    /// Thrust or tension.
    pub kind: InputKind,
    /// Physical limits [N]; `max` is infinite for tensions.
    pub min: f64,
    /// See `min`.
    pub max: f64,
}

/// A model produced by the code generator. The generator writes an
/// implementation for every model in `generated/`, so estimator code is
/// written once for all models.
///
/// The dimensions are the trait's const parameters (`NQ` coordinates, `NV`
/// speeds, `NU` inputs, `NF` force components) rather than associated
/// constants, because stable Rust cannot size an array by an associated
/// constant in generic code; each model type also has them as inherent
/// constants (`Planar4::NQ`). A planar model has NV = NQ (v = q'); a
/// spatial one has a unit quaternion among its coordinates and NV = NQ - 1.
pub trait GeneratedModel<const NQ: usize, const NV: usize, const NU: usize, const NF: usize>:
    Copy + Default + core::fmt::Debug + Send + Sync + 'static
{
    /// Model name, also the prefix of every C symbol (`planar4`).
    const NAME: &'static str;
    /// One line about the model.
    const DESCRIPTION: &'static str;
    /// CasADi version that generated the code.
    const CASADI_VERSION: &'static str;
    /// Hash of the geometry file the code was generated from.
    const GEOMETRY_SHA256: &'static str;
    /// Names of the generalised coordinates (`x`, `y`, `theta`, `q1`, ...).
    const COORDINATES: [&'static str; NQ];
    /// Names of the generalised speeds, also their log columns (`xd`, ... or `vx`, `wx`, `a1d`, ...).
    const VELOCITIES: [&'static str; NV];
    /// The first `BASE_COORDINATES` coordinates belong to the flying base.
    const BASE_COORDINATES: usize;
    /// The first `BASE_VELOCITIES` speeds belong to the flying base.
    const BASE_VELOCITIES: usize;
    /// Index of the quaternion's scalar part qw in q (spatial models).
    const QUATERNION: Option<usize>;
    /// Which rows of the equations of motion (one per speed) the estimates
    /// solve with: every row whose generalised force the model knows, so
    /// all but a position-controlled joint's.
    const ESTIMATE_ROWS: [bool; NV];
    /// The inputs: rotor thrusts, then tendon tensions.
    const INPUTS: [InputSpec; NU];
    /// Names of the force components (`fx`, `fy`, `fz`).
    const FORCE_AXES: [&'static str; NF];
    /// The model's structure, for independent implementations.
    const STRUCTURE: &'static Structure;
    /// The coordinates' names as C strings (for the C ABI).
    #[doc(hidden)]
    const COORDINATE_CNAMES: [&'static core::ffi::CStr; NQ];
    /// The speeds' names as C strings.
    #[doc(hidden)]
    const VELOCITY_CNAMES: [&'static core::ffi::CStr; NV];
    /// The inputs' names as C strings.
    #[doc(hidden)]
    const INPUT_CNAMES: [&'static core::ffi::CStr; NU];
    /// The parameters' names as C strings, in vector order.
    #[doc(hidden)]
    const PARAMETER_CNAMES: &'static [&'static core::ffi::CStr];
    /// The parameter struct.
    type Params: Parameters;
    #[doc(hidden)]
    type Work: WorkArrays;
    #[doc(hidden)]
    type StaticWork: WorkArrays;
    #[doc(hidden)]
    type DynamicWork: WorkArrays;
    #[doc(hidden)]
    type ObserverWork: WorkArrays;
    #[doc(hidden)]
    type FilterWork: WorkArrays;
    /// The model's Kalman filter, its error-state dimension fixed by the
    /// generated code (`KalmanEstimator<Self, NQ, NV, NU, NF, {2 NV + 2 NF + 1}>`),
    /// with its offline smoother under `std`.
    #[cfg(feature = "std")]
    type Kalman: crate::KalmanFilter<Self, NQ, NV, NU, NF> + crate::KalmanSmoother<Self, NQ, NV, NU, NF>;
    /// The model's Kalman filter (see the `std` declaration).
    #[cfg(not(feature = "std"))]
    type Kalman: crate::KalmanFilter<Self, NQ, NV, NU, NF>;
    #[doc(hidden)]
    const FUNCTIONS: &'static [CasadiFunction; FUNCTION_COUNT];

    #[doc(hidden)]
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
/// zero. 1e-6 keeps a factor of 70 above that floor. The physical threshold
/// ([`Resolution`]) is normally the larger of the two.
pub const DEFAULT_PINV_RCOND: f64 = 1e-6;

/// When an estimate can resolve the force: a generalised-force error of
/// `generalized_force_noise` (the same on every row of J_EE^T f = tau, in N
/// or N m) moves the force along a direction of singular value sigma by
/// noise / sigma. A direction whose amplified noise would exceed
/// `force_noise` is not resolved: its component is set to zero and the
/// estimate reports `resolved() == false`. So sigma_min must be at least
/// `generalized_force_noise / force_noise` (in m for the joint rows).
///
/// Defaults: 0.01 N m (ten times the joint-torque error of the realistic
/// sensor set: encoder quantisation on the springs gives 0.2 mN m, joint
/// rate noise on the damping 2.5 mN m) against 1 N of force noise, i.e.
/// sigma_min >= 0.01 m. A full-model estimate of a free-flying base always
/// has sigma_min >= 1 (its base rows hold an identity) and is never
/// flagged; the arm-only estimate is, while the arm hangs straight.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Resolution {
    /// Error of every generalised force [N, N m].
    pub generalized_force_noise: f64,
    /// The largest force error accepted along any direction [N].
    pub force_noise: f64,
}

impl Resolution {
    /// The defaults documented on [`Resolution`].
    pub const DEFAULT: Resolution = Resolution { generalized_force_noise: 0.01, force_noise: 1.0 };

    /// The smallest singular value of J_EE^T that resolves a direction.
    pub fn sigma_required(&self) -> f64 {
        self.generalized_force_noise / self.force_noise
    }
}

impl Default for Resolution {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// The immutable description of one model instance: validated parameters
/// and the numerics of the pseudo-inverse (Pinocchio's `Model`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Model<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>
{
    params: G::Params,
    pinv_rcond: f64,
    resolution: Resolution,
    plausibility: crate::Plausibility,
    _model: PhantomData<G>,
}

impl<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>
    Model<G, NQ, NV, NU, NF>
{
    /// Checks every parameter against its constraint, and every inertia
    /// for physical realisability (positive definite, and no principal
    /// moment above the sum of the other two).
    pub fn new(params: G::Params) -> Result<Self, Error> {
        let p = params.as_slice();
        for (spec, &value) in G::Params::specs().iter().zip(p) {
            if !spec.constraint.admits(value) {
                return Err(Error::InvalidParameter {
                    name: spec.name,
                    value,
                    requirement: spec.constraint.requirement(),
                });
            }
        }
        for inertia in G::STRUCTURE.inertias() {
            if !physical_inertia(&Structure::inertia(p, inertia)) {
                return Err(Error::NonPhysicalInertia { parameter: G::Params::specs()[inertia.zz].name });
            }
        }
        Ok(Self {
            params,
            pinv_rcond: DEFAULT_PINV_RCOND,
            resolution: Resolution::DEFAULT,
            plausibility: crate::Plausibility::for_model::<G, NQ, NV, NU, NF>(),
            _model: PhantomData,
        })
    }

    /// The model with the geometry file's parameters.
    pub fn with_defaults() -> Self {
        // The code generator validated the file's values against the same
        // rules; this cannot fail for the defaults it wrote.
        match Self::new(G::Params::default()) {
            Ok(model) => model,
            Err(_) => Self {
                params: G::Params::default(),
                pinv_rcond: DEFAULT_PINV_RCOND,
                resolution: Resolution::DEFAULT,
                plausibility: crate::Plausibility::for_model::<G, NQ, NV, NU, NF>(),
                _model: PhantomData,
            },
        }
    }

    /// Sets the relative pseudo-inverse tolerance (see [`DEFAULT_PINV_RCOND`]).
    pub fn with_pinv_rcond(mut self, rcond: f64) -> Result<Self, Error> {
        if !(rcond.is_finite() && (0.0..1.0).contains(&rcond)) {
            return Err(Error::InvalidTolerance { value: rcond });
        }
        self.pinv_rcond = rcond;
        Ok(self)
    }

    /// Sets the physical resolution threshold (see [`Resolution`]).
    pub fn with_resolution(mut self, resolution: Resolution) -> Result<Self, Error> {
        for value in [resolution.generalized_force_noise, resolution.force_noise] {
            if !(value.is_finite() && value > 0.0) {
                return Err(Error::InvalidTolerance { value });
            }
        }
        self.resolution = resolution;
        Ok(self)
    }

    /// Sets the plausibility bounds every sample must lie within (see
    /// [`crate::Plausibility`]; every bound positive).
    pub fn with_plausibility(mut self, plausibility: crate::Plausibility) -> Result<Self, Error> {
        plausibility.check()?;
        self.plausibility = plausibility;
        Ok(self)
    }

    /// The same numerics and bounds with other parameters (validated).
    pub fn with_params(&self, params: G::Params) -> Result<Self, Error> {
        Ok(Self {
            pinv_rcond: self.pinv_rcond,
            resolution: self.resolution,
            plausibility: self.plausibility,
            ..Self::new(params)?
        })
    }

    /// The parameters.
    pub fn params(&self) -> &G::Params {
        &self.params
    }

    /// The relative pseudo-inverse tolerance.
    pub fn pinv_rcond(&self) -> f64 {
        self.pinv_rcond
    }

    /// The physical resolution threshold.
    pub fn resolution(&self) -> Resolution {
        self.resolution
    }

    /// The plausibility bounds of every sample.
    pub fn plausibility(&self) -> &crate::Plausibility {
        &self.plausibility
    }

    pub(crate) fn thresholds(&self) -> crate::pinv::Thresholds {
        crate::pinv::Thresholds { rcond: self.pinv_rcond, sigma_required: self.resolution.sigma_required() }
    }
}

/// Positive definite (leading minors) and a rigid body's moments (each
/// diagonal entry at most the sum of the other two).
fn physical_inertia(m: &[[f64; 3]; 3]) -> bool {
    let minor2 = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    let det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    let planar = m[0][0] == 0.0 && m[1][1] == 0.0;
    if planar {
        return m[2][2] > 0.0;
    }
    let d = [m[0][0], m[1][1], m[2][2]];
    let sum: f64 = d.iter().sum();
    m[0][0] > 0.0 && minor2 > 0.0 && det > 0.0 && d.iter().all(|&x| x <= (sum - x) * (1.0 + 1e-9))
}

/// Preallocated scratch for evaluating any function of a model: CasADi's
/// work arrays, sized for the largest function (Pinocchio's `Data`). One per
/// thread; creating it allocates nothing on the heap. The estimators own
/// smaller ones, sized for the functions they call.
#[derive(Clone, Debug, Default)]
pub struct Workspace<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
> {
    pub(crate) work: G::Work,
}

impl<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>
    Workspace<G, NQ, NV, NU, NF>
{
    /// Fresh work arrays.
    pub fn new() -> Self {
        Self { work: G::Work::default() }
    }

    /// Evaluates generated function `id` on raw buffers (lengths checked).
    #[doc(hidden)]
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
