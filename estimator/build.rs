//! Compiles the committed generated C (generated/<model>/) and writes the
//! Rust side of every model from its manifest.
//!
//! Boring on purpose: check that each expected file exists and agrees with
//! its manifest, compile all C with one `cc::Build`, emit one module per
//! model, and print one `rerun-if-changed` per input. Python is never needed.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::{env, fs};

use serde_json::Value;

include!("src/spec.rs");

/// C flags, and why: portable code for flight computers first. No
/// -march/-mtune (the binary must run on any CPU of the target), no
/// -ffast-math (NaN and infinity must keep their IEEE meaning: the Rust side
/// checks results for them, and results stay reproducible).
/// * -fno-math-errno: sin, cos and sqrt need not set errno, which nothing
///   reads; sqrt becomes one instruction.
/// * -fno-thread-jumps: CasADi guards every input read with a null test;
///   jump threading duplicates the code along those tests and splits each
///   sin(x) from its cos(x), so gcc can no longer merge them into one
///   sincos call. Without threading all five pairs of planar4 merge
///   (measured: dynamic estimate 99 -> 95 ns, static 68 -> 64 ns, gcc 12).
const C_FLAGS: &[&str] = &["-fno-math-errno", "-fno-thread-jumps"];
/// The generated code always has these: unused work-array arguments and
/// parameters a term does not depend on.
const C_WARNINGS: &[&str] = &["-Wall", "-Wno-unused-parameter", "-Wno-unused-variable"];
/// The generated C is optimised even in debug builds: it is straight-line
/// arithmetic that compiles in seconds, and the simulator calls it millions
/// of times.
const C_OPT_LEVEL: u32 = 2;

fn fail(message: String) -> ! {
    eprintln!("error: {message}");
    panic!("{message}");
}

struct ModelFiles {
    name: String,
    dir: PathBuf,
    manifest: Value,
}

fn main() {
    let manifest_dir = PathBuf::from(env::var("CARGO_MANIFEST_DIR").unwrap());
    println!("cargo:rerun-if-env-changed=AM_GENERATED_DIR");
    let generated =
        env::var_os("AM_GENERATED_DIR").map(PathBuf::from).unwrap_or_else(|| manifest_dir.join("../generated"));
    println!("cargo:rerun-if-changed={}", generated.display());

    let models = discover(&generated);
    let mut build = cc::Build::new();
    build.opt_level(C_OPT_LEVEL).warnings(false);
    for flag in C_FLAGS.iter().chain(C_WARNINGS) {
        build.flag_if_supported(flag);
    }
    let mut rust = String::new();
    let mut names = Vec::new();
    for model in &models {
        let c = model.dir.join(format!("{}.c", model.name));
        let h = model.dir.join(format!("{}.h", model.name));
        let m = model.dir.join("manifest.json");
        for f in [&c, &h, &m] {
            println!("cargo:rerun-if-changed={}", f.display());
        }
        check_consistent(model, &[&c, &h]);
        build.file(&c).include(&model.dir);
        rust.push_str(&model_module(model));
        names.push(model.name.clone());
    }
    build.compile("am_generated");
    let out_dir = PathBuf::from(env::var("OUT_DIR").unwrap());
    println!("cargo:rustc-env=AM_GENERATED_ARCHIVE={}", out_dir.join("libam_generated.a").display());
    rust.push_str(&registry(&models));
    write_if_changed(&out_dir.join("models.rs"), &rust);
}

fn discover(generated: &Path) -> Vec<ModelFiles> {
    let entries = fs::read_dir(generated)
        .unwrap_or_else(|e| fail(format!("{} cannot be read ({e}): run make codegen", generated.display())));
    let mut dirs: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_dir() && !p.file_name().unwrap().to_string_lossy().starts_with('.'))
        .collect();
    dirs.sort();
    if dirs.is_empty() {
        fail(format!("{} holds no generated model: run make codegen", generated.display()));
    }
    dirs.into_iter()
        .map(|dir| {
            let name = dir.file_name().unwrap().to_string_lossy().into_owned();
            let path = dir.join("manifest.json");
            let text = fs::read_to_string(&path)
                .unwrap_or_else(|_| fail(format!("{} is missing: run make codegen", path.display())));
            let manifest: Value = serde_json::from_str(&text)
                .unwrap_or_else(|e| fail(format!("{} is not valid JSON ({e}): run make codegen", path.display())));
            if manifest["model"].as_str() != Some(name.as_str()) {
                fail(format!(
                    "{} describes model {:?}, not {name:?}: run make codegen",
                    path.display(),
                    manifest["model"]
                ));
            }
            ModelFiles { name, dir, manifest }
        })
        .collect()
}

