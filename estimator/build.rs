//! Compiles the committed generated C of the models this build enables
//! (cargo features `model-<name>`, all by default) and writes the model
//! registry (`$OUT_DIR/models.rs`: a module per model, `MODEL_NAMES`,
//! `for_each_model!`, `with_model!`) for exactly those models.
//!
//! Boring on purpose: check that every expected file exists, that the
//! files of a model come from one run of the generator and that every
//! model has its feature, compile all C with one `cc::Build` (or take the
//! objects of an identical earlier compile from the shared cache, see
//! `object_cache`), and print one `rerun-if-changed` per input. Python is
//! never needed. A missing or inconsistent file is reported with the fix
//! (`make codegen`) and fails the build without a panic.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::{env, fs, process};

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
/// * -fno-tree-pre -fno-code-hoisting: partial redundancy elimination has
///   nothing left to find in CasADi's output (it is common-subexpression
///   eliminated already) and is superlinear in a function's size: it took
///   53 of gcc's 79 s on spatial4's 2.2 MB, most of it in the Kalman
///   filter's 45,660-instruction model. Without the pass: 16-27 s. Cost at
///   run time, by callgrind: 0.4 % more instructions over a probe of the
///   Kalman, observer and dynamic updates (planar4 observer +2.8 %,
///   dynamic estimate +2.0 %, spatial4 filter model -0.3 %).
const C_FLAGS: &[&str] = &["-fno-math-errno", "-fno-thread-jumps", "-fno-tree-pre", "-fno-code-hoisting"];
/// The generated code always has these: unused work-array arguments and
/// parameters a term does not depend on.
const C_WARNINGS: &[&str] = &["-Wall", "-Wno-unused-parameter", "-Wno-unused-variable"];
/// The generated C is optimised even in debug builds: it is straight-line
/// arithmetic, and the simulator calls it millions of times.
const C_OPT_LEVEL: u32 = 2;
const FIX: &str = "run `make codegen` (it regenerates generated/ from codegen/models/*.toml)";

fn fail(message: String) -> ! {
    println!("cargo:warning={message}");
    eprintln!("error: {message}");
    process::exit(1);
}

/// One model of generated/, as the registry needs it.
struct ModelEntry {
    name: String,
    dir: PathBuf,
    /// `[NQ, NV, NU, NF]`, read from the generated Rust data.
    dims: [usize; 4],
    description: String,
}

fn main() {
    let manifest_dir = PathBuf::from(env::var_os("CARGO_MANIFEST_DIR").unwrap_or_default());
    println!("cargo:rerun-if-env-changed=AM_GENERATED_DIR");
    let generated =
        env::var_os("AM_GENERATED_DIR").map(PathBuf::from).unwrap_or_else(|| manifest_dir.join("../generated"));
    let generated = generated
        .canonicalize()
        .unwrap_or_else(|e| fail(format!("{} cannot be read ({e}): {FIX}", generated.display())));
    println!("cargo:rerun-if-changed={}", generated.display());
    let cargo_toml = manifest_dir.join("Cargo.toml");
    println!("cargo:rerun-if-changed={}", cargo_toml.display());
    let features = read(&cargo_toml);

    let mut enabled = Vec::new();
    for (name, dir) in discover(&generated) {
        let feature = format!("model-{name}");
        let declared = features.lines().any(|l| l.trim_start().starts_with(&format!("{feature} = ")));
        let wanted = if declared {
            env::var_os(format!("CARGO_FEATURE_MODEL_{}", name.to_uppercase())).is_some()
        } else {
            // A model generated outside `make codegen`'s feature block (a
            // scratch AM_GENERATED_DIR): it comes with every model.
            println!("cargo:warning={} declares no feature {feature}: {FIX}", cargo_toml.display());
            env::var_os("CARGO_FEATURE_ALL_MODELS").is_some()
        };
        if !wanted {
            continue;
        }
        let files = ["c", "h", "rs"].map(|ext| dir.join(format!("{name}.{ext}")));
        let manifest = dir.join("manifest.json");
        let expected = generator_inputs(&manifest);
        for f in files.iter().chain([&manifest]) {
            println!("cargo:rerun-if-changed={}", f.display());
            if generator_inputs(f) != expected {
                fail(format!(
                    "{} and {} come from different runs of the generator: {FIX}",
                    f.display(),
                    manifest.display()
                ));
            }
        }
        let rust = read(&files[2]);
        let dim = |key: &str| -> usize {
            let prefix = format!("pub const {key}: usize = ");
            rust.lines()
                .find_map(|l| l.strip_prefix(&prefix)?.strip_suffix(';')?.parse().ok())
                .unwrap_or_else(|| fail(format!("{} does not define {key}: {FIX}", files[2].display())))
        };
        let description = rust
            .lines()
            .find_map(|l| l.trim().strip_prefix("const DESCRIPTION: &'static str = ")?.strip_suffix(';'))
            .unwrap_or("\"\"")
            .to_string();
        enabled.push(ModelEntry { dims: [dim("NQ"), dim("NV"), dim("NU"), dim("NF")], name, dir, description });
    }
    for (key, _) in env::vars() {
        if let Some(model) = key.strip_prefix("CARGO_FEATURE_MODEL_") {
            let model = model.to_lowercase();
            if !enabled.iter().any(|m| m.name == model) {
                fail(format!("feature model-{model} is enabled, but generated/{model}/ is missing: {FIX}"));
            }
        }
    }

    let out_dir = PathBuf::from(env::var_os("OUT_DIR").unwrap_or_default());
    if !enabled.is_empty() {
        let objects = object_cache::objects(&enabled, &out_dir);
        let mut archive = cc::Build::new();
        for object in &objects {
            archive.object(object);
        }
        archive.compile("am_generated");
    }
    let registry = out_dir.join("models.rs");
    if let Err(e) = fs::write(&registry, registry_source(&enabled)) {
        fail(format!("{}: {e}", registry.display()));
    }
    println!("cargo:rustc-env=AM_GENERATED_ARCHIVE={}", out_dir.join("libam_generated.a").display());
    println!("cargo:rustc-env=AM_GENERATED_DIR={}", generated.display());
}

