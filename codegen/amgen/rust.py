"""The Rust side of a model: data only.

For every model the generator writes `generated/<model>/<model>.rs`:
dimensions, names, parameter defaults and constraints, the model's
structure with the parameter index of every quantity, the extern
declarations of the C functions and their sizes. The estimator's build
script writes the registry of the models a build enables (cargo features
`model-<name>`, a block of estimator/Cargo.toml this module keeps). Every line of logic stays
hand-written and generic in the estimator crate; the generated files are
committed and diffable like the C, and `make check-generated` covers them.
"""

from __future__ import annotations

import json
import re


def type_name(model: str) -> str:
    return model[0].upper() + model[1:]


def _str(s: str) -> str:
    return json.dumps(s, ensure_ascii=False)


def _f64(x: float | None) -> str:
    if x is None or x == float("inf"):
        return "f64::INFINITY"
    r = repr(float(x))
    return f"{r}_f64" if "e" in r or "." in r else f"{r}.0_f64"


def _opt(i: int | None) -> str:
    return "None" if i is None else f"Some({i})"


def _strings(items: list[str]) -> str:
    return "[" + ", ".join(_str(s) for s in items) + "]"


def _comment(banner: list[str]) -> str:
    return "".join(f"// {line}\n" for line in banner)


def _inertia(d: dict) -> str:
    return ("InertiaParams { " + ", ".join(f"{k}: {_opt(d[k])}" if k != "zz" else f"zz: {d[k]}"
                                            for k in ("xx", "yy", "zz", "xy", "xz", "yz")) + " }")


def _vec3(items: list) -> str:
    return "[" + ", ".join(_opt(i) for i in items) + "]"


def _axis(a: list[float]) -> str:
    return "[" + ", ".join(_f64(x) for x in a) + "]"


def _structure(s: dict) -> str:
    out = ["const STRUCTURE: Structure = Structure {"]
    out.append(f"    base: BaseKind::{'Planar' if s['base'] == 'planar' else 'Spatial'},")
    out.append(f"    gravity: {s['gravity']},")
    out.append(f"    base_mass: {s['base_mass']},")
    out.append(f"    base_inertia: {_inertia(s['base_inertia'])},")
    out.append(f"    base_damping: &{s['base_damping']},")
    out.append(f"    arm_mount: {_vec3(s['arm_mount'])},")
    out.append("    links: &[")
    for link in s["links"]:
        out.append("        LinkStructure {")
        out.append(f"            mass: {link['mass']},")
        out.append(f"            length: {link['length']},")
        out.append(f"            com: {_vec3(link['com'])},")
        out.append(f"            inertia: {_inertia(link['inertia'])},")
        out.append("            axes: &[")
        for a in link["axes"]:
            out.append(f"                JointAxis {{ axis: {_axis(a['axis'])}, coordinate: {a['coordinate']}, "
                       f"velocity: {a['velocity']}, stiffness: {a['stiffness']}, damping: {a['damping']}, rest: {a['rest']}, "
                       f"actuation: Actuation::{a['actuation'].capitalize()} }},")
        out.append("            ],")
        out.append("        },")
    out.append("    ],")
    out.append("    rotors: &[")
    for r in s["rotors"]:
        out.append(f"        RotorStructure {{ input: {r['input']}, position: {_vec3(r['position'])}, axis: {_axis(r['axis'])}, "
                   f"reaction: {_opt(r['reaction'])}, spin: {_f64(r['spin'])}, thrust_scale: {r['thrust_scale']} }},")
    out.append("    ],")
    out.append("    tendons: &[")
    for t in s["tendons"]:
        out.append(f"        TendonStructure {{ input: {t['input']}, angle_degrees: {_f64(t['angle_degrees'])}, offsets: &{t['offsets']}, joints: &{t['joints']} }},")
    out.append("    ],")
    out.append(f"    ee_link: {_opt(s['ee_link'])},")
    out.append(f"    ee_offset: {_vec3(s['ee_offset'])},")
    out.append("};")
    return "\n".join(out) + "\n"


CONSTRAINTS = {"positive": "Positive", "nonnegative": "NonNegative", "finite": "Finite"}
KINDS = {"thrust": "Thrust", "tension": "Tension"}


