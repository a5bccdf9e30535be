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

/// Central differences on a model's configuration manifold: q moves as
/// q (+) h v (the exponential map of `estimator::manifold`, which keeps a
/// quaternion unit), so a derivative "along v" is what a speed v does.
pub mod manifold {
    use estimator::nalgebra::{DMatrix, DVector, SVector};
    use estimator::GeneratedModel;

    use super::STEP;

    /// q (+) h v.
    pub fn step<
        G: GeneratedModel<NQ, NV, NU, NF>,
        const NQ: usize,
        const NV: usize,
        const NU: usize,
        const NF: usize,
    >(
        q: &SVector<f64, NQ>,
        v: &SVector<f64, NV>,
        h: f64,
    ) -> SVector<f64, NQ> {
        estimator::manifold::integrate::<G, NQ, NV, NU, NF>(q, v, h)
    }

    /// d/ds f(q (+) s v) at s = 0, f any vector-valued function.
    pub fn along<
        G: GeneratedModel<NQ, NV, NU, NF>,
        E,
        const NQ: usize,
        const NV: usize,
        const NU: usize,
        const NF: usize,
    >(
        q: &SVector<f64, NQ>,
        v: &SVector<f64, NV>,
        h: f64,
        mut f: impl FnMut(&SVector<f64, NQ>) -> Result<DVector<f64>, E>,
    ) -> Result<DVector<f64>, E> {
        let plus = f(&step::<G, NQ, NV, NU, NF>(q, v, h))?;
        let minus = f(&step::<G, NQ, NV, NU, NF>(q, v, -h))?;
        Ok((plus - minus) / (2.0 * h))
    }

    /// The Jacobian of f with respect to the speeds at q: column j is f's
    /// derivative along the unit speed e_j.
    pub fn jacobian<
        G: GeneratedModel<NQ, NV, NU, NF>,
        E,
        const NQ: usize,
        const NV: usize,
        const NU: usize,
        const NF: usize,
    >(
        q: &SVector<f64, NQ>,
        mut f: impl FnMut(&SVector<f64, NQ>) -> Result<DVector<f64>, E>,
    ) -> Result<DMatrix<f64>, E> {
        let mut columns = Vec::with_capacity(NV);
        for j in 0..NV {
            let e = SVector::<f64, NV>::from_fn(|i, _| f64::from(u8::from(i == j)));
            columns.push(along::<G, E, NQ, NV, NU, NF>(q, &e, STEP, &mut f)?);
        }
        Ok(DMatrix::from_columns(&columns))
    }

    /// The right Jacobian of SO(3), J_r(phi): the body angular velocity of
    /// R0 exp([phi]x) is J_r(phi) phi'. Used to write a spatial model's
    /// kinetic energy in chart coordinates around a configuration.
    pub fn right_jacobian(phi: &estimator::nalgebra::Vector3<f64>) -> estimator::nalgebra::Matrix3<f64> {
        use estimator::nalgebra::Matrix3;
        let angle = phi.norm();
        let k = phi.cross_matrix();
        if angle < 1e-2 {
            // The closed form cancels catastrophically for the small angles
            // of a finite-difference stencil (1 - cos 2e-5 keeps 6 digits);
            // the series is exact to rounding below 0.01 rad.
            let a2 = angle * angle;
            let c1 = 0.5 - a2 / 24.0 + a2 * a2 / 720.0;
            let c2 = 1.0 / 6.0 - a2 / 120.0 + a2 * a2 / 5040.0;
            return Matrix3::identity() - k * c1 + k * k * c2;
        }
        Matrix3::identity() - k * ((1.0 - angle.cos()) / (angle * angle))
            + k * k * ((angle - angle.sin()) / (angle * angle * angle))
    }
}
