"""Load and validate a model description (geometry file, schema 2).

One schema serves planar and spatial bases. A geometry file fixes two kinds
of information:

* structure, baked into the generated code: the base kind, the chain of
  links and the revolute axes of each joint, the rotor layout (position,
  thrust axis, spin), the tendon routing (angle around the backbone, which
  joints a tendon crosses), which link carries the end effector, and which
  components of the geometric vectors and inertias are zero;
* every number (masses, lengths, non-zero vector components, inertias,
  stiffness, damping, rest angles, rotor positions and reaction
  coefficients, tendon offsets, gravity) becomes a runtime parameter whose
  default is the value written in the file.

Frames: the base frame has its origin at the base centre of mass. A planar
base lives in the vertical x-y plane (y up, angles about z); a spatial base
has z along the thrust. Every link frame has its origin at the link's joint;
the link points along the frame's "down" axis (-y planar, -z spatial), so an
arm of zero joint angles hangs along the base's down axis (docs/conventions.md).

Every problem is reported as a GeometryError that names the file, the key
(in dotted form, e.g. ``links[2].mass``) and what is wrong with it.
"""

from __future__ import annotations

import keyword
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

SCHEMA_VERSION = 2
BASE_KINDS = ("planar", "spatial")
_IDENT = re.compile(r"^[a-z][a-z0-9_]*$")
# Model names prefix C symbols (`am_planar4_M`), name Rust modules and
# cargo features (`model-planar4`): no underscore, and nothing that collides
# with a module of the estimator crate or a Rust keyword.
_MODEL_NAME = re.compile(r"^[a-z][a-z0-9]*$")
RESERVED_MODEL_NAMES = frozenset({
    "any", "capi", "core", "crate", "error", "estimate", "estimator", "filter", "generated", "kalman", "limits",
    "manifold", "method", "model", "models", "nalgebra", "observer", "pinv", "registry", "self", "spec", "status",
    "std", "structure", "super", "terms", "timing", "validate", "work",
}) | frozenset(keyword.kwlist) | frozenset({
    "as", "async", "await", "box", "break", "const", "continue", "dyn", "enum", "extern", "fn", "impl", "let", "loop",
    "match", "mod", "move", "mut", "priv", "pub", "ref", "static", "struct", "trait", "type", "typeof", "unsafe", "use",
    "where", "yield",
})
# Log columns besides the model's own names: a coordinate or input called
# like one of these would make a log ambiguous.
RESERVED_COLUMNS = frozenset({"t", "penetration", "sigma_min", "resolved"})

AXIS_NAMES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0),
              "-x": (-1.0, 0.0, 0.0), "-y": (0.0, -1.0, 0.0), "-z": (0.0, 0.0, -1.0)}
UNIT_TOLERANCE = 1e-9


class GeometryError(Exception):
    """A geometry file is malformed; the message names file, key and problem."""

    def __init__(self, path: Path, key: str, problem: str):
        self.path, self.key, self.problem = path, key, problem
        super().__init__(f"{path}: {key}: {problem}" if key else f"{path}: {problem}")


@dataclass(frozen=True)
class Inertia:
    """Rotational inertia about a body's centre of mass, in its own frame.

    `matrix` is always 3 x 3 (a planar body has only the z-z entry); `full`
    says whether the products of inertia are parameters (a file that gives
    only the diagonal makes them structural zeros).
    """

    matrix: tuple[tuple[float, float, float], ...]
    full: bool


# How a joint's torque is known. "elastic": from the model (its spring, its
# damping and the tendons that cross it), so its rows enter the estimates.
# "position": a position-controlled servo whose torque is unknown; its rows
# leave every estimate, its angle and rate are measured, and its stiffness,
# damping and rest angle are the servo's position loop (gains and command),
# which only the simulator uses.
ACTUATIONS = ("elastic", "position")


@dataclass(frozen=True)
class Joint:
    axes: tuple[tuple[float, float, float], ...]  # unit vectors, applied in sequence (intrinsic)
    names: tuple[str, ...]  # one coordinate per axis
    stiffness: tuple[float, ...]
    damping: tuple[float, ...]
    rest: tuple[float, ...]
    actuation: str = "elastic"  # one of ACTUATIONS

    @property
    def position_controlled(self) -> bool:
        return self.actuation == "position"


@dataclass(frozen=True)
class Link:
    joint: Joint
    mass: float
    length: float
    com: tuple[float, float, float]  # link frame, from the joint [m]
    inertia: Inertia


