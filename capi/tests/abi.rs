//! The header and the library agree, checked against the compiled library
//! itself rather than against the table they are both written from:
//!
//! * every `am_*` function `libam.a` defines is declared in
//!   `include/am.h`, and every declared function is defined: an
//!   `export_name` spelled wrongly, a row left out of the header or a
//!   function added to the library by hand fails here;
//! * every symbol the generated C contributes starts with `am_`: a CasADi
//!   name (`spatial4_M`, `casadi_*`) that would clash with other generated
//!   code in a flight stack's static link fails here;
//! * every function's C parameter and return types are the C spelling of
//!   its Rust types (mapped below): a Rust signature changed without its
//!   C text (a `double` become `int`, a pointer dropped) fails here.

use std::collections::BTreeSet;
use std::ffi::{c_char, c_int, c_void};

use am::{MethodCode, Status, StatusCode};

use crate::common::{capi, library};

#[macro_use]
#[path = "../src/functions.rs"]
mod functions;

/// `(object file, symbol)` of every global symbol `libam.a` defines.
fn defined_symbols() -> Vec<(String, String)> {
    let out = std::process::Command::new("nm")
        .args(["-g", "--defined-only"])
        .arg(library())
        .output()
        .expect("nm (binutils) is needed for this test");
    assert!(out.status.success(), "nm failed on libam.a");
    let mut member = String::new();
    let mut symbols = Vec::new();
    for line in String::from_utf8_lossy(&out.stdout).lines() {
        if let Some(name) = line.strip_suffix(':') {
            member = name.to_string();
        } else if let Some(symbol) = line.split_whitespace().nth(2) {
            symbols.push((member.clone(), symbol.to_string()));
        }
    }
    symbols
}

/// The name of every function `include/am.h` declares.
fn declared_functions() -> BTreeSet<String> {
    let header = std::fs::read_to_string(capi().join("include/am.h")).unwrap();
    let mut names = BTreeSet::new();
    for line in header.lines().filter(|l| !l.trim_start().starts_with(['/', '*', '#'])) {
        if let Some(open) = line.find('(') {
            if let Some(name) = line[..open].rsplit([' ', '*']).next().filter(|n| n.starts_with("am_")) {
                names.insert(name.to_string());
            }
        }
    }
    names
}

#[test]
fn the_library_defines_exactly_what_the_header_declares() {
    let declared = declared_functions();
    let models: Vec<String> = estimator::MODEL_NAMES.iter().map(|m| format!("-{m}.o")).collect();
    let mut api = BTreeSet::new();
    let mut generated = 0;
    for (member, symbol) in defined_symbols() {
        if models.iter().any(|m| member.ends_with(m.as_str())) {
            generated += 1;
            assert!(symbol.starts_with("am_"), "{member} exports {symbol}: generated C must be prefixed am_<model>_");
        } else if symbol.starts_with("am_") {
            api.insert(symbol);
        }
    }
    assert!(generated > 100, "found only {generated} symbols of the generated C in libam.a");
    let undeclared: Vec<_> = api.difference(&declared).collect();
    let undefined: Vec<_> = declared.difference(&api).collect();
    assert!(undeclared.is_empty(), "libam.a defines functions am.h does not declare: {undeclared:?}");
    assert!(undefined.is_empty(), "am.h declares functions libam.a does not define: {undefined:?}");
    // Per model and global: the table's rows, no more.
    let rows = model_rows().len() * estimator::MODEL_NAMES.len() + global_rows().len();
    assert_eq!(api.len(), rows, "{api:?}");
}

/// The C spelling of a Rust type at the C boundary, with `{e}` for the
/// model's estimator type.
trait CType {
    const C: &'static str;
}

macro_rules! c_types {
    ($($rust:ty => $c:literal),* $(,)?) => {
        $(impl CType for $rust { const C: &'static str = $c; })*
    };
}

c_types! {
    () => "void",
    f64 => "double",
    usize => "size_t",
    c_int => "int",
    *const f64 => "const double *",
    *mut f64 => "double *",
    *mut c_int => "int *",
    *mut c_void => "void *",
    *const c_char => "const char *",
    Status => "am_status",
    MethodCode => "am_method",
    StatusCode => "am_status",
}

/// Any model's estimator: the C text names it `{e}`.
struct Estimator;
c_types! { *mut Estimator => "{e} *", *mut *mut Estimator => "{e} **" }

/// One row of a table: its name, the C text's types and the Rust types' C spellings.
struct Row {
    name: &'static str,
    c_return: &'static str,
    c_params: &'static str,
    rust_return: &'static str,
    rust_params: Vec<&'static str>,
}

macro_rules! row {
    ($out:ident; doc: $doc:literal, c: ($ret:literal, $params:literal), fn $name:ident($($arg:ident: $t:ty),*) -> $r:ty;) => {
        $out.push(Row {
            name: stringify!($name),
            c_return: $ret,
            c_params: $params,
            rust_return: <$r as CType>::C,
            rust_params: vec![$(<$t as CType>::C),*],
        });
    };
}

#[allow(clippy::vec_init_then_push)] // one push per row of the table
fn model_rows() -> Vec<Row> {
    let mut out = Vec::new();
    am_model_functions!(row!(out;));
    out
}

#[allow(clippy::vec_init_then_push)] // one push per row of the table
fn global_rows() -> Vec<Row> {
    let mut out = Vec::new();
    am_global_functions!(row!(out;));
    out
}

/// The type of a C parameter declaration: `const double *q` -> `const double *`.
fn parameter_type(declaration: &str) -> String {
    let d = declaration.trim();
    let cut = d.rfind(['*', ' ']).map_or(d.len(), |i| i + 1);
    let ty = d[..cut].trim_end();
    // `double *` is spelled with a space before the stars.
    match ty.find('*') {
        Some(i) => format!("{} {}", ty[..i].trim_end(), &ty[i..]),
        None => ty.to_string(),
    }
}

#[test]
fn every_c_declaration_spells_its_rust_signature() {
    assert_eq!(parameter_type("const double *parameters"), "const double *");
    assert_eq!(parameter_type("{e} **out"), "{e} **");
    assert_eq!(parameter_type("size_t i"), "size_t");
    for row in model_rows().into_iter().chain(global_rows()) {
        assert_eq!(row.c_return, row.rust_return, "{}: the return type", row.name);
        let c: Vec<String> =
            if row.c_params == "void" { Vec::new() } else { row.c_params.split(',').map(parameter_type).collect() };
        assert_eq!(c, row.rust_params, "{}: the parameters", row.name);
    }
}
