//! What the C tests share: the library of the test's own profile, the
//! compilers' flags, scratch directories.

use std::path::{Path, PathBuf};
use std::process::Command;

/// The system libraries `cargo rustc -p am-capi --release -- --print native-static-libs` names on Linux.
pub const NATIVE_LIBS: &[&str] = &["-lgcc_s", "-lutil", "-lrt", "-lpthread", "-lm", "-ldl", "-lc"];
pub const WARNINGS: &[&str] = &["-Wall", "-Wextra", "-Werror", "-pedantic"];

pub fn capi() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// libam.a of the test's own profile, never one left stale by another build.
///
/// A test's library dependency is built, with all its crate types, before
/// the test binary is linked, so after `cargo test` libam.a is normally
/// older than this binary and already current. The staticlib's file name
/// carries no feature hash, though: a later build under other features
/// (`cargo build -p am-capi --no-default-features ...`) overwrites it while
/// cargo still counts this test build fresh. Then libam.a is newer than this
/// binary, and only then is it rebuilt here, with `--workspace --lib
/// --tests` (the crates and features `cargo test --workspace` uses). The
/// rebuild used to run every time: it built the Python binding, which
/// `cargo test` does not, and maturin then built it again (45 s each in CI).
pub fn library() -> PathBuf {
    static BUILT: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    BUILT
        .get_or_init(|| {
            let exe = std::env::current_exe().unwrap();
            let profile_dir = exe.parent().and_then(Path::parent).unwrap().to_path_buf();
            let lib = profile_dir.join("libam.a");
            if !newer_than(&lib, &exe) {
                return lib;
            }
            let mut cargo = Command::new(env!("CARGO"));
            cargo.args(["build", "--workspace", "--lib", "--tests"]).current_dir(capi());
            if profile_dir.file_name().is_some_and(|p| p == "release") {
                cargo.arg("--release");
            }
            let status = cargo.status().expect("cargo runs");
            assert!(status.success(), "cargo build --workspace --lib --tests failed");
            assert!(lib.is_file(), "{} is missing after cargo build --workspace --lib --tests", lib.display());
            lib
        })
        .clone()
}

/// Whether `file` is missing or was modified after `reference`.
fn newer_than(file: &Path, reference: &Path) -> bool {
    let modified = |p: &Path| std::fs::metadata(p).and_then(|m| m.modified()).ok();
    match (modified(file), modified(reference)) {
        (Some(f), Some(r)) => f > r,
        _ => true,
    }
}

pub fn scratch(test: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("c-clients-{test}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

pub fn compile(compiler: &str, standard: &str, source: &Path, out: &Path) {
    let status = Command::new(compiler)
        .arg(standard)
        .args(WARNINGS)
        .arg("-O2")
        .arg("-I")
        .arg(capi().join("include"))
        .arg(source)
        .arg(library())
        .args(NATIVE_LIBS)
        .arg("-o")
        .arg(out)
        .status()
        .unwrap_or_else(|e| panic!("{compiler} cannot run: {e}"));
    assert!(status.success(), "{compiler} {standard} failed on {}", source.display());
}
