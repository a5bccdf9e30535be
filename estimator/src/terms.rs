//! The Euler-Lagrange terms of a model, one function each:
//!
//! M(q) qdd + C(q, qd) qd + D qd + G(q) + K(q) = J_EE(q)^T f + A(q) u
//!
//! Every function checks its inputs, evaluates the generated code into
//! stack buffers and allocates nothing.

use nalgebra::{SMatrix, SVector};

use crate::spec::FunctionId;
use crate::{validate, Error, GeneratedModel, Model, Parameters, Workspace};

/// Evaluates a single-output generated function.
#[inline(always)]
fn eval<G, const NQ: usize, const NU: usize, const NF: usize, const R: usize, const C: usize, const I: usize>(
    ws: &mut Workspace<G, NQ, NU, NF>,
    id: FunctionId,
    inputs: [&[f64]; I],
) -> Result<SMatrix<f64, R, C>, Error>
where
    G: GeneratedModel<NQ, NU, NF>,
{
    let mut out = SMatrix::<f64, R, C>::zeros();
    ws.call(id, inputs, [out.as_mut_slice()])?;
    validate::result(id.signature().name, out.as_slice())?;
    Ok(out)
}

macro_rules! term {
    ($(#[$doc:meta])* $fn:ident, $id:ident, ($($arg:ident),*) -> scalar) => {
        $(#[$doc])*
        pub fn $fn<G: GeneratedModel<NQ, NU, NF>, const NQ: usize, const NU: usize, const NF: usize>(
            model: &Model<G, NQ, NU, NF>,
            ws: &mut Workspace<G, NQ, NU, NF>,
            $($arg: &SVector<f64, NQ>),*
        ) -> Result<f64, Error> {
            $(validate::finite(stringify!($arg), $arg.as_slice())?;)*
            let inputs = [$($arg.as_slice(),)* model.params().as_slice()];
            eval::<G, NQ, NU, NF, 1, 1, _>(ws, FunctionId::$id, inputs).map(|m| m[0])
        }
    };
    ($(#[$doc:meta])* $fn:ident, $id:ident, ($($arg:ident),*) -> $out:ty) => {
        $(#[$doc])*
        pub fn $fn<G: GeneratedModel<NQ, NU, NF>, const NQ: usize, const NU: usize, const NF: usize>(
            model: &Model<G, NQ, NU, NF>,
            ws: &mut Workspace<G, NQ, NU, NF>,
            $($arg: &SVector<f64, NQ>),*
        ) -> Result<$out, Error> {
            $(validate::finite(stringify!($arg), $arg.as_slice())?;)*
            eval(ws, FunctionId::$id, [$($arg.as_slice(),)* model.params().as_slice()])
        }
    };
}

term!(
    /// Mass matrix M(q) (dim NQ x NQ) [kg, kg m, kg m^2]: the Hessian of the
    /// kinetic energy in qd. Symmetric positive definite.
    compute_mass_matrix, MassMatrix, (q) -> SMatrix<f64, NQ, NQ>
);
term!(
    /// Coriolis matrix C(q, qd) (dim NQ x NQ) from Christoffel symbols, with
    /// Mdot - 2C skew-symmetric. For inspection: the estimates use the
    /// vector form [`compute_coriolis`].
    compute_coriolis_matrix, CoriolisMatrix, (q, qd) -> SMatrix<f64, NQ, NQ>
);
term!(
    /// Coriolis and centrifugal generalised forces C(q, qd) qd (dim NQ)
    /// [N, N m], as Mdot qd - dT/dq.
    compute_coriolis, CoriolisVector, (q, qd) -> SVector<f64, NQ>
);
term!(
    /// Generalised gravity G(q) = dV_gravity/dq (dim NQ) [N, N m].
    compute_generalized_gravity, Gravity, (q) -> SVector<f64, NQ>
);
term!(
    /// Joint spring forces K(q) = dV_spring/dq (dim NQ) [N m]; zero on base rows.
    compute_spring_forces, Spring, (q) -> SVector<f64, NQ>
);
term!(
    /// Generalised momentum p = M(q) qd (dim NQ) [N s, N m s].
    compute_momentum, Momentum, (q, qd) -> SVector<f64, NQ>
);
term!(
    /// beta(q, qd) = G + K + D qd - C^T qd (dim NQ) [N, N m], with
    /// C^T qd = dT/dq: the momentum balance is pdot = A u - beta + J_EE^T f.
    compute_beta, Beta, (q, qd) -> SVector<f64, NQ>
);
term!(
    /// Input matrix A(q) (dim NQ x NU): generalised force per unit thrust
    /// or tension, from the actuators' virtual work.
    compute_input_matrix, InputMatrix, (q) -> SMatrix<f64, NQ, NU>
);
term!(
    /// End-effector position x_EE(q) (dim NF) [m], world frame.
    compute_ee_position, EePosition, (q) -> SVector<f64, NF>
);
term!(
    /// End-effector Jacobian J_EE(q) = dx_EE/dq (dim NF x NQ).
    compute_ee_jacobian, EeJacobian, (q) -> SMatrix<f64, NF, NQ>
);
term!(
    /// Kinetic energy T(q, qd) [J].
    compute_kinetic_energy, KineticEnergy, (q, qd) -> scalar
);
term!(
    /// Gravitational potential V_gravity(q) = sum over bodies of m g y_com [J].
    compute_gravity_potential, GravityPotential, (q) -> scalar
);
term!(
    /// Spring potential V_spring(q) [J].
    compute_spring_potential, SpringPotential, (q) -> scalar
);

/// Viscous damping matrix D (dim NQ x NQ) [N s/m, N m s/rad]: the Hessian
/// of the Rayleigh dissipation function.
pub fn compute_damping_matrix<G: GeneratedModel<NQ, NU, NF>, const NQ: usize, const NU: usize, const NF: usize>(
    model: &Model<G, NQ, NU, NF>,
    ws: &mut Workspace<G, NQ, NU, NF>,
) -> Result<SMatrix<f64, NQ, NQ>, Error> {
    eval(ws, FunctionId::Damping, [model.params().as_slice()])
}

/// Everything forward dynamics needs at one state, from one generated call.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DynamicsTerms<const NQ: usize, const NF: usize> {
    /// M(q) (dim NQ x NQ).
    pub mass_matrix: SMatrix<f64, NQ, NQ>,
    /// h = A u - C qd - D qd - G - K (dim NQ): M qdd = h + J_EE^T f.
    pub bias: SVector<f64, NQ>,
    /// x_EE (dim NF) [m].
    pub ee_position: SVector<f64, NF>,
    /// xd_EE = J_EE qd (dim NF) [m/s].
    pub ee_velocity: SVector<f64, NF>,
    /// J_EE (dim NF x NQ).
    pub ee_jacobian: SMatrix<f64, NF, NQ>,
}

/// Mass matrix, bias forces and end-effector kinematics at (q, qd, u).
pub fn compute_dynamics<G: GeneratedModel<NQ, NU, NF>, const NQ: usize, const NU: usize, const NF: usize>(
    model: &Model<G, NQ, NU, NF>,
    ws: &mut Workspace<G, NQ, NU, NF>,
    q: &SVector<f64, NQ>,
    qd: &SVector<f64, NQ>,
    u: &SVector<f64, NU>,
) -> Result<DynamicsTerms<NQ, NF>, Error> {
    validate::state::<G, NQ, NU, NF>(q, qd, u)?;
    let mut t = DynamicsTerms::<NQ, NF> {
        mass_matrix: SMatrix::zeros(),
        bias: SVector::zeros(),
        ee_position: SVector::zeros(),
        ee_velocity: SVector::zeros(),
        ee_jacobian: SMatrix::zeros(),
    };
    ws.call(
        FunctionId::Dynamics,
        [q.as_slice(), qd.as_slice(), u.as_slice(), model.params().as_slice()],
        [
            t.mass_matrix.as_mut_slice(),
            t.bias.as_mut_slice(),
            t.ee_position.as_mut_slice(),
            t.ee_velocity.as_mut_slice(),
            t.ee_jacobian.as_mut_slice(),
        ],
    )?;
    for part in [t.mass_matrix.as_slice(), t.bias.as_slice(), t.ee_jacobian.as_slice(), t.ee_position.as_slice()] {
        validate::result("dynamics", part)?;
    }
    Ok(t)
}

/// Accelerations qdd = M^-1 (h + J_EE^T f) (dim NQ) [m/s^2, rad/s^2]
/// under inputs u and an end-effector force f [N], world frame. M is
/// factorised by Cholesky inside the generated code.
pub fn compute_forward_dynamics<G: GeneratedModel<NQ, NU, NF>, const NQ: usize, const NU: usize, const NF: usize>(
    model: &Model<G, NQ, NU, NF>,
    ws: &mut Workspace<G, NQ, NU, NF>,
    q: &SVector<f64, NQ>,
    qd: &SVector<f64, NQ>,
    u: &SVector<f64, NU>,
    f: &SVector<f64, NF>,
) -> Result<SVector<f64, NQ>, Error> {
    validate::state::<G, NQ, NU, NF>(q, qd, u)?;
    validate::finite("f", f.as_slice())?;
    let inputs = [q.as_slice(), qd.as_slice(), u.as_slice(), f.as_slice(), model.params().as_slice()];
    eval(ws, FunctionId::ForwardDynamics, inputs)
}

/// End-effector position x_EE [m] and velocity xd_EE = J_EE qd [m/s] (dim NF each).
pub fn compute_ee_state<G: GeneratedModel<NQ, NU, NF>, const NQ: usize, const NU: usize, const NF: usize>(
    model: &Model<G, NQ, NU, NF>,
    ws: &mut Workspace<G, NQ, NU, NF>,
    q: &SVector<f64, NQ>,
    qd: &SVector<f64, NQ>,
) -> Result<(SVector<f64, NF>, SVector<f64, NF>), Error> {
    validate::finite("q", q.as_slice())?;
    validate::finite("qd", qd.as_slice())?;
    let (mut x, mut xd) = (SVector::<f64, NF>::zeros(), SVector::<f64, NF>::zeros());
    ws.call(
        FunctionId::EeState,
        [q.as_slice(), qd.as_slice(), model.params().as_slice()],
        [x.as_mut_slice(), xd.as_mut_slice()],
    )?;
    validate::result("ee_state", x.as_slice())?;
    validate::result("ee_state", xd.as_slice())?;
    Ok((x, xd))
}
