"""Symbolic kinematics: where every body, rotor, tendon and the end effector is.

This is the only structure-specific part of the derivation. It turns a
geometry into a Mechanism: the generalised coordinates q (NQ) and speeds v
(NV) with q' = N(q) v, the body poses and body-frame angular velocities as
expressions of (q, v), and the actuator geometry. Everything dynamic
(energies, M, C, G, K, D, A, J_EE) is derived from a Mechanism by
dynamics.py, whatever the base kind.

Both base kinds are built in three dimensions; a planar model lives in the
x-y plane (y up, every rotation about z) and its outputs are the in-plane
components. Coordinates and speeds (docs/conventions.md):

* planar: q = [x, y, theta, joint angles], v = q' (N = I);
* spatial: q = [x, y, z, qw, qx, qy, qz, joint angles] with the unit
  quaternion (Hamilton, scalar first) of the body-to-world rotation R;
  v = [world-frame velocity of the base centre of mass, body-frame angular
  velocity omega, joint rates], q' = N(q) v with quat' = quat * (0, omega) / 2.

No Euler angles anywhere: R is the quaternion's rotation matrix, so the
model has no singularity on SO(3).

Velocities are propagated link by link (v_point = v_origin + w x r, w the
world-frame angular velocity) rather than differentiated from the
positions: the same kinematics, but expressions the automatic
differentiation of dynamics.py works through far faster (spatial4's
kinetic energy: 563 instead of 782 instructions, its gradient 1,480
instead of 3,530). `am verify` holds them to differences of the poses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca

from .geometry import Geometry, base_coordinates, base_velocities
from .parameters import Layout, ParameterVector

# Coefficients closer to zero than this (cos 90 deg) are zero, not 6e-17.
SNAP = 1e-12


@dataclass(frozen=True)
class Body:
    name: str
    mass: ca.SX
    com: ca.SX  # centre of mass in the world frame (dim)
    rotation: ca.SX  # body-to-world rotation (dim x dim)
    velocity: ca.SX  # centre-of-mass velocity in the world frame (dim), linear in v
    omega: ca.SX  # body-frame angular velocity, linear in v (1 in the plane, 3 in space)
    inertia: ca.SX  # rotational inertia about the centre of mass, body frame (matching omega)


@dataclass(frozen=True)
class Rotor:
    name: str
    position: ca.SX  # point of application in the world frame (dim)
    velocity: ca.SX  # its velocity (dim), linear in v
    axis: ca.SX  # unit thrust direction in the world frame (dim)
    torque: ca.SX | None  # reaction torque on the base per newton of thrust, base frame (3); None in the plane
    scale: ca.SX  # thrust produced per unit commanded


@dataclass(frozen=True)
class Tendon:
    name: str
    length: ca.SX  # length change of the tendon from zero joint angles [m]


@dataclass(frozen=True)
class Mechanism:
    q: ca.SX
    v: ca.SX
    qdot: ca.SX  # N(q) v
    N: ca.SX  # dq'/dv (NQ x NV)
    coordinates: list[str]
    velocities: list[str]
    base_coordinates: int
    base_velocities: int  # the first speeds belong to the free-flying base
    quaternion: int | None  # index of qw in q for a spatial base
    identity_n: bool  # q' = v
    up: ca.DM  # unit vector opposite to gravity (dim)
    base_omega: ca.SX  # base angular velocity, base frame (3)
    bodies: list[Body]
    spring_potential: ca.SX
    rayleigh: ca.SX  # dissipation function R(v), D = d2R/dv2
    rotors: list[Rotor]
    tendons: list[Tendon]
    ee_position: ca.SX
    ee_velocity: ca.SX  # world frame, linear in v
    force_axes: list[str]
    servo_speeds: list[int]  # speeds of position-controlled joints (their torque is unknown)
    estimate_rows: list[int]  # the other rows: what every estimate solves with

    @property
    def arm_estimate_rows(self) -> list[int]:
        """The joint rows an estimate may use: the arm-only estimate's rows."""
        return [i for i in self.estimate_rows if i >= self.base_velocities]

    @property
    def dim(self) -> int:
        return self.ee_position.numel()


def _principal(axis: tuple[float, float, float], c: ca.SX, s: ca.SX) -> ca.SX:
    """Rotation about a principal axis (cheaper than Rodrigues' formula)."""
    sign = sum(axis)
    s = s * sign
    if axis[0]:
        return ca.vertcat(ca.horzcat(1, 0, 0), ca.horzcat(0, c, -s), ca.horzcat(0, s, c))
    if axis[1]:
        return ca.vertcat(ca.horzcat(c, 0, s), ca.horzcat(0, 1, 0), ca.horzcat(-s, 0, c))
    return ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1))


def rotation(axis: tuple[float, float, float], angle: ca.SX) -> ca.SX:
    """Rotation by `angle` about the unit `axis` (Rodrigues)."""
    c, s = ca.cos(angle), ca.sin(angle)
    if sorted(abs(a) for a in axis) == [0.0, 0.0, 1.0]:
        return _principal(axis, c, s)
    e = ca.DM(axis)
    ex = ca.skew(e)
    return ca.DM.eye(3) + s * ex + (1 - c) * ca.mtimes(ex, ex)


