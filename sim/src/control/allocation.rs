//! Rotor allocation: body torques and collective thrust into rotor thrusts
//! through the model's own rotor map, so any layout (a quadrotor, a
//! hexarotor, tilted rotors) needs no code.
//!
//! The map B (6 x rotors) takes rotor thrusts to the base's body-frame
//! wrench: the base rows of the generated input matrix A(q), the force
//! rotated into the body frame. With B+ its pseudo-inverse, a desired
//! collective thrust T along body z and torques (tau_x, tau_y, tau_z) ask for
//! u = T u_T + u_rp + u_yaw, u_T = B+ e_z, u_rp = B+ (0, 0, 0, tau_x, tau_y, 0),
//! u_yaw = B+ (0, .., tau_z) (zero lateral force: tilted rotors cancel
//! their sideways components).
//!
//! When that leaves a rotor's limits, the priority is:
//! 1. roll and pitch torque (attitude, hence position, depends on them),
//! 2. collective thrust: T moves to the nearest value that keeps every
//!    rotor in its limits with the full roll and pitch torque; if none
//!    does, the roll/pitch torque is scaled down (bisection) until one does;
//! 3. yaw torque, which rotor reaction torques provide weakly: scaled down
//!    to what still fits.

use estimator::nalgebra::{DMatrix, DVector};

/// The result of one allocation.
#[derive(Clone, Debug, PartialEq)]
pub struct Allocation {
    /// Rotor thrusts [N], within their limits.
    pub thrusts: DVector<f64>,
    /// Whether anything was cut (thrust moved or a torque scaled).
    pub saturated: bool,
}

/// The part of `direction` that keeps `base + s direction` in [lo, hi]:
/// the largest s in [0, 1].
fn largest_fraction(base: &DVector<f64>, direction: &DVector<f64>, lo: &[f64], hi: &[f64]) -> f64 {
    let mut s: f64 = 1.0;
    for i in 0..base.len() {
        let (b, d) = (base[i], direction[i]);
        if d > 0.0 && b + d > hi[i] {
            s = s.min(((hi[i] - b) / d).max(0.0));
        } else if d < 0.0 && b + d < lo[i] {
            s = s.min(((lo[i] - b) / d).max(0.0));
        }
    }
    s
}

/// The interval of collective thrusts T with lo <= base + T unit <= hi
/// (rotors with no share of the thrust must already fit).
fn thrust_interval(base: &DVector<f64>, unit: &DVector<f64>, lo: &[f64], hi: &[f64]) -> Option<(f64, f64)> {
    let (mut t_lo, mut t_hi) = (f64::NEG_INFINITY, f64::INFINITY);
    for i in 0..base.len() {
        let (b, k) = (base[i], unit[i]);
        if k.abs() < 1e-12 {
            if b < lo[i] - 1e-12 || b > hi[i] + 1e-12 {
                return None;
            }
            continue;
        }
        let (a, c) = ((lo[i] - b) / k, (hi[i] - b) / k);
        t_lo = t_lo.max(a.min(c));
        t_hi = t_hi.min(a.max(c));
    }
    (t_lo <= t_hi).then_some((t_lo, t_hi))
}

/// A rotor layout's allocation: the pseudo-inverse of its body wrench map,
/// factorised once (the map is constant in the body frame), and the rotor
/// limits.
#[derive(Clone, Debug, PartialEq)]
pub struct Allocator {
    pinv: DMatrix<f64>,
    lo: Vec<f64>,
    hi: Vec<f64>,
}

impl Allocator {
    /// For the body wrench map `map` (6 x rotors) and rotor limits [N].
    pub fn new(map: &DMatrix<f64>, lo: Vec<f64>, hi: Vec<f64>) -> Self {
        let pinv = map.clone().pseudo_inverse(1e-10).unwrap_or_else(|_| DMatrix::zeros(map.ncols(), 6));
        Self { pinv, lo, hi }
    }

    /// Allocates collective thrust `thrust` [N] and body torques `torque` [N m].
    pub fn allocate(&self, thrust: f64, torque: [f64; 3]) -> Allocation {
        allocate(&self.pinv, thrust, torque, &self.lo, &self.hi)
    }
}

