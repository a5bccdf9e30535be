//! The generated functions the Rust side calls, and the signature it
//! expects of each. Every model's generated table is checked against these
//! signatures when the crate compiles (`check_table`, a const fn), so a
//! generator change the Rust side does not follow fails the build with a
//! message instead of passing a buffer of the wrong size to C.
//!
//! Internal: public only for the simulator's model checks and the
//! benchmarks.

use crate::generated::CasadiFunction;

/// A dimension in a signature, resolved from the model's dimensions.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Size {
    /// Generalised coordinates.
    Nq,
    /// Generalised speeds.
    Nv,
    /// Inputs (rotor thrusts, then tendon tensions).
    Nu,
    /// End-effector force components.
    Nf,
    /// Runtime parameters.
    Np,
    /// One.
    One,
    /// A [min, max] pair, such as the extreme eigenvalues of J J^T.
    Two,
    /// Model-dependent (the bodies and actuators of a model).
    Any,
}

/// Expected name and shape (rows, cols) of every argument and result of one function.
#[derive(Debug)]
pub struct Signature {
    /// Name without the model prefix, as in the manifest (`M`, `dynamic_estimate`).
    pub name: &'static str,
    /// (name, rows, cols) of each input.
    pub inputs: &'static [(&'static str, Size, Size)],
    /// (name, rows, cols) of each output.
    pub outputs: &'static [(&'static str, Size, Size)],
}

/// Every generated function, in the order of [`SIGNATURES`] (and of
/// `FUNCTION_NAMES` in codegen/amgen/functions.py).
#[allow(missing_docs)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(usize)]
pub enum FunctionId {
    MassMatrix,
    CoriolisMatrix,
    CoriolisVector,
    Gravity,
    Spring,
    Damping,
    InputMatrix,
    EePosition,
    EeJacobian,
    KineticEnergy,
    GravityPotential,
    SpringPotential,
    ConfigurationRate,
    Bodies,
    Actuators,
    Dynamics,
    ForwardDynamics,
    EeState,
    StaticEstimate,
    DynamicEstimate,
    ArmOnlyEstimate,
    WeightedEstimate,
    Momentum,
    Beta,
    MomentumState,
    MomentumObserver,
    FilterModel,
}

/// Number of generated functions per model.
pub const FUNCTION_COUNT: usize = 27;

impl FunctionId {
    /// Every function, in table order.
    pub const ALL: [FunctionId; FUNCTION_COUNT] = [
        FunctionId::MassMatrix,
        FunctionId::CoriolisMatrix,
        FunctionId::CoriolisVector,
        FunctionId::Gravity,
        FunctionId::Spring,
        FunctionId::Damping,
        FunctionId::InputMatrix,
        FunctionId::EePosition,
        FunctionId::EeJacobian,
        FunctionId::KineticEnergy,
        FunctionId::GravityPotential,
        FunctionId::SpringPotential,
        FunctionId::ConfigurationRate,
        FunctionId::Bodies,
        FunctionId::Actuators,
        FunctionId::Dynamics,
        FunctionId::ForwardDynamics,
        FunctionId::EeState,
        FunctionId::StaticEstimate,
        FunctionId::DynamicEstimate,
        FunctionId::ArmOnlyEstimate,
        FunctionId::WeightedEstimate,
        FunctionId::Momentum,
        FunctionId::Beta,
        FunctionId::MomentumState,
        FunctionId::MomentumObserver,
        FunctionId::FilterModel,
    ];

    /// The signature the Rust side expects.
    pub const fn signature(self) -> &'static Signature {
        &SIGNATURES[self as usize]
    }
}

const Q: (&str, Size, Size) = ("q", Size::Nq, Size::One);
const V: (&str, Size, Size) = ("v", Size::Nv, Size::One);
const VD: (&str, Size, Size) = ("vd", Size::Nv, Size::One);
const U: (&str, Size, Size) = ("u", Size::Nu, Size::One);
const P: (&str, Size, Size) = ("p", Size::Np, Size::One);
const SCALAR: Size = Size::One;
const NV_VECTOR: Size = Size::Nv;
const ESTIMATE: &[(&str, Size, Size)] = &[
    ("f", Size::Nf, Size::One),
    ("gram_eigenvalues", Size::Two, Size::One),
    ("jtau", Size::Nf, Size::One),
    ("gram", Size::Nf, Size::Nf),
];

