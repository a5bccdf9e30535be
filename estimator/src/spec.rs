// The generated functions the Rust side calls, and the signature it expects
// of each. build.rs includes this file and checks every manifest against it,
// so a generator change the Rust side does not follow fails the build with a
// message instead of passing a buffer of the wrong size to C.
//
// (Plain `//` comments: build.rs pulls this file in with `include!`.)

/// A size in a signature, resolved from a manifest's `dimensions`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Size {
    /// Generalised coordinates.
    Nq,
    /// Inputs (rotor thrusts, then tendon tensions).
    Nu,
    /// End-effector force components.
    Nf,
    /// Runtime parameters.
    Np,
    One,
    /// A [min, max] pair, such as the extreme eigenvalues of J J^T.
    Two,
    /// Model-dependent, checked at run time against the manifest's size.
    Any,
}

/// Expected name and shape of every argument and result of one function.
#[derive(Debug)]
pub struct Signature {
    /// Name without the model prefix, as in the manifest (`M`, `dynamic_estimate`).
    pub name: &'static str,
    pub inputs: &'static [(&'static str, Size, Size)],
    pub outputs: &'static [(&'static str, Size, Size)],
}

/// Every generated function, in the order of [`SIGNATURES`].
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
}

impl FunctionId {
    pub const ALL: [FunctionId; 25] = [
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
    ];

    pub const fn signature(self) -> &'static Signature {
        &SIGNATURES[self as usize]
    }
}

const Q: (&str, Size, Size) = ("q", Size::Nq, Size::One);
const QD: (&str, Size, Size) = ("qd", Size::Nq, Size::One);
const QDD: (&str, Size, Size) = ("qdd", Size::Nq, Size::One);
const U: (&str, Size, Size) = ("u", Size::Nu, Size::One);
const P: (&str, Size, Size) = ("p", Size::Np, Size::One);
const SCALAR: Size = Size::One;
const ESTIMATE: &[(&str, Size, Size)] = &[
    ("f", Size::Nf, Size::One),
    ("gram_eigenvalues", Size::Two, Size::One),
    ("jtau", Size::Nf, Size::One),
    ("gram", Size::Nf, Size::Nf),
];

pub const SIGNATURES: [Signature; 25] = [
    Signature { name: "M", inputs: &[Q, P], outputs: &[("M", Size::Nq, Size::Nq)] },
    Signature { name: "C", inputs: &[Q, QD, P], outputs: &[("C", Size::Nq, Size::Nq)] },
    Signature { name: "coriolis", inputs: &[Q, QD, P], outputs: &[("coriolis", Size::Nq, Size::One)] },
    Signature { name: "G", inputs: &[Q, P], outputs: &[("G", Size::Nq, Size::One)] },
    Signature { name: "K", inputs: &[Q, P], outputs: &[("K", Size::Nq, Size::One)] },
    Signature { name: "D", inputs: &[P], outputs: &[("D", Size::Nq, Size::Nq)] },
    Signature { name: "A", inputs: &[Q, P], outputs: &[("A", Size::Nq, Size::Nu)] },
    Signature { name: "x_EE", inputs: &[Q, P], outputs: &[("x_EE", Size::Nf, Size::One)] },
    Signature { name: "J_EE", inputs: &[Q, P], outputs: &[("J_EE", Size::Nf, Size::Nq)] },
    Signature { name: "T", inputs: &[Q, QD, P], outputs: &[("T", SCALAR, SCALAR)] },
    Signature { name: "V_gravity", inputs: &[Q, P], outputs: &[("V_gravity", SCALAR, SCALAR)] },
    Signature { name: "V_spring", inputs: &[Q, P], outputs: &[("V_spring", SCALAR, SCALAR)] },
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
        inputs: &[Q, QD, U, P],
        outputs: &[
            ("M", Size::Nq, Size::Nq),
            ("h", Size::Nq, Size::One),
            ("x_EE", Size::Nf, Size::One),
            ("xd_EE", Size::Nf, Size::One),
            ("J_EE", Size::Nf, Size::Nq),
        ],
    },
    Signature {
        name: "forward_dynamics",
        inputs: &[Q, QD, U, ("f", Size::Nf, Size::One), P],
        outputs: &[("qdd", Size::Nq, Size::One)],
    },
    Signature {
        name: "ee_state",
        inputs: &[Q, QD, P],
        outputs: &[("x_EE", Size::Nf, Size::One), ("xd_EE", Size::Nf, Size::One)],
    },
    Signature { name: "static_estimate", inputs: &[Q, U, P], outputs: ESTIMATE },
    Signature { name: "dynamic_estimate", inputs: &[Q, QD, QDD, U, P], outputs: ESTIMATE },
    Signature { name: "arm_only_estimate", inputs: &[Q, QD, QDD, U, P], outputs: ESTIMATE },
    Signature { name: "weighted_estimate", inputs: &[Q, QD, QDD, U, ("w", Size::Nq, Size::One), P], outputs: ESTIMATE },
    Signature { name: "momentum", inputs: &[Q, QD, P], outputs: &[("momentum", Size::Nq, Size::One)] },
    Signature { name: "beta", inputs: &[Q, QD, P], outputs: &[("beta", Size::Nq, Size::One)] },
    Signature {
        name: "momentum_state",
        inputs: &[Q, QD, U, P],
        outputs: &[("momentum", Size::Nq, Size::One), ("drift", Size::Nq, Size::One)],
    },
    Signature {
        name: "momentum_observer",
        inputs: &[
            Q,
            QD,
            ("u_prev", Size::Nu, Size::One),
            U,
            ("dt", Size::One, Size::One),
            ("decay", Size::Nq, Size::One),
            ("p_prev", Size::Nq, Size::One),
            ("drift_prev", Size::Nq, Size::One),
            ("r_prev", Size::Nq, Size::One),
            P,
        ],
        outputs: &[
            ("f", Size::Nf, Size::One),
            ("gram_eigenvalues", Size::Two, Size::One),
            ("jtau", Size::Nf, Size::One),
            ("gram", Size::Nf, Size::Nf),
            ("r", Size::Nq, Size::One),
            ("momentum", Size::Nq, Size::One),
            ("drift", Size::Nq, Size::One),
        ],
    },
];

/// Largest `sz_arg` / `sz_res` of any generated function the crate accepts;
/// build.rs refuses a manifest that needs more.
pub const MAX_ARGS: usize = 12;
pub const MAX_RESULTS: usize = 8;
