"""Equations of motion derived from a Mechanism, whatever its structure.

    M(q) v' + C(q, v) v + D v + G(q) + K(q) = J_EE(q)^T f + A(q) u,   q' = N(q) v

in generalised speeds v (docs/conventions.md: planar models have v = q', spatial
models the base's world-frame velocity, its body-frame angular velocity and
the joint rates). Nothing here is typed by hand: every term is a derivative
of the body kinematics.

* T = 1/2 sum (m |v_c|^2 + omega^T I omega), M = d2T/dv2, momentum dT/dv.
* Potentials and actuators enter through their power along the motion,
  which is linear in v: G = d/dv (dV_gravity/dt), K = d/dv (dV_spring/dt),
  A's columns = d/dv of the power of a unit thrust or tension, J_EE =
  d/dv (dx_EE/dt). With N = I these are the gradients and dx_EE/dq.
* D = d2R/dv2 of the Rayleigh function.
* Inertial forces in Kane's form (projected Newton-Euler), which holds for
  any generalised speeds: with J_c = dv_c/dv and J_w = domega/dv,
      M v' + C v = sum_b J_c^T m a_c + J_w^T (I alpha + omega x I omega),
  a_c and alpha the time derivatives of the body velocities along
  (q' = N v, v'); M = sum_b m J_c^T J_c + J_w^T I J_w, or the same M in
  the composite-rigid-body form where that takes fewer instructions
  (spatial4's forward dynamics 7,635 -> 5,750).
* The observer's beta = G + K + D v - C^T v uses C^T v = Mdot v - C v
  (true for any C with Mdot = C + C^T), Mdot v the derivative of the
  momentum M(q) v along q' = N(q) v at fixed v. With N = I it is dT/dq,
  cheaper in the body-momentum form.
* The C matrix (inspection and the skew test only): the Christoffel matrix
  when N = I (the classical, unique one); otherwise the body-level
  factorisation C = sum_b m J_c^T J_c' + J_w^T (I J_w' - [I omega]x J_w),
  which satisfies C v = the Kane bias and Mdot - 2C skew, because
  [I omega]x is skew and the rest pairs J'^T I J with its transpose.

Measured for planar4 with CasADi 3.8.2 (instructions, with CSE): the dynamic
estimate takes 519 in Kane's form, 793 as d/dt(dT/dqd) - dT/dq, 933 with
M qdd and C qd formed apart, 3,200 through the Christoffel matrix; the
simulator's dynamics (M and bias forces) 872 against 1,410.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from .kinematics import Mechanism


@dataclass(frozen=True)
class Terms:
    q: ca.SX
    v: ca.SX
    vd: ca.SX
    u: ca.SX
    T: ca.SX
    V_gravity: ca.SX
    V_spring: ca.SX
    M: ca.SX
    C: ca.SX
    coriolis: ca.SX  # C v, vector form (Lagrangian when N = I, Kane otherwise)
    G: ca.SX
    K: ca.SX
    D: ca.SX
    A: ca.SX
    x_EE: ca.SX
    J_EE: ca.SX
    xd_EE: ca.SX
    ct_v: ca.SX  # C^T v
    M_kane: ca.SX
    inertial_kane: ca.SX  # M v' + C v
    coriolis_kane: ca.SX  # C v
    momentum_kane: ca.SX  # M v as sum of J_c^T m v_c + J_w^T I w


def _rate(expr: ca.SX, mech: Mechanism) -> ca.SX:
    """d/dt of an expression of q along q' = N(q) v."""
    return ca.jtimes(expr, mech.q, mech.qdot)


def _velocities(mech: Mechanism, body) -> tuple[ca.SX, ca.SX]:
    return body.velocity, body.omega


def _cross(a: ca.SX, b: ca.SX) -> ca.SX:
    """a x b for 3-vectors; zero for the scalar angular velocity of a planar body."""
    return ca.cross(a, b) if a.numel() == 3 else ca.SX.zeros(a.numel())


