//! Input checks shared by every entry point.

use nalgebra::{ComplexField, SVector};

use crate::{Error, GeneratedModel, InputKind, Model};

pub use crate::limits::QUATERNION_TOLERANCE;

// Inlined so the loop sees the constant length of the caller's vector and
// unrolls into a few branch-free compares; only the error path, out of
// line, looks for the index.
#[inline(always)]
pub(crate) fn finite(field: &'static str, values: &[f64]) -> Result<(), Error> {
    let mut all_finite = true;
    for v in values {
        all_finite &= v.is_finite();
    }
    if all_finite {
        Ok(())
    } else {
        Err(non_finite(field, values))
    }
}

#[cold]
#[inline(never)]
fn non_finite(field: &'static str, values: &[f64]) -> Error {
    let index = values.iter().position(|v| !v.is_finite()).unwrap_or(0);
    Error::NonFinite { field, index, value: values.get(index).copied().unwrap_or(f64::NAN) }
}

/// A configuration: finite, and its attitude quaternion (if the model has
/// one) of unit norm within [`QUATERNION_TOLERANCE`]. Returns q with the
/// quaternion normalised, which every function of the model then uses.
#[inline(always)]
pub(crate) fn configuration<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    field: &'static str,
    q: &SVector<f64, NQ>,
) -> Result<SVector<f64, NQ>, Error> {
    finite(field, q.as_slice())?;
    let mut q = *q;
    if let Some(i) = G::QUATERNION {
        let norm = ComplexField::sqrt(q[i] * q[i] + q[i + 1] * q[i + 1] + q[i + 2] * q[i + 2] + q[i + 3] * q[i + 3]);
        if (norm - 1.0).abs() > QUATERNION_TOLERANCE || norm.is_nan() {
            return Err(Error::QuaternionNotUnit { field, norm });
        }
        for k in i..i + 4 {
            q[k] /= norm;
        }
    }
    Ok(q)
}

/// `u` must be finite and every tendon tension non-negative.
#[inline(always)]
pub(crate) fn input<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    u: &[f64],
) -> Result<(), Error> {
    finite("u", u)?;
    for (index, (spec, &value)) in G::INPUTS.iter().zip(u).enumerate() {
        if spec.kind == InputKind::Tension && value < 0.0 {
            return Err(Error::NegativeTension { input: spec.name, index, value });
        }
    }
    Ok(())
}

/// A state and the input acting on it: q a valid configuration, v finite,
/// u a valid input. Returns the normalised configuration.
#[inline(always)]
pub(crate) fn state<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    q: &SVector<f64, NQ>,
    v: &SVector<f64, NV>,
    u: &SVector<f64, NU>,
) -> Result<SVector<f64, NQ>, Error> {
    let q = configuration::<G, NQ, NV, NU, NF>("q", q)?;
    finite("v", v.as_slice())?;
    input::<G, NQ, NV, NU, NF>(u.as_slice())?;
    Ok(q)
}

/// A state an estimate takes: [`state`] and within the model's
/// plausibility bounds.
#[inline(always)]
pub(crate) fn plausible_state<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    model: &Model<G, NQ, NV, NU, NF>,
    q: &SVector<f64, NQ>,
    v: &SVector<f64, NV>,
    u: &SVector<f64, NU>,
) -> Result<SVector<f64, NQ>, Error> {
    let q = state::<G, NQ, NV, NU, NF>(q, v, u)?;
    crate::plausible::sample::<G, NQ, NV, NU, NF>(model.plausibility(), q.as_slice(), v.as_slice(), u.as_slice())?;
    Ok(q)
}

/// Whether a sample (time, configuration, speeds, input) is one the
/// estimators of `model` take: finite, a unit quaternion within
/// [`QUATERNION_TOLERANCE`], no negative tension, within the model's
/// plausibility bounds. The error names the field and the bound. For the
/// readers that screen a log before an offline pass (the smoother).
pub fn check_sample<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    model: &Model<G, NQ, NV, NU, NF>,
    t: f64,
    q: &SVector<f64, NQ>,
    v: &SVector<f64, NV>,
    u: &SVector<f64, NU>,
) -> Result<(), Error> {
    sample::<G, NQ, NV, NU, NF>(model, t, q, v, u).map(|_| ())
}

/// One sample of a sample-by-sample estimator: a finite time and a
/// plausible state (the time's own plausibility is the clock's, see
/// `crate::timing::Clock`).
#[inline(always)]
pub(crate) fn sample<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    model: &Model<G, NQ, NV, NU, NF>,
    t: f64,
    q: &SVector<f64, NQ>,
    v: &SVector<f64, NV>,
    u: &SVector<f64, NU>,
) -> Result<SVector<f64, NQ>, Error> {
    finite("t", &[t])?;
    crate::plausible::within("t", 0, &[t], model.plausibility().max_time, "max_time")?;
    plausible_state::<G, NQ, NV, NU, NF>(model, q, v, u)
}

/// Results of generated code must be finite when the inputs were.
#[inline(always)]
pub(crate) fn result(function: &'static str, values: &[f64]) -> Result<(), Error> {
    finite("result", values).map_err(|e| match e {
        Error::NonFinite { index, .. } => Error::NonFiniteResult { function, index },
        other => other,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finite_names_the_first_bad_element() {
        assert_eq!(finite("q", &[0.0, 1.0, -2.0]), Ok(()));
        let err = finite("q", &[0.0, f64::NAN, f64::INFINITY]).unwrap_err();
        assert!(matches!(err, Error::NonFinite { field: "q", index: 1, .. }));
        let err = finite("v", &[0.0, 1.0, f64::NEG_INFINITY]).unwrap_err();
        assert!(matches!(err, Error::NonFinite { field: "v", index: 2, .. }));
    }

    #[test]
    fn finite_accepts_extreme_finite_values() {
        assert_eq!(finite("q", &[f64::MAX, -f64::MAX, f64::MIN_POSITIVE, 5e-324, -0.0]), Ok(()));
    }
}
