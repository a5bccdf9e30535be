//! First-order low-pass filtering with exact discretisation, shared by the
//! momentum observer and the filtered dynamic estimate so that both see the
//! same bandwidth the same way.
//!
//! y' = w (x - y) with x constant over a sample interval dt has the exact
//! solution y_k = a y_{k-1} + (1 - a) x, a = exp(-w dt). The exponentials
//! are recomputed only when dt changes by more than a part in 1e9 (a fixed
//! rate loop pays for them once, whatever the rounding of its timestamps;
//! the factor then differs from the exact one by less than w dt 1e-9), and
//! only once when every channel has the same corner frequency.

use nalgebra::{ComplexField, SVector};

use crate::Error;

/// Per-channel decay factors a_i = exp(-w_i dt), cached for the last dt.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Decay<const N: usize> {
    /// Corner frequencies w_i = 2 pi f_i [rad/s].
    omega: SVector<f64, N>,
    /// All channels share one corner frequency: one exponential.
    uniform: bool,
    dt: f64,
    decay: SVector<f64, N>,
}

/// Relative change of dt below which the cached factors are reused.
const DT_TOLERANCE: f64 = 1e-9;

impl<const N: usize> Decay<N> {
    /// `bandwidth_hz`: corner frequency of each channel [Hz], finite and positive.
    pub(crate) fn new(bandwidth_hz: &SVector<f64, N>) -> Result<Self, Error> {
        if let Some(index) = bandwidth_hz.iter().position(|b| !(b.is_finite() && *b > 0.0)) {
            return Err(Error::InvalidBandwidth { index, value: bandwidth_hz[index] });
        }
        let uniform = bandwidth_hz.iter().all(|b| *b == bandwidth_hz[0]);
        Ok(Self { omega: bandwidth_hz * (2.0 * core::f64::consts::PI), uniform, dt: f64::NAN, decay: SVector::zeros() })
    }

    pub(crate) fn omega(&self) -> &SVector<f64, N> {
        &self.omega
    }

    /// exp(-w dt), per channel.
    pub(crate) fn at(&mut self, dt: f64) -> &SVector<f64, N> {
        // A fresh cache (NaN dt) never matches.
        let cached = (dt - self.dt).abs() <= DT_TOLERANCE * dt;
        if !cached {
            self.dt = dt;
            self.decay = if self.uniform {
                SVector::repeat(ComplexField::exp(-self.omega[0] * dt))
            } else {
                self.omega.map(|w| ComplexField::exp(-w * dt))
            };
        }
        &self.decay
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;

    #[test]
    fn decay_is_the_exact_first_order_response() {
        let mut d = Decay::new(&Vector2::new(1.0, 10.0)).unwrap();
        let a = *d.at(0.01);
        assert!((a[0] - (-2.0 * core::f64::consts::PI * 0.01).exp()).abs() < 1e-15);
        // Filtering a unit step for 1 s in steps of 10 ms lands on 1 - exp(-w t).
        let mut y = Vector2::zeros();
        for _ in 0..100 {
            let a = *d.at(0.01);
            y = a.component_mul(&y) + (Vector2::repeat(1.0) - a);
        }
        let exact =
            Vector2::new(1.0 - (-2.0 * core::f64::consts::PI).exp(), 1.0 - (-20.0 * core::f64::consts::PI).exp());
        assert!((y - exact).norm() < 1e-12, "{y} vs {exact}");
    }

    #[test]
    fn bandwidth_must_be_positive() {
        assert_eq!(Decay::new(&Vector2::new(1.0, 0.0)), Err(Error::InvalidBandwidth { index: 1, value: 0.0 }));
        assert!(Decay::new(&Vector2::new(f64::NAN, 1.0)).is_err());
    }
}
