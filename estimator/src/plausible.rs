//! Physical plausibility: the bounds every sample an estimate takes must
//! lie within. A finite but absurd value (a position of 1e154 m, a thrust
//! of 1e308 N, a negative thrust, a tendon pulling a kilotonne) is not a
//! measurement: fed to the generated code it overflows, or it poisons an
//! estimator's state so that every later sample fails. Such a sample is
//! refused with [`crate::Error::Implausible`], naming the field, its value
//! and the bound, and the estimator is left as it was.
//!
//! The defaults are derived from the model ([`Plausibility::for_model`])
//! and generous: they catch unit mistakes and corrupted values, never a
//! flight.

use crate::{Error, GeneratedModel, InputKind};

/// The bounds a sample must lie within; see the module documentation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plausibility {
    /// Largest |base position| component [m]. Default 1e5 (100 km from
    /// the origin of the local frame).
    pub max_position: f64,
    /// Largest |angle| of a planar base's pitch or a joint [rad]. Default
    /// 100 (16 turns).
    pub max_angle: f64,
    /// Largest |base velocity| component [m/s]. Default 100.
    pub max_speed: f64,
    /// Largest |rate| of the base's rotation or of a joint [rad/s].
    /// Default 100 (a gyroscope saturates near 35).
    pub max_rate: f64,
    /// A thrust may lie outside its rotor's limits by this fraction of the
    /// larger limit's magnitude (default 0.5: for limits [0, 5] N, thrusts
    /// in [-2.5, 7.5] N are taken).
    pub thrust_margin: f64,
    /// Largest tendon tension [N]. Default ten times the rotors' combined
    /// largest thrust (1e4 N if a rotor has no upper limit).
    pub max_tension: f64,
    /// Largest |accelerometer| component [m/s^2]. Default 1000 (100 g).
    pub max_acceleration: f64,
    /// The longest interval between two samples [s]: a later sample is a
    /// jump of the clock (see `crate::timing`). Default 1.
    pub max_interval: f64,
    /// Largest |t| [s]. Default 1e10: time since boot, or since the Unix
    /// epoch (1.7e9 s in 2024) as ROS bags stamp it, but not 1e308.
    pub max_time: f64,
}

impl Plausibility {
    /// The defaults for model `G`, as documented on each field.
    pub fn for_model<
        G: GeneratedModel<NQ, NV, NU, NF>,
        const NQ: usize,
        const NV: usize,
        const NU: usize,
        const NF: usize,
    >() -> Self {
        let thrust: f64 = G::INPUTS.iter().filter(|i| i.kind == InputKind::Thrust).map(|i| i.max).sum();
        let max_tension = if thrust.is_finite() && thrust > 0.0 { 10.0 * thrust } else { 1e4 };
        Self {
            max_position: 1e5,
            max_angle: 100.0,
            max_speed: 100.0,
            max_rate: 100.0,
            thrust_margin: 0.5,
            max_tension,
            max_acceleration: 1e3,
            max_interval: 1.0,
            max_time: 1e10,
        }
    }

    /// Every bound must be positive (and the margin non-negative); NaN is
    /// refused.
    pub(crate) fn check(&self) -> Result<(), Error> {
        for (name, value) in [
            ("max_position", self.max_position),
            ("max_angle", self.max_angle),
            ("max_speed", self.max_speed),
            ("max_rate", self.max_rate),
            ("max_tension", self.max_tension),
            ("max_acceleration", self.max_acceleration),
            ("max_interval", self.max_interval),
            ("max_time", self.max_time),
        ] {
            if value.is_nan() || value <= 0.0 {
                return Err(Error::InvalidSetting { name, value });
            }
        }
        if self.thrust_margin.is_nan() || self.thrust_margin < 0.0 {
            return Err(Error::InvalidSetting { name: "thrust_margin", value: self.thrust_margin });
        }
        Ok(())
    }

    /// The range thrust input `i` of model `G` may take.
    pub fn thrust_range<
        G: GeneratedModel<NQ, NV, NU, NF>,
        const NQ: usize,
        const NV: usize,
        const NU: usize,
        const NF: usize,
    >(
        &self,
        i: usize,
    ) -> (f64, f64) {
        let spec = G::INPUTS[i];
        let scale = spec.min.abs().max(if spec.max.is_finite() { spec.max.abs() } else { 0.0 });
        let margin = self.thrust_margin * scale;
        (spec.min - margin, spec.max + margin)
    }
}

/// `Err(Implausible)` for the first of `values` (elements `offset..` of
/// `field`) whose magnitude exceeds `bound`.
#[inline(always)]
pub(crate) fn within(
    field: &'static str,
    offset: usize,
    values: &[f64],
    bound: f64,
    limit: &'static str,
) -> Result<(), Error> {
    let mut fine = true;
    for v in values {
        fine &= v.abs() <= bound;
    }
    if fine {
        Ok(())
    } else {
        Err(outside(field, offset, values, bound, limit))
    }
}

#[cold]
#[inline(never)]
fn outside(field: &'static str, offset: usize, values: &[f64], bound: f64, limit: &'static str) -> Error {
    let i = values.iter().position(|v| v.is_nan() || v.abs() > bound).unwrap_or(0);
    Error::Implausible { field, index: offset + i, value: values.get(i).copied().unwrap_or(f64::NAN), bound, limit }
}

/// A sample's q, v and u within `bounds` for model `G` (q and v finite,
/// the quaternion checked, already).
#[inline(always)]
pub(crate) fn sample<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    bounds: &Plausibility,
    q: &[f64],
    v: &[f64],
    u: &[f64],
) -> Result<(), Error> {
    // Positions and speeds are the first NF entries (the space's
    // dimensions); the quaternion has its own check; the rest are angles
    // and rates.
    within("q", 0, &q[..NF], bounds.max_position, "max_position")?;
    let angles = match G::QUATERNION {
        Some(iq) => iq + 4,
        None => NF,
    };
    within("q", angles, &q[angles..], bounds.max_angle, "max_angle")?;
    within("v", 0, &v[..NF], bounds.max_speed, "max_speed")?;
    within("v", NF, &v[NF..], bounds.max_rate, "max_rate")?;
    inputs::<G, NQ, NV, NU, NF>(bounds, u)
}

/// u within `bounds`: each thrust in its rotor's range, each tension at
/// most the largest (tensions are non-negative, checked already).
#[inline(always)]
pub(crate) fn inputs<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    bounds: &Plausibility,
    u: &[f64],
) -> Result<(), Error> {
    for (i, (spec, &value)) in G::INPUTS.iter().zip(u).enumerate() {
        match spec.kind {
            InputKind::Thrust => {
                let (lo, hi) = bounds.thrust_range::<G, NQ, NV, NU, NF>(i);
                if value < lo || value > hi {
                    let bound = if value < lo { lo } else { hi };
                    return Err(Error::Implausible { field: "u", index: i, value, bound, limit: "thrust range" });
                }
            }
            InputKind::Tension => {
                if value > bounds.max_tension {
                    return Err(Error::Implausible {
                        field: "u",
                        index: i,
                        value,
                        bound: bounds.max_tension,
                        limit: "max_tension",
                    });
                }
            }
        }
    }
    Ok(())
}
