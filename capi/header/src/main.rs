//! `am-header`: writes `capi/include/am.h`, the C ABI's header, from the
//! same table the library defines its functions from (`capi/src/functions.rs`),
//! the status list and the methods of the estimator crate, and the models'
//! manifests in `generated/`. `make codegen` runs it after the code
//! generator; `make check-generated` runs it with `--check`, which fails
//! with a diff and the fix when the committed header is stale.
//!
//! It needs no generated C: the estimator crate is built with no model.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use estimator::{timing::SHORT_INTERVAL_FACTOR, Status, QUATERNION_TOLERANCE};
use serde_json::Value;

#[macro_use]
#[path = "../../src/functions.rs"]
mod functions;
#[path = "../../src/methods.rs"]
mod methods;
#[path = "../../src/storage.rs"]
#[allow(dead_code)]
mod storage;

/// The command that regenerates the header.
const REGENERATE: &str = "make codegen";

/// One row of the function table, as C sees it.
struct Function {
    name: &'static str,
    doc: &'static str,
    ret: &'static str,
    params: &'static str,
}

macro_rules! collect_model_function {
    ($out:ident; doc: $doc:literal, c: ($ret:literal, $params:literal), fn $name:ident($($arg:ident: $t:ty),*) -> $r:ty;) => {
        $out.push(Function { name: stringify!($name), doc: $doc, ret: $ret, params: $params });
    };
}

#[allow(clippy::vec_init_then_push)] // one push per row of the table
fn model_functions() -> Vec<Function> {
    let mut out = Vec::new();
    am_model_functions!(collect_model_function!(out;));
    out
}

#[allow(clippy::vec_init_then_push)] // one push per row of the table
fn global_functions() -> Vec<Function> {
    let mut out = Vec::new();
    am_global_functions!(collect_model_function!(out;));
    out
}

/// What the header needs of one model's manifest.
struct ModelInfo {
    name: String,
    description: String,
    dims: [usize; 5],
    coordinates: Vec<String>,
    velocities: Vec<String>,
    thrusts: Vec<String>,
    tensions: Vec<String>,
    force_axes: Vec<String>,
    /// The largest work-array set of its generated functions [elements].
    work: usize,
}

fn strings(v: &Value, key: &str) -> Result<Vec<String>, String> {
    v[key]
        .as_array()
        .ok_or(format!("no list {key:?}"))?
        .iter()
        .map(|s| s.as_str().map(str::to_string).ok_or(format!("{key:?} holds a non-string")))
        .collect()
}

fn read_model(manifest: &Path) -> Result<ModelInfo, String> {
    let text = std::fs::read_to_string(manifest).map_err(|e| format!("{}: {e}", manifest.display()))?;
    let m: Value = serde_json::from_str(&text).map_err(|e| format!("{}: {e}", manifest.display()))?;
    let dim = |key: &str| {
        m["dimensions"][key].as_u64().map(|n| n as usize).ok_or(format!("{}: no dimensions.{key}", manifest.display()))
    };
    let inputs = m["inputs"].as_array().ok_or(format!("{}: no inputs", manifest.display()))?;
    let of_kind = |kind: &str| -> Vec<String> {
        inputs.iter().filter(|i| i["kind"] == kind).filter_map(|i| i["name"].as_str().map(str::to_string)).collect()
    };
    let work = m["work"]
        .as_object()
        .ok_or(format!("{}: no work", manifest.display()))?
        .values()
        .map(|g| g["sz_iw"].as_u64().unwrap_or(0) + g["sz_w"].as_u64().unwrap_or(0))
        .max()
        .unwrap_or(0) as usize;
    let with_path = |e: String| format!("{}: {e}", manifest.display());
    Ok(ModelInfo {
        name: m["model"].as_str().ok_or(format!("{}: no model", manifest.display()))?.to_string(),
        description: m["description"].as_str().unwrap_or("").to_string(),
        dims: [dim("nq")?, dim("nv")?, dim("nu")?, dim("nf")?, dim("np")?],
        coordinates: strings(&m, "coordinates").map_err(with_path)?,
        velocities: strings(&m, "velocities").map_err(with_path)?,
        thrusts: of_kind("thrust"),
        tensions: of_kind("tension"),
        force_axes: strings(&m, "force_axes").map_err(with_path)?,
        work,
    })
}