/// One model's C, compiled with the project's flags.
fn c_build(model: &ModelEntry) -> cc::Build {
    let mut build = cc::Build::new();
    // No debug information for the generated C: it is straight-line code
    // nobody steps through (symbols stay for profilers), and -g doubled
    // gcc's time on spatial4.
    build.opt_level(C_OPT_LEVEL).debug(false).warnings(false).cargo_warnings(false);
    for flag in C_FLAGS.iter().chain(C_WARNINGS) {
        build.flag_if_supported(flag);
    }
    build.file(model.dir.join(format!("{}.c", model.name))).include(&model.dir);
    build
}

/// The objects of the generated C, each compiled once per target
/// directory: every profile and feature set (clippy's check build, the
/// no_std build, the release tests, the Python package) compiles the same
/// files with the same compiler and arguments, so an object is kept in
/// `<target>/am-generated-objects/`, keyed by a hash of the C source, its
/// header, the compiler's path, version and arguments and the target, and
/// reused. spatial4's C alone takes gcc 16-27 s.
mod object_cache {
    use std::path::{Path, PathBuf};
    use std::process::Command;
    use std::{env, fs, thread};

    use super::{c_build, fail, ModelEntry};

    /// FNV-1a, 64 bits: a cache key, not a defence against forgery.
    fn hash(parts: &[&[u8]]) -> u64 {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for part in parts {
            for &b in part.iter().chain([0xff].iter()) {
                h = (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3);
            }
        }
        h
    }

    /// `<target>/am-generated-objects`: the parent of the profile directory
    /// that holds `build/` (OUT_DIR is `<target>/<profile>/build/<crate>/out`).
    fn directory(out_dir: &Path) -> Option<PathBuf> {
        let build = out_dir.ancestors().find(|a| a.file_name().is_some_and(|n| n == "build"))?;
        Some(build.parent()?.parent()?.join("am-generated-objects"))
    }

    fn key(model: &ModelEntry, build: &cc::Build) -> u64 {
        let read = |ext: &str| fs::read(model.dir.join(format!("{}.{ext}", model.name))).unwrap_or_default();
        let compiler = build.get_compiler();
        let version = Command::new(compiler.path()).arg("--version").output().map(|o| o.stdout).unwrap_or_default();
        let args: Vec<u8> =
            compiler.args().iter().flat_map(|a| a.as_encoded_bytes().iter().copied().chain([0])).collect();
        let target = env::var("TARGET").unwrap_or_default();
        hash(&[
            &read("c"),
            &read("h"),
            compiler.path().as_os_str().as_encoded_bytes(),
            &version,
            &args,
            target.as_bytes(),
        ])
    }

