//! Central finite differences, the numeric side of every model check.
//!
//! Steps and their error: a central difference of step h has truncation
//! error O(h^2 f''') and rounding error O(eps |f| / h); h = 1e-6 balances
//! the two for O(1) quantities at about 1e-10. Functions that are exactly
//! quadratic (T in qd) have no truncation error, so their second
//! differences can use h = 1 and keep only rounding error.

use nalgebra::{SMatrix, SVector};

/// Step for first derivatives of smooth O(1) functions.
pub const STEP: f64 = 1e-6;

/// Jacobian d f / d x (dim R x N) of `f` at `x` by central differences.
pub fn jacobian<const N: usize, const R: usize, E>(
    x: &SVector<f64, N>,
    h: f64,
    mut f: impl FnMut(&SVector<f64, N>) -> Result<SVector<f64, R>, E>,
) -> Result<SMatrix<f64, R, N>, E> {
    let mut j = SMatrix::<f64, R, N>::zeros();
    for i in 0..N {
        let (mut plus, mut minus) = (*x, *x);
        plus[i] += h;
        minus[i] -= h;
        j.set_column(i, &((f(&plus)? - f(&minus)?) / (2.0 * h)));
    }
    Ok(j)
}

/// Gradient of a scalar `f` at `x` (dim N).
pub fn gradient<const N: usize, E>(
    x: &SVector<f64, N>,
    h: f64,
    mut f: impl FnMut(&SVector<f64, N>) -> Result<f64, E>,
) -> Result<SVector<f64, N>, E> {
    jacobian::<N, 1, E>(x, h, |x| f(x).map(SVector::<f64, 1>::new)).map(|j| j.transpose())
}

/// Hessian of a scalar `f` at `x` by second central differences (dim N x N).
pub fn hessian<const N: usize, E>(
    x: &SVector<f64, N>,
    h: f64,
    mut f: impl FnMut(&SVector<f64, N>) -> Result<f64, E>,
) -> Result<SMatrix<f64, N, N>, E> {
    let mut hess = SMatrix::<f64, N, N>::zeros();
    let at = |i: usize, si: f64, j: usize, sj: f64| {
        let mut y = *x;
        y[i] += si * h;
        y[j] += sj * h;
        y
    };
    for i in 0..N {
        for j in i..N {
            let v = (f(&at(i, 1.0, j, 1.0))? - f(&at(i, 1.0, j, -1.0))? - f(&at(i, -1.0, j, 1.0))?
                + f(&at(i, -1.0, j, -1.0))?)
                / (4.0 * h * h);
            hess[(i, j)] = v;
            hess[(j, i)] = v;
        }
    }
    Ok(hess)
}

/// d/ds g(s) at s = 0 by a central difference.
pub fn derivative<const R: usize, E>(
    h: f64,
    mut g: impl FnMut(f64) -> Result<SVector<f64, R>, E>,
) -> Result<SVector<f64, R>, E> {
    Ok((g(h)? - g(-h)?) / (2.0 * h))
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix2, Vector2};

    type Never = std::convert::Infallible;

    #[test]
    fn derivatives_of_known_functions() {
        let x = Vector2::new(0.3, -1.2);
        let f = |v: &Vector2<f64>| Ok::<_, Never>(Vector2::new(v[0].sin() * v[1], v[1] * v[1]));
        let j = jacobian(&x, STEP, f).unwrap();
        let exact = Matrix2::new(0.3f64.cos() * -1.2, 0.3f64.sin(), 0.0, -2.4);
        assert!((j - exact).abs().max() < 1e-9, "{j}");
        let q = |v: &Vector2<f64>| Ok::<_, Never>(3.0 * v[0] * v[0] + v[0] * v[1] - 2.0 * v[1] * v[1]);
        let h = hessian(&x, 1.0, q).unwrap();
        assert!((h - Matrix2::new(6.0, 1.0, 1.0, -4.0)).abs().max() < 1e-12, "{h}");
        let g = gradient(&x, STEP, q).unwrap();
        assert!((g - Vector2::new(6.0 * 0.3 - 1.2, 0.3 + 4.8)).abs().max() < 1e-9);
    }
}