/// The priorities of the module documentation, with `pinv` the map's pseudo-inverse.
fn allocate(pinv: &DMatrix<f64>, thrust: f64, torque: [f64; 3], lo: &[f64], hi: &[f64]) -> Allocation {
    let n = pinv.nrows();
    let column = |w: [f64; 6]| pinv * DVector::from_column_slice(&w);
    let unit = column([0.0, 0.0, 1.0, 0.0, 0.0, 0.0]);
    let roll_pitch = column([0.0, 0.0, 0.0, torque[0], torque[1], 0.0]);
    let yaw = column([0.0, 0.0, 0.0, 0.0, 0.0, torque[2]]);
    let mut saturated = false;

    // 1 and 2: the largest roll/pitch fraction with some feasible thrust,
    // then the thrust nearest the request.
    let mut fraction = 1.0;
    let mut interval = thrust_interval(&roll_pitch, &unit, lo, hi);
    if interval.is_none() {
        saturated = true;
        let (mut a, mut b) = (0.0, 1.0);
        for _ in 0..40 {
            let mid = 0.5 * (a + b);
            if thrust_interval(&(&roll_pitch * mid), &unit, lo, hi).is_some() {
                a = mid;
            } else {
                b = mid;
            }
        }
        fraction = a;
        interval = thrust_interval(&(&roll_pitch * fraction), &unit, lo, hi);
    }
    let base = &roll_pitch * fraction;
    let t = match interval {
        Some((t_lo, t_hi)) => {
            let t = thrust.clamp(t_lo, t_hi);
            saturated |= t != thrust;
            t
        }
        None => thrust,
    };
    let base = base + &unit * t;
    // 3: as much yaw torque as fits.
    let s = largest_fraction(&base, &yaw, lo, hi);
    saturated |= s < 1.0;
    let mut thrusts = base + yaw * s;
    for i in 0..n {
        // Rounding only: the steps above kept every rotor in its limits.
        thrusts[i] = thrusts[i].clamp(lo[i], hi[i]);
    }
    Allocation { thrusts, saturated }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An X quadrotor's body wrench map (arm r, reaction coefficient c, spins +-).
    fn quad() -> DMatrix<f64> {
        let d = 0.1 / 2f64.sqrt();
        let pos = [(d, d), (-d, d), (-d, -d), (d, -d)];
        let spin = [1.0, -1.0, 1.0, -1.0];
        DMatrix::from_fn(6, 4, |r, c| match r {
            2 => 1.0,
            3 => pos[c].1,
            4 => -pos[c].0,
            5 => 0.01 * spin[c],
            _ => 0.0,
        })
    }

    fn allocate(b: &DMatrix<f64>, thrust: f64, torque: [f64; 3], lo: &[f64], hi: &[f64]) -> Allocation {
        Allocator::new(b, lo.to_vec(), hi.to_vec()).allocate(thrust, torque)
    }

    #[test]
    fn within_limits_the_wrench_is_exact() {
        let b = quad();
        let a = allocate(&b, 6.0, [0.05, -0.03, 0.01], &[0.0; 4], &[5.0; 4]);
        assert!(!a.saturated);
        let w = &b * &a.thrusts;
        for (got, want) in w.iter().zip([0.0, 0.0, 6.0, 0.05, -0.03, 0.01]) {
            assert!((got - want).abs() < 1e-12, "{w}");
        }
    }

    #[test]
    fn yaw_gives_way_first_then_thrust_but_never_roll_and_pitch() {
        let b = quad();
        // Near full thrust with a large yaw request: yaw is cut, thrust and roll kept.
        let a = allocate(&b, 19.0, [0.02, 0.0, 0.2], &[0.0; 4], &[5.0; 4]);
        let w = &b * &a.thrusts;
        assert!(a.saturated);
        assert!((w[3] - 0.02).abs() < 1e-12 && (w[2] - 19.0).abs() < 1e-9, "{w}");
        assert!(w[5] < 0.2);
        // Full thrust asked with a roll torque: the thrust gives way.
        let a = allocate(&b, 20.0, [0.1, 0.0, 0.0], &[0.0; 4], &[5.0; 4]);
        let w = &b * &a.thrusts;
        assert!((w[3] - 0.1).abs() < 1e-12 && w[2] < 20.0, "{w}");
        assert!(a.thrusts.iter().all(|&u| (0.0..=5.0).contains(&u)));
        // A roll torque no thrust can carry is scaled, with every rotor in its limits.
        let a = allocate(&b, 10.0, [2.0, 0.0, 0.0], &[0.0; 4], &[5.0; 4]);
        assert!(a.thrusts.iter().all(|&u| (0.0..=5.0).contains(&u)));
        let w = &b * &a.thrusts;
        assert!(w[3] > 0.3 && w[3] < 2.0, "{w}");
    }
}
