//! The terms of the equations of motion, one function each:
//!
//! M(q) v' + C(q, v) v + D v + G(q) + K(q) = J_EE(q)^T f + A(q) u,  q' = N(q) v
//!
//! Every function checks its inputs (and normalises a spatial model's
//! quaternion), evaluates the generated code into stack buffers and
//! allocates nothing. Dimensions: q has NQ entries, v NV (they differ for a
//! spatial base, whose attitude is a unit quaternion).

use nalgebra::{SMatrix, SVector};

use crate::spec::FunctionId;
use crate::{validate, Error, GeneratedModel, Model, Parameters, Workspace};

/// Evaluates a single-output generated function into a fixed-size matrix.
#[inline(always)]
fn eval<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
    const R: usize,
    const C: usize,
    const I: usize,
>(
    ws: &mut Workspace<G, NQ, NV, NU, NF>,
    id: FunctionId,
    inputs: [&[f64]; I],
) -> Result<SMatrix<f64, R, C>, Error> {
    let mut out = SMatrix::<f64, R, C>::zeros();
    ws.call(id, inputs, [out.as_mut_slice()])?;
    validate::result(id.signature().name, out.as_slice())?;
    Ok(out)
}

macro_rules! of_q {
    ($(#[$doc:meta])* $fn:ident, $id:ident -> scalar) => {
        $(#[$doc])*
        pub fn $fn<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
            model: &Model<G, NQ, NV, NU, NF>,
            ws: &mut Workspace<G, NQ, NV, NU, NF>,
            q: &SVector<f64, NQ>,
        ) -> Result<f64, Error> {
            let q = validate::configuration::<G, NQ, NV, NU, NF>("q", q)?;
            eval::<G, NQ, NV, NU, NF, 1, 1, 2>(ws, FunctionId::$id, [q.as_slice(), model.params().as_slice()]).map(|m| m[0])
        }
    };
    ($(#[$doc:meta])* $fn:ident, $id:ident -> $out:ty) => {
        $(#[$doc])*
        pub fn $fn<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
            model: &Model<G, NQ, NV, NU, NF>,
            ws: &mut Workspace<G, NQ, NV, NU, NF>,
            q: &SVector<f64, NQ>,
        ) -> Result<$out, Error> {
            let q = validate::configuration::<G, NQ, NV, NU, NF>("q", q)?;
            eval(ws, FunctionId::$id, [q.as_slice(), model.params().as_slice()])
        }
    };
}

macro_rules! of_q_v {
    ($(#[$doc:meta])* $fn:ident, $id:ident -> scalar) => {
        $(#[$doc])*
        pub fn $fn<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
            model: &Model<G, NQ, NV, NU, NF>,
            ws: &mut Workspace<G, NQ, NV, NU, NF>,
            q: &SVector<f64, NQ>,
            v: &SVector<f64, NV>,
        ) -> Result<f64, Error> {
            let q = validate::configuration::<G, NQ, NV, NU, NF>("q", q)?;
            validate::finite("v", v.as_slice())?;
            let inputs = [q.as_slice(), v.as_slice(), model.params().as_slice()];
            eval::<G, NQ, NV, NU, NF, 1, 1, 3>(ws, FunctionId::$id, inputs).map(|m| m[0])
        }
    };
    ($(#[$doc:meta])* $fn:ident, $id:ident -> $out:ty) => {
        $(#[$doc])*
        pub fn $fn<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
            model: &Model<G, NQ, NV, NU, NF>,
            ws: &mut Workspace<G, NQ, NV, NU, NF>,
            q: &SVector<f64, NQ>,
            v: &SVector<f64, NV>,
        ) -> Result<$out, Error> {
            let q = validate::configuration::<G, NQ, NV, NU, NF>("q", q)?;
            validate::finite("v", v.as_slice())?;
            eval(ws, FunctionId::$id, [q.as_slice(), v.as_slice(), model.params().as_slice()])
        }
    };
}

of_q!(
    /// Mass matrix M(q) (dim NV x NV) [kg, kg m, kg m^2]: T = 1/2 v^T M v.
    /// Symmetric positive definite.
    compute_mass_matrix, MassMatrix -> SMatrix<f64, NV, NV>
);
of_q_v!(
    /// Coriolis matrix C(q, v) (dim NV x NV), linear in v, with C v the
    /// Coriolis and centrifugal forces and Mdot - 2C skew-symmetric (the
    /// Christoffel matrix when v = q'). For inspection: the estimates use
    /// the vector form.
    compute_coriolis_matrix, CoriolisMatrix -> SMatrix<f64, NV, NV>
);
of_q_v!(
    /// Coriolis and centrifugal generalised forces C(q, v) v (dim NV) [N, N m].
    compute_coriolis, CoriolisVector -> SVector<f64, NV>
);
of_q!(
    /// Generalised gravity G(q) (dim NV) [N, N m], dual to v: G = N^T dV_gravity/dq.
    compute_generalized_gravity, Gravity -> SVector<f64, NV>
);
of_q!(
    /// Joint spring forces K(q) (dim NV) [N m]; zero on the base rows.
    compute_spring_forces, Spring -> SVector<f64, NV>
);
of_q_v!(
    /// Generalised momentum p = M(q) v (dim NV) [N s, N m s].
    compute_momentum, Momentum -> SVector<f64, NV>
);
of_q_v!(
    /// beta(q, v) = G + K + D v - C^T v (dim NV) [N, N m]: the momentum
    /// balance is p' = A u - beta + J_EE^T f.
    compute_beta, Beta -> SVector<f64, NV>
);
of_q!(
    /// Input matrix A(q) (dim NV x NU): generalised force per unit thrust
    /// or tension, from the actuators' virtual power.
    compute_input_matrix, InputMatrix -> SMatrix<f64, NV, NU>
);
of_q!(
    /// End-effector position x_EE(q) (dim NF) [m], world frame.
    compute_ee_position, EePosition -> SVector<f64, NF>
);
of_q!(
    /// End-effector Jacobian J_EE(q) = d x_EE' / d v (dim NF x NV).
    compute_ee_jacobian, EeJacobian -> SMatrix<f64, NF, NV>
);
of_q!(
    /// N(q) (dim NQ x NV): q' = N(q) v. The identity for a planar model.
    compute_configuration_rate_matrix, ConfigurationRate -> SMatrix<f64, NQ, NV>
);
of_q_v!(
    /// Kinetic energy T(q, v) [J].
    compute_kinetic_energy, KineticEnergy -> scalar
);
of_q!(
    /// Gravitational potential V_gravity(q) = sum over bodies of m g <up, com> [J].
    compute_gravity_potential, GravityPotential -> scalar
);
of_q!(
    /// Spring potential V_spring(q) [J].
    compute_spring_potential, SpringPotential -> scalar
);

/// Viscous damping matrix D (dim NV x NV) [N s/m, N m s/rad]: the Hessian
/// of the Rayleigh dissipation function.
pub fn compute_damping_matrix<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    model: &Model<G, NQ, NV, NU, NF>,
    ws: &mut Workspace<G, NQ, NV, NU, NF>,
) -> Result<SMatrix<f64, NV, NV>, Error> {
    eval(ws, FunctionId::Damping, [model.params().as_slice()])
}

/// Everything forward dynamics needs at one state, from one generated call.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DynamicsTerms<const NV: usize, const NF: usize> {
    /// M(q) (dim NV x NV).
    pub mass_matrix: SMatrix<f64, NV, NV>,
    /// h = A u - C v - D v - G - K (dim NV): M v' = h + J_EE^T f.
    pub bias: SVector<f64, NV>,
    /// x_EE (dim NF) [m].
    pub ee_position: SVector<f64, NF>,
    /// x_EE' = J_EE v (dim NF) [m/s].
    pub ee_velocity: SVector<f64, NF>,
    /// J_EE (dim NF x NV).
    pub ee_jacobian: SMatrix<f64, NF, NV>,
}

/// Mass matrix, bias forces and end-effector kinematics at (q, v, u).
pub fn compute_dynamics<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    model: &Model<G, NQ, NV, NU, NF>,
    ws: &mut Workspace<G, NQ, NV, NU, NF>,
    q: &SVector<f64, NQ>,
    v: &SVector<f64, NV>,
    u: &SVector<f64, NU>,
) -> Result<DynamicsTerms<NV, NF>, Error> {
    let q = validate::state::<G, NQ, NV, NU, NF>(q, v, u)?;
    let mut t = DynamicsTerms::<NV, NF> {
        mass_matrix: SMatrix::zeros(),
        bias: SVector::zeros(),
        ee_position: SVector::zeros(),
        ee_velocity: SVector::zeros(),
        ee_jacobian: SMatrix::zeros(),
    };
    ws.call(
        FunctionId::Dynamics,
        [q.as_slice(), v.as_slice(), u.as_slice(), model.params().as_slice()],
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

/// The state's rates under inputs u and an end-effector force f [N], world
/// frame: q' = N(q) v (dim NQ) and v' = M^-1 (h + J_EE^T f) (dim NV)
/// [m/s^2, rad/s^2]; M is factorised by Cholesky inside the generated code.
pub fn compute_forward_dynamics<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    model: &Model<G, NQ, NV, NU, NF>,
    ws: &mut Workspace<G, NQ, NV, NU, NF>,
    q: &SVector<f64, NQ>,
    v: &SVector<f64, NV>,
    u: &SVector<f64, NU>,
    f: &SVector<f64, NF>,
) -> Result<(SVector<f64, NQ>, SVector<f64, NV>), Error> {
    compute_forward_dynamics_with_mass(model, ws, q, v, u, f).map(|r| (r.qd, r.vd))
}

/// What [`compute_forward_dynamics_with_mass`] returns.
#[derive(Clone, Copy, Debug)]
pub struct ForwardDynamics<const NQ: usize, const NV: usize> {
    /// q' = N(q) v (dim NQ).
    pub qd: SVector<f64, NQ>,
    /// v' (dim NV).
    pub vd: SVector<f64, NV>,
    /// M(q) (NV x NV), the matrix the generated code factorised for v'.
    pub mass: SMatrix<f64, NV, NV>,
}

/// [`compute_forward_dynamics`] and the mass matrix M(q) it factorised
/// (dim NV x NV): what a linearly implicit integrator needs per step, from
/// one generated call.
pub fn compute_forward_dynamics_with_mass<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    model: &Model<G, NQ, NV, NU, NF>,
    ws: &mut Workspace<G, NQ, NV, NU, NF>,
    q: &SVector<f64, NQ>,
    v: &SVector<f64, NV>,
    u: &SVector<f64, NU>,
    f: &SVector<f64, NF>,
) -> Result<ForwardDynamics<NQ, NV>, Error> {
    let q = validate::state::<G, NQ, NV, NU, NF>(q, v, u)?;
    validate::finite("f", f.as_slice())?;
    let (mut qd, mut vd, mut m) =
        (SVector::<f64, NQ>::zeros(), SVector::<f64, NV>::zeros(), SMatrix::<f64, NV, NV>::zeros());
    ws.call(
        FunctionId::ForwardDynamics,
        [q.as_slice(), v.as_slice(), u.as_slice(), f.as_slice(), model.params().as_slice()],
        [qd.as_mut_slice(), vd.as_mut_slice(), m.as_mut_slice()],
    )?;
    validate::result("forward_dynamics", vd.as_slice())?;
    validate::result("forward_dynamics", qd.as_slice())?;
    Ok(ForwardDynamics { qd, vd, mass: m })
}

/// End-effector position x_EE [m] and velocity x_EE' = J_EE v [m/s] (dim NF each).
pub fn compute_ee_state<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    model: &Model<G, NQ, NV, NU, NF>,
    ws: &mut Workspace<G, NQ, NV, NU, NF>,
    q: &SVector<f64, NQ>,
    v: &SVector<f64, NV>,
) -> Result<(SVector<f64, NF>, SVector<f64, NF>), Error> {
    let q = validate::configuration::<G, NQ, NV, NU, NF>("q", q)?;
    validate::finite("v", v.as_slice())?;
    let (mut x, mut xd) = (SVector::<f64, NF>::zeros(), SVector::<f64, NF>::zeros());
    ws.call(
        FunctionId::EeState,
        [q.as_slice(), v.as_slice(), model.params().as_slice()],
        [x.as_mut_slice(), xd.as_mut_slice()],
    )?;
    validate::result("ee_state", x.as_slice())?;
    validate::result("ee_state", xd.as_slice())?;
    Ok((x, xd))
}