@dataclass(frozen=True)
class Rotor:
    name: str
    position: tuple[float, float, float]  # base frame [m]
    axis: tuple[float, float, float]  # unit thrust direction, base frame
    limits: tuple[float, float]  # [N]
    reaction: float  # reaction-torque coefficient c_tau [m]: torque spin * c_tau * u about the axis
    spin: int  # +1 or -1
    thrust_scale: float  # thrust produced per unit commanded


@dataclass(frozen=True)
class Tendon:
    name: str
    angle: float  # around the backbone, from the link frame's +x [rad]
    offsets: tuple[float, ...]  # distance from the backbone at each joint it crosses [m]
    joints: tuple[int, ...]  # 0-based indices of the joints it crosses
    uniform: bool = True  # one offset for every joint (the file gave a number, not a list)


@dataclass(frozen=True)
class Geometry:
    path: Path
    name: str
    description: str
    base: str  # "planar" | "spatial"
    gravity: float
    base_mass: float
    base_inertia: Inertia
    base_damping: tuple[float, ...]  # one per base velocity
    arm_mount: tuple[float, float, float]
    rotors: tuple[Rotor, ...]
    tendons: tuple[Tendon, ...]
    links: tuple[Link, ...]  # empty: a rigid tool fixed to the base
    ee_link: int | None  # 0-based; None for a rigid tool
    ee_offset: tuple[float, float, float]  # link frame from the link's far end; base frame from the base COM for a tool
    source_bytes: bytes = field(repr=False, compare=False, default=b"")

    @property
    def n_links(self) -> int:
        return len(self.links)

    @property
    def rigid_tool(self) -> bool:
        """No arm: the end effector is a point fixed to the base."""
        return not self.links

    @property
    def planar(self) -> bool:
        return self.base == "planar"

    @property
    def dim(self) -> int:
        """Dimension of positions and forces: 2 in the plane, 3 in space."""
        return 2 if self.planar else 3


def base_coordinates(base: str) -> list[str]:
    return ["x", "y", "theta"] if base == "planar" else ["x", "y", "z", "qw", "qx", "qy", "qz"]


def base_velocities(base: str) -> list[str]:
    """Base velocity names; for a planar base the coordinate rates."""
    return ["xd", "yd", "thetad"] if base == "planar" else ["vx", "vy", "vz", "wx", "wy", "wz"]


def base_damping_labels(base: str) -> list[str]:
    """What each base damping parameter is called after (`base_damping_<label>`)."""
    return ["x", "y", "theta"] if base == "planar" else ["vx", "vy", "vz", "wx", "wy", "wz"]


class _Table:
    """A TOML table with the dotted path it was read from, for messages."""

    def __init__(self, path: Path, key: str, data: dict):
        self.path, self.key, self.data = path, key, data
        self.used: set[str] = set()

    def _name(self, key: str) -> str:
        return f"{self.key}.{key}" if self.key else key

    def error(self, key: str, problem: str) -> GeometryError:
        return GeometryError(self.path, self._name(key) if key else self.key, problem)

    def has(self, key: str) -> bool:
        return key in self.data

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
        return _vector(self, key, value, length, check)

    def string(self, key: str, default=None) -> str:
        value = self.raw(key, default, required=default is None)
        if not isinstance(value, str):
            raise self.error(key, f"expected a string, got {_type_name(value)}")
        return value

    def integer(self, key: str, default=None) -> int:
        value = self.raw(key, default, required=default is None)
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(key, f"expected an integer, got {_type_name(value)}")
        return value

    def table(self, key: str) -> "_Table":
        value = self.raw(key)
        if not isinstance(value, dict):
            raise self.error(key, f"expected a table, got {_type_name(value)}")
        return _Table(self.path, self._name(key), value)

    def tables(self, key: str, required: bool = True) -> list["_Table"]:
        value = self.raw(key, [], required=required)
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


# The estimator's bounds on every runtime parameter (estimator::MAX_PARAMETER,
# MIN_POSITIVE_PARAMETER): beyond them a value is a unit mistake.
MAX_PARAMETER = 1e6
MIN_POSITIVE_PARAMETER = 1e-12