    /// One object per model, from the cache or compiled now (in parallel).
    pub(super) fn objects(models: &[ModelEntry], out_dir: &Path) -> Vec<PathBuf> {
        let cache = directory(out_dir);
        thread::scope(|scope| {
            let jobs: Vec<_> = models
                .iter()
                .map(|model| {
                    let cache = cache.clone();
                    scope.spawn(move || {
                        let mut build = c_build(model);
                        build.out_dir(out_dir.join(&model.name));
                        let Some(cache) = cache else { return build.compile_intermediates().remove(0) };
                        let cached = cache.join(format!("{:016x}-{}.o", key(model, &build), model.name));
                        if cached.is_file() {
                            return cached;
                        }
                        let compiled = build.compile_intermediates().remove(0);
                        // Whole or not at all: a temporary beside it, then a rename.
                        let tmp = cache.join(format!(".{}.{}.tmp", model.name, std::process::id()));
                        let stored = fs::create_dir_all(&cache)
                            .and_then(|_| fs::copy(&compiled, &tmp))
                            .and_then(|_| fs::rename(&tmp, &cached));
                        if stored.is_err() {
                            let _ = fs::remove_file(&tmp);
                            return compiled;
                        }
                        cached
                    })
                })
                .collect();
            jobs.into_iter()
                .map(|j| j.join().unwrap_or_else(|_| fail("compiling the generated C failed".into())))
                .collect()
        })
    }
}

/// The registry of the enabled models, included by `src/lib.rs`.
fn registry_source(models: &[ModelEntry]) -> String {
    let type_name = |name: &str| name[..1].to_uppercase() + &name[1..];
    let path = |m: &ModelEntry| {
        let [nq, nv, nu, nf] = m.dims;
        format!("$crate::{}::{}, {nq}, {nv}, {nu}, {nf}", m.name, type_name(&m.name))
    };
    let mut s = String::from("// Written by estimator/build.rs for the models this build enables.\n\n");
    for m in models {
        let [nq, nv, nu, nf] = m.dims;
        let _ = writeln!(s, "/// Model `{}`: {}.", m.name, m.description.trim_matches('"'));
        let _ =
            writeln!(s, "///\n/// Dimensions NQ = {nq}, NV = {nv}, NU = {nu}, NF = {nf}; feature `model-{}`.", m.name);
        let file = m.dir.join(format!("{}.rs", m.name));
        let _ = writeln!(s, "pub mod {} {{\n    include!({:?});\n}}\n", m.name, file.display().to_string());
    }
    let names: Vec<String> = models.iter().map(|m| format!("{:?}", m.name)).collect();
    let _ = writeln!(
        s,
        "/// Every model this build has, in alphabetical order.\npub const MODEL_NAMES: [&str; {}] = [{}];\n",
        models.len(),
        names.join(", ")
    );
    s.push_str("/// Invokes `$callback!(args..., name, Type, NQ, NV, NU, NF)` once per model.\n");
    s.push_str("#[macro_export]\nmacro_rules! for_each_model {\n    ($callback:ident $(, $arg:tt)*) => {\n");
    for m in models {
        let _ = writeln!(s, "        $callback!($($arg,)* {}, {});", m.name, path(m));
    }
    s.push_str("    };\n}\n\n");
    s.push_str("/// Calls the generic function `$f::<Type, NQ, NV, NU, NF>(args)` for the model named by `$name`;\n");
    s.push_str("/// evaluates to `Some(result)`, or `None` for a name this build does not have.\n");
    s.push_str(
        "#[macro_export]\nmacro_rules! with_model {\n    ($name:expr, $f:ident ( $($arg:expr),* $(,)? )) => {\n        match $name {\n",
    );
    for m in models {
        let _ = writeln!(s, "            {:?} => Some($f::<{}>($($arg),*)),", m.name, path(m));
    }
    s.push_str("            _ => None,\n        }\n    };\n}\n");
    s
}

fn read(path: &Path) -> String {
    fs::read_to_string(path).unwrap_or_else(|e| fail(format!("{} cannot be read ({e}): {FIX}", path.display())))
}

/// Every model directory (one holding a manifest) in `generated`, sorted.
fn discover(generated: &Path) -> Vec<(String, PathBuf)> {
    let entries = fs::read_dir(generated)
        .unwrap_or_else(|e| fail(format!("{} cannot be read ({e}): {FIX}", generated.display())));
    let mut models: Vec<(String, PathBuf)> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_dir() && p.join("manifest.json").is_file())
        .filter_map(|p| Some((p.file_name()?.to_str()?.to_string(), p)))
        .collect();
    models.sort();
    models
}

/// The two input hashes (geometry file, generator sources) in a generated
/// file's banner: every file of one model must carry the same pair.
fn generator_inputs(path: &Path) -> Vec<String> {
    let text = read(path);
    let head: String = text.lines().take(8).collect::<Vec<_>>().join("\n");
    if !head.contains("@generated") {
        fail(format!("{} has no @generated banner: {FIX}", path.display()));
    }
    head.split("sha256 ")
        .skip(1)
        .map(|rest| rest.chars().take_while(|c| c.is_ascii_hexdigit()).collect::<String>())
        .filter(|hash| hash.len() == 64)
        .collect()
}
