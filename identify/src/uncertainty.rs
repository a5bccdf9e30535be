//! How well the log determines the estimate: the covariance and the
//! combinations of parameters it cannot separate.
//!
//! The residual's rows within one window share that window's sensor
//! noise (every row sees the same q and v), so they are not independent;
//! windows are (they do not overlap). The covariance is therefore the
//! cluster-robust sandwich `A B A`, with `A = (J^T J)^+` and
//! `B = (G-1)/G sum_w J_w^T e_w e_w^T J_w` over the G windows, where
//! `e_w = (I - J_w A J_w^T)^-1 r_w` undoes the shrinking of each window's
//! residual by its own pull on the fit (the jackknife's form, "CR3").
//! `s^2 (J^T J)^-1`, which assumes every row independent, was 4x too small
//! for a tendon offset on spatial4 under realistic noise; the plain
//! sandwich (r_w for e_w) was still 1.6x too small with 25 windows and 7
//! parameters (the RMS of the normalised errors over 12 seeds: 1.57),
//! the jackknife's form 1.3x. Over 10 s of flight with the default
//! 0.2 s windows (45 of them), the estimates' spread over 128 noise seeds
//! (planar4) and 48 (spatial4) is 0.84-1.12 of the stated deviation per
//! parameter (`deviations_are_calibrated_over_seeds`).

use nalgebra_lm::{DMatrix, DVector};

/// A singular value below this fraction of the largest is a combination
/// the log does not determine at all.
const NULL: f64 = 1e-8;
/// A combination determined worse than this (relative standard
/// deviation) is reported as not separable.
const POOR: f64 = 0.1;

/// One combination the log does not separate: the weights of the fitted
/// parameters (relative changes, unit norm) and its relative deviation.
pub struct Combination {
    pub weights: DVector<f64>,
    pub relative_std: f64,
}

/// The deviations of x (the parameters relative to their starting values)
/// and the combinations the log does not separate, from the weighted
/// residual's Jacobian and residual at the solution, `rows` rows per window.
pub fn analyse(jacobian: &DMatrix<f64>, residual: &DVector<f64>, rows: usize) -> (DVector<f64>, Vec<Combination>) {
    let (m, n) = jacobian.shape();
    let svd = jacobian.clone().svd(false, true);
    let sigma_max = svd.singular_values.max();
    let Some(vt) = svd.v_t.as_ref() else {
        return (DVector::repeat(n, f64::INFINITY), Vec::new());
    };
    // A = V S^-2 V^T over the determined directions.
    let mut a = DMatrix::<f64>::zeros(n, n);
    let mut null = Vec::new();
    for (i, &sigma) in svd.singular_values.iter().enumerate() {
        let v: DVector<f64> = vt.row(i).transpose();
        if sigma > NULL * sigma_max {
            a += &v * v.transpose() / (sigma * sigma);
        } else {
            null.push(v);
        }
    }
    // B: each window's score, its residual first freed of the window's
    // own leverage, summed as outer products.
    let windows = m / rows.max(1);
    let mut b = DMatrix::<f64>::zeros(n, n);
    for w in 0..windows {
        let jw = jacobian.rows(w * rows, rows);
        let rw = residual.rows(w * rows, rows);
        let leverage = DMatrix::<f64>::identity(rows, rows) - jw * &a * jw.transpose();
        let e = leverage.clone().lu().solve(&rw.clone_owned()).unwrap_or_else(|| rw.clone_owned());
        let g: DVector<f64> = jw.transpose() * e;
        b += &g * g.transpose();
    }
    if windows > 1 {
        b *= (windows - 1) as f64 / windows as f64;
    }
    let cov = &a * b * &a;
    let mut std: DVector<f64> = DVector::from_iterator(n, (0..n).map(|j| cov[(j, j)].abs().sqrt()));
    // A parameter in an undetermined combination is undetermined.
    for v in &null {
        for (j, w) in v.iter().enumerate() {
            if w.abs() > 1e-3 {
                std[j] = f64::INFINITY;
            }
        }
    }
    let mut combinations: Vec<Combination> =
        null.into_iter().map(|weights| Combination { weights, relative_std: f64::INFINITY }).collect();
    for (i, &sigma) in svd.singular_values.iter().enumerate() {
        if sigma > NULL * sigma_max {
            let v: DVector<f64> = vt.row(i).transpose();
            let relative_std = (v.transpose() * &cov * &v)[(0, 0)].abs().sqrt();
            if relative_std > POOR {
                combinations.push(Combination { weights: v, relative_std });
            }
        }
    }
    (std, combinations)
}