/// Every file of a model carries the same input hashes in its banner; a
/// mismatch means an interrupted or partial regeneration.
fn check_consistent(model: &ModelFiles, sources: &[&Path]) {
    let sha = model.manifest["geometry"]["sha256"].as_str().unwrap_or("?");
    let codegen = model.manifest["codegen_sha256"].as_str().unwrap_or("?");
    for path in sources {
        let text = fs::read_to_string(path)
            .unwrap_or_else(|_| fail(format!("{} is missing: run make codegen", path.display())));
        let head: String = text.lines().take(6).collect::<Vec<_>>().join("\n");
        if !head.contains("@generated") || !head.contains(sha) || !head.contains(codegen) {
            fail(format!(
                "{} does not match {}/manifest.json (different generator inputs): run make codegen",
                path.display(),
                model.dir.display()
            ));
        }
    }
}

fn dim(model: &ModelFiles, key: &str) -> usize {
    model.manifest["dimensions"][key]
        .as_u64()
        .unwrap_or_else(|| fail(format!("{}: dimensions.{key} missing", model.name))) as usize
}

fn size_of(model: &ModelFiles, size: Size) -> Option<usize> {
    match size {
        Size::Nq => Some(dim(model, "nq")),
        Size::Nu => Some(dim(model, "nu")),
        Size::Nf => Some(dim(model, "nf")),
        Size::Np => Some(dim(model, "np")),
        Size::One => Some(1),
        Size::Two => Some(2),
        Size::Any => None,
    }
}

/// Check one manifest function against its expected signature; returns the
/// (input sizes, output sizes) in elements.
fn check_signature(model: &ModelFiles, entry: &Value, sig: &Signature) -> (Vec<usize>, Vec<usize>) {
    let where_ = format!("{}/manifest.json, function {}", model.dir.display(), sig.name);
    let side = |key: &str, expected: &[(&str, Size, Size)]| -> Vec<usize> {
        let got = entry[key].as_array().unwrap_or_else(|| fail(format!("{where_}: no {key}")));
        if got.len() != expected.len() {
            fail(format!(
                "{where_}: {} {key}, the Rust side expects {}: update estimator/src/spec.rs or run make codegen",
                got.len(),
                expected.len()
            ));
        }
        got.iter()
            .zip(expected)
            .map(|(io, (name, rows, cols))| {
                let (r, c) = (io["rows"].as_u64().unwrap() as usize, io["cols"].as_u64().unwrap() as usize);
                if io["name"].as_str() != Some(name) {
                    fail(format!("{where_}: {key} {:?} where the Rust side expects {name:?}", io["name"]));
                }
                for (axis, want, have) in [("rows", *rows, r), ("cols", *cols, c)] {
                    if let Some(want) = size_of(model, want) {
                        if want != have {
                            fail(format!("{where_}: {key} {name} has {have} {axis}, expected {want}"));
                        }
                    }
                }
                r * c
            })
            .collect()
    };
    let inputs = side("inputs", sig.inputs);
    let outputs = side("outputs", sig.outputs);
    for (key, max) in [("sz_arg", MAX_ARGS), ("sz_res", MAX_RESULTS)] {
        if entry[key].as_u64().unwrap() as usize > max {
            fail(format!("{where_}: {key} exceeds the crate's limit {max} (estimator/src/spec.rs)"));
        }
    }
    (inputs, outputs)
}

fn type_name(model: &str) -> String {
    model
        .split('_')
        .map(|w| {
            let mut c = w.chars();
            c.next().map(|f| f.to_ascii_uppercase().to_string() + c.as_str()).unwrap_or_default()
        })
        .collect()
}

fn rust_str(s: &str) -> String {
    format!("{s:?}")
}

fn rust_f64(v: &Value) -> String {
    let x = v.as_f64().unwrap_or_else(|| fail(format!("expected a number, got {v}")));
    format!("{x:?}_f64")
}