def derive(mech: Mechanism, gravity: ca.SX) -> Terms:
    q, v = mech.q, mech.v
    nv = v.numel()
    vd = ca.SX.sym("vd", nv)
    u = ca.SX.sym("u", len(mech.rotors) + len(mech.tendons))

    T = 0
    V_gravity = 0
    for body in mech.bodies:
        vc, w = _velocities(mech, body)
        T += 0.5 * body.mass * ca.dot(vc, vc)
        T += 0.5 * ca.dot(w, ca.mtimes(ca.SX(body.inertia), w))
        V_gravity += body.mass * gravity * ca.dot(mech.up, body.com)
    V_spring = ca.SX(mech.spring_potential)

    momentum = ca.gradient(T, v)
    M = ca.jacobian(momentum, v)
    G = ca.gradient(_rate(ca.SX(V_gravity), mech), v)
    K = ca.gradient(_rate(V_spring, mech), v)
    D = ca.hessian(ca.SX(mech.rayleigh), v)[0]

    # Virtual power: a thrust u_i along axis a_i at point r_i delivers
    # scale u_i (a_i . r_i' + tau_i . omega_base) (tau_i its reaction torque
    # per newton); a tendon of tension tau whose length changes by L(q)
    # delivers -tau L'. A's columns are these powers per unit input, d/dv.
    columns = []
    for r in mech.rotors:
        power = ca.dot(r.axis, r.velocity)
        if r.torque is not None:
            power += ca.dot(r.torque, mech.base_omega)
        columns.append(r.scale * ca.gradient(power, v))
    columns += [-ca.gradient(_rate(ca.SX(t.length), mech), v) for t in mech.tendons]
    A = ca.horzcat(*columns)

    x_EE = mech.ee_position
    xd_EE = mech.ee_velocity
    J_EE = ca.jacobian(xd_EE, v)

    M_kane, inertial_kane = _projected_newton_euler(mech, vd)
    M_kane = _cheaper(M_kane, _composite_mass_matrix(mech))
    coriolis_kane = ca.substitute(inertial_kane, vd, ca.DM.zeros(nv))
    momentum_kane = _body_momentum(mech)

    if mech.identity_n:
        # Lagrange's equations hold for v = q': the Lagrangian forms, held
        # to Kane's by `am verify`, and the Christoffel C.
        dT_dq = ca.gradient(T, q)
        coriolis = ca.jtimes(momentum, q, v) - dT_dq
        Mdot = ca.reshape(ca.jtimes(ca.vec(M), q, v), nv, nv)
        dp_dq = ca.jacobian(ca.mtimes(M, v), q)
        C = 0.5 * (Mdot + dp_dq - dp_dq.T)
        ct_v = _body_dT_dq(mech)
    else:
        coriolis = coriolis_kane
        C = _body_coriolis_matrix(mech)
        ct_v = _body_ct_v(mech)

    return Terms(q=q, v=v, vd=vd, u=u, T=T, V_gravity=ca.SX(V_gravity), V_spring=V_spring, M=M, C=C,
                 coriolis=coriolis, G=G, K=K, D=D, A=A, x_EE=x_EE, J_EE=J_EE, xd_EE=xd_EE, ct_v=ct_v,
                 M_kane=M_kane, inertial_kane=inertial_kane, coriolis_kane=coriolis_kane,
                 momentum_kane=momentum_kane)


def _body_momentum(mech: Mechanism) -> ca.SX:
    """dT/dv = M v as a sum over bodies of reverse-mode directional
    derivatives of the body velocities (no Jacobian formed)."""
    v = mech.v
    momentum = 0
    for body in mech.bodies:
        vc, w = _velocities(mech, body)
        spin = ca.mtimes(ca.SX(body.inertia), w)
        momentum += ca.jtimes(vc, v, body.mass * vc, True) + ca.jtimes(w, v, spin, True)
    return momentum


def _body_dT_dq(mech: Mechanism) -> ca.SX:
    """dT/dq (= C^T v when N = I) as a sum over bodies of reverse-mode
    directional derivatives; 245 instead of 280 instructions for planar4's
    momentum, 428 instead of 456 together with beta."""
    q = mech.q
    dT_dq = 0
    for body in mech.bodies:
        vc, w = _velocities(mech, body)
        spin = ca.mtimes(ca.SX(body.inertia), w)
        dT_dq += ca.jtimes(vc, q, body.mass * vc, True) + ca.jtimes(w, q, spin, True)
    return dT_dq


