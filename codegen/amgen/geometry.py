"""Load and validate a model description (geometry file).

A geometry file fixes two kinds of information:

* structure (base kind, number of links, joint kind per joint, rotor layout,
  tendon routing, which link carries the end effector) is baked into the
  generated code;
* every number (masses, inertias, lengths, stiffness, damping, rotor arm,
  tendon radius, gravity) becomes a runtime parameter whose default is the
  value written in the file.

Every problem is reported as a GeometryError that names the file, the key
(in dotted form, e.g. ``links[2].mass``) and what is wrong with it.
"""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

SCHEMA_VERSION = 1
BASE_KINDS = ("planar",)
# Joint kinds per base kind: a planar arm can only bend in its plane.
JOINT_KINDS = {"planar": ("revolute",)}
_IDENT = re.compile(r"^[a-z][a-z0-9_]*$")


class GeometryError(Exception):
    """A geometry file is malformed; the message names file, key and problem."""

    def __init__(self, path: Path, key: str, problem: str):
        self.path, self.key, self.problem = path, key, problem
        super().__init__(f"{path}: {key}: {problem}" if key else f"{path}: {problem}")


@dataclass(frozen=True)
class Link:
    joint: str
    mass: float
    length: float
    com: float  # distance from the joint to the link's centre of mass [m]
    inertia: float  # about the centre of mass, normal to the plane [kg m^2]
    stiffness: float
    damping: float
    rest: float


@dataclass(frozen=True)
class Rotor:
    name: str
    direction: tuple[float, ...]  # unit vector in the base frame; position = arm * direction


@dataclass(frozen=True)
class Tendon:
    name: str
    side: int  # +1: pulling bends every spanned joint positively
    joints: tuple[int, ...]  # 0-based indices of the joints the tendon spans


@dataclass(frozen=True)
class Geometry:
    path: Path
    name: str
    description: str
    base: str
    gravity: float
    base_mass: float
    base_inertia: float
    base_damping: tuple[float, ...]
    arm_mount: tuple[float, ...]
    rotor_arm: float
    thrust_limits: tuple[float, float]
    rotors: tuple[Rotor, ...]
    tendon_radius: float
    tendons: tuple[Tendon, ...]
    links: tuple[Link, ...]
    ee_link: int  # 0-based
    ee_extension: float
    source_bytes: bytes = field(repr=False, compare=False, default=b"")

    @property
    def n_links(self) -> int:
        return len(self.links)


class _Table:
    """A TOML table with the dotted path it was read from, for messages."""

    def __init__(self, path: Path, key: str, data: dict):
        self.path, self.key, self.data = path, key, data
        self.used: set[str] = set()

    def _name(self, key: str) -> str:
        return f"{self.key}.{key}" if self.key else key

    def error(self, key: str, problem: str) -> GeometryError:
        return GeometryError(self.path, self._name(key) if key else self.key, problem)

    def raw(self, key: str, default=None, required=True):
        self.used.add(key)
        if key not in self.data:
            if required:
                raise self.error(key, "missing")
            return default
        return self.data[key]

    def number(self, key: str, check: str = "finite", default=None) -> float:
        value = self.raw(key, default, required=default is None)
        return _check_number(self, key, value, check)

    def vector(self, key: str, length: int, check: str = "finite", default=None) -> tuple[float, ...]:
        value = self.raw(key, default, required=default is None)
        if not isinstance(value, list):
            raise self.error(key, f"expected a list of {length} numbers, got {_type_name(value)}")
        if len(value) != length:
            raise self.error(key, f"expected {length} numbers, got {len(value)}")
        return tuple(_check_number(self, f"{key}[{i}]", v, check) for i, v in enumerate(value))

    def string(self, key: str, default=None) -> str:
        value = self.raw(key, default, required=default is None)
        if not isinstance(value, str):
            raise self.error(key, f"expected a string, got {_type_name(value)}")
        return value

    def integer(self, key: str) -> int:
        value = self.raw(key)
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(key, f"expected an integer, got {_type_name(value)}")
        return value

    def table(self, key: str) -> "_Table":
        value = self.raw(key)
        if not isinstance(value, dict):
            raise self.error(key, f"expected a table, got {_type_name(value)}")
        return _Table(self.path, self._name(key), value)

    def tables(self, key: str) -> list["_Table"]:
        value = self.raw(key)
        if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
            raise self.error(key, f"expected an array of tables ([[{self._name(key)}]]), got {_type_name(value)}")
        return [_Table(self.path, f"{self._name(key)}[{i}]", v) for i, v in enumerate(value)]

    def finish(self) -> None:
        """Reject keys nobody read: a typo must not silently fall back to a default."""
        for key in self.data:
            if key not in self.used:
                known = ", ".join(sorted(self.used))
                raise self.error(key, f"unknown key (known here: {known})")


def _type_name(value) -> str:
    return {bool: "a boolean", int: "an integer", float: "a number", str: "a string",
            list: "a list", dict: "a table"}.get(type(value), type(value).__name__)