fn model_module(model: &ModelFiles) -> String {
    let m = &model.manifest;
    let name = &model.name;
    let ty = type_name(name);
    let (nq, nu, nf, np) = (dim(model, "nq"), dim(model, "nu"), dim(model, "nf"), dim(model, "np"));
    let functions: BTreeMap<&str, &Value> =
        m["functions"].as_array().unwrap().iter().map(|f| (f["name"].as_str().unwrap(), f)).collect();
    let params = m["parameters"].as_array().unwrap();
    if params.len() != np {
        fail(format!("{name}: {} parameters listed, dimensions.np = {np}", params.len()));
    }
    let strings = |key: &str| -> Vec<String> {
        m[key].as_array().unwrap().iter().map(|v| rust_str(v.as_str().unwrap())).collect()
    };

    let mut s = String::new();
    let description = m["description"].as_str().unwrap_or("");
    let geometry = m["geometry"]["file"].as_str().unwrap_or("?");
    writeln!(s, "/// Model `{name}`: {description}.").unwrap();
    writeln!(s, "///").unwrap();
    writeln!(s, "/// Generated by build.rs from `generated/{name}/manifest.json` (geometry `{geometry}`).").unwrap();
    writeln!(s, "pub mod {name} {{").unwrap();
    writeln!(s, "    use crate::generated::{{CasadiEval, CasadiFunction, CasadiWorkSizes, WorkArrays}};").unwrap();
    writeln!(s, "    use crate::{{Constraint, GeneratedModel, InputKind, InputSpec, ParameterSpec, Parameters}};\n")
        .unwrap();
    writeln!(s, "    /// Generalised coordinates (dim of q and qd).\n    pub const NQ: usize = {nq};").unwrap();
    writeln!(s, "    /// Inputs: rotor thrusts, then tendon tensions.\n    pub const NU: usize = {nu};").unwrap();
    writeln!(s, "    /// End-effector force components.\n    pub const NF: usize = {nf};").unwrap();
    writeln!(s, "    /// Runtime parameters.\n    pub const NP: usize = {np};\n").unwrap();

    // extern declarations
    writeln!(s, "    extern \"C\" {{").unwrap();
    for id in FunctionId::ALL {
        let sig = id.signature();
        let entry = functions
            .get(sig.name)
            .unwrap_or_else(|| fail(format!("{name}/manifest.json: function {} missing: run make codegen", sig.name)));
        let symbol = entry["symbol"].as_str().unwrap();
        writeln!(s, "        fn {symbol}(arg: *const *const f64, res: *const *mut f64, iw: *mut i64, w: *mut f64, mem: core::ffi::c_int) -> core::ffi::c_int;").unwrap();
        writeln!(s, "        fn {symbol}_work(sz_arg: *mut i64, sz_res: *mut i64, sz_iw: *mut i64, sz_w: *mut i64) -> core::ffi::c_int;").unwrap();
    }
    writeln!(s, "    }}\n").unwrap();

    // function table
    writeln!(s, "    // A const, not a static: every use site sees the table's contents, so the").unwrap();
    writeln!(s, "    // length checks of CasadiFunction::call fold away for typed callers.").unwrap();
    writeln!(s, "    const FUNCTIONS: [CasadiFunction; {}] = [", FunctionId::ALL.len()).unwrap();
    for id in FunctionId::ALL {
        let sig = id.signature();
        let entry = functions[sig.name];
        let (ins, outs) = check_signature(model, entry, sig);
        let symbol = entry["symbol"].as_str().unwrap();
        writeln!(
            s,
            "        CasadiFunction {{ name: {:?}, symbol: {:?}, eval: {symbol} as CasadiEval, work_sizes: {symbol}_work as CasadiWorkSizes, input_sizes: &{ins:?}, output_sizes: &{outs:?}, sz_arg: {}, sz_res: {}, sz_iw: {}, sz_w: {} }},",
            sig.name, symbol, entry["sz_arg"], entry["sz_res"], entry["sz_iw"], entry["sz_w"]
        )
        .unwrap();
    }
    writeln!(s, "    ];\n").unwrap();

    // parameters
    writeln!(s, "    /// Runtime parameters of `{name}`, defaults from its geometry file; field order is the order of the parameter vector `p`.").unwrap();
    writeln!(s, "    #[repr(C)]\n    #[derive(Clone, Copy, Debug, PartialEq)]\n    pub struct Params {{").unwrap();
    for p in params {
        writeln!(
            s,
            "        /// {} [{}] ({}).",
            p["description"].as_str().unwrap(),
            p["unit"].as_str().unwrap(),
            p["constraint"].as_str().unwrap()
        )
        .unwrap();
        writeln!(s, "        pub {}: f64,", p["name"].as_str().unwrap()).unwrap();
    }
    writeln!(s, "    }}\n").unwrap();
    writeln!(s, "    impl Default for Params {{\n        fn default() -> Self {{\n            Self {{").unwrap();
    for p in params {
        writeln!(s, "                {}: {},", p["name"].as_str().unwrap(), rust_f64(&p["default"])).unwrap();
    }
    writeln!(s, "            }}\n        }}\n    }}\n").unwrap();
    writeln!(s, "    static PARAMETER_SPECS: [ParameterSpec; {np}] = [").unwrap();
    for p in params {
        let constraint = match p["constraint"].as_str().unwrap() {
            "positive" => "Positive",
            "nonnegative" => "NonNegative",
            "finite" => "Finite",
            other => fail(format!("{name}: unknown parameter constraint {other:?}")),
        };
        writeln!(s, "        ParameterSpec {{ name: {:?}, default: {}, constraint: Constraint::{constraint}, unit: {:?}, description: {:?} }},",
            p["name"].as_str().unwrap(), rust_f64(&p["default"]), p["unit"].as_str().unwrap(), p["description"].as_str().unwrap()).unwrap();
    }
    writeln!(s, "    ];\n").unwrap();
    writeln!(s, "    // SAFETY: Params is #[repr(C)] with exactly NP f64 fields and no padding.").unwrap();
    writeln!(s, "    const _: () = assert!(core::mem::size_of::<Params>() == NP * core::mem::size_of::<f64>());")
        .unwrap();
    writeln!(s, "    impl Parameters for Params {{").unwrap();
    writeln!(s, "        fn specs() -> &'static [ParameterSpec] {{ &PARAMETER_SPECS }}").unwrap();
    writeln!(s, "        fn as_slice(&self) -> &[f64] {{ unsafe {{ core::slice::from_raw_parts(self as *const Self as *const f64, NP) }} }}").unwrap();
    writeln!(s, "        fn as_mut_slice(&mut self) -> &mut [f64] {{ unsafe {{ core::slice::from_raw_parts_mut(self as *mut Self as *mut f64, NP) }} }}").unwrap();
    writeln!(s, "    }}\n").unwrap();

    // work arrays
    let sz_iw = m["work"]["sz_iw"].as_u64().unwrap();
    let sz_w = m["work"]["sz_w"].as_u64().unwrap();
    writeln!(s, "    /// CasADi work arrays, sized from the manifest (largest `sz_iw`, `sz_w` of any function).")
        .unwrap();
    writeln!(s, "    #[derive(Clone, Debug)]\n    pub struct Work {{\n        iw: [i64; {sz_iw}],\n        w: [f64; {sz_w}],\n    }}").unwrap();
    writeln!(s, "    impl Default for Work {{\n        fn default() -> Self {{ Self {{ iw: [0; {sz_iw}], w: [0.0; {sz_w}] }} }}\n    }}").unwrap();
    writeln!(s, "    impl WorkArrays for Work {{\n        fn arrays(&mut self) -> (&mut [i64], &mut [f64]) {{ (&mut self.iw, &mut self.w) }}\n    }}\n").unwrap();

    // inputs
    let inputs: Vec<String> = m["inputs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|i| {
            let kind = match i["kind"].as_str().unwrap() {
                "thrust" => "Thrust",
                "tension" => "Tension",
                other => fail(format!("{name}: unknown input kind {other:?}")),
            };
            let max = if i["max"].is_null() { "f64::INFINITY".to_string() } else { rust_f64(&i["max"]) };
            format!(
                "InputSpec {{ name: {:?}, kind: InputKind::{kind}, min: {}, max: {max} }}",
                i["name"].as_str().unwrap(),
                rust_f64(&i["min"])
            )
        })
        .collect();

    writeln!(s, "    /// The model type: implements [`GeneratedModel`] with its dimensions.").unwrap();
    writeln!(s, "    #[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]\n    pub struct {ty};\n").unwrap();
    writeln!(s, "    impl {ty} {{\n        pub const NQ: usize = NQ;\n        pub const NU: usize = NU;\n        pub const NF: usize = NF;\n        pub const NP: usize = NP;\n    }}\n").unwrap();
    writeln!(s, "    impl GeneratedModel<{nq}, {nu}, {nf}> for {ty} {{").unwrap();
    writeln!(s, "        const NAME: &'static str = {};", rust_str(name)).unwrap();
    writeln!(s, "        const DESCRIPTION: &'static str = {};", rust_str(description)).unwrap();
    writeln!(
        s,
        "        const CASADI_VERSION: &'static str = {};",
        rust_str(m["generator"]["casadi"].as_str().unwrap())
    )
    .unwrap();
    writeln!(
        s,
        "        const GEOMETRY_SHA256: &'static str = {};",
        rust_str(m["geometry"]["sha256"].as_str().unwrap())
    )
    .unwrap();
    writeln!(s, "        const COORDINATES: [&'static str; {nq}] = [{}];", strings("coordinates").join(", ")).unwrap();
    writeln!(s, "        const BASE_COORDINATES: usize = {};", dim(model, "base_coordinates")).unwrap();
    writeln!(s, "        const INPUTS: [InputSpec; {nu}] = [{}];", inputs.join(", ")).unwrap();
    writeln!(s, "        const FORCE_AXES: [&'static str; {nf}] = [{}];", strings("force_axes").join(", ")).unwrap();
    writeln!(s, "        type Params = Params;\n        type Work = Work;").unwrap();
    writeln!(s, "        const FUNCTIONS: &'static [CasadiFunction; {}] = &FUNCTIONS;", FunctionId::ALL.len()).unwrap();
    writeln!(s, "    }}\n").unwrap();
    writeln!(
        s,
        "    /// Validated parameters of `{name}`.\n    pub type Model = crate::Model<{ty}, {nq}, {nu}, {nf}>;"
    )
    .unwrap();
    writeln!(s, "    /// Preallocated work arrays for `{name}`.\n    pub type Workspace = crate::Workspace<{ty}, {nq}, {nu}, {nf}>;").unwrap();
    writeln!(s, "    /// The paper's dynamic estimate from sampled states, for `{name}`.\n    pub type DynamicEstimator = crate::DynamicEstimator<{ty}, {nq}, {nu}, {nf}>;").unwrap();
    writeln!(s, "}}\n").unwrap();
    s
}