/// Every model in `generated/` (a directory with a manifest), by name.
fn models(generated: &Path) -> Result<Vec<ModelInfo>, String> {
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(generated)
        .map_err(|e| format!("{}: {e}", generated.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join("manifest.json").is_file())
        .collect();
    dirs.sort();
    dirs.iter().map(|d| read_model(&d.join("manifest.json"))).collect()
}

/// A C comment of `text`'s lines, with `indent` before each.
fn comment(text: &str, indent: &str) -> String {
    let lines: Vec<&str> = text.lines().collect();
    let mut s = String::new();
    for (i, line) in lines.iter().enumerate() {
        let lead = if i == 0 { "/* " } else { " * " };
        let end = if i + 1 == lines.len() { " */" } else { "" };
        let _ = writeln!(s, "{indent}{lead}{line}{end}");
    }
    s
}

/// `ret name(params);`, its parameters wrapped under the parenthesis past 110 columns.
fn declaration(ret: &str, name: &str, params: &str) -> String {
    let head = if ret.ends_with('*') { format!("{ret}{name}(") } else { format!("{ret} {name}(") };
    let mut lines = vec![head.clone()];
    for (i, p) in params.split(", ").enumerate() {
        let piece = if i == 0 { p.to_string() } else { format!(", {p}") };
        let last = lines.last_mut().expect("one line at least");
        if last.len() + piece.len() > 110 && i > 0 {
            last.push(',');
            lines.push(format!("{}{}", " ".repeat(head.len()), p));
        } else {
            last.push_str(&piece);
        }
    }
    lines.join("\n") + ");\n"
}

fn substitute(text: &str, m: &ModelInfo) -> String {
    text.replace("{m}", &m.name)
        .replace("{M}", &m.name.to_uppercase())
        .replace("{e}", &format!("am_{}_estimator", m.name))
}

fn preamble() -> String {
    let mut s = String::new();
    s.push_str(include_str!("preamble.h"));
    let _ = writeln!(s, "/* Input limits the estimators apply. */");
    let _ = writeln!(
        s,
        "#define AM_QUATERNION_TOLERANCE {QUATERNION_TOLERANCE:e} /* a quaternion's norm may be off 1 by this much */"
    );
    let _ = writeln!(
        s,
        "#define AM_SHORT_INTERVAL_FACTOR {SHORT_INTERVAL_FACTOR} /* intervals under 1/this of the recent median are skipped */\n"
    );
    let _ = writeln!(s, "/* Result of every fallible call. Values are stable; new ones are appended. */");
    let _ = writeln!(s, "typedef enum am_status {{");
    for (i, status) in Status::ALL.iter().enumerate() {
        let sep = if i + 1 == Status::ALL.len() { "" } else { "," };
        let message = status.message().to_str().unwrap_or("");
        let _ = writeln!(s, "    {} = {}{sep} /* {message} */", status.c_name(), *status as i32);
    }
    let _ = writeln!(s, "}} am_status;\n");
    for f in global_functions() {
        s.push_str(&comment(f.doc, ""));
        s.push_str(&declaration(f.ret, &format!("am_{}", f.name), f.params));
    }
    let _ = writeln!(s, "\n/* Estimation methods. Values are stable; new methods are appended, never renumbered. */");
    let _ = writeln!(s, "typedef enum am_method {{");
    for (i, (method, what)) in methods::METHODS.iter().enumerate() {
        let sep = if i + 1 == methods::METHODS.len() { "" } else { "," };
        let _ = writeln!(s, "    {} = {i}{sep} /* {what} */", methods::c_name(*method));
    }
    let _ = writeln!(s, "}} am_method;");
    s
}

fn model_section(m: &ModelInfo) -> String {
    let [nq, nv, nu, nf, np] = m.dims;
    let upper = m.name.to_uppercase();
    let e = format!("am_{}_estimator", m.name);
    let mut s = String::new();
    let w = &mut s;
    let _ = writeln!(w, "\n/* ---------------------------------------------------------------------------");
    let _ = writeln!(w, " * Model {}: {}.", m.name, m.description.trim_end_matches('.'));
    let _ = writeln!(w, " * q  ({nq}): {}", m.coordinates.join(", "));
    let _ = writeln!(w, " * v  ({nv}): {}", m.velocities.join(", "));
    let _ =
        writeln!(w, " * u  ({nu}): thrusts {} [N]; tensions {} [N, >= 0]", m.thrusts.join(", "), m.tensions.join(", "));
    let _ = writeln!(w, " * force ({nf}): {} [N], world frame", m.force_axes.join(", "));
    let _ = writeln!(w, " * parameters ({np}): see am_{}_parameter_name; defaults from the geometry file", m.name);
    let _ = writeln!(w, " * ------------------------------------------------------------------------- */");
    for (key, value) in [("NQ", nq), ("NV", nv), ("NU", nu), ("NF", nf), ("NP", np)] {
        let _ = writeln!(w, "#define AM_{upper}_{key} {value}");
    }
    let size = storage::estimator_storage_bound(nq, nv, nu, nf, np, m.work);
    let _ = writeln!(
        w,
        "/* Static storage for am_{}_estimator_init: bytes (at least am_{}_estimator_size()) and",
        m.name, m.name
    );
    let _ = writeln!(w, " * alignment (at least am_{}_estimator_align()), e.g.", m.name);
    let _ = writeln!(
        w,
        " * static _Alignas(AM_{upper}_ESTIMATOR_ALIGN) unsigned char storage[AM_{upper}_ESTIMATOR_SIZE]; */"
    );
    let _ = writeln!(w, "#define AM_{upper}_ESTIMATOR_SIZE {size}");
    let _ = writeln!(w, "#define AM_{upper}_ESTIMATOR_ALIGN {}\n", storage::ESTIMATOR_ALIGN);
    let _ = writeln!(w, "/* An estimator of model {}; opaque. */", m.name);
    let _ = writeln!(w, "typedef struct {e} {e};");
    for f in model_functions() {
        let _ = writeln!(w);
        w.push_str(&comment(&substitute(f.doc, m), ""));
        w.push_str(&declaration(f.ret, &format!("am_{}_{}", m.name, f.name), &substitute(f.params, m)));
    }
    s
}

/// The whole header for the models in `generated`.
fn header(generated: &Path) -> Result<String, String> {
    let mut s = preamble();
    for m in models(generated)? {
        s.push_str(&model_section(&m));
    }
    s.push_str("\n#ifdef __cplusplus\n} /* extern \"C\" */\n#endif\n\n#endif /* AM_H */\n");
    Ok(s)
}

fn run() -> Result<bool, String> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let target = root.join("capi/include/am.h");
    let expected = header(&root.join("generated"))?;
    let committed = std::fs::read_to_string(&target).unwrap_or_default();
    let check = std::env::args().any(|a| a == "--check");
    if committed == expected {
        println!("capi/include/am.h is {}", if check { "fresh" } else { "up to date" });
        return Ok(true);
    }
    if check {
        let first = committed
            .lines()
            .zip(expected.lines())
            .enumerate()
            .find(|(_, (a, b))| a != b)
            .map(|(i, (a, b))| format!("line {}:\n  committed:   {a}\n  regenerated: {b}", i + 1))
            .unwrap_or_else(|| "the files differ in length".to_string());
        println!("capi/include/am.h is stale ({first}).\nFix: {REGENERATE}, then commit capi/include/am.h");
        return Ok(false);
    }
    // Written whole or not at all: a temporary file beside it, then a rename.
    let tmp = target.with_extension("h.tmp");
    std::fs::write(&tmp, &expected).map_err(|e| format!("{}: {e}", tmp.display()))?;
    std::fs::rename(&tmp, &target).map_err(|e| format!("{}: {e}", target.display()))?;
    println!("updated capi/include/am.h");
    Ok(true)
}

fn main() -> ExitCode {
    match run() {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::FAILURE,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