def quaternion_rotation(quat: ca.SX) -> ca.SX:
    """Body-to-world rotation of a unit quaternion (w, x, y, z), Hamilton convention."""
    w, x, y, z = quat[0], quat[1], quat[2], quat[3]
    return ca.vertcat(
        ca.horzcat(1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
        ca.horzcat(2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
        ca.horzcat(2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)),
    )


def quaternion_rate(quat: ca.SX, omega: ca.SX) -> ca.SX:
    """quat' = quat * (0, omega) / 2 for the body-frame angular velocity omega."""
    w, x, y, z = quat[0], quat[1], quat[2], quat[3]
    wx, wy, wz = omega[0], omega[1], omega[2]
    return 0.5 * ca.vertcat(
        -(x * wx + y * wy + z * wz),
        w * wx + y * wz - z * wy,
        w * wy + z * wx - x * wz,
        w * wz + x * wy - y * wx,
    )


def _snap(x: float) -> float:
    return 0.0 if abs(x) < SNAP else x


def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def tendon_coefficients(geometry: Geometry, tendon) -> list[tuple[int, int, float]]:
    """Constant moment arms of a tendon: (link, axis, dL/dangle per metre of offset).

    A tendon runs parallel to the backbone at offset r and angle alpha
    around it, rho = r (cos alpha e1 + sin alpha e2) in the link frame
    (e1, e2 = x, y in space; x, z in the plane, where only the x part has a
    moment). Turning the child link by a small angle about the joint axis e
    moves the tendon's exit point by angle (e x rho); the tendon lengthens
    by that displacement's component along the backbone's down direction:
    dL = angle (e x rho) . down. This reproduces the reference model's
    L = L0 + r_t sum (b_i cos alpha - a_i sin alpha) for universal joints
    and r_t (tau1 - tau2) on every joint of planar4.
    """
    down = (0.0, -1.0, 0.0) if geometry.planar else (0.0, 0.0, -1.0)
    e1, e2 = ((1.0, 0.0, 0.0), (0.0, 0.0, 1.0)) if geometry.planar else ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0))
    ca_, sa = _snap(math.cos(tendon.angle)), _snap(math.sin(tendon.angle))
    rho = tuple(ca_ * a + sa * b for a, b in zip(e1, e2))
    out = []
    for j in tendon.joints:
        for k, axis in enumerate(geometry.links[j].joint.axes):
            coefficient = _snap(sum(c * d for c, d in zip(_cross(axis, rho), down)))
            if coefficient != 0.0:
                out.append((j, k, coefficient))
    return out


