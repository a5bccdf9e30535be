"""Symbolic kinematics: where every body, rotor, tendon and the end effector is.

This is the only structure-specific part of the derivation. It turns a
geometry into a Mechanism: positions and orientations of the bodies as
expressions of the generalised coordinates q, plus the actuator geometry.
Everything dynamic (energies, M, C, G, K, D, A, J_EE) is derived from a
Mechanism by dynamics.py, whatever the base kind.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from .geometry import Geometry
from .parameters import ParameterVector, coordinate_names


@dataclass(frozen=True)
class Body:
    name: str
    mass: ca.SX
    com: ca.SX  # centre of mass in the world frame (dim)
    rotation: ca.SX  # body-to-world rotation (dim x dim)
    omega: ca.SX  # body angular velocity (1 in the plane), linear in qd
    inertia: ca.SX  # rotational inertia about the centre of mass (matching omega)


@dataclass(frozen=True)
class Rotor:
    name: str
    position: ca.SX  # point of application in the world frame
    axis: ca.SX  # unit thrust direction in the world frame


@dataclass(frozen=True)
class Tendon:
    name: str
    length: ca.SX  # length change of the tendon from q = 0 [m]


@dataclass(frozen=True)
class Mechanism:
    q: ca.SX
    qd: ca.SX
    coordinates: list[str]
    base_coordinates: int  # the first coordinates belong to the free-flying base
    up: ca.DM  # unit vector opposite to gravity
    bodies: list[Body]
    spring_potential: ca.SX
    rayleigh: ca.SX  # dissipation function R(qd), D = d2R/dqd2
    rotors: list[Rotor]
    tendons: list[Tendon]
    ee_position: ca.SX
    force_axes: list[str]

    @property
    def dim(self) -> int:
        return self.ee_position.numel()


def _rot2(angle: ca.SX) -> ca.SX:
    c, s = ca.cos(angle), ca.sin(angle)
    return ca.vertcat(ca.horzcat(c, -s), ca.horzcat(s, c))


def planar(geometry: Geometry, p: ParameterVector) -> Mechanism:
    """A base moving in the vertical x-y plane with a chain of revolute links.

    MODEL.md (planar4): link i has absolute angle phi_i = theta + q1 + ... + qi
    and direction d_i = (sin phi_i, -cos phi_i), so the arm hangs straight
    down at q = 0; joint 1 sits at the arm mount (the base COM by default).
    """
    names = coordinate_names(geometry)
    n = len(names)
    q = ca.SX.sym("q", n)
    qd = ca.SX.sym("qd", n)
    theta = q[2]
    base_rot = _rot2(theta)
    base_pos = q[0:2]

    bodies = [Body("base", p["base_mass"], base_pos, base_rot, qd[2], p["base_inertia"])]
    joint = base_pos + ca.mtimes(base_rot, ca.vertcat(p["arm_mount_x"], p["arm_mount_y"]))
    phi = theta
    link_dirs = []
    for i in range(geometry.n_links):
        k = i + 1
        phi = phi + q[3 + i]
        direction = ca.vertcat(ca.sin(phi), -ca.cos(phi))
        link_dirs.append((joint, direction))
        com = joint + p[f"link{k}_com"] * direction
        # The link frame's x axis points along the link: rotation by phi - pi/2.
        rotation = ca.horzcat(direction, ca.vertcat(-direction[1], direction[0]))
        omega = ca.jtimes(phi, q, qd)
        bodies.append(Body(f"link{k}", p[f"link{k}_mass"], com, rotation, omega, p[f"link{k}_inertia"]))
        joint = joint + p[f"link{k}_length"] * direction

    ee_joint, ee_dir = link_dirs[geometry.ee_link]
    ee_position = ee_joint + (p[f"link{geometry.ee_link + 1}_length"] + p["ee_extension"]) * ee_dir

    spring = 0
    rayleigh = 0
    for i in range(geometry.n_links):
        k = i + 1
        spring += 0.5 * p[f"joint{k}_stiffness"] * (q[3 + i] - p[f"joint{k}_rest"]) ** 2
        rayleigh += 0.5 * p[f"joint{k}_damping"] * qd[3 + i] ** 2
    for j, coord in enumerate(names[:3]):
        rayleigh += 0.5 * p[f"base_damping_{coord}"] * qd[j] ** 2

    up_body = ca.vertcat(0, 1)
    rotors = [
        Rotor(r.name, base_pos + ca.mtimes(base_rot, p["rotor_arm"] * ca.DM(r.direction)), ca.mtimes(base_rot, up_body))
        for r in geometry.rotors
    ]
    # Constant moment arm: pulling a tendon routed at distance r_t on side s
    # of the backbone shortens it by s * r_t * q_j per spanned joint j.
    tendons = [
        Tendon(t.name, -t.side * p["tendon_radius"] * sum(q[3 + j] for j in t.joints))
        for t in geometry.tendons
    ]

    return Mechanism(
        q=q, qd=qd, coordinates=names, base_coordinates=3, up=ca.DM([0, 1]), bodies=bodies,
        spring_potential=spring, rayleigh=rayleigh, rotors=rotors, tendons=tendons,
        ee_position=ee_position, force_axes=["fx", "fy"],
    )


def build(geometry: Geometry, p: ParameterVector) -> Mechanism:
    builders = {"planar": planar}
    return builders[geometry.base](geometry, p)
