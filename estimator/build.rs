//! Compiles the committed generated C (generated/<model>/) and points the
//! crate at the generated Rust data (generated/models.rs and
//! generated/<model>/<model>.rs, written by the code generator).
//!
//! Boring on purpose: check that every expected file exists and that the
//! files of a model come from one run of the generator, compile all C with
//! one `cc::Build`, and print one `rerun-if-changed` per input. Python is
//! never needed. A missing or inconsistent file is reported with the fix
//! (`make codegen`) and fails the build without a panic.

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

fn main() {
    let manifest_dir = PathBuf::from(env::var_os("CARGO_MANIFEST_DIR").unwrap_or_default());
    println!("cargo:rerun-if-env-changed=AM_GENERATED_DIR");
    let generated =
        env::var_os("AM_GENERATED_DIR").map(PathBuf::from).unwrap_or_else(|| manifest_dir.join("../generated"));
    let generated = generated
        .canonicalize()
        .unwrap_or_else(|e| fail(format!("{} cannot be read ({e}): {FIX}", generated.display())));
    println!("cargo:rerun-if-changed={}", generated.display());

    let registry = generated.join("models.rs");
    let registry_text = read(&registry);
    let models = discover(&generated);
    let mut build = cc::Build::new();
    // No debug information for the generated C: it is straight-line code
    // nobody steps through (symbols stay for profilers), and -g doubled
    // gcc's time on spatial4.
    build.opt_level(C_OPT_LEVEL).debug(false).warnings(false);
    for flag in C_FLAGS.iter().chain(C_WARNINGS) {
        build.flag_if_supported(flag);
    }
    for (name, dir) in &models {
        if !registry_text.contains(&format!("pub mod {name} {{")) {
            fail(format!("{} does not include model {name} found in {}: {FIX}", registry.display(), dir.display()));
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
        build.file(&files[0]).include(dir);
    }
    for line in registry_text.lines().filter(|l| l.starts_with("pub mod ")) {
        let name = line.trim_start_matches("pub mod ").trim_end_matches(" {");
        if !models.iter().any(|(m, _)| m == name) {
            fail(format!("{} includes model {name}, but generated/{name}/ is missing: {FIX}", registry.display()));
        }
    }
    build.compile("am_generated");
    let out_dir = PathBuf::from(env::var_os("OUT_DIR").unwrap_or_default());
    println!("cargo:rustc-env=AM_GENERATED_ARCHIVE={}", out_dir.join("libam_generated.a").display());
    println!("cargo:rustc-env=AM_GENERATED_DIR={}", generated.display());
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
    if models.is_empty() {
        fail(format!("{} holds no generated model: {FIX}", generated.display()));
    }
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