def build(geometry: Geometry, p: ParameterVector, layout: Layout) -> Mechanism:
    g = geometry
    planar = g.planar
    coordinates = base_coordinates(g.base) + [c for link in g.links for c in link.joint.names]
    velocities = base_velocities(g.base) + [f"{c}d" for link in g.links for c in link.joint.names]
    nq, nv = len(coordinates), len(velocities)
    q = ca.SX.sym("q", nq)
    v = ca.SX.sym("v", nv)

    if planar:
        nbq = nbv = 3
        base_pos = ca.vertcat(q[0], q[1], 0)
        angle = q[2]  # planar rotations compose by adding angles about z
        base_rot = rotation((0.0, 0.0, 1.0), angle)
        base_omega = ca.vertcat(0, 0, v[2])
        qdot = v
        quaternion = None
    else:
        nbq, nbv = 7, 6
        base_pos = q[0:3]
        base_rot = quaternion_rotation(q[3:7])
        base_omega = v[3:6]
        qdot = ca.vertcat(v[0:3], quaternion_rate(q[3:7], base_omega), v[6:])
        quaternion = 3
        angle = None
    N = ca.jacobian(qdot, v)
    d = g.dim

    def planar_body(name, mass, com, rot, velocity, omega3, inertia3):
        if planar:
            return Body(name, mass, com[0:2], rot[0:2, 0:2], velocity[0:2], omega3[2], inertia3[2, 2])
        return Body(name, mass, com, rot, velocity, omega3, inertia3)

    base_velocity = ca.vertcat(v[0], v[1], 0) if planar else v[0:3]
    bodies = [planar_body("base", p.at(layout.base_mass), base_pos, base_rot, base_velocity, base_omega,
                          layout.base_inertia.matrix(p))]

    def carried(origin_velocity, omega_body, rot, r_body):
        """Velocity of a point fixed r_body (body frame) from a point moving at origin_velocity."""
        w_world = ca.vertcat(0, 0, omega_body[2]) if planar else ca.mtimes(rot, omega_body)
        return origin_velocity + ca.cross(w_world, ca.mtimes(rot, r_body))

    down = ca.DM([0, -1, 0]) if planar else ca.DM([0, 0, -1])
    mount = p.vec(layout.arm_mount)
    joint = base_pos + ca.mtimes(base_rot, mount)
    joint_velocity = carried(base_velocity, base_omega, base_rot, mount)
    rot, omega = base_rot, base_omega
    qi, vi = nbq, nbv
    spring = 0
    rayleigh = 0
    far_ends = []
    for i, (link, lay) in enumerate(zip(g.links, layout.links), start=1):
        for k, axis in enumerate(link.joint.axes):
            theta, rate = q[qi], v[vi]
            if planar:
                angle = angle + theta
                rot = rotation((0.0, 0.0, 1.0), angle)
                omega = omega + ca.DM(axis) * rate
            else:
                step = rotation(axis, theta)
                rot = ca.mtimes(rot, step)
                omega = ca.mtimes(step.T, omega) + ca.DM(axis) * rate
            spring += 0.5 * p.at(lay["stiffness"][k]) * (theta - p.at(lay["rest"][k])) ** 2
            rayleigh += 0.5 * p.at(lay["damping"][k]) * rate ** 2
            qi, vi = qi + 1, vi + 1
        com = joint + ca.mtimes(rot, p.vec(lay["com"]))
        com_velocity = carried(joint_velocity, omega, rot, p.vec(lay["com"]))
        bodies.append(planar_body(f"link{i}", p.at(lay["mass"]), com, rot, com_velocity, omega, lay["inertia"].matrix(p)))
        span = p.at(lay["length"]) * down
        far = joint + ca.mtimes(rot, span)
        far_velocity = carried(joint_velocity, omega, rot, span)
        far_ends.append((far, far_velocity, rot, omega))
        joint, joint_velocity = far, far_velocity
    for j, index in enumerate(layout.base_damping):
        rayleigh += 0.5 * p.at(index) * v[j] ** 2

    if g.rigid_tool:
        # The tool tip is fixed in the base frame, from the base's centre of mass.
        ee_far, ee_far_velocity, ee_rot, ee_omega = base_pos, base_velocity, base_rot, base_omega
    else:
        ee_far, ee_far_velocity, ee_rot, ee_omega = far_ends[g.ee_link]
    ee_position = (ee_far + ca.mtimes(ee_rot, p.vec(layout.ee_offset)))[0:d]
    ee_velocity = carried(ee_far_velocity, ee_omega, ee_rot, p.vec(layout.ee_offset))[0:d]

    rotors = []
    for r, lay in zip(g.rotors, layout.rotors):
        position = (base_pos + ca.mtimes(base_rot, p.vec(lay["position"])))[0:d]
        velocity = carried(base_velocity, base_omega, base_rot, p.vec(lay["position"]))[0:d]
        axis = ca.mtimes(base_rot, ca.DM(r.axis))[0:d]
        torque = None
        if not planar and lay["reaction"] is not None:
            torque = r.spin * p.at(lay["reaction"]) * ca.DM(r.axis)
        rotors.append(Rotor(r.name, position, velocity, axis, torque, p.at(lay["thrust_scale"])))

    # Index of each joint's first coordinate, for the tendon routing.
    first = [nbq + sum(len(l.joint.axes) for l in g.links[:j]) for j in range(g.n_links)]
    tendons = []
    for t, lay in zip(g.tendons, layout.tendons):
        if t.uniform:
            length = 0
            for j, k, coefficient in tendon_coefficients(g, t):
                length += coefficient * q[first[j] + k]
            tendons.append(Tendon(t.name, p.at(lay["offset"]) * length))
        else:
            # A tapered arm: each joint's moment arm is its own parameter.
            offset = dict(zip(t.joints, lay["offsets"]))
            length = 0
            for j, k, coefficient in tendon_coefficients(g, t):
                length += p.at(offset[j]) * coefficient * q[first[j] + k]
            tendons.append(Tendon(t.name, length))

    # The rows of the equations of motion the estimates use: every speed
    # but a position-controlled joint's, whose torque is unknown.
    servo = [first_v + k for first_v, link in zip(_first_speeds(g, nbv), g.links)
             for k in range(len(link.joint.axes)) if link.joint.position_controlled]
    estimate_rows = [i for i in range(nv) if i not in servo]

    return Mechanism(
        q=q, v=v, qdot=qdot, N=N, coordinates=coordinates, velocities=velocities,
        base_coordinates=nbq, base_velocities=nbv, quaternion=quaternion, identity_n=planar,
        up=ca.DM([0, 1]) if planar else ca.DM([0, 0, 1]), base_omega=base_omega, bodies=bodies,
        spring_potential=spring, rayleigh=rayleigh, rotors=rotors, tendons=tendons,
        ee_position=ee_position, ee_velocity=ee_velocity, force_axes=["fx", "fy"] if planar else ["fx", "fy", "fz"],
        servo_speeds=servo, estimate_rows=estimate_rows,
    )


def _first_speeds(g: Geometry, nbv: int) -> list[int]:
    """Index in v of each joint's first rate."""
    return [nbv + sum(len(l.joint.axes) for l in g.links[:j]) for j in range(g.n_links)]