def model_module(m: dict, banner: list[str]) -> str:
    name = m["model"]
    ty = type_name(name)
    d = m["dimensions"]
    nq, nv, nu, nf, np_ = d["nq"], d["nv"], d["nu"], d["nf"], d["np"]
    s = [_comment(banner)]
    s.append("use crate::generated::{CasadiFunction, Work};\n")
    structure = _structure(m["structure"])
    # Only the structure types this model's data names (a rigid tool has no links, joints or tendons).
    used = [t for t in ("Actuation", "BaseKind", "InertiaParams", "JointAxis", "LinkStructure", "RotorStructure",
                        "Structure", "TendonStructure") if re.search(rf"\b{t}\b", structure)]
    s.append(f"use crate::structure::{{{', '.join(used)}}};\n")
    s.append("use crate::{Constraint, GeneratedModel, InputKind, InputSpec, ParameterSpec};\n")
    s.append("use core::ffi::CStr;\n\n")
    s.append(f"/// Generalised coordinates: the length of q.\npub const NQ: usize = {nq};\n")
    s.append(f"/// Generalised speeds: the length of v (NQ when v is the rate of q).\npub const NV: usize = {nv};\n")
    s.append(f"/// Inputs: rotor thrusts, then tendon tensions.\npub const NU: usize = {nu};\n")
    s.append(f"/// End-effector force components.\npub const NF: usize = {nf};\n")
    s.append(f"/// Runtime parameters.\npub const NP: usize = {np_};\n\n")

    s.append("extern \"C\" {\n")
    for f in m["functions"]:
        sym = f["symbol"]
        s.append(f"    fn {sym}(arg: *const *const f64, res: *const *mut f64, iw: *mut i64, w: *mut f64, mem: core::ffi::c_int) -> core::ffi::c_int;\n")
        s.append(f"    fn {sym}_work(sz_arg: *mut i64, sz_res: *mut i64, sz_iw: *mut i64, sz_w: *mut i64) -> core::ffi::c_int;\n")
    s.append("}\n\n")

    s.append(f"const FUNCTIONS: [CasadiFunction; {len(m['functions'])}] = [\n")
    for f in m["functions"]:
        ins = [io["rows"] * io["cols"] for io in f["inputs"]]
        outs = [io["rows"] * io["cols"] for io in f["outputs"]]
        sym = f["symbol"]
        s.append(f"    CasadiFunction {{ name: {_str(f['name'])}, symbol: {_str(sym)}, eval: {sym}, work_sizes: {sym}_work, "
                 f"input_sizes: &{ins}, output_sizes: &{outs}, sz_arg: {f['sz_arg']}, sz_res: {f['sz_res']}, "
                 f"sz_iw: {f['sz_iw']}, sz_w: {f['sz_w']} }},\n")
    s.append("];\n\n")

    params = m["parameters"]
    s.append(f"/// Runtime parameters of `{name}`, defaults from its geometry file; the field order is the order of\n")
    s.append("/// the parameter vector `p` every generated function takes.\n")
    s.append("#[repr(C)]\n#[derive(Clone, Copy, Debug, PartialEq)]\npub struct Params {\n")
    for p in params:
        s.append(f"    /// {p['description'][0].upper() + p['description'][1:]} [{p['unit']}] ({p['constraint']}).\n")
        s.append(f"    pub {p['name']}: f64,\n")
    s.append("}\n\n")
    s.append("impl Default for Params {\n    fn default() -> Self {\n        Self {\n")
    for p in params:
        s.append(f"            {p['name']}: {_f64(p['default'])},\n")
    s.append("        }\n    }\n}\n\n")
    s.append(f"const PARAMETER_SPECS: [ParameterSpec; NP] = [\n")
    for p in params:
        s.append(f"    ParameterSpec {{ name: {_str(p['name'])}, default: {_f64(p['default'])}, "
                 f"constraint: Constraint::{CONSTRAINTS[p['constraint']]}, unit: {_str(p['unit'])}, description: {_str(p['description'])} }},\n")
    s.append("];\n\n")
    s.append("crate::parameters_struct!(Params, NP, PARAMETER_SPECS);\n\n")
    s.append(structure + "\n")

    inputs = ", ".join(
        f"InputSpec {{ name: {_str(i['name'])}, kind: InputKind::{KINDS[i['kind']]}, min: {_f64(i['min'])}, max: {_f64(i['max'])} }}"
        for i in m["inputs"])
    work = m["work"]
    description = m["description"] or name
    s.append(f"/// The model `{name}`: {description}. Implements [`GeneratedModel`].\n")
    s.append(f"#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]\npub struct {ty};\n\n")
    s.append(f"impl {ty} {{\n")
    for const, doc in (("NQ", "Generalised coordinates."), ("NV", "Generalised speeds."), ("NU", "Inputs."),
                       ("NF", "End-effector force components."), ("NP", "Runtime parameters.")):
        s.append(f"    /// {doc}\n    pub const {const}: usize = {const};\n")
    s.append("}\n\n")
    s.append(f"impl GeneratedModel<NQ, NV, NU, NF> for {ty} {{\n")
    s.append(f"    const NAME: &'static str = {_str(name)};\n")
    s.append(f"    const DESCRIPTION: &'static str = {_str(m['description'])};\n")
    s.append(f"    const CASADI_VERSION: &'static str = {_str(m['generator']['casadi'])};\n")
    s.append(f"    const GEOMETRY_SHA256: &'static str = {_str(m['geometry']['sha256'])};\n")
    s.append(f"    const COORDINATES: [&'static str; NQ] = {_strings(m['coordinates'])};\n")
    s.append(f"    const VELOCITIES: [&'static str; NV] = {_strings(m['velocities'])};\n")
    s.append(f"    const BASE_COORDINATES: usize = {d['base_coordinates']};\n")
    s.append(f"    const BASE_VELOCITIES: usize = {d['base_velocities']};\n")
    s.append(f"    const QUATERNION: Option<usize> = {_opt(m['quaternion'])};\n")
    rows = ", ".join("true" if i in m["estimate_rows"] else "false" for i in range(nv))
    s.append(f"    const ESTIMATE_ROWS: [bool; NV] = [{rows}];\n")
    s.append(f"    const INPUTS: [InputSpec; NU] = [{inputs}];\n")
    s.append(f"    const FORCE_AXES: [&'static str; NF] = {_strings(m['force_axes'])};\n")
    s.append("    const STRUCTURE: &'static Structure = &STRUCTURE;\n")
    cnames = lambda items: "[" + ", ".join(f'c"{n}"' for n in items) + "]"
    s.append(f"    const COORDINATE_CNAMES: [&'static CStr; NQ] = {cnames(m['coordinates'])};\n")
    s.append(f"    const VELOCITY_CNAMES: [&'static CStr; NV] = {cnames(m['velocities'])};\n")
    s.append(f"    const INPUT_CNAMES: [&'static CStr; NU] = {cnames([i['name'] for i in m['inputs']])};\n")
    s.append(f"    const PARAMETER_CNAMES: &'static [&'static CStr] = &{cnames([p['name'] for p in m['parameters']])};\n")
    s.append("    type Params = Params;\n")
    for group in ("Work", "StaticWork", "DynamicWork", "ObserverWork", "FilterWork"):
        s.append(f"    type {group} = Work<{work[group]['sz_iw']}, {work[group]['sz_w']}>;\n")
    s.append("    type Kalman = KalmanEstimator;\n")
    s.append("    const FUNCTIONS: &'static [CasadiFunction; crate::spec::FUNCTION_COUNT] = &FUNCTIONS;\n")
    s.append("}\n\n")
    s.append("// The table must match the signatures estimator/src/spec.rs expects: checked at compile time.\n")
    s.append("const _: () = crate::spec::check_table(&FUNCTIONS, [NQ, NV, NU, NF, NP]);\n\n")
    for alias, what in (("Model", "Validated parameters"), ("Workspace", "Preallocated work arrays"),
                        ("StaticEstimator", "The static estimate (paper eq. 3), sample by sample"),
                        ("DynamicEstimator", "The paper's dynamic estimate (eq. 2) from sampled states"),
                        ("FilteredDynamicEstimator", "The dynamic estimate through a first-order low-pass"),
                        ("MomentumObserver", "The generalised-momentum observer")):
        s.append(f"/// {what} for `{name}`.\npub type {alias} = crate::{alias}<{ty}, NQ, NV, NU, NF>;\n")
    s.append("/// The Kalman filter's error-state dimension, 2 NV + 2 NF + 1 (q, v, f, thrust scale, accelerometer bias).\n")
    s.append("pub const NX: usize = 2 * NV + 2 * NF + 1;\n")
    s.append(f"/// The model-based Kalman filter for `{name}`.\npub type KalmanEstimator = crate::KalmanEstimator<{ty}, NQ, NV, NU, NF, NX>;\n")
    s.append(f"/// The Kalman filter's fixed-lag smoother for `{name}` (std only).\n#[cfg(feature = \"std\")]\n"
             f"pub type FixedLagSmoother = crate::FixedLagSmoother<{ty}, NQ, NV, NU, NF, NX>;\n")
    return "".join(s)


FEATURES_BEGIN = "# @generated by make codegen from codegen/models/*.toml: begin\n"
FEATURES_END = "# @generated: end\n"


def cargo_features(cargo_toml: str, models: list[str]) -> str:
    """estimator/Cargo.toml with its block of per-model features rewritten:
    `all-models` and one `model-<name>` per model (the build script compiles
    the C of the enabled ones and writes the registry of models)."""
    begin, end = cargo_toml.find(FEATURES_BEGIN), cargo_toml.find(FEATURES_END)
    if begin < 0 or end < begin:
        raise ValueError(f"no block between {FEATURES_BEGIN.strip()!r} and {FEATURES_END.strip()!r} for the model features")
    names = sorted(models)
    block = ["all-models = [" + ", ".join(_str(f"model-{n}") for n in names) + "]\n"]
    block += [f"model-{n} = []\n" for n in names]
    return cargo_toml[:begin + len(FEATURES_BEGIN)] + "".join(block) + cargo_toml[end:]