def _body_ct_v(mech: Mechanism) -> ca.SX:
    """C^T v = Mdot v - C v for any C with Mdot = C + C^T, per body:
    Mdot v = sum m (J_c'^T v_c + J_c^T J_c' v) + J_w'^T I w + J_w^T I J_w' v and
    C v = sum m J_c^T J_c' v + J_w^T (I J_w' v + w x I w), so
    C^T v = sum m J_c'^T v_c + J_w'^T I w - J_w^T (w x I w).
    J'^T x is the derivative along q' = N v of J^T x at fixed x (forward over
    reverse mode): the terms that cancel in Mdot v - C v are never formed
    (spatial4's beta: 7,208 instructions as Mdot v - C v, fewer this way)."""
    q, v = mech.q, mech.v
    ct_v = 0
    for body in mech.bodies:
        vc, w = _velocities(mech, body)
        inertia = ca.SX(body.inertia)
        for velocity, weight in ((vc, body.mass * vc), (w, ca.mtimes(inertia, w))):
            seed = ca.SX.sym("seed", velocity.numel())
            jt_seed = ca.jtimes(velocity, v, seed, True)  # J^T seed, J = d velocity / dv (a function of q)
            ct_v += ca.substitute(ca.jtimes(jt_seed, q, mech.qdot), seed, weight)
        ct_v -= ca.jtimes(w, v, _cross(w, ca.mtimes(inertia, w)), True)
    return ct_v


def _projected_newton_euler(mech: Mechanism, vd: ca.SX) -> tuple[ca.SX, ca.SX]:
    """(M, M v' + C v) as sums over bodies of Jacobian-transposed
    Newton-Euler forces: Kane's equations for the speeds v."""
    q, v = mech.q, mech.v
    x, xd = ca.vertcat(q, v), ca.vertcat(mech.qdot, vd)
    M = 0
    inertial = 0
    for body in mech.bodies:
        vc, w = _velocities(mech, body)
        J_c = ca.jacobian(vc, v)
        J_w = ca.jacobian(w, v)
        inertia = ca.SX(body.inertia)
        a = ca.jtimes(vc, x, xd)
        alpha = ca.jtimes(w, x, xd)
        moment = ca.mtimes(inertia, alpha) + _cross(w, ca.mtimes(inertia, w))
        # J^T w by reverse-mode directional derivatives: no Jacobian formed.
        inertial += ca.jtimes(vc, v, body.mass * a, True) + ca.jtimes(w, v, moment, True)
        M += body.mass * ca.mtimes(J_c.T, J_c) + ca.mtimes(J_w.T, ca.mtimes(inertia, J_w))
    return M, inertial


def instructions(expr: ca.SX) -> int:
    """The instructions of a function evaluating `expr` from its symbols,
    after common-subexpression elimination."""
    return ca.Function("form", [ca.vertcat(*ca.symvar(expr))], [expr], {"cse": True}).n_instructions()


def _cheaper(*forms: ca.SX) -> ca.SX:
    """Of equal forms of one quantity, the one with the fewest instructions."""
    counts = [instructions(form) for form in forms]
    return forms[counts.index(min(counts))]


def _skew(c: ca.SX) -> ca.SX:
    return ca.vertcat(ca.horzcat(0, -c[2], c[1]), ca.horzcat(c[2], 0, -c[0]), ca.horzcat(-c[1], c[0], 0))


