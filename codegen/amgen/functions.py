"""The set of functions emitted for every model, with their signatures.

The order of FUNCTION_NAMES is the order of the Rust side's `FunctionId`
(estimator/src/spec.rs), and the generated Rust table is checked against
that file's signatures when the crate compiles, so a change here that the
Rust side does not follow fails the build instead of corrupting memory.

Work groups: every estimator owns CasADi work arrays sized for the
functions it calls, not for the largest function of the model (the
inspection-only C matrix needs several times what an estimate does).
"""

from __future__ import annotations

import casadi as ca

from .dynamics import Terms, cholesky_solve, least_squares_force
from .kinematics import Mechanism
from .parameters import ParameterVector

# CasADi options for every emitted Function: common-subexpression
# elimination shrinks the straight-line code the estimator runs.
FUNCTION_OPTIONS = {"cse": True}

FUNCTION_NAMES = [
    "M", "C", "coriolis", "G", "K", "D", "A", "x_EE", "J_EE", "T", "V_gravity", "V_spring", "N",
    "bodies", "actuators", "dynamics", "forward_dynamics", "ee_state",
    "static_estimate", "dynamic_estimate", "arm_only_estimate", "weighted_estimate",
    "momentum", "beta", "momentum_state", "momentum_observer",
    "filter_model",
]

# Which functions each estimator calls; `Work` (every function) is the
# general workspace of the one-shot API.
WORK_GROUPS = {
    "StaticWork": ["static_estimate"],
    "DynamicWork": ["dynamic_estimate", "arm_only_estimate", "weighted_estimate"],
    "ObserverWork": ["momentum_state", "momentum_observer"],
    "FilterWork": ["filter_model"],
    "Work": FUNCTION_NAMES,
}


def symbol_prefix(model: str) -> str:
    """Every C symbol the generated code exports starts with this: `am_`
    (the C ABI's namespace) and the model's name, so that two models, or the
    estimator and other CasADi code in one flight stack, never collide."""
    return f"am_{model}_"


