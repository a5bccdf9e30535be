"""The set of functions emitted for every model, with their signatures.

The Rust side (estimator/build.rs) checks each function's name, argument
names, order and sizes against its own expectations, so a change here that
the Rust side does not follow fails the build instead of corrupting memory.
"""

from __future__ import annotations

import casadi as ca

from .dynamics import Terms, cholesky_solve, least_squares_force
from .kinematics import Mechanism
from .parameters import ParameterVector

# CasADi options for every emitted Function: common-subexpression
# elimination shrinks the straight-line code the estimator runs.
FUNCTION_OPTIONS = {"cse": True}


def build(model: str, mech: Mechanism, t: Terms, p: ParameterVector) -> list[ca.Function]:
    q, qd, qdd, u, P = t.q, t.qd, t.qdd, t.u, p.sym
    dense = ca.densify

    def fn(name, inputs, outputs):
        """inputs/outputs: lists of (name, expression)."""
        return ca.Function(
            f"{model}_{name}",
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
    tendon_len = ca.vertcat(*[ca.SX(tn.length) for tn in mech.tendons])

    tau_static = t.G + t.K - ca.mtimes(t.A, u)
    tau_dynamic = t.inertial_kane + ca.mtimes(t.D, qd) + tau_static
    estimate_outputs = ("f", "gram_eigenvalues", "jtau", "gram")
    static = zip(estimate_outputs, least_squares_force(t.J_EE, tau_static))
    dynamic = zip(estimate_outputs, least_squares_force(t.J_EE, tau_dynamic))
    h = ca.mtimes(t.A, u) - t.coriolis_kane - ca.mtimes(t.D, qd) - t.G - t.K

    f_ee = ca.SX.sym("f", mech.dim)
    qdd_forward = cholesky_solve(t.M_kane, h + ca.mtimes(t.J_EE.T, f_ee))

    # Arm-only: the joint rows alone (base rows dropped, coupling kept), free of
    # the thrust model. Weighted: every row, scaled by the square root of its weight.
    nb = mech.base_coordinates
    arm_only = zip(estimate_outputs, least_squares_force(t.J_EE[:, nb:], tau_dynamic[nb:]))
    weights = ca.SX.sym("w", q.numel())
    root = ca.sqrt(weights)
    weighted = zip(estimate_outputs, least_squares_force(ca.mtimes(t.J_EE, ca.diag(root)), root * tau_dynamic))

    # Generalised-momentum observer (De Luca and Mattone 2005): with
    # p = M qd and beta = G + K + D qd - dT/dq (C^T qd = dT/dq for any C with
    # Mdot = C + C^T), pdot = A u - beta + J_EE^T f. Over a sample interval
    # the mean external generalised force is (p_k - p_{k-1}) / dt minus the
    # mean of A u - beta (trapezoid, with the input held over the interval);
    # the residual follows rdot = K_O (tau_ext - r) exactly for a tau_ext
    # constant over the interval: r_k = a r_{k-1} + (1 - a) tau, a = exp(-K_O dt).
    # The decay a comes in as an input: the Rust side computes the
    # exponentials once per sample period, not on every update.
    beta = t.G + t.K + ca.mtimes(t.D, qd) - t.dT_dq_kane
    u_prev = ca.SX.sym("u_prev", u.numel())
    dt = ca.SX.sym("dt")
    decay = ca.SX.sym("decay", q.numel())
    p_prev, drift_prev, r_prev = (ca.SX.sym(n, q.numel()) for n in ("p_prev", "drift_prev", "r_prev"))
    drift = ca.mtimes(t.A, u) - beta
    drift_end = ca.mtimes(t.A, u_prev) - beta
    tau_ext = (t.momentum_kane - p_prev) / dt - 0.5 * (drift_prev + drift_end)
    residual = decay * r_prev + (1 - decay) * tau_ext
    observer = zip(estimate_outputs, least_squares_force(t.J_EE, residual))

    Q, QD, QDD, U, PP = ("q", q), ("qd", qd), ("qdd", qdd), ("u", u), ("p", P)
    return [
        # The Euler-Lagrange terms, one function each (inspection, am terms, verify).
        fn("M", [Q, PP], [("M", t.M)]),
        fn("C", [Q, QD, PP], [("C", t.C)]),
        fn("coriolis", [Q, QD, PP], [("coriolis", t.coriolis)]),
        fn("G", [Q, PP], [("G", t.G)]),
        fn("K", [Q, PP], [("K", t.K)]),
        fn("D", [PP], [("D", t.D)]),
        fn("A", [Q, PP], [("A", t.A)]),
        fn("x_EE", [Q, PP], [("x_EE", t.x_EE)]),
        fn("J_EE", [Q, PP], [("J_EE", t.J_EE)]),
        fn("T", [Q, QD, PP], [("T", t.T)]),
        fn("V_gravity", [Q, PP], [("V_gravity", t.V_gravity)]),
        fn("V_spring", [Q, PP], [("V_spring", t.V_spring)]),
        # Primitive kinematics, for checks independent of the derivation.
        fn("bodies", [Q, PP], [("mass", masses), ("com", coms), ("rotation", rotations), ("inertia", inertias)]),
        fn("actuators", [Q, PP], [("rotor_position", rotor_pos), ("rotor_axis", rotor_axis), ("tendon_length", tendon_len)]),
        # Forward dynamics pieces: M qdd = h + J_EE^T f (Kane's form).
        fn("dynamics", [Q, QD, U, PP], [("M", t.M_kane), ("h", h), ("x_EE", t.x_EE),
                                        ("xd_EE", ca.mtimes(t.J_EE, qd)), ("J_EE", t.J_EE)]),
        # The simulator's right-hand side: qdd by Cholesky, and the EE state the contact needs.
        fn("forward_dynamics", [Q, QD, U, ("f", f_ee), PP], [("qdd", qdd_forward)]),
        fn("ee_state", [Q, QD, PP], [("x_EE", t.x_EE), ("xd_EE", ca.mtimes(t.J_EE, qd))]),
        # The paper's estimates: eq. 3 (static) and eq. 2 (dynamic, Kane's form).
        fn("static_estimate", [Q, U, PP], list(static)),
        fn("dynamic_estimate", [Q, QD, QDD, U, PP], list(dynamic)),
        fn("arm_only_estimate", [Q, QD, QDD, U, PP], list(arm_only)),
        fn("weighted_estimate", [Q, QD, QDD, U, ("w", weights), PP], list(weighted)),
        # The momentum observer: its terms, its first sample, its update.
        fn("momentum", [Q, QD, PP], [("momentum", t.momentum_kane)]),
        fn("beta", [Q, QD, PP], [("beta", beta)]),
        fn("momentum_state", [Q, QD, U, PP], [("momentum", t.momentum_kane), ("drift", drift)]),
        fn("momentum_observer", [Q, QD, ("u_prev", u_prev), U, ("dt", dt), ("decay", decay), ("p_prev", p_prev),
                                 ("drift_prev", drift_prev), ("r_prev", r_prev), PP],
           list(observer) + [("r", residual), ("momentum", t.momentum_kane), ("drift", drift)]),
    ]
