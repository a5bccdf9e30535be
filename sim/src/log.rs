//! The simulator's CSV log. Column names come from the model's manifest,
//! so the same code serves every model; they follow the convention
//! `am estimate` reads (a row's inputs act from that row's t on).
//!
//! Columns (docs/conventions.md): `t`; the true state, coordinates then speeds
//! (planar4: `x, y, theta, q1..q4, xd, yd, thetad, q1d..q4d`; spatial4:
//! `x, y, z, qw, qx, qy, qz, a1, b1, .., vx, vy, vz, wx, wy, wz, a1d, b1d, ..`);
//! the state the estimators saw (`<name>_measured`); with an accelerometer,
//! its reading `acc_x, acc_y[, acc_z]` (specific force at the base's centre
//! of mass in the body frame, bias and noise included) [m/s^2]; the commanded inputs
//! (`u1, u2, tau_t1, tau_t2`) and those the rotors produced
//! (`<name>_actual`); the true contact force (`fx_true, fy_true`); every
//! estimate (`fx_static, fy_static, fx_dynamic, ...`, NaN while a method
//! warms up; `fx_dynamic_filtered`, `fx_momentum`, `fx_arm_only`,
//! `fx_weighted` likewise); the end effector (`x_ee, y_ee, xd_ee, yd_ee`);
//! the deepest `penetration` over all walls [m]; `sigma_min`, the smallest
//! singular value of J_EE^T at the measured configuration; and per method
//! `resolved_<method>`, 1 when the estimate resolved every force direction
//! at the stated generalised-force noise, 0 when not, NaN before the first.

use std::io::Write;

use estimator::GeneratedModel;

use flightlog::format::{axes, Numbers};

use crate::simulate::Run;

/// The log's column names for a run, in order (see the module documentation).
pub fn header<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    run: &Run<NQ, NV, NU, NF>,
) -> Vec<String> {
    let q: Vec<String> = G::COORDINATES.iter().map(|c| c.to_string()).collect();
    let qd: Vec<String> = G::VELOCITIES.iter().map(|c| c.to_string()).collect();
    let u: Vec<String> = G::INPUTS.iter().map(|i| i.name.to_string()).collect();
    let axes = axes(&G::FORCE_AXES);
    let mut h = vec!["t".to_string()];
    h.extend(q.iter().cloned());
    h.extend(qd.iter().cloned());
    h.extend(q.iter().chain(&qd).map(|c| format!("{c}_measured")));
    if run.samples.first().is_some_and(|s| s.acc.is_some()) {
        h.extend(axes.iter().map(|a| format!("acc_{a}")));
    }
    h.extend(u.iter().cloned());
    h.extend(u.iter().map(|c| format!("{c}_actual")));
    h.extend(G::FORCE_AXES.iter().map(|a| format!("{a}_true")));
    for spec in &run.estimators {
        h.extend(G::FORCE_AXES.iter().map(|a| format!("{a}_{}", spec.method.column())));
    }
    h.extend(axes.iter().map(|a| format!("{a}_ee")));
    h.extend(axes.iter().map(|a| format!("{a}d_ee")));
    h.push("penetration".into());
    h.push("sigma_min".into());
    for spec in &run.estimators {
        h.push(format!("resolved_{}", spec.method.column()));
    }
    h
}

/// Writes the whole run as CSV. Every field is a number and every column
/// name an identifier, so nothing needs quoting: the rows go straight to a
/// buffered writer, at about half the cost of the csv crate's per-field
/// checks (measured in `cargo bench -p sim --bench wall`).
pub fn write_csv<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    run: &Run<NQ, NV, NU, NF>,
    out: impl Write,
) -> std::io::Result<()> {
    let mut w = std::io::BufWriter::with_capacity(1 << 16, out);
    writeln!(w, "{}", header::<G, NQ, NV, NU, NF>(run).join(","))?;
    let mut row: Vec<f64> = Vec::new();
    let mut field = Numbers::default();
    let mut line: Vec<u8> = Vec::with_capacity(4096);
    for k in 0..run.samples.len() {
        values(run, k, &mut row);
        line.clear();
        for (i, v) in row.iter().enumerate() {
            if i > 0 {
                line.push(b',');
            }
            line.extend_from_slice(field.format(*v).as_bytes());
        }
        line.push(b'\n');
        w.write_all(&line)?;
    }
    w.flush()
}

/// Row `k` of the log, the values in [`header`]'s order, into `row`
/// (cleared first): what [`write_csv`] writes and the Python package's
/// arrays hold.
pub fn values<const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    run: &Run<NQ, NV, NU, NF>,
    k: usize,
    row: &mut Vec<f64>,
) {
    let s = &run.samples[k];
    row.clear();
    row.push(s.t);
    row.extend(s.q.iter().chain(&s.v).chain(&s.q_measured).chain(&s.v_measured));
    if let Some(acc) = &s.acc {
        row.extend(acc.iter());
    }
    row.extend(s.u_commanded.iter().chain(&s.u_actual).chain(&s.force));
    let mut sigma_min = f64::NAN;
    for column in &run.estimates {
        match column[k] {
            Some(e) => {
                row.extend(e.force.iter());
                if sigma_min.is_nan() {
                    sigma_min = e.sigma_min();
                }
            }
            None => row.extend(std::iter::repeat_n(f64::NAN, NF)),
        }
    }
    row.extend(s.ee_position.iter().chain(&s.ee_velocity));
    row.push(s.penetration);
    row.push(sigma_min);
    row.extend(run.estimates.iter().map(|column| column[k].map_or(f64::NAN, |e| f64::from(u8::from(e.resolved())))));
}