def _check_number(table: _Table, key: str, value, check: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise table.error(key, f"expected a number, got {_type_name(value)}")
    value = float(value)
    if not math.isfinite(value):
        raise table.error(key, f"must be finite, got {value}")
    if abs(value) > MAX_PARAMETER:
        raise table.error(key, f"must be at most {MAX_PARAMETER:g} in magnitude (SI units), got {value}")
    if check == "positive" and not value >= MIN_POSITIVE_PARAMETER:
        raise table.error(key, f"must be positive (at least {MIN_POSITIVE_PARAMETER:g}), got {value}")
    if check == "nonnegative" and value < 0:
        raise table.error(key, f"must be non-negative, got {value}")
    return value


def _vector(table: _Table, key: str, value, length: int, check: str = "finite") -> tuple[float, ...]:
    if not isinstance(value, list):
        raise table.error(key, f"expected a list of {length} numbers, got {_type_name(value)}")
    if len(value) != length:
        raise table.error(key, f"expected {length} numbers, got {len(value)}")
    return tuple(_check_number(table, f"{key}[{i}]", v, check) for i, v in enumerate(value))


def _identifier(table: _Table, key: str, value: str, what: str) -> str:
    if not _IDENT.match(value):
        raise table.error(key, f"{what} {value!r} must match [a-z][a-z0-9_]* (it names C symbols, Rust items and log columns)")
    return value


def _embed(v: tuple[float, ...]) -> tuple[float, float, float]:
    return tuple(v) + (0.0,) * (3 - len(v))


def _unit(table: _Table, key: str, v: tuple[float, ...]) -> tuple[float, ...]:
    norm = math.sqrt(sum(c * c for c in v))
    if abs(norm - 1.0) > UNIT_TOLERANCE:
        raise table.error(key, f"must be a unit {len(v)}-vector, has norm {norm}")
    return v


def _axis(table: _Table, key: str, value) -> tuple[float, float, float]:
    if isinstance(value, str):
        if value not in AXIS_NAMES:
            raise table.error(key, f"unknown axis {value!r} (x, y, z, -x, -y, -z or a unit 3-vector)")
        return AXIS_NAMES[value]
    return _unit(table, key, _vector(table, key, value, 3))


def _per_axis(table: _Table, key: str, n: int, check: str, default=None) -> tuple[float, ...]:
    """A number applied to every axis of a joint, or a list with one per axis."""
    value = table.raw(key, default, required=default is None)
    if isinstance(value, list):
        return _vector(table, key, value, n, check)
    return (_check_number(table, key, value, check),) * n


def _inertia(table: _Table, key: str, planar: bool) -> Inertia:
    value = table.raw(key)
    if planar:
        izz = _check_number(table, key, value, "positive")
        return Inertia(((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, izz)), full=False)
    if isinstance(value, list) and value and all(isinstance(r, list) for r in value):
        if len(value) != 3:
            raise table.error(key, f"expected a 3 x 3 matrix, got {len(value)} rows")
        rows = tuple(_vector(table, f"{key}[{i}]", r, 3) for i, r in enumerate(value))
        for i in range(3):
            for j in range(i + 1, 3):
                if abs(rows[i][j] - rows[j][i]) > 1e-12 * max(abs(rows[i][j]), abs(rows[j][i]), 1e-300):
                    raise table.error(key, f"must be symmetric: [{i}][{j}] = {rows[i][j]} but [{j}][{i}] = {rows[j][i]}")
        inertia = Inertia(rows, full=True)
    else:
        d = _vector(table, key, value, 3)
        inertia = Inertia(((d[0], 0.0, 0.0), (0.0, d[1], 0.0), (0.0, 0.0, d[2])), full=False)
    _positive_definite(table, key, inertia.matrix)
    return inertia


def _positive_definite(table: _Table, key: str, m) -> None:
    """Sylvester's criterion, then the triangle inequality every rigid body's principal moments satisfy."""
    minors = [m[0][0], m[0][0] * m[1][1] - m[0][1] * m[1][0],
              m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
              + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])]
    if not all(x > 0 for x in minors):
        raise table.error(key, f"must be positive definite (leading minors {', '.join(f'{x:.6g}' for x in minors)})")
    d = (m[0][0], m[1][1], m[2][2])
    for i in range(3):
        others = sum(d) - d[i]
        if d[i] > others * (1 + 1e-9):
            raise table.error(key, f"is not a rigid body's inertia: the diagonal entry {d[i]} exceeds the sum of the other two ({others})")