/// `MODEL_NAMES` and two macros that let code written once for any model
/// run for every generated model.
fn registry(models: &[ModelFiles]) -> String {
    let mut s = String::new();
    let names: Vec<String> = models.iter().map(|m| rust_str(&m.name)).collect();
    writeln!(s, "/// Every model generated into `generated/`, in alphabetical order.").unwrap();
    writeln!(s, "pub const MODEL_NAMES: [&str; {}] = [{}];\n", models.len(), names.join(", ")).unwrap();
    let path = |m: &ModelFiles| {
        format!("$crate::{}::{}, {}, {}, {}", m.name, type_name(&m.name), dim(m, "nq"), dim(m, "nu"), dim(m, "nf"))
    };
    writeln!(s, "/// Invokes `$callback!(args..., name, Type, NQ, NU, NF)` once per generated model.").unwrap();
    writeln!(s, "#[macro_export]\nmacro_rules! for_each_model {{\n    ($callback:ident $(, $arg:tt)*) => {{").unwrap();
    for m in models {
        writeln!(s, "        $callback!($($arg,)* {}, {});", m.name, path(m)).unwrap();
    }
    writeln!(s, "    }};\n}}\n").unwrap();
    writeln!(s, "/// Calls the generic function `$f::<Type, NQ, NU, NF>(args)` for the model named by `$name`;")
        .unwrap();
    writeln!(s, "/// evaluates to `Some(result)`, or `None` for an unknown name.").unwrap();
    writeln!(s, "#[macro_export]\nmacro_rules! with_model {{\n    ($name:expr, $f:ident ( $($arg:expr),* $(,)? )) => {{\n        match $name {{").unwrap();
    for m in models {
        writeln!(s, "            {:?} => Some($f::<{}>($($arg),*)),", m.name, path(m)).unwrap();
    }
    writeln!(s, "            _ => None,\n        }}\n    }};\n}}").unwrap();
    s
}

fn write_if_changed(path: &Path, content: &str) {
    if fs::read_to_string(path).ok().as_deref() != Some(content) {
        fs::write(path, content).unwrap_or_else(|e| fail(format!("cannot write {}: {e}", path.display())));
    }
}
