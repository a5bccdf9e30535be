"""The runtime parameter vector of a model.

Every number of a geometry file becomes one entry of the parameter vector p
that each generated function takes as its last argument, so a user changes a
mass or a stiffness without regenerating. The file supplies the defaults.

Sparsity is structure: a component of a geometric vector (centre of mass,
arm mount, rotor position, end-effector offset) written as 0 in the file,
and the products of inertia of a body whose file gives only the diagonal,
are structural zeros that the generated code drops; every other number is
a parameter. So the default spatial4 links, whose centres of mass lie on
their backbones, pay nothing for lateral offsets they do not have.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from .geometry import Geometry, Inertia, base_damping_labels

AXES = "xyz"


@dataclass(frozen=True)
class Parameter:
    name: str
    default: float
    constraint: str  # "positive" | "nonnegative" | "finite"
    unit: str
    description: str


class ParameterVector:
    """Ordered parameters, the symbolic vector they map to, and where each
    geometric quantity of the model lives in it (for the manifest)."""

    def __init__(self):
        self.entries: list[Parameter] = []
        self._index: dict[str, int] = {}
        self.sym: ca.SX | None = None

    def add(self, name: str, default: float, constraint: str, unit: str, description: str) -> int:
        if name in self._index:
            raise ValueError(f"duplicate parameter name {name!r}")
        self._index[name] = len(self.entries)
        self.entries.append(Parameter(name, default, constraint, unit, description))
        return self._index[name]

    def freeze(self) -> None:
        self.sym = ca.SX.sym("p", len(self.entries))

    def index(self, name: str) -> int:
        return self._index[name]

    def __getitem__(self, name: str) -> ca.SX:
        return self.sym[self._index[name]]

    def at(self, index: int | None) -> ca.SX:
        """The parameter at `index`, or a structural zero for None."""
        return ca.SX(0) if index is None else self.sym[index]

    def vec(self, indices: list[int | None]) -> ca.SX:
        return ca.vertcat(*[self.at(i) for i in indices])

    def __len__(self) -> int:
        return len(self.entries)


@dataclass(frozen=True)
class InertiaIndices:
    """Parameter indices of an inertia: diagonal, then xy, xz, yz (None: structural zero)."""

    xx: int | None
    yy: int | None
    zz: int
    xy: int | None
    xz: int | None
    yz: int | None

    def matrix(self, p: ParameterVector) -> ca.SX:
        a = p.at
        return ca.vertcat(
            ca.horzcat(a(self.xx), a(self.xy), a(self.xz)),
            ca.horzcat(a(self.xy), a(self.yy), a(self.yz)),
            ca.horzcat(a(self.xz), a(self.yz), a(self.zz)),
        )

    def as_json(self) -> dict:
        return {k: getattr(self, k) for k in ("xx", "yy", "zz", "xy", "xz", "yz")}


@dataclass(frozen=True)
class Layout:
    """Where every geometric quantity sits in the parameter vector."""

    gravity: int
    base_mass: int
    base_inertia: InertiaIndices
    base_damping: list[int]
    arm_mount: list[int | None]
    links: list[dict]
    rotors: list[dict]
    tendons: list[dict]
    ee_offset: list[int | None]


def _vector(p: ParameterVector, prefix: str, values, unit: str, what: str, dim: int) -> list[int | None]:
    """Components of a geometric vector: non-zero ones become parameters `<prefix>_<axis>`."""
    out: list[int | None] = []
    for axis, value in zip(AXES[:dim], values):
        out.append(None if value == 0.0 else p.add(f"{prefix}_{axis}", value, "finite", unit, f"{what}, {axis} component"))
    return out + [None] * (3 - dim)


def _inertia(p: ParameterVector, prefix: str, inertia: Inertia, planar: bool, what: str) -> InertiaIndices:
    m = inertia.matrix
    if planar:
        zz = p.add(prefix, m[2][2], "positive", "kg m^2", f"moment of inertia of {what} about its centre of mass")
        return InertiaIndices(None, None, zz, None, None, None)
    diag = [p.add(f"{prefix}_{a}{a}", m[k][k], "positive", "kg m^2", f"{what}: inertia about its centre of mass, {a}{a}")
            for k, a in enumerate(AXES)]
    off = [None, None, None]
    if inertia.full:
        for slot, (i, j) in enumerate(((0, 1), (0, 2), (1, 2))):
            name = f"{AXES[i]}{AXES[j]}"
            off[slot] = p.add(f"{prefix}_{name}", m[i][j], "finite", "kg m^2", f"{what}: product of inertia {name}")
    return InertiaIndices(diag[0], diag[1], diag[2], *off)


def build(geometry: Geometry) -> tuple[ParameterVector, Layout]:
    g = geometry
    planar, dim = g.planar, g.dim
    p = ParameterVector()
    gravity = p.add("gravity", g.gravity, "nonnegative", "m/s^2", "gravitational acceleration, along minus the up axis")
    base_mass = p.add("base_mass", g.base_mass, "positive", "kg", "base mass")
    base_inertia = _inertia(p, "base_inertia", g.base_inertia, planar, "the base")
    labels = base_damping_labels(g.base)
    units = ["N s/m"] * (2 if planar else 3) + ["N m s/rad"] * (1 if planar else 3)
    base_damping = [p.add(f"base_damping_{label}", value, "nonnegative", unit, f"viscous damping on the base velocity {label}")
                    for label, value, unit in zip(labels, g.base_damping, units)]
    arm_mount = _vector(p, "arm_mount", g.arm_mount, "m", "joint 1 in the base frame", dim)

    rotors = []
    for r in g.rotors:
        rotors.append({
            "position": _vector(p, f"{r.name}_position", r.position, "m", f"rotor {r.name} in the base frame", dim),
            "reaction": None if r.reaction == 0.0 else p.add(
                f"{r.name}_reaction", r.reaction, "nonnegative", "m", f"reaction-torque coefficient of rotor {r.name}"),
            "thrust_scale": p.add(f"{r.name}_thrust_scale", r.thrust_scale, "positive", "1",
                                  f"thrust rotor {r.name} produces per newton commanded"),
        })
    tendons = []
    for t in g.tendons:
        if t.uniform:
            index = p.add(f"{t.name}_offset", t.offsets[0], "positive", "m", f"distance of tendon {t.name} from the backbone")
            offsets = [index] * len(t.joints)
        else:
            offsets = [p.add(f"{t.name}_offset_{j + 1}", r, "positive", "m",
                             f"distance of tendon {t.name} from the backbone at joint {j + 1}")
                       for j, r in zip(t.joints, t.offsets)]
        tendons.append({"offset": offsets[0] if t.uniform else None, "offsets": offsets})

    links = []
    for i, link in enumerate(g.links, start=1):
        entry = {
            "mass": p.add(f"link{i}_mass", link.mass, "positive", "kg", f"mass of link {i}"),
            "length": p.add(f"link{i}_length", link.length, "positive", "m", f"length of link {i}, joint to joint"),
            "com": _vector(p, f"link{i}_com", link.com, "m", f"centre of mass of link {i} in its frame", dim),
            "inertia": _inertia(p, f"link{i}_inertia", link.inertia, planar, f"link {i}"),
            "stiffness": [], "damping": [], "rest": [],
        }
        single = len(link.joint.names) == 1
        for k, coord in enumerate(link.joint.names):
            prefix = f"joint{i}" if single else coord
            where = f"joint {i}" if single else f"joint {i}, axis {coord}"
            entry["stiffness"].append(p.add(f"{prefix}_stiffness", link.joint.stiffness[k], "nonnegative", "N m/rad", f"spring stiffness of {where}"))
            entry["damping"].append(p.add(f"{prefix}_damping", link.joint.damping[k], "nonnegative", "N m s/rad", f"viscous damping of {where}"))
            entry["rest"].append(p.add(f"{prefix}_rest", link.joint.rest[k], "finite", "rad", f"spring rest angle of {where}"))
        links.append(entry)
    where = ("end effector from the base's centre of mass, in the base frame (a rigid tool)" if g.rigid_tool
             else f"end effector from the far end of link {g.ee_link + 1}, in its frame")
    ee_offset = _vector(p, "ee_offset", g.ee_offset, "m", where, dim)
    p.freeze()
    layout = Layout(gravity, base_mass, base_inertia, base_damping, arm_mount, links, rotors, tendons, ee_offset)
    return p, layout
