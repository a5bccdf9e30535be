"""The runtime parameter vector of a model.

Every number of a geometry file becomes one entry of the parameter vector p
that each generated function takes as its last argument, so a user changes a
mass or a stiffness without regenerating. The file supplies the defaults.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from .geometry import Geometry


@dataclass(frozen=True)
class Parameter:
    name: str
    default: float
    constraint: str  # "positive" | "nonnegative" | "finite"
    unit: str
    description: str


class ParameterVector:
    """Ordered parameters and the symbolic vector they map to."""

    def __init__(self, entries: list[Parameter]):
        names = [e.name for e in entries]
        duplicates = {n for n in names if names.count(n) > 1}
        if duplicates:
            raise ValueError(f"duplicate parameter names: {sorted(duplicates)}")
        self.entries = entries
        self.sym = ca.SX.sym("p", len(entries))
        self._index = {e.name: i for i, e in enumerate(entries)}

    def __getitem__(self, name: str) -> ca.SX:
        return self.sym[self._index[name]]

    def __len__(self) -> int:
        return len(self.entries)


def coordinate_names(geometry: Geometry) -> list[str]:
    base = ["x", "y", "theta"]
    return base + [f"q{i + 1}" for i in range(geometry.n_links)]


def build(geometry: Geometry) -> ParameterVector:
    g = geometry
    entries = [
        Parameter("gravity", g.gravity, "nonnegative", "m/s^2", "gravitational acceleration, along -y"),
        Parameter("base_mass", g.base_mass, "positive", "kg", "base mass"),
        Parameter("base_inertia", g.base_inertia, "positive", "kg m^2", "base moment of inertia about its centre of mass"),
    ]
    units = {"x": "N s/m", "y": "N s/m", "theta": "N m s/rad"}
    for coord, value in zip(coordinate_names(g)[:3], g.base_damping):
        entries.append(Parameter(f"base_damping_{coord}", value, "nonnegative", units[coord], f"viscous damping on the base coordinate {coord}"))
    for axis, value in zip("xy", g.arm_mount):
        entries.append(Parameter(f"arm_mount_{axis}", value, "finite", "m", f"joint 1 in the base frame, {axis} component"))
    entries.append(Parameter("rotor_arm", g.rotor_arm, "positive", "m", "distance r_b of each rotor from the base centre of mass"))
    entries.append(Parameter("tendon_radius", g.tendon_radius, "positive", "m", "distance r_t of the tendons from the backbone"))
    for i, link in enumerate(g.links, start=1):
        entries += [
            Parameter(f"link{i}_mass", link.mass, "positive", "kg", f"mass of link {i}"),
            Parameter(f"link{i}_length", link.length, "positive", "m", f"length of link {i}, joint to joint"),
            Parameter(f"link{i}_com", link.com, "finite", "m", f"distance from joint {i} to the centre of mass of link {i}"),
            Parameter(f"link{i}_inertia", link.inertia, "nonnegative", "kg m^2", f"moment of inertia of link {i} about its centre of mass"),
            Parameter(f"joint{i}_stiffness", link.stiffness, "nonnegative", "N m/rad", f"spring stiffness of joint {i}"),
            Parameter(f"joint{i}_damping", link.damping, "nonnegative", "N m s/rad", f"viscous damping of joint {i}"),
            Parameter(f"joint{i}_rest", link.rest, "finite", "rad", f"spring rest angle of joint {i}"),
        ]
    entries.append(Parameter("ee_extension", g.ee_extension, "finite", "m", f"end-effector distance beyond the far end of link {g.ee_link + 1}"))
    return ParameterVector(entries)
