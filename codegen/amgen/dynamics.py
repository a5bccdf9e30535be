"""Euler-Lagrange terms derived from a Mechanism, whatever its structure.

    M(q) qdd + C(q, qd) qd + D qd + G(q) + K(q) = J_EE(q)^T f + A(q) u

Nothing here is typed by hand: T, V_gravity, V_spring and the Rayleigh
function R come from the body poses, and every matrix is a derivative of
them (M = d2T/dqd2, G = dV_gravity/dq, K = dV_spring/dq, D = d2R/dqd2),
A comes from the virtual work of the actuators and J_EE = dx_EE/dq.

Two derivations of the same equations are emitted, and the tests hold them
to each other:

* Lagrangian, for the individual terms (inspection, `am terms`, `am verify`):
  M as the Hessian of T, C qd = Mdot qd - dT/dq with Mdot qd a directional
  derivative (jtimes), and the Christoffel matrix C for the skew-symmetry
  test;
* projected Newton-Euler (Kane's form), for the hot paths (the estimates and
  the simulator's forward dynamics): with each body's centre-of-mass
  Jacobian J_c and angular-velocity Jacobian J_w,
      M qdd + C qd = sum_b J_c^T m a_c + J_w^T (I alpha + omega x I omega),
  where a_c and alpha are directional derivatives of the body velocities
  along (qd, qdd), and M = sum_b m J_c^T J_c + J_w^T I J_w. Nothing is typed
  by hand here either: the Jacobians and accelerations come from the same
  body kinematics by automatic differentiation.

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
    qd: ca.SX
    qdd: ca.SX
    u: ca.SX
    T: ca.SX
    V_gravity: ca.SX
    V_spring: ca.SX
    M: ca.SX
    C: ca.SX
    coriolis: ca.SX  # C qd, vector form
    G: ca.SX
    K: ca.SX
    D: ca.SX
    A: ca.SX
    x_EE: ca.SX
    J_EE: ca.SX
    dT_dq: ca.SX
    momentum: ca.SX  # dT/dqd = M qd
    M_kane: ca.SX  # M, projected Newton-Euler form
    inertial_kane: ca.SX  # M qdd + C qd, projected Newton-Euler form
    coriolis_kane: ca.SX  # C qd, projected Newton-Euler form
    momentum_kane: ca.SX  # M qd as sum of J_c^T m v_c + J_w^T I w
    dT_dq_kane: ca.SX  # dT/dq = C^T qd as sum of (dv_c/dq)^T m v_c + (dw/dq)^T I w


def derive(mech: Mechanism, gravity: ca.SX) -> Terms:
    q, qd = mech.q, mech.qd
    n = q.numel()
    qdd = ca.SX.sym("qdd", n)
    u = ca.SX.sym("u", len(mech.rotors) + len(mech.tendons))

    T = 0
    V_gravity = 0
    for body in mech.bodies:
        v = ca.jtimes(body.com, q, qd)
        T += 0.5 * body.mass * ca.dot(v, v)
        T += 0.5 * ca.dot(body.omega, ca.mtimes(body.inertia, body.omega))
        V_gravity += body.mass * gravity * ca.dot(mech.up, body.com)
    V_spring = mech.spring_potential

    momentum = ca.gradient(T, qd)
    M = ca.jacobian(momentum, qd)
    dT_dq = ca.gradient(T, q)
    coriolis = ca.jtimes(momentum, q, qd) - dT_dq
    # Christoffel form C = (Mdot + dp/dq - dp/dq^T) / 2 with p = M qd held at
    # fixed qd; it satisfies C qd = Mdot qd - dT/dq and Mdot - 2C skew.
    Mdot = ca.reshape(ca.jtimes(ca.vec(M), q, qd), n, n)
    dp_dq = ca.jacobian(ca.mtimes(M, qd), q)
    C = 0.5 * (Mdot + dp_dq - dp_dq.T)

    G = ca.gradient(V_gravity, q)
    K = ca.gradient(ca.SX(V_spring), q)
    D = ca.hessian(ca.SX(mech.rayleigh), qd)[0]

    # Virtual work: a thrust u_i along axis a_i at point r_i(q) does
    # u_i a_i^T dr_i, i.e. the column J_ri^T a_i; a tendon of tension tau
    # whose length changes by L(q) does -tau dL, i.e. the column -dL/dq.
    columns = [ca.mtimes(ca.jacobian(r.position, q).T, r.axis) for r in mech.rotors]
    columns += [-ca.gradient(ca.SX(t.length), q) for t in mech.tendons]
    A = ca.horzcat(*columns)

    x_EE = mech.ee_position
    J_EE = ca.jacobian(x_EE, q)
    M_kane, inertial_kane = _projected_newton_euler(mech, qdd)
    coriolis_kane = ca.substitute(inertial_kane, qdd, ca.DM.zeros(n))
    momentum_kane, dT_dq_kane = _body_momentum(mech)

    return Terms(q=q, qd=qd, qdd=qdd, u=u, T=T, V_gravity=V_gravity, V_spring=ca.SX(V_spring), M=M, C=C,
                 coriolis=coriolis, G=G, K=K, D=D, A=A, x_EE=x_EE, J_EE=J_EE, dT_dq=dT_dq,
                 momentum=momentum, M_kane=M_kane, inertial_kane=inertial_kane, coriolis_kane=coriolis_kane,
                 momentum_kane=momentum_kane, dT_dq_kane=dT_dq_kane)


def _body_momentum(mech: Mechanism) -> tuple[ca.SX, ca.SX]:
    """(dT/dqd, dT/dq) as sums over bodies of reverse-mode directional
    derivatives of the body velocities; 245 instead of 280 instructions for
    planar4's momentum, 428 instead of 456 together with beta."""
    q, qd = mech.q, mech.qd
    momentum = 0
    dT_dq = 0
    for body in mech.bodies:
        v = ca.jtimes(body.com, q, qd)
        spin = ca.mtimes(ca.SX(body.inertia), body.omega)
        momentum += ca.jtimes(body.com, q, body.mass * v, True) + ca.jtimes(body.omega, qd, spin, True)
        dT_dq += ca.jtimes(v, q, body.mass * v, True) + ca.jtimes(body.omega, q, spin, True)
    return momentum, dT_dq


