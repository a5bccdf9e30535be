// The static storage a C caller reserves for one estimator: an upper
// bound of its size from the model's dimensions and the largest work
// array of its generated code, the same formula on both sides. The header
// writer prints it as AM_<MODEL>_ESTIMATOR_SIZE; the library asserts, when
// it compiles, that every estimator fits (so the bound can never be too
// small, and a change that makes it so fails the build).
//
// Self-contained (no `crate::` paths): the header writer includes it.

/// The alignment every estimator's storage gets, at least.
pub const ESTIMATOR_ALIGN: usize = 16;

/// Bytes that hold an estimator of a model with `nq` coordinates, `nv`
/// speeds, `nu` inputs, `nf` force components and `np` parameters whose
/// largest generated work array set has `work` elements (integer and real
/// together). The Kalman filter is the largest estimator: its covariance,
/// double-buffered (2 nx^2 with nx = 2 nv + 2 nf + 1), dominates; the rest
/// is its state, its settings, the model's parameters and the work arrays,
/// with room to spare, rounded up to a cache line.
pub const fn estimator_storage_bound(nq: usize, nv: usize, nu: usize, nf: usize, np: usize, work: usize) -> usize {
    let nx = 2 * nv + 2 * nf + 1;
    let words = 2 * nx * nx + 4 * nx + np + 2 * nq + 8 * nv + 4 * nf + 2 * nu + work + 64;
    (8 * words).div_ceil(64) * 64
}
