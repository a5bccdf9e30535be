//! The filter's state: the nominal estimate (q, v, f, s, b), its error
//! state of dimension NX = 2 NV + 2 NF + 1 (its covariance P is the filter's), and the
//! two operations that join them, x (+) dx and x (-) y (Pinocchio's
//! `integrate` and `difference`, extended to the force, the thrust scale
//! and the bias).

use nalgebra::SVector;

use crate::GeneratedModel;

/// Offsets of the error state's blocks: [dq (NV), dv (NV), df (NF), ds (1), db (NF)].
pub(crate) struct Layout<const NV: usize, const NF: usize>;

impl<const NV: usize, const NF: usize> Layout<NV, NF> {
    /// First speed error.
    pub(crate) const V: usize = NV;
    /// First force error.
    pub(crate) const F: usize = 2 * NV;
    /// The thrust-scale error.
    pub(crate) const S: usize = 2 * NV + NF;
    /// First accelerometer-bias error.
    pub(crate) const B: usize = 2 * NV + NF + 1;
    /// The error state's dimension.
    pub(crate) const NX: usize = 2 * NV + 2 * NF + 1;
}

/// The nominal estimate: configuration, speeds, end-effector force [N],
/// thrust-scale factor and accelerometer bias [m/s^2].
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Nominal<const NQ: usize, const NV: usize, const NF: usize> {
    pub(crate) q: SVector<f64, NQ>,
    pub(crate) v: SVector<f64, NV>,
    pub(crate) f: SVector<f64, NF>,
    pub(crate) s: f64,
    pub(crate) b: SVector<f64, NF>,
}

impl<const NQ: usize, const NV: usize, const NF: usize> Nominal<NQ, NV, NF> {
    /// x (+) dx: the estimate moved by the error-state vector dx (dim NX);
    /// the configuration on its manifold.
    pub(crate) fn plus<G: GeneratedModel<NQ, NV, NU, NF>, const NU: usize, const NX: usize>(
        &self,
        dx: &SVector<f64, NX>,
    ) -> Self {
        Self {
            q: crate::manifold::integrate::<G, NQ, NV, NU, NF>(&self.q, &dx.fixed_rows::<NV>(0).into_owned(), 1.0),
            v: self.v + dx.fixed_rows::<NV>(Layout::<NV, NF>::V),
            f: self.f + dx.fixed_rows::<NF>(Layout::<NV, NF>::F),
            s: self.s + dx[Layout::<NV, NF>::S],
            b: self.b + dx.fixed_rows::<NF>(Layout::<NV, NF>::B),
        }
    }

    /// Whether every component is finite.
    pub(crate) fn is_finite(&self) -> bool {
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        finite(self.q.as_slice())
            && finite(self.v.as_slice())
            && finite(self.f.as_slice())
            && self.s.is_finite()
            && finite(self.b.as_slice())
    }

    /// x (-) y: the error-state vector d with y (+) d = x (the attitude
    /// difference as a body-frame rotation vector).
    #[cfg_attr(not(feature = "std"), allow(dead_code))] // used by the smoother
    pub(crate) fn minus<G: GeneratedModel<NQ, NV, NU, NF>, const NU: usize, const NX: usize>(
        &self,
        y: &Self,
    ) -> SVector<f64, NX> {
        let mut d = SVector::<f64, NX>::zeros();
        d.fixed_rows_mut::<NV>(0).copy_from(&crate::manifold::difference::<G, NQ, NV, NU, NF>(&y.q, &self.q));
        d.fixed_rows_mut::<NV>(Layout::<NV, NF>::V).copy_from(&(self.v - y.v));
        d.fixed_rows_mut::<NF>(Layout::<NV, NF>::F).copy_from(&(self.f - y.f));
        d[Layout::<NV, NF>::S] = self.s - y.s;
        d.fixed_rows_mut::<NF>(Layout::<NV, NF>::B).copy_from(&(self.b - y.b));
        d
    }
}

/// Everything the filter carries from one sample to the next but the
/// covariance, which the filter double-buffers.
#[derive(Clone, Copy, Debug)]
pub(crate) struct State<const NQ: usize, const NV: usize, const NU: usize, const NF: usize> {
    pub(crate) x: Nominal<NQ, NV, NF>,
    /// The input applied from t on.
    pub(crate) u: SVector<f64, NU>,
    /// Samples in a row with a mean NIS above [`super::DIVERGENCE_NIS`].
    pub(crate) streak: u32,
    /// Samples in a row whose arm channels were consistent (mean NIS below
    /// [`super::JUMP_CALM_NIS`]): a jump is believed only after a calm stretch.
    pub(crate) calm: u32,
    /// Samples since a jump event began (0: none), see [`super::JUMP_EVENT_SAMPLES`].
    pub(crate) event: u32,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spatial4::Spatial4;

    #[test]
    fn plus_and_minus_are_inverse_on_the_manifold() {
        // A spatial model: the attitude error is a rotation vector, so a
        // plain subtraction of quaternions would not come back.
        let mut q = SVector::<f64, 15>::zeros();
        q[3] = 1.0;
        let x = Nominal::<15, 14, 3> { q, v: SVector::repeat(0.1), f: SVector::zeros(), s: 1.0, b: SVector::zeros() };
        let dx = SVector::<f64, 35>::from_fn(|i, _| 0.01 * (i as f64 + 1.0) * if i % 2 == 0 { 1.0 } else { -1.0 });
        let y = x.plus::<Spatial4, 8, 35>(&dx);
        let back: SVector<f64, 35> = y.minus::<Spatial4, 8, 35>(&x);
        assert!((back - dx).norm() < 1e-14, "{}", (back - dx).norm());
    }
}