def _joint(lt: _Table, index: int, planar: bool) -> Joint:
    actuation = lt.string("actuation", default="elastic")
    if actuation not in ACTUATIONS:
        raise lt.error("actuation", f"unknown actuation {actuation!r} (known: {', '.join(ACTUATIONS)}: "
                                    "\"elastic\" for a joint whose torque the model gives, \"position\" for a servo)")
    if planar:
        raw = lt.raw("axes", default=["z"], required=False)
    else:
        raw = lt.raw("axes")
    if not isinstance(raw, list) or not raw:
        raise lt.error("axes", "expected a non-empty list of axes (e.g. [\"x\", \"y\"] for a universal joint)")
    if len(raw) > 3:
        raise lt.error("axes", f"a joint has at most 3 revolute axes, got {len(raw)}")
    axes = tuple(_axis(lt, f"axes[{k}]", a) for k, a in enumerate(raw))
    if planar and any(a != (0.0, 0.0, 1.0) for a in axes):
        raise lt.error("axes", "a planar model's joints rotate about z, the plane's normal: use [\"z\"]")
    for k in range(1, len(axes)):
        if abs(sum(a * b for a, b in zip(axes[k - 1], axes[k]))) > 1 - 1e-9:
            raise lt.error(f"axes[{k}]", "is parallel to the previous axis: the two angles would be one degree of freedom")
    n = len(axes)
    default_names = [f"q{index + 1}"] if n == 1 else [f"{'abc'[k]}{index + 1}" for k in range(n)]
    names_raw = lt.raw("names", default=default_names, required=False)
    if not isinstance(names_raw, list) or len(names_raw) != n or not all(isinstance(s, str) for s in names_raw):
        raise lt.error("names", f"expected {n} coordinate names, one per axis")
    names = tuple(_identifier(lt, f"names[{k}]", s, "coordinate name") for k, s in enumerate(names_raw))
    return Joint(
        axes=axes,
        names=names,
        stiffness=_per_axis(lt, "stiffness", n, "nonnegative"),
        damping=_per_axis(lt, "damping", n, "nonnegative"),
        rest=_per_axis(lt, "rest", n, "finite", default=0.0),
        actuation=actuation,
    )


