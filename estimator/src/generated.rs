//! The boundary to the CasADi-generated C: a table entry per function, the
//! work arrays, and one safe call that checks every buffer length before C
//! touches it.
//!
//! Internal: public only so that benchmarks can call the C directly beside
//! the Rust API; not part of the embedding API.

use crate::Error;
use core::ffi::c_int;

/// Signature of every CasADi-generated function:
/// `int f(const double** arg, double** res, long long* iw, double* w, int mem)`.
pub type CasadiEval = unsafe extern "C" fn(*const *const f64, *const *mut f64, *mut i64, *mut f64, c_int) -> c_int;

/// `int f_work(long long* sz_arg, long long* sz_res, long long* sz_iw, long long* sz_w)`:
/// the work-array sizes the compiled C itself reports.
pub type CasadiWorkSizes = unsafe extern "C" fn(*mut i64, *mut i64, *mut i64, *mut i64) -> c_int;

/// One generated function and the sizes its manifest records.
#[derive(Debug)]
pub struct CasadiFunction {
    /// Name without the model prefix (`dynamic_estimate`).
    pub name: &'static str,
    /// C symbol (`planar4_dynamic_estimate`).
    pub symbol: &'static str,
    /// Raw entry point. Calling it directly is unsafe: every `arg` and `res`
    /// pointer must address as many elements as `input_sizes` /
    /// `output_sizes` say, and `iw`, `w` at least `sz_iw`, `sz_w`.
    pub eval: CasadiEval,
    /// The compiled code's own report of its work-array sizes.
    pub work_sizes: CasadiWorkSizes,
    /// Elements of each input, in argument order (all dense, column-major).
    pub input_sizes: &'static [usize],
    /// Elements of each output.
    pub output_sizes: &'static [usize],
    /// Argument slots CasADi reads.
    pub sz_arg: usize,
    /// Result slots CasADi writes.
    pub sz_res: usize,
    /// Integer work elements.
    pub sz_iw: usize,
    /// Real work elements.
    pub sz_w: usize,
}

/// CasADi's integer and real work arrays.
pub trait WorkArrays: Clone + Default + core::fmt::Debug + Send + Sync + 'static {
    /// The two arrays, for one call.
    fn arrays(&mut self) -> (&mut [i64], &mut [f64]);
}

/// Work arrays of fixed sizes: each model names one per group of functions
/// (an estimator owns the one its functions need, not the largest).
#[derive(Clone, Debug)]
pub struct Work<const IW: usize, const W: usize> {
    iw: [i64; IW],
    w: [f64; W],
}

impl<const IW: usize, const W: usize> Default for Work<IW, W> {
    fn default() -> Self {
        Self { iw: [0; IW], w: [0.0; W] }
    }
}

impl<const IW: usize, const W: usize> WorkArrays for Work<IW, W> {
    fn arrays(&mut self) -> (&mut [i64], &mut [f64]) {
        (&mut self.iw, &mut self.w)
    }
}

impl CasadiFunction {
    /// (sz_arg, sz_res, sz_iw, sz_w) as reported by the compiled C, to check
    /// against the manifest's sizes, which the Rust buffers are built from.
    pub fn compiled_work_sizes(&self) -> [usize; 4] {
        let mut sz = [0i64; 4];
        let [a, r, i, w] = &mut sz;
        // SAFETY: the function only writes the four integers it is given.
        unsafe { (self.work_sizes)(a, r, i, w) };
        sz.map(|v| v as usize)
    }

    /// Evaluates the function on dense column-major buffers, `I` inputs and
    /// `O` outputs. Allocates nothing; every length is checked first, so a
    /// mismatch is an error, never a write out of bounds. Inlined so that
    /// for typed callers the checks fold against the constant table.
    #[inline(always)]
    pub fn call<W: WorkArrays, const I: usize, const O: usize>(
        &self,
        work: &mut W,
        inputs: [&[f64]; I],
        outputs: [&mut [f64]; O],
    ) -> Result<(), Error> {
        let size_error = |argument, expected, got| Error::ArgumentSize { function: self.name, argument, expected, got };
        let count_error = |what, expected, got| Error::ArgumentCount { function: self.name, what, expected, got };
        // CasADi reads sz_arg argument slots and writes sz_res result slots.
        if I != self.input_sizes.len() || I < self.sz_arg {
            return Err(count_error("inputs", self.input_sizes.len().max(self.sz_arg), I));
        }
        if O != self.output_sizes.len() || O < self.sz_res {
            return Err(count_error("outputs", self.output_sizes.len().max(self.sz_res), O));
        }
        for (i, (buf, &n)) in inputs.iter().zip(self.input_sizes).enumerate() {
            if buf.len() != n {
                return Err(size_error(i, n, buf.len()));
            }
        }
        for (i, (buf, &n)) in outputs.iter().zip(self.output_sizes).enumerate() {
            if buf.len() != n {
                return Err(size_error(I + i, n, buf.len()));
            }
        }
        let (iw, w) = work.arrays();
        if iw.len() < self.sz_iw || w.len() < self.sz_w {
            return Err(count_error("work arrays", self.sz_w + self.sz_iw, w.len() + iw.len()));
        }
        let arg = inputs.map(|b| b.as_ptr());
        let res = outputs.map(|b| b.as_mut_ptr());
        // SAFETY: every pointer addresses a buffer of exactly the length the
        // generated code reads or writes, the pointer arrays have at least
        // sz_arg / sz_res slots, and the work arrays are at least as large
        // as the manifest requires (all checked above).
        let status = unsafe { (self.eval)(arg.as_ptr(), res.as_ptr(), iw.as_mut_ptr(), w.as_mut_ptr(), 0) };
        if status != 0 {
            return Err(Error::GeneratedCode { function: self.name, status });
        }
        Ok(())
    }
}

/// Implements [`crate::Parameters`] for a generated `#[repr(C)]` struct of
/// `$n` `f64` fields described by `$specs`.
#[doc(hidden)]
#[macro_export]
macro_rules! parameters_struct {
    ($ty:ident, $n:expr, $specs:ident) => {
        // SAFETY (for the casts below): the struct is #[repr(C)] with exactly
        // $n f64 fields, so it has no padding and the layout of [f64; $n].
        const _: () = assert!(core::mem::size_of::<$ty>() == $n * core::mem::size_of::<f64>());
        const _: () = assert!(core::mem::align_of::<$ty>() == core::mem::align_of::<f64>());
        impl $crate::Parameters for $ty {
            fn specs() -> &'static [$crate::ParameterSpec] {
                &$specs
            }
            fn as_slice(&self) -> &[f64] {
                // SAFETY: see the layout assertions above.
                unsafe { core::slice::from_raw_parts(self as *const Self as *const f64, $n) }
            }
            fn as_mut_slice(&mut self) -> &mut [f64] {
                // SAFETY: see the layout assertions above.
                unsafe { core::slice::from_raw_parts_mut(self as *mut Self as *mut f64, $n) }
            }
        }
    };
}
