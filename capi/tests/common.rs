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

/// libam.a as the build of this test binary left it.
///
/// A test's library dependency is built, with all its crate types, before
/// the test binary is linked; cargo leaves the staticlib in `deps/` (it
/// copies a library up to the profile's directory only when the library
/// is asked for by name). Its file name carries no feature hash, so
/// another build can replace it; a libam.a newer than this binary is not
/// the one this test was built with, and the test stops and names the fix.
/// (It used to run `cargo build --workspace --lib --tests` every time,
/// which built the Python binding that `cargo test` does not and maturin
/// builds again: 45 s in CI.)
pub fn library() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let deps = exe.parent().unwrap();
    let lib = deps.join("libam.a");
    let modified = |p: &Path| std::fs::metadata(p).and_then(|m| m.modified());
    match (modified(&lib), modified(&exe)) {
        (Ok(lib_time), Ok(exe_time)) if lib_time <= exe_time => lib,
        (Err(e), _) => panic!("{}: {e}; `cargo test` builds it before this binary", lib.display()),
        _ => panic!(
            "{} is newer than this test binary: another build (other features) overwrote it and cargo \
             cannot tell; `touch capi/src/lib.rs` and run the tests again",
            lib.display()
        ),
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