def _check_model_name(top: _Table, name: str, path: Path) -> str:
    if not _MODEL_NAME.match(name):
        raise top.error("name", f"model name {name!r} must match [a-z][a-z0-9]* (no underscore: it prefixes C symbols and names a Rust module)")
    if name in RESERVED_MODEL_NAMES:
        raise top.error("name", f"model name {name!r} is reserved (a Rust keyword or a module of the estimator crate)")
    if name != path.stem:
        raise top.error("name", f"model name {name!r} must equal the file name {path.stem!r}")
    return name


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
    name = _check_model_name(top, top.string("name"), path)
    description = top.string("description", default="")
    gravity = top.number("gravity", "nonnegative")

    base_t = top.table("base")
    base = base_t.string("kind")
    if base not in BASE_KINDS:
        raise base_t.error("kind", f"unknown base kind {base!r} (known: {', '.join(BASE_KINDS)})")
    planar = base == "planar"
    dim = 2 if planar else 3
    base_mass = base_t.number("mass", "positive")
    base_inertia = _inertia(base_t, "inertia", planar)
    labels = base_damping_labels(base)
    base_damping = base_t.vector("damping", len(labels), "nonnegative")
    has_links = bool(top.raw("links", [], required=False))
    if not has_links and base_t.has("arm_mount"):
        raise base_t.error("arm_mount", "a model with no [[links]] (a rigid tool) has no arm to mount")
    arm_mount = _embed(base_t.vector("arm_mount", dim, default=[0.0] * dim))
    base_t.finish()

    rotors = []
    for r in top.tables("rotors"):
        rname = _identifier(r, "name", r.string("name"), "input name")
        position = _embed(r.vector("position", dim))
        axis = _embed(_unit(r, "axis", r.vector("axis", dim)))
        limits = r.vector("thrust_limits", 2, "nonnegative")
        if limits[0] > limits[1]:
            raise r.error("thrust_limits", f"lower limit {limits[0]} exceeds upper limit {limits[1]}")
        if planar and (r.has("reaction") or r.has("spin")):
            raise r.error("reaction" if r.has("reaction") else "spin",
                          "a planar model has no yaw: rotor reaction torques act out of its plane")
        reaction = r.number("reaction", "nonnegative", default=0.0)
        spin = r.integer("spin", default=1)
        if spin not in (1, -1):
            raise r.error("spin", f"must be 1 or -1, got {spin}")
        thrust_scale = r.number("thrust_scale", "positive", default=1.0)
        rotors.append(Rotor(rname, position, axis, limits, reaction, spin, thrust_scale))
        r.finish()
    if not rotors:
        raise top.error("rotors", "at least one rotor is required ([[rotors]])")

    # No [[links]]: a drone carrying a rigid tool, its end effector a point
    # fixed in the base frame.
    link_tables = top.tables("links", required=False)
    links = []
    for i, lt in enumerate(link_tables):
        joint = _joint(lt, i, planar)
        links.append(Link(
            joint=joint,
            mass=lt.number("mass", "positive"),
            length=lt.number("length", "positive"),
            com=_embed(lt.vector("com", dim)),
            inertia=_inertia(lt, "inertia", planar),
        ))
        lt.finish()

    tendons = []
    tendon_tables = top.tables("tendons", required=False)
    if tendon_tables and not links:
        raise top.error("tendons", "a tendon crosses joints, and a model with no [[links]] (a rigid tool) has none")
    for tt in tendon_tables:
        tname = _identifier(tt, "name", tt.string("name"), "input name")
        angle = math.radians(tt.number("angle"))
        # By default a tendon crosses every joint whose torque it can drive:
        # a servo's torque is unknown, so no tendon crosses one.
        elastic = [j + 1 for j, link in enumerate(links) if not link.joint.position_controlled]
        joints_raw = tt.raw("joints", default=elastic, required=False)
        if not isinstance(joints_raw, list) or not joints_raw:
            raise tt.error("joints", "expected a non-empty list of joint numbers (1-based)")
        joints = []
        for k, j in enumerate(joints_raw):
            if isinstance(j, bool) or not isinstance(j, int) or not 1 <= j <= len(links):
                raise tt.error(f"joints[{k}]", f"expected a joint number in 1..{len(links)} (joint j is at the start of link j), got {j!r}")
            if j - 1 in joints:
                raise tt.error(f"joints[{k}]", f"joint {j} listed twice")
            if links[j - 1].joint.position_controlled:
                raise tt.error(f"joints[{k}]", f"joint {j} is a servo (actuation = \"position\"): its torque is unknown, so no tendon may cross it")
            joints.append(j - 1)
        # One moment arm for every joint, or one per joint it crosses (a
        # tapered arm), in the order of `joints`.
        raw_offset = tt.raw("offset")
        if isinstance(raw_offset, list):
            offsets = _vector(tt, "offset", raw_offset, len(joints), "positive")
            uniform = False
        else:
            offsets = (_check_number(tt, "offset", raw_offset, "positive"),) * len(joints)
            uniform = True
        tendons.append(Tendon(tname, angle, offsets, tuple(joints), uniform))
        tt.finish()

    ee_t = top.table("end_effector")
    if links:
        ee_link = ee_t.integer("link")
        if not 1 <= ee_link <= len(links):
            raise ee_t.error("link", f"expected a link number in 1..{len(links)}, got {ee_link}")
        ee_link -= 1
        ee_offset = _embed(ee_t.vector("offset", dim, default=[0.0] * dim))
    else:
        if ee_t.has("link"):
            raise ee_t.error("link", "a model with no [[links]] is a rigid tool: give only `offset`, the tool tip in the base frame")
        ee_link = None
        ee_offset = _embed(ee_t.vector("offset", dim))
    ee_t.finish()
    top.finish()

    columns: dict[str, str] = {}
    names = [("coordinate", c) for c in base_coordinates(base)] + [("velocity", c) for c in base_velocities(base)]
    for link in links:
        names += [("coordinate", c) for c in link.joint.names] + [("velocity", f"{c}d") for c in link.joint.names]
    names += [("input", r.name) for r in rotors] + [("input", t.name) for t in tendons]
    for what, n in names:
        if n in RESERVED_COLUMNS:
            raise GeometryError(path, "", f"{what} name {n!r} is reserved for a log column")
        if n in columns:
            raise GeometryError(path, "", f"{what} name {n!r} is already used as a {columns[n]} name (log columns must be unique)")
        columns[n] = what

    return Geometry(
        path=path, name=name, description=description, base=base, gravity=gravity,
        base_mass=base_mass, base_inertia=base_inertia, base_damping=base_damping, arm_mount=arm_mount,
        rotors=tuple(rotors), tendons=tuple(tendons), links=tuple(links), ee_link=ee_link, ee_offset=ee_offset,
        source_bytes=source,
    )