/// The expected signatures, indexed by [`FunctionId`].
pub const SIGNATURES: [Signature; FUNCTION_COUNT] = [
    Signature { name: "M", inputs: &[Q, P], outputs: &[("M", Size::Nv, Size::Nv)] },
    Signature { name: "C", inputs: &[Q, V, P], outputs: &[("C", Size::Nv, Size::Nv)] },
    Signature { name: "coriolis", inputs: &[Q, V, P], outputs: &[("coriolis", NV_VECTOR, Size::One)] },
    Signature { name: "G", inputs: &[Q, P], outputs: &[("G", NV_VECTOR, Size::One)] },
    Signature { name: "K", inputs: &[Q, P], outputs: &[("K", NV_VECTOR, Size::One)] },
    Signature { name: "D", inputs: &[P], outputs: &[("D", Size::Nv, Size::Nv)] },
    Signature { name: "A", inputs: &[Q, P], outputs: &[("A", Size::Nv, Size::Nu)] },
    Signature { name: "x_EE", inputs: &[Q, P], outputs: &[("x_EE", Size::Nf, Size::One)] },
    Signature { name: "J_EE", inputs: &[Q, P], outputs: &[("J_EE", Size::Nf, Size::Nv)] },
    Signature { name: "T", inputs: &[Q, V, P], outputs: &[("T", SCALAR, SCALAR)] },
    Signature { name: "V_gravity", inputs: &[Q, P], outputs: &[("V_gravity", SCALAR, SCALAR)] },
    Signature { name: "V_spring", inputs: &[Q, P], outputs: &[("V_spring", SCALAR, SCALAR)] },
    Signature { name: "N", inputs: &[Q, P], outputs: &[("N", Size::Nq, Size::Nv)] },
    Signature {
        name: "bodies",
        inputs: &[Q, P],
        outputs: &[
            ("mass", Size::Any, Size::One),
            ("com", Size::Any, Size::Any),
            ("rotation", Size::Any, Size::Any),
            ("inertia", Size::Any, Size::Any),
        ],
    },
    Signature {
        name: "actuators",
        inputs: &[Q, P],
        outputs: &[
            ("rotor_position", Size::Any, Size::Any),
            ("rotor_axis", Size::Any, Size::Any),
            ("tendon_length", Size::Any, Size::One),
        ],
    },
    Signature {
        name: "dynamics",
        inputs: &[Q, V, U, P],
        outputs: &[
            ("M", Size::Nv, Size::Nv),
            ("h", NV_VECTOR, Size::One),
            ("x_EE", Size::Nf, Size::One),
            ("xd_EE", Size::Nf, Size::One),
            ("J_EE", Size::Nf, Size::Nv),
        ],
    },
    Signature {
        name: "forward_dynamics",
        inputs: &[Q, V, U, ("f", Size::Nf, Size::One), P],
        outputs: &[("qd", Size::Nq, Size::One), ("vd", NV_VECTOR, Size::One), ("M", Size::Nv, Size::Nv)],
    },
    Signature {
        name: "ee_state",
        inputs: &[Q, V, P],
        outputs: &[("x_EE", Size::Nf, Size::One), ("xd_EE", Size::Nf, Size::One)],
    },
    Signature { name: "static_estimate", inputs: &[Q, U, P], outputs: ESTIMATE },
    Signature { name: "dynamic_estimate", inputs: &[Q, V, VD, U, P], outputs: ESTIMATE },
    Signature { name: "arm_only_estimate", inputs: &[Q, V, VD, U, P], outputs: ESTIMATE },
    Signature { name: "weighted_estimate", inputs: &[Q, V, VD, U, ("w", NV_VECTOR, Size::One), P], outputs: ESTIMATE },
    Signature { name: "momentum", inputs: &[Q, V, P], outputs: &[("momentum", NV_VECTOR, Size::One)] },
    Signature { name: "beta", inputs: &[Q, V, P], outputs: &[("beta", NV_VECTOR, Size::One)] },
    Signature {
        name: "momentum_state",
        inputs: &[Q, V, U, P],
        outputs: &[("momentum", NV_VECTOR, Size::One), ("drift", NV_VECTOR, Size::One)],
    },
    Signature {
        name: "momentum_observer",
        inputs: &[
            Q,
            V,
            ("u_prev", Size::Nu, Size::One),
            U,
            ("dt", Size::One, Size::One),
            ("decay", NV_VECTOR, Size::One),
            ("p_prev", NV_VECTOR, Size::One),
            ("drift_prev", NV_VECTOR, Size::One),
            ("r_prev", NV_VECTOR, Size::One),
            P,
        ],
        outputs: &[
            ("f", Size::Nf, Size::One),
            ("gram_eigenvalues", Size::Two, Size::One),
            ("jtau", Size::Nf, Size::One),
            ("gram", Size::Nf, Size::Nf),
            ("r", NV_VECTOR, Size::One),
            ("momentum", NV_VECTOR, Size::One),
            ("drift", NV_VECTOR, Size::One),
        ],
    },
    Signature {
        name: "filter_model",
        inputs: &[Q, V, U, ("f", Size::Nf, Size::One), P],
        outputs: &[
            ("vd", NV_VECTOR, Size::One),
            ("M", Size::Nv, Size::Nv),
            ("dr_dq", Size::Nv, Size::Nv),
            ("dr_dv", Size::Nv, Size::Nv),
            ("J_EE", Size::Nf, Size::Nv),
            ("thrust_force", NV_VECTOR, Size::One),
            // NV x NV for a model with position-controlled joints, 0 x 0 otherwise.
            ("servo_coupling", Size::Any, Size::Any),
        ],
    },
];