def build(model: str, mech: Mechanism, t: Terms, p: ParameterVector) -> list[ca.Function]:
    q, v, vd, u, P = t.q, t.v, t.vd, t.u, p.sym
    dense = ca.densify

    def fn(name, inputs, outputs):
        """inputs/outputs: lists of (name, expression)."""
        return ca.Function(
            symbol_prefix(model) + name,
            [e for _, e in inputs], [dense(ca.SX(e)) for _, e in outputs],
            [n for n, _ in inputs], [n for n, _ in outputs],
            FUNCTION_OPTIONS,
        )

    bodies = mech.bodies
    masses = ca.vertcat(*[b.mass for b in bodies])
    coms = ca.horzcat(*[b.com for b in bodies])
    rotations = ca.horzcat(*[ca.vec(b.rotation) for b in bodies])
    inertias = ca.horzcat(*[ca.vec(ca.SX(b.inertia)) for b in bodies])
    rotor_pos = ca.horzcat(*[r.position for r in mech.rotors])
    rotor_axis = ca.horzcat(*[r.axis for r in mech.rotors])
    tendon_len = ca.vertcat(*[ca.SX(tn.length) for tn in mech.tendons]) if mech.tendons else ca.SX(0, 1)

    Au = ca.mtimes(t.A, u)
    tau_static = t.G + t.K - Au
    tau_dynamic = t.inertial_kane + ca.mtimes(t.D, v) + tau_static
    estimate_outputs = ("f", "gram_eigenvalues", "jtau", "gram")
    nv = v.numel()
    rows = mech.estimate_rows

    def solve(J: ca.SX, tau: ca.SX, keep: list[int] = rows):
        """J^T f = tau on the rows whose generalised force is known: a
        position-controlled joint's row carries its unknown servo torque."""
        if len(keep) == J.size2():
            return least_squares_force(J, tau)
        return least_squares_force(J[:, keep], tau[keep])

    static = zip(estimate_outputs, solve(t.J_EE, tau_static))
    dynamic = zip(estimate_outputs, solve(t.J_EE, tau_dynamic))
    h = Au - t.coriolis_kane - ca.mtimes(t.D, v) - t.G - t.K

    f_ee = ca.SX.sym("f", mech.dim)
    vd_forward = cholesky_solve(t.M_kane, h + ca.mtimes(t.J_EE.T, f_ee))

    # Arm-only: the joint rows alone (base rows dropped, coupling kept), free of
    # the thrust model. Weighted: every row, scaled by the square root of its weight.
    # A model with no such rows (a rigid tool, an arm of servos) still emits
    # the function; the Rust side refuses the method for it.
    nb = mech.base_velocities
    arm_rows = [i - nb for i in mech.arm_estimate_rows]
    arm_only = zip(estimate_outputs, solve(t.J_EE[:, nb:], tau_dynamic[nb:], arm_rows))
    weights = ca.SX.sym("w", v.numel())
    root = ca.sqrt(weights)
    weighted = zip(estimate_outputs, solve(ca.mtimes(t.J_EE, ca.diag(root)), root * tau_dynamic))

    # Generalised-momentum observer (De Luca and Mattone 2005): with
    # p = M v and beta = G + K + D v - C^T v, p' = A u - beta + J_EE^T f. Over a
    # sample interval the mean external generalised force is (p_k - p_{k-1}) / dt
    # minus the mean of A u - beta (trapezoid, with the input held over the
    # interval); the residual follows r' = K_O (tau_ext - r) exactly for a
    # tau_ext constant over the interval: r_k = a r_{k-1} + (1 - a) tau,
    # a = exp(-K_O dt). The decay a comes in as an input: the Rust side
    # computes the exponentials once per sample period, not on every update.
    beta = t.G + t.K + ca.mtimes(t.D, v) - t.ct_v
    u_prev = ca.SX.sym("u_prev", u.numel())
    dt = ca.SX.sym("dt")
    decay = ca.SX.sym("decay", nv)
    p_prev, drift_prev, r_prev = (ca.SX.sym(n, nv) for n in ("p_prev", "drift_prev", "r_prev"))
    drift = Au - beta
    drift_end = ca.mtimes(t.A, u_prev) - beta
    tau_ext = (t.momentum_kane - p_prev) / dt - 0.5 * (drift_prev + drift_end)
    residual = decay * r_prev + (1 - decay) * tau_ext
    observer = zip(estimate_outputs, solve(t.J_EE, residual))

    # The Kalman filter's process model: v' from the forward dynamics with
    # J_EE^T f, and its Jacobians in the speeds' tangent space. With
    # r(q, v, vd) = A u - (M vd + C v) - D v - G - K + J_EE^T f (zero on the
    # trajectory), dv'/dx = M^-1 dr/dx at the solved v' (implicit
    # differentiation): no derivative through the Cholesky factorisation.
    # dr/dq is taken along q' = N v (dq = N dv), so a spatial base's
    # attitude error is the body-frame rotation vector. `thrust_force` is
    # the thrusts' generalised force A[:, rotors] u[rotors]: a common
    # thrust-scale factor s moves r by thrust_force ds / s.
    residual_dyn = Au - t.inertial_kane - ca.mtimes(t.D, v) - t.G - t.K + ca.mtimes(t.J_EE.T, f_ee)
    n_rotors = len(mech.rotors)
    thrust_force = ca.mtimes(t.A[:, :n_rotors], u[:n_rotors])
    filter_vd, filter_M, filter_J = vd_forward, t.M_kane, t.J_EE
    servo_coupling = ca.SX(0, 0)  # no servo: nothing to return, nothing computed per call
    if mech.servo_speeds:
        # A servo's torque is unknown and it holds its rate: the filter's
        # process model keeps each servo's v' at zero (its motion comes from
        # its encoder, with a large process noise) and the other rows follow
        # their dynamics, M_rr v_r' = (h + J_EE^T f)_r. As one symmetric
        # positive definite system: M with the servo rows and columns
        # replaced by the identity's, and every right-hand side masked to
        # the known rows. J_EE's servo columns are zeroed with them, which is
        # also the Jacobian whose Gram matrix conditions the force.
        keep = ca.DM([1.0 if i in rows else 0.0 for i in range(nv)])
        mask = ca.diag(keep)
        filter_M = ca.mtimes(mask, ca.mtimes(t.M_kane, mask)) + ca.diag(1 - keep)
        filter_vd = cholesky_solve(filter_M, ca.mtimes(mask, h + ca.mtimes(t.J_EE.T, f_ee)))
        filter_J = ca.mtimes(t.J_EE, mask)
        residual_dyn = ca.mtimes(mask, residual_dyn)
        thrust_force = ca.mtimes(mask, thrust_force)
        # The true M's block between the known rows and the servo columns:
        # a servo's acceleration a moves the other rows by -M_rr^-1 M_rs a,
        # the direction along which the filter spreads the servo's process
        # noise (the arm's reaction on the base).
        servo_coupling = ca.mtimes(mask, ca.mtimes(t.M_kane, ca.diag(1 - keep)))
    dr_dq = ca.substitute(ca.mtimes(ca.jacobian(residual_dyn, q), mech.N), vd, filter_vd)
    dr_dv = ca.substitute(ca.jacobian(residual_dyn, v), vd, filter_vd)

    Q, V, VD, U, PP = ("q", q), ("v", v), ("vd", vd), ("u", u), ("p", P)
    funcs = [
        # The equations' terms, one function each (inspection, am terms, verify).
        fn("M", [Q, PP], [("M", t.M)]),
        fn("C", [Q, V, PP], [("C", t.C)]),
        fn("coriolis", [Q, V, PP], [("coriolis", t.coriolis)]),
        fn("G", [Q, PP], [("G", t.G)]),
        fn("K", [Q, PP], [("K", t.K)]),
        fn("D", [PP], [("D", t.D)]),
        fn("A", [Q, PP], [("A", t.A)]),
        fn("x_EE", [Q, PP], [("x_EE", t.x_EE)]),
        fn("J_EE", [Q, PP], [("J_EE", t.J_EE)]),
        fn("T", [Q, V, PP], [("T", t.T)]),
        fn("V_gravity", [Q, PP], [("V_gravity", t.V_gravity)]),
        fn("V_spring", [Q, PP], [("V_spring", t.V_spring)]),
        fn("N", [Q, PP], [("N", mech.N)]),
        # Primitive kinematics, for checks independent of the derivation.
        fn("bodies", [Q, PP], [("mass", masses), ("com", coms), ("rotation", rotations), ("inertia", inertias)]),
        fn("actuators", [Q, PP], [("rotor_position", rotor_pos), ("rotor_axis", rotor_axis), ("tendon_length", tendon_len)]),
        # Forward dynamics pieces: M v' = h + J_EE^T f (Kane's form).
        fn("dynamics", [Q, V, U, PP], [("M", t.M_kane), ("h", h), ("x_EE", t.x_EE), ("xd_EE", t.xd_EE), ("J_EE", t.J_EE)]),
        # The simulator's right-hand side: q' = N v, v' by Cholesky, and the
        # M it factorised (a linearly implicit integrator's W needs it).
        fn("forward_dynamics", [Q, V, U, ("f", f_ee), PP], [("qd", mech.qdot), ("vd", vd_forward), ("M", t.M_kane)]),
        fn("ee_state", [Q, V, PP], [("x_EE", t.x_EE), ("xd_EE", t.xd_EE)]),
        # The paper's estimates: eq. 3 (static) and eq. 2 (dynamic, Kane's form).
        fn("static_estimate", [Q, U, PP], list(static)),
        fn("dynamic_estimate", [Q, V, VD, U, PP], list(dynamic)),
        fn("arm_only_estimate", [Q, V, VD, U, PP], list(arm_only)),
        fn("weighted_estimate", [Q, V, VD, U, ("w", weights), PP], list(weighted)),
        # The momentum observer: its terms, its first sample, its update.
        fn("momentum", [Q, V, PP], [("momentum", t.momentum_kane)]),
        fn("beta", [Q, V, PP], [("beta", beta)]),
        fn("momentum_state", [Q, V, U, PP], [("momentum", t.momentum_kane), ("drift", drift)]),
        fn("momentum_observer", [Q, V, ("u_prev", u_prev), U, ("dt", dt), ("decay", decay), ("p_prev", p_prev),
                                 ("drift_prev", drift_prev), ("r_prev", r_prev), PP],
           list(observer) + [("r", residual), ("momentum", t.momentum_kane), ("drift", drift)]),
        # The Kalman filter's process model and its Jacobians.
        fn("filter_model", [Q, V, U, ("f", f_ee), PP],
           [("vd", filter_vd), ("M", filter_M), ("dr_dq", dr_dq), ("dr_dv", dr_dv), ("J_EE", filter_J),
            ("thrust_force", thrust_force), ("servo_coupling", servo_coupling)]),
    ]
    names = [f.name().removeprefix(symbol_prefix(model)) for f in funcs]
    assert names == FUNCTION_NAMES, names
    return funcs
