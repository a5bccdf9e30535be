//! What the filter measures and how it models what it does not know:
//! [`KalmanSettings`], its defaults and their checks.

use nalgebra::SVector;

use crate::{Error, GeneratedModel};

/// What the filter measures and how it models what it does not know.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KalmanSettings<const NV: usize> {
    /// Standard deviation of each measured configuration component, per
    /// tangent coordinate (base position [m], attitude as a body-frame
    /// rotation vector [rad], joint angles [rad]); infinite: not measured.
    pub sigma_q: SVector<f64, NV>,
    /// Standard deviation of each measured speed [m/s, rad/s]; infinite: not measured.
    pub sigma_v: SVector<f64, NV>,
    /// Accelerometer noise per axis at the sample rate [m/s^2] (noise
    /// density times the square root of half the sample rate); `None`: no
    /// accelerometer.
    pub sigma_acc: Option<f64>,
    /// Random-walk intensity of the force [N/sqrt(s)]: how fast the filter
    /// lets the force change. Larger follows contact faster, smaller reads
    /// less noise.
    pub force_rate: f64,
    /// Process noise density on each v' [(m/s^2)/sqrt(Hz), (rad/s^2)/sqrt(Hz)]:
    /// the model's error.
    pub acceleration_noise: SVector<f64, NV>,
    /// The force's random-walk intensity over an interval whose innovations
    /// say the force jumped [N/sqrt(s)] (0: never); see `jump_nis`.
    pub jump_force_rate: f64,
    /// The mean normalised innovation squared of the q and v channels at
    /// the prediction above which an interval counts as a jump (a
    /// consistent filter's mean is 1, its spread about sqrt(2 / channels)).
    pub jump_nis: f64,
    /// Estimate the common thrust-scale factor s (otherwise s = 1).
    pub estimate_thrust_scale: bool,
    /// Random-walk intensity of s [1/sqrt(s)].
    pub thrust_scale_rate: f64,
    /// Random-walk intensity of the accelerometer bias [(m/s^2)/sqrt(s)].
    pub bias_rate: f64,
    /// Prior standard deviations of f [N], s and b [m/s^2].
    pub initial_force_std: f64,
    /// See `initial_force_std`.
    pub initial_thrust_scale_std: f64,
    /// See `initial_force_std`.
    pub initial_bias_std: f64,
}

/// Process noise density on a position-controlled joint's v'
/// [(rad/s^2)/sqrt(Hz)]: the filter does not know the servo's torque, so
/// it holds the servo's rate and lets its encoder move it (a random walk
/// of the rate: 0.4 rad/s of spread after a 24 Hz encoder's 42 ms).
pub const SERVO_ACCELERATION_NOISE: f64 = 2.0;

impl<const NV: usize> KalmanSettings<NV> {
    /// The defaults for model `G`: the realistic sensor set of the
    /// project's study (motion capture and encoders: base position 0.5 mm,
    /// attitude 2 mrad, joint angles 0.44 mrad; base velocity 10 mm/s, body
    /// rate 5 mrad/s, joint rates 50 mrad/s), no accelerometer; the force a
    /// random walk of 0.05 N/sqrt(s) starting at 0 +- 0.02 N (the filter
    /// starts in free flight, as the observer does); process noise 0.0025
    /// m/s^2, 0.025 rad/s^2 and 0.25 rad/s^2 per sqrt(Hz) on base
    /// translation, base rotation and joints; thrust-scale estimation off
    /// (rate 0.02/sqrt(s), prior 0.2 when on); a position-controlled joint's
    /// rate a random walk of [`SERVO_ACCELERATION_NOISE`]; accelerometer bias rate
    /// 0.002 (m/s^2)/sqrt(s), prior 0.3 m/s^2. The force rate and the
    /// prior were chosen on the planar wall study at realistic noise
    /// (`docs/estimators.md`): a faster force model follows contact sooner
    /// and reads more noise.
    pub fn defaults<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NU: usize, const NF: usize>() -> Self {
        let per_kind = |translation: f64, rotation: f64, joint: f64| {
            SVector::<f64, NV>::from_fn(|i, _| match i {
                i if i < NF => translation,
                i if i < G::BASE_VELOCITIES => rotation,
                _ => joint,
            })
        };
        Self {
            sigma_q: per_kind(5e-4, 2e-3, 4.4e-4),
            sigma_v: per_kind(1e-2, 5e-3, 5e-2),
            sigma_acc: None,
            force_rate: 0.05,
            jump_force_rate: 300.0,
            jump_nis: 9.0,
            acceleration_noise: SVector::from_fn(|i, _| {
                if G::ESTIMATE_ROWS[i] {
                    per_kind(0.0025, 0.025, 0.25)[i]
                } else {
                    SERVO_ACCELERATION_NOISE
                }
            }),
            estimate_thrust_scale: false,
            thrust_scale_rate: 0.02,
            bias_rate: 2e-3,
            initial_force_std: 0.02,
            initial_thrust_scale_std: 0.2,
            initial_bias_std: 0.3,
        }
    }

    pub(crate) fn check(&self) -> Result<(), Error> {
        let positive_or_inf = |x: f64| x > 0.0 && !x.is_nan();
        let nonneg = |x: f64| x >= 0.0 && x.is_finite();
        for (i, &s) in self.sigma_q.iter().chain(self.sigma_v.iter()).enumerate() {
            if !positive_or_inf(s) {
                return Err(Error::InvalidSetting { name: if i < NV { "sigma_q" } else { "sigma_v" }, value: s });
            }
        }
        if let Some(s) = self.sigma_acc {
            if !(s > 0.0 && s.is_finite()) {
                return Err(Error::InvalidSetting { name: "sigma_acc", value: s });
            }
        }
        for (name, value) in [
            ("force_rate", self.force_rate),
            ("jump_force_rate", self.jump_force_rate),
            ("jump_nis", self.jump_nis),
            ("thrust_scale_rate", self.thrust_scale_rate),
            ("bias_rate", self.bias_rate),
            ("initial_force_std", self.initial_force_std),
            ("initial_thrust_scale_std", self.initial_thrust_scale_std),
            ("initial_bias_std", self.initial_bias_std),
        ] {
            if !nonneg(value) {
                return Err(Error::InvalidSetting { name, value });
            }
        }
        if let Some(&a) = self.acceleration_noise.iter().find(|a| !nonneg(**a)) {
            return Err(Error::InvalidSetting { name: "acceleration_noise", value: a });
        }
        Ok(())
    }
}
