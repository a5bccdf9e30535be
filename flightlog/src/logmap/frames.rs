//! Flight-stack frames to the project's: a NED world and an FRD body (PX4,
//! ArduPilot) to the z-up ENU world and the FLU body (docs/conventions.md).
//! Every conversion is a permutation with sign flips, and the attitude one
//! quaternion product on each side.

/// (x, y, z)_ENU from (x, y, z)_NED: east is NED's y, north its x, up −z.
pub fn ned_to_enu(v: [f64; 3]) -> [f64; 3] {
    [v[1], v[0], -v[2]]
}

/// (x, y, z)_FLU from (x, y, z)_FRD: forward stays, left is −right, up −down.
pub fn frd_to_flu(v: [f64; 3]) -> [f64; 3] {
    [v[0], -v[1], -v[2]]
}

/// Hamilton product a ⊗ b, scalar first.
fn product(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
    [
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ]
}

/// The attitude q_ENU←FLU from PX4's q_NED←FRD (Hamilton, scalar first):
/// q_ENU←NED ⊗ q ⊗ q_FRD←FLU, with q_ENU←NED = (0, √½, √½, 0) (a half turn
/// about the bisector of north and east) and q_FRD←FLU = (0, 1, 0, 0) (a
/// half turn about x). The sign is chosen with a non-negative scalar part,
/// so that a log's quaternion does not flip sign from sample to sample.
pub fn frd_ned_to_flu_enu(q: [f64; 4]) -> [f64; 4] {
    let h = core::f64::consts::FRAC_1_SQRT_2;
    let r = product(product([0.0, h, h, 0.0], q), [0.0, 1.0, 0.0, 0.0]);
    if r[0] < 0.0 {
        r.map(|x| -x)
    } else {
        r
    }
}

/// The inverse of [`frd_ned_to_flu_enu`], for writing a log in PX4's
/// frames: both half turns are their own inverses up to sign, so it is the
/// same product.
pub fn flu_enu_to_frd_ned(q: [f64; 4]) -> [f64; 4] {
    frd_ned_to_flu_enu(q)
}

/// (x, y, z)_NED from (x, y, z)_ENU: the swap is its own inverse.
pub fn enu_to_ned(v: [f64; 3]) -> [f64; 3] {
    ned_to_enu(v)
}

/// (x, y, z)_FRD from (x, y, z)_FLU: the flip is its own inverse.
pub fn flu_to_frd(v: [f64; 3]) -> [f64; 3] {
    frd_to_flu(v)
}

#[cfg(test)]
mod tests {
    //! Fails on: a swapped or unsigned axis, a quaternion product in the
    //! wrong order, a half turn about the wrong axis. The reference is the
    //! rotation matrix built by hand from the frames' definitions.
    use super::*;

    fn rotate(q: [f64; 4], v: [f64; 3]) -> [f64; 3] {
        let p = product(product(q, [0.0, v[0], v[1], v[2]]), [q[0], -q[1], -q[2], -q[3]]);
        [p[1], p[2], p[3]]
    }

    /// Any attitude: a body vector taken to the world by PX4's quaternion
    /// and converted to ENU equals the FLU vector taken by the converted one.
    #[test]
    fn the_converted_attitude_rotates_converted_vectors() {
        let n = (0.3f64 * 0.3 + 0.5 * 0.5 + 0.2 * 0.2 + 0.7 * 0.7).sqrt();
        let q_ned = [0.3 / n, -0.5 / n, 0.2 / n, 0.7 / n];
        let q_enu = frd_ned_to_flu_enu(q_ned);
        for v_frd in [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.3, -2.0, 0.5]] {
            let world_ned = rotate(q_ned, v_frd);
            let world_enu = rotate(q_enu, frd_to_flu(v_frd));
            let expected = ned_to_enu(world_ned);
            for k in 0..3 {
                assert!((world_enu[k] - expected[k]).abs() < 1e-14, "{v_frd:?}: {world_enu:?} vs {expected:?}");
            }
        }
        let back = flu_enu_to_frd_ned(q_enu);
        let sign = if back[0] * q_ned[0] < 0.0 { -1.0 } else { 1.0 };
        for k in 0..4 {
            assert!((back[k] * sign - q_ned[k]).abs() < 1e-14);
        }
    }

    /// Level and facing north in NED is, in ENU/FLU, level and facing north:
    /// a yaw of +90 degrees from east (ENU's x).
    #[test]
    fn level_facing_north_is_a_quarter_turn_from_east() {
        let q = frd_ned_to_flu_enu([1.0, 0.0, 0.0, 0.0]);
        let h = core::f64::consts::FRAC_1_SQRT_2;
        let expected = [h, 0.0, 0.0, h];
        for k in 0..4 {
            assert!((q[k] - expected[k]).abs() < 1e-15, "{q:?}");
        }
        assert_eq!(ned_to_enu([1.0, 2.0, 3.0]), [2.0, 1.0, -3.0]);
        assert_eq!(frd_to_flu([1.0, 2.0, 3.0]), [1.0, -2.0, -3.0]);
    }
}
