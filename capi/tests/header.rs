//! The committed `include/am.h` is exactly what the crate's header
//! generator writes for the models in `generated/`.
//!
//! Why: C clients compile against the committed header alone; a model
//! regenerated with another parameter count, a renamed function or a new
//! status that the header does not show would let them pass the wrong
//! array lengths or call symbols that do not exist. The test fails with the
//! first differing line and the fix command; `AM_OVERWRITE_HEADER=1`
//! rewrites the file instead.

use std::path::Path;

#[test]
fn the_committed_header_is_fresh() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("include/am.h");
    let expected = am::header::header();
    if std::env::var("AM_OVERWRITE_HEADER").as_deref() == Ok("1") {
        std::fs::write(&path, &expected).expect("include/am.h is writable");
        return;
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    if committed != expected {
        let first = committed
            .lines()
            .zip(expected.lines())
            .enumerate()
            .find(|(_, (a, b))| a != b)
            .map(|(i, (a, b))| format!("line {}:\n  committed:   {a}\n  regenerated: {b}", i + 1))
            .unwrap_or_else(|| "the files differ in length".to_string());
        panic!("{} is stale ({first}).\nFix: {}", path.display(), am::header::REGENERATE);
    }
}
