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

/// libam.a of the test's own profile, brought up to date now, so that one
/// left by an earlier build is never linked stale. `--workspace --lib
/// --tests` is the build `cargo test --workspace` runs the tests with (the
/// same crates and features, the dev-dependencies' included), so after it
/// there is nothing to do but check; `-p am-capi` alone would rebuild the
/// estimator and its generated C under other features (96 s in CI),
/// `--lib` alone the Python binding (39 s).
pub fn library() -> PathBuf {
    static BUILT: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    BUILT
        .get_or_init(|| {
            let exe = std::env::current_exe().unwrap();
            let profile_dir = exe.parent().and_then(Path::parent).unwrap().to_path_buf();
            let mut cargo = Command::new(env!("CARGO"));
            cargo.args(["build", "--workspace", "--lib", "--tests"]).current_dir(capi());
            if profile_dir.file_name().is_some_and(|p| p == "release") {
                cargo.arg("--release");
            }
            let status = cargo.status().expect("cargo runs");
            assert!(status.success(), "cargo build --workspace --lib --tests failed");
            let lib = profile_dir.join("libam.a");
            assert!(lib.is_file(), "{} is missing after cargo build --workspace --lib --tests", lib.display());
            lib
        })
        .clone()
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