def _composite_mass_matrix(mech: Mechanism) -> ca.SX:
    """M in the composite-rigid-body form: M_kl = S_k^T I^c S_l, S_k the
    twist (world-frame angular velocity, and the velocity of the body point
    at the base's centre of mass) per unit of speed k, the same for every
    body speed k moves (rigid links), and I^c the summed spatial inertias,
    about that point, of the bodies both speeds move. On a chain those are
    the bodies from the later speed's first one outwards, and each such sum
    extends the next one's: one 6 x 6 product per entry instead of a sum
    over bodies. Measured with CasADi 3.8.2 (instructions, with CSE): M
    3,889 -> 1,904 on spatial4, 313 -> 202 on planar4, the forward dynamics
    7,635 -> 5,750 and 803 -> 689; a rigid tool's single body 17 -> 205,
    so the form with fewer instructions is emitted (`_cheaper`).

    The reference point moves with the machine: about the world origin
    (tried first) the inertias carry m |c|^2, which at 40 m from the origin
    is 1e9 times a link's inertia, and M's joint entries lost nine digits
    (the energy test's integration then failed).

    Body b's inertia about the point, r = c - c_base, for the twist
    V = (w, v_P) with v_c = v_P + w x r:
    [[I_w + m [r]x^T [r]x, m [r]x], [-m [r]x, m 1]], I_w = R I R^T, so that
    1/2 V^T I V = 1/2 (m |v_c|^2 + w^T I_w w)."""
    v = mech.v
    nv = v.numel()
    twists, inertias, moved = [], [], []
    # r = c - c_base does not depend on where the base is: formed with the
    # base's position at zero, it is not the difference of two large
    # numbers far from the origin.
    position = mech.q[0:mech.dim]
    base = mech.bodies[0].com

    def offset(com: ca.SX) -> ca.SX:
        return ca.substitute(com - base, position, ca.DM.zeros(mech.dim))

    for body in mech.bodies:
        if body.com.numel() == 2:  # planar: embedded in space, every rotation about z
            r, vc = ca.vertcat(offset(body.com), 0), ca.vertcat(body.velocity, 0)
            w = ca.vertcat(0, 0, body.omega)
            i_w = ca.diag(ca.vertcat(0, 0, body.inertia))
        else:
            r, vc = offset(body.com), body.velocity
            w = ca.mtimes(body.rotation, body.omega)
            i_w = ca.mtimes(body.rotation, ca.mtimes(ca.SX(body.inertia), body.rotation.T))
        twist = ca.jacobian(ca.vertcat(w, vc - ca.cross(w, r)), v)
        cx = _skew(r)
        m = body.mass
        twists.append(twist)
        inertias.append(ca.vertcat(ca.horzcat(i_w + m * ca.mtimes(cx.T, cx), m * cx),
                                   ca.horzcat(-m * cx, m * ca.SX.eye(3))))
        moved.append(frozenset(k for k in range(nv) if any(not twist[i, k].is_zero() for i in range(6))))
    bodies = range(len(twists))
    # The bodies each speed moves.
    moves = [frozenset(b for b in bodies if k in moved[b]) for k in range(nv)]
    column = [twists[min(moves[k])][:, k] for k in range(nv)]
    composite: dict[frozenset, ca.SX] = {}

    def inertia_of(group: frozenset) -> ca.SX:
        # The innermost body added to the sum of the rest: on a chain the
        # rest is the next suffix, already summed.
        if group not in composite:
            rest = group - {min(group)}
            composite[group] = inertias[min(group)] + (inertia_of(rest) if rest else 0)
        return composite[group]

    force: dict[tuple, ca.SX] = {}
    M = ca.SX(nv, nv)
    for l in range(nv):
        for k in range(l + 1):
            group = moves[k] & moves[l]
            if not group:
                continue
            # I^c S_j for the speed j whose bodies are the group (the outer
            # one on a chain): shared by every entry of j's column.
            j, i = (k, l) if group == moves[k] else (l, k)
            if (group, j) not in force:
                force[(group, j)] = ca.mtimes(inertia_of(group), column[j])
            M[k, l] = M[l, k] = ca.dot(column[i], force[(group, j)])
    return M


def _body_coriolis_matrix(mech: Mechanism) -> ca.SX:
    """C = sum_b m J_c^T J_c' + J_w^T (I J_w' - [I w]x J_w): linear in v,
    C v = the Kane bias, Mdot - 2C skew-symmetric."""
    v = mech.v
    nv = v.numel()
    C = 0
    for body in mech.bodies:
        vc, w = _velocities(mech, body)
        J_c = ca.jacobian(vc, v)
        J_w = ca.jacobian(w, v)
        inertia = ca.SX(body.inertia)
        J_c_dot = ca.reshape(_rate(ca.vec(J_c), mech), J_c.size1(), nv)
        J_w_dot = ca.reshape(_rate(ca.vec(J_w), mech), J_w.size1(), nv)
        gyro = ca.skew(ca.mtimes(inertia, w)) if w.numel() == 3 else ca.SX.zeros(1, 1)
        C += body.mass * ca.mtimes(J_c.T, J_c_dot) + ca.mtimes(J_w.T, ca.mtimes(inertia, J_w_dot) - ca.mtimes(gyro, J_w))
    return C


