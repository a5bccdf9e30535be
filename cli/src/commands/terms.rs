//! `am terms`: every term of the equations of motion at states read as JSON
//! lines, so a user can compare this model with another tool.
//!
//! Input, one object per line: `{"q": [...], "v": [...]}` (`"qd"` is
//! accepted instead of `"v"` for models whose speeds are the coordinate
//! rates), optionally `"params": {"name": value, ...}` overriding defaults
//! by name. Output, one line per input line: the terms (matrices as
//! row-major nested lists; `coriolis` = C(q, v) v), or `{"line": n,
//! "error": "..."}` for a line that cannot be answered; the other lines are
//! still answered.

use std::io::{self, BufRead, Write};

use flightlog::lines::Line;

use estimator::nalgebra::{SMatrix, SVector};
use estimator::{GeneratedModel, Model, Parameters, Workspace};
use serde_json::{json, Map, Value};

fn rows<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> Value {
    Value::Array((0..R).map(|r| Value::Array((0..C).map(|c| json!(m[(r, c)])).collect())).collect())
}

fn list<const R: usize>(v: &SVector<f64, R>) -> Value {
    Value::Array(v.iter().map(|x| json!(x)).collect())
}

fn vector<const N: usize>(obj: &Map<String, Value>, key: &str, names: &[&str; N]) -> Result<SVector<f64, N>, String> {
    let value = obj.get(key).ok_or_else(|| format!("missing key \"{key}\""))?;
    let items = value.as_array().ok_or_else(|| format!("\"{key}\" must be a list of {N} numbers"))?;
    if items.len() != N {
        return Err(format!("\"{key}\" has {} elements, the model has {N} ({})", items.len(), names.join(", ")));
    }
    let mut v = SVector::<f64, N>::zeros();
    for (i, item) in items.iter().enumerate() {
        v[i] = item.as_f64().ok_or_else(|| format!("\"{key}\"[{i}] ({}) is not a number: {item}", names[i]))?;
    }
    Ok(v)
}

fn answer<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    line: &str,
    ws: &mut Workspace<G, NQ, NV, NU, NF>,
) -> Result<Value, String> {
    let value: Value = serde_json::from_str(line).map_err(|e| format!("invalid JSON: {e}"))?;
    let obj = value.as_object().ok_or("expected a JSON object {\"q\": [...], \"v\": [...]}")?;
    for key in obj.keys() {
        if !["q", "v", "qd", "params"].contains(&key.as_str()) {
            return Err(format!("unknown key \"{key}\" (known: q, v, qd, params)"));
        }
    }
    let q = vector(obj, "q", &G::COORDINATES)?;
    let v = match (obj.contains_key("v"), obj.contains_key("qd")) {
        (true, true) => return Err("give \"v\" or its alias \"qd\", not both".into()),
        (false, true) if G::QUATERNION.is_some() => {
            return Err(format!(
                "{}'s speeds are not coordinate rates (its attitude is a quaternion): give \"v\" ({})",
                G::NAME,
                G::VELOCITIES.join(", ")
            ))
        }
        (false, true) => vector(obj, "qd", &G::VELOCITIES)?,
        _ => vector(obj, "v", &G::VELOCITIES)?,
    };
    let mut params = G::Params::default();
    if let Some(overrides) = obj.get("params") {
        let overrides = overrides.as_object().ok_or("\"params\" must be an object {\"name\": value}")?;
        for (name, v) in overrides {
            let v = v.as_f64().ok_or_else(|| format!("params.{name} is not a number: {v}"))?;
            params.set(name, v).map_err(|_| {
                let known: Vec<&str> = G::Params::specs().iter().map(|s| s.name).collect();
                format!("unknown parameter \"{name}\" (known: {})", known.join(", "))
            })?;
        }
    }
    let model = Model::<G, NQ, NV, NU, NF>::new(params).map_err(|e| e.to_string())?;
    let err = |e: estimator::Error| e.to_string();
    Ok(json!({
        "M": rows(&estimator::compute_mass_matrix(&model, ws, &q).map_err(err)?),
        "C": rows(&estimator::compute_coriolis_matrix(&model, ws, &q, &v).map_err(err)?),
        "coriolis": list(&estimator::compute_coriolis(&model, ws, &q, &v).map_err(err)?),
        "G": list(&estimator::compute_generalized_gravity(&model, ws, &q).map_err(err)?),
        "K": list(&estimator::compute_spring_forces(&model, ws, &q).map_err(err)?),
        "D": rows(&estimator::compute_damping_matrix(&model, ws).map_err(err)?),
        "A": rows(&estimator::compute_input_matrix(&model, ws, &q).map_err(err)?),
        "J_EE": rows(&estimator::compute_ee_jacobian(&model, ws, &q).map_err(err)?),
        "x_EE": list(&estimator::compute_ee_position(&model, ws, &q).map_err(err)?),
        "T": estimator::compute_kinetic_energy(&model, ws, &q, &v).map_err(err)?,
        "V_gravity": estimator::compute_gravity_potential(&model, ws, &q).map_err(err)?,
        "V_spring": estimator::compute_spring_potential(&model, ws, &q).map_err(err)?,
    }))
}

/// Answers every line of `input`; returns how many lines failed. Blank
/// lines are skipped (and not answered). A line that is not UTF-8, or
/// longer than [`flightlog::lines::MAX_LINE_BYTES`] (skipped without being
/// held), is answered with its error like any other bad line.
pub fn run<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    mut input: impl BufRead,
    mut output: impl Write,
    mut errors: impl Write,
) -> io::Result<usize> {
    let mut ws = Workspace::<G, NQ, NV, NU, NF>::new();
    let mut failed = 0;
    let mut bytes = Vec::new();
    for number in 1.. {
        let limit = flightlog::lines::MAX_LINE_BYTES;
        let text = match flightlog::lines::next_line(&mut input, &mut bytes, limit)? {
            Line::End => break,
            Line::TooLong => Err(format!("longer than {limit} bytes: skipped")),
            Line::Text => std::str::from_utf8(&bytes).map_err(|e| format!("not UTF-8 text: {e}")),
        };
        if text.as_ref().is_ok_and(|t| t.trim().is_empty()) {
            continue;
        }
        match text.and_then(|line| answer(line, &mut ws)) {
            Ok(value) => writeln!(output, "{value}")?,
            Err(message) => {
                failed += 1;
                writeln!(errors, "line {number}: {message}")?;
                writeln!(output, "{}", json!({"line": number, "error": message}))?;
            }
        }
    }
    output.flush()?;
    Ok(failed)
}

/// `am terms` for model `G` on stdin and stdout; whether every line was answered.
pub fn terms_model<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>() -> Result<bool, String> {
    let failed = run::<G, NQ, NV, NU, NF>(io::stdin().lock(), io::stdout().lock(), io::stderr().lock())
        .map_err(|e| format!("I/O error: {e}"))?;
    if failed > 0 {
        eprintln!("{failed} line(s) could not be answered");
    }
    Ok(failed == 0)
}