def _check_number(table: _Table, key: str, value, check: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise table.error(key, f"expected a number, got {_type_name(value)}")
    value = float(value)
    if not math.isfinite(value):
        raise table.error(key, f"must be finite, got {value}")
    if check == "positive" and not value > 0:
        raise table.error(key, f"must be positive, got {value}")
    if check == "nonnegative" and value < 0:
        raise table.error(key, f"must be non-negative, got {value}")
    return value


def _identifier(table: _Table, key: str, value: str, what: str) -> str:
    if not _IDENT.match(value):
        raise table.error(key, f"{what} {value!r} must match [a-z][a-z0-9_]* (it names C symbols and Rust items)")
    return value


def load(path: Path) -> Geometry:
    """Read and validate one geometry file; raise GeometryError on any problem."""
    path = Path(path)
    try:
        source = path.read_bytes()
    except OSError as e:
        raise GeometryError(path, "", f"cannot read: {e.strerror}") from None
    try:
        data = tomllib.loads(source.decode("utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise GeometryError(path, "", f"invalid TOML: {e}") from None
    top = _Table(path, "", data)

    schema = top.integer("schema")
    if schema != SCHEMA_VERSION:
        raise top.error("schema", f"unsupported schema version {schema} (this generator reads {SCHEMA_VERSION})")
    name = _identifier(top, "name", top.string("name"), "model name")
    if name != path.stem:
        raise top.error("name", f"model name {name!r} must equal the file name {path.stem!r}")
    description = top.string("description", default="")
    gravity = top.number("gravity", "nonnegative")

    base_t = top.table("base")
    base = base_t.string("kind")
    if base not in BASE_KINDS:
        raise base_t.error("kind", f"unknown base kind {base!r} (known: {', '.join(BASE_KINDS)})")
    dim = 2  # planar: the x-y plane
    base_mass = base_t.number("mass", "positive")
    base_inertia = base_t.number("inertia", "positive")
    base_damping = base_t.vector("damping", 3, "nonnegative")
    arm_mount = base_t.vector("arm_mount", dim)
    base_t.finish()

    rotors_t = top.table("rotors")
    rotor_arm = rotors_t.number("arm", "positive")
    thrust_limits = rotors_t.vector("thrust_limits", 2, "nonnegative")
    if thrust_limits[0] > thrust_limits[1]:
        raise rotors_t.error("thrust_limits", f"lower limit {thrust_limits[0]} exceeds upper limit {thrust_limits[1]}")
    rotors = []
    for r in rotors_t.tables("rotor"):
        direction = r.vector("direction", dim)
        norm = math.sqrt(sum(c * c for c in direction))
        if abs(norm - 1.0) > 1e-9:
            raise r.error("direction", f"must be a unit vector, has norm {norm}")
        rotors.append(Rotor(_identifier(r, "name", r.string("name"), "input name"), direction))
        r.finish()
    if not rotors:
        raise rotors_t.error("rotor", "at least one rotor is required")
    rotors_t.finish()

    links = []
    link_tables = top.tables("links")
    if not link_tables:
        raise top.error("links", "at least one link is required")
    for lt in link_tables:
        joint = lt.string("joint")
        if joint not in JOINT_KINDS[base]:
            raise lt.error("joint", f"unknown joint kind {joint!r} for a {base} base (known: {', '.join(JOINT_KINDS[base])})")
        length = lt.number("length", "positive")
        links.append(Link(
            joint=joint,
            mass=lt.number("mass", "positive"),
            length=length,
            com=lt.number("com"),
            inertia=lt.number("inertia", "nonnegative"),
            stiffness=lt.number("stiffness", "nonnegative"),
            damping=lt.number("damping", "nonnegative"),
            rest=lt.number("rest", default=0.0),
        ))
        lt.finish()

    tendons_t = top.table("tendons")
    tendon_radius = tendons_t.number("radius", "positive")
    tendons = []
    for tt in tendons_t.tables("tendon"):
        side = tt.integer("side")
        if side not in (1, -1):
            raise tt.error("side", f"must be 1 or -1, got {side}")
        joints_raw = tt.raw("joints", default=list(range(1, len(links) + 1)), required=False)
        if not isinstance(joints_raw, list) or not joints_raw:
            raise tt.error("joints", "expected a non-empty list of joint numbers (1-based)")
        joints = []
        for i, j in enumerate(joints_raw):
            if isinstance(j, bool) or not isinstance(j, int) or not 1 <= j <= len(links):
                raise tt.error(f"joints[{i}]", f"expected a joint number in 1..{len(links)}, got {j!r}")
            if j - 1 in joints:
                raise tt.error(f"joints[{i}]", f"joint {j} listed twice")
            joints.append(j - 1)
        tendons.append(Tendon(_identifier(tt, "name", tt.string("name"), "input name"), side, tuple(joints)))
        tt.finish()
    tendons_t.finish()

    ee_t = top.table("end_effector")
    ee_link = ee_t.integer("link")
    if not 1 <= ee_link <= len(links):
        raise ee_t.error("link", f"expected a link number in 1..{len(links)}, got {ee_link}")
    ee_extension = ee_t.number("extension", default=0.0)
    ee_t.finish()
    top.finish()

    names = [r.name for r in rotors] + [t.name for t in tendons]
    for n in names:
        if names.count(n) > 1:
            raise GeometryError(path, "rotors/tendons", f"input name {n!r} is used twice")

    return Geometry(
        path=path, name=name, description=description, base=base, gravity=gravity,
        base_mass=base_mass, base_inertia=base_inertia, base_damping=base_damping,
        arm_mount=arm_mount, rotor_arm=rotor_arm, thrust_limits=thrust_limits,
        rotors=tuple(rotors), tendon_radius=tendon_radius, tendons=tuple(tendons),
        links=tuple(links), ee_link=ee_link - 1, ee_extension=ee_extension,
        source_bytes=source,
    )