def cholesky_solve(a: ca.SX, b: ca.SX) -> ca.SX:
    """x = A^-1 b for symmetric positive definite A by Cholesky, unrolled.

    Straight-line code (n^3/6 multiply-adds, n square roots), no pivoting
    or branches: the simulator's forward dynamics solve M v' = h. A matrix
    that is not positive definite gives NaN, which the Rust side reports.
    """
    n = a.size1()
    L = [[None] * n for _ in range(n)]
    for j in range(n):
        d = a[j, j] - sum(L[j][k] * L[j][k] for k in range(j))
        L[j][j] = ca.sqrt(d)
        inv = 1 / L[j][j]
        for i in range(j + 1, n):
            L[i][j] = (a[i, j] - sum(L[i][k] * L[j][k] for k in range(j))) * inv
    y = [None] * n
    for i in range(n):
        y[i] = (b[i] - sum(L[i][k] * y[k] for k in range(i))) / L[i][i]
    x = [None] * n
    for i in reversed(range(n)):
        x[i] = (y[i] - sum(L[k][i] * x[k] for k in range(i + 1, n))) / L[i][i]
    return ca.vertcat(*x)


def _adjugate_and_determinant(a: ca.SX) -> tuple[ca.SX, ca.SX]:
    """Adjugate and determinant of a 1x1, 2x2 or 3x3 matrix by cofactors."""
    n = a.size1()
    if n == 1:
        return ca.SX.ones(1, 1), a[0, 0]
    if n == 2:
        adj = ca.vertcat(ca.horzcat(a[1, 1], -a[0, 1]), ca.horzcat(-a[1, 0], a[0, 0]))
        return adj, a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]
    if n == 3:
        cof = ca.SX(3, 3)
        for i in range(3):
            for j in range(3):
                r = [k for k in range(3) if k != i]
                c = [k for k in range(3) if k != j]
                cof[i, j] = (-1) ** (i + j) * (a[r[0], c[0]] * a[r[1], c[1]] - a[r[0], c[1]] * a[r[1], c[0]])
        return cof.T, ca.dot(a[0, :].T, cof[0, :].T)
    raise ValueError(f"the end-effector force must have 1 to 3 components, got {n}")


def gram_eigenvalues(gram: ca.SX, det: ca.SX) -> ca.SX:
    """[lambda_min, lambda_max] of a symmetric positive semi-definite Gram
    matrix J J^T: the squared extreme singular values of J^T. Closed form:
    from trace and determinant for 2 x 2, from the trigonometric solution of
    the characteristic cubic (Smith 1961) for 3 x 3. Clamped at zero against
    rounding.
    """
    n = gram.size1()
    if n == 1:
        lo = hi = gram[0, 0]
    elif n == 2:
        a, b, c = gram[0, 0], gram[0, 1], gram[1, 1]
        hi = 0.5 * (a + c) + ca.sqrt(0.25 * (a - c) ** 2 + b * b)
        # det / lambda_max rather than mean - radius: no cancellation.
        lo = ca.if_else(hi > 0, det / hi, 0)
    elif n == 3:
        m = ca.trace(gram) / 3
        k = gram - m * ca.SX.eye(3)
        p = ca.sumsqr(k) / 6
        sp = ca.sqrt(p)
        r = ca.if_else(p > 0, ca.det(k) / (2 * p * sp), 0)
        phi = ca.acos(ca.fmin(ca.fmax(r, -1), 1)) / 3
        hi = m + 2 * sp * ca.cos(phi)
        lo = m + 2 * sp * ca.cos(phi + 2 * ca.pi / 3)
    else:
        raise ValueError(f"the end-effector force must have 1 to 3 components, got {n}")
    return ca.fmax(ca.vertcat(lo, hi), 0)


def least_squares_force(J: ca.SX, tau: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
    """Solve J^T f = tau in the least-squares sense.

    Returns (f, [lambda_min, lambda_max] of J J^T, J tau, J J^T). The force
    is pinv(J^T) tau = (J J^T)^-1 J tau, by adjugate over determinant (one
    division), valid when J^T has full column rank; the Rust side compares
    the eigenvalues with its tolerance and, when J^T is rank-deficient,
    rebuilds a truncated pseudo-inverse from (J tau, J J^T).
    """
    jtau = ca.mtimes(J, tau)
    gram = ca.mtimes(J, J.T)
    adj, det = _adjugate_and_determinant(gram)
    f = ca.mtimes(adj, jtau) * (1 / det)
    return f, gram_eigenvalues(gram, det), jtau, gram