/// Largest `sz_arg` / `sz_res` of any generated function the crate accepts.
pub const MAX_ARGS: usize = 12;
/// See [`MAX_ARGS`].
pub const MAX_RESULTS: usize = 8;

const fn resolve(size: Size, dims: [usize; 5]) -> Option<usize> {
    match size {
        Size::Nq => Some(dims[0]),
        Size::Nv => Some(dims[1]),
        Size::Nu => Some(dims[2]),
        Size::Nf => Some(dims[3]),
        Size::Np => Some(dims[4]),
        Size::One => Some(1),
        Size::Two => Some(2),
        Size::Any => None,
    }
}

const fn str_eq(a: &str, b: &str) -> bool {
    let (a, b) = (a.as_bytes(), b.as_bytes());
    if a.len() != b.len() {
        return false;
    }
    let mut i = 0;
    while i < a.len() {
        if a[i] != b[i] {
            return false;
        }
        i += 1;
    }
    true
}

const fn check_sizes(got: &[usize], expected: &[(&str, Size, Size)], dims: [usize; 5]) -> bool {
    if got.len() != expected.len() {
        return false;
    }
    let mut i = 0;
    while i < got.len() {
        let (_, rows, cols) = expected[i];
        if let (Some(r), Some(c)) = (resolve(rows, dims), resolve(cols, dims)) {
            if got[i] != r * c {
                return false;
            }
        }
        i += 1;
    }
    true
}

/// Checks a model's generated table against [`SIGNATURES`] for its
/// dimensions `[NQ, NV, NU, NF, NP]`; evaluated at compile time by every
/// generated model module, so a stale table fails the build.
pub const fn check_table(table: &[CasadiFunction; FUNCTION_COUNT], dims: [usize; 5]) {
    let mut i = 0;
    while i < FUNCTION_COUNT {
        let (f, sig) = (&table[i], &SIGNATURES[i]);
        if !str_eq(f.name, sig.name) {
            panic!("the generated function table does not list the functions estimator/src/spec.rs expects, in its order: run make codegen");
        }
        if !check_sizes(f.input_sizes, sig.inputs, dims) {
            panic!("a generated function's inputs differ from estimator/src/spec.rs: run make codegen");
        }
        if !check_sizes(f.output_sizes, sig.outputs, dims) {
            panic!("a generated function's outputs differ from estimator/src/spec.rs: run make codegen");
        }
        if f.sz_arg > MAX_ARGS || f.sz_res > MAX_RESULTS {
            panic!("a generated function needs more argument slots than estimator/src/spec.rs allows");
        }
        i += 1;
    }
}