def _cross(a: ca.SX, b: ca.SX) -> ca.SX:
    """a x b for 3-vectors; zero for the scalar angular velocity of a planar body."""
    return ca.cross(a, b) if a.numel() == 3 else ca.SX.zeros(a.numel())


def _projected_newton_euler(mech: Mechanism, qdd: ca.SX) -> tuple[ca.SX, ca.SX]:
    """(M, M qdd + C qd) as sums over bodies of Jacobian-transposed
    Newton-Euler forces: Kane's equations for the coordinates q."""
    q, qd = mech.q, mech.qd
    x, xd = ca.vertcat(q, qd), ca.vertcat(qd, qdd)
    M = 0
    inertial = 0
    for body in mech.bodies:
        v = ca.jtimes(body.com, q, qd)
        J_c = ca.jacobian(body.com, q)
        J_w = ca.jacobian(body.omega, qd)
        inertia = ca.SX(body.inertia)
        a = ca.jtimes(v, x, xd)
        alpha = ca.jtimes(body.omega, x, xd)
        moment = ca.mtimes(inertia, alpha) + _cross(body.omega, ca.mtimes(inertia, body.omega))
        # J^T w by reverse-mode directional derivatives: no Jacobian formed.
        inertial += ca.jtimes(body.com, q, body.mass * a, True) + ca.jtimes(body.omega, qd, moment, True)
        M += body.mass * ca.mtimes(J_c.T, J_c) + ca.mtimes(J_w.T, ca.mtimes(inertia, J_w))
    return M, inertial


def cholesky_solve(a: ca.SX, b: ca.SX) -> ca.SX:
    """x = A^-1 b for symmetric positive definite A by Cholesky, unrolled.

    Straight-line code (n^3/6 multiply-adds, n square roots), no pivoting
    or branches: the simulator's forward dynamics solve M qdd = h. A matrix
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
