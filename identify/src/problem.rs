//! The least-squares problem: the weighted residual of the equations of
//! motion over the fit's samples, as a function of the fitted parameters
//! relative to their starting values.

use std::cell::{Cell, RefCell};

use estimator::{GeneratedModel, Model, Parameters, Workspace};
use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra_lm::storage::Owned;
use nalgebra_lm::{DMatrix, DVector, Dyn};

use crate::data::Window;

/// The relative step of the central differences.
const STEP: f64 = 1e-6;

pub struct Problem<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
> {
    /// The parameters not fitted, and the fitted ones' starting values.
    base: G::Params,
    /// Which parameters are fitted (indices in the parameter vector).
    indices: Vec<usize>,
    /// Each fitted parameter's scale: x_j = p_j / scale_j.
    scale: Vec<f64>,
    /// The rows of the equations with a known generalised force.
    rows: Vec<usize>,
    /// Each row's weight.
    weights: Vec<f64>,
    windows: Vec<Window<NQ, NV, NU, NF>>,
    /// Where the solver is.
    x: DVector<f64>,
    work: RefCell<Workspace<G, NQ, NV, NU, NF>>,
    evaluations: Cell<usize>,
    /// Why the solver's last residual or Jacobian could not be computed.
    failure: RefCell<Option<String>>,
}

impl<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>
    Problem<G, NQ, NV, NU, NF>
{
    pub fn new(base: G::Params, indices: Vec<usize>, rows: Vec<usize>, windows: Vec<Window<NQ, NV, NU, NF>>) -> Self {
        // Relative to the starting value; a parameter that starts at zero
        // moves in its own unit.
        let scale: Vec<f64> =
            indices.iter().map(|&k| base.as_slice()[k]).map(|p| if p != 0.0 { p } else { 1.0 }).collect();
        let x = DVector::from_iterator(indices.len(), indices.iter().zip(&scale).map(|(&k, s)| base.as_slice()[k] / s));
        let weights = vec![1.0; rows.len()];
        Self {
            base,
            indices,
            scale,
            rows,
            weights,
            windows,
            x,
            work: RefCell::new(Workspace::new()),
            evaluations: Cell::new(0),
            failure: RefCell::new(None),
        }
    }

    pub fn x0(&self) -> DVector<f64> {
        self.x.clone()
    }

    pub fn scale(&self) -> &[f64] {
        &self.scale
    }

    pub fn windows(&self) -> usize {
        self.windows.len()
    }

    pub fn samples(&self) -> usize {
        self.windows.iter().map(|w| w.samples).sum()
    }

    pub fn evaluations(&self) -> usize {
        self.evaluations.get()
    }

    pub fn start_at(&mut self, x: &DVector<f64>) {
        self.x = x.clone();
    }

    /// Weights each row by the inverse of its residual's RMS (floored, so
    /// that a row with no residual does not dominate).
    pub fn set_weights(&mut self, rms: &[f64]) {
        let largest = rms.iter().copied().fold(0.0, f64::max);
        let floor = (1e-9 * largest).max(1e-300);
        self.weights = rms.iter().map(|r| 1.0 / r.max(floor)).collect();
    }

    /// The parameters at x: the fitted ones from x, the rest as they were.
    pub fn params(&self, x: &DVector<f64>) -> G::Params {
        let mut params = self.base;
        for ((&k, s), xj) in self.indices.iter().zip(&self.scale).zip(x.iter()) {
            params.as_mut_slice()[k] = xj * s;
        }
        params
    }

    fn model(&self, x: &DVector<f64>) -> Result<Model<G, NQ, NV, NU, NF>, String> {
        Model::new(self.params(x)).map_err(|e| e.to_string())
    }

    /// The unweighted residual, window by window and row by row.
    fn raw(&self, x: &DVector<f64>) -> Result<Vec<f64>, String> {
        self.evaluations.set(self.evaluations.get() + 1);
        let model = self.model(x)?;
        let mut ws = self.work.borrow_mut();
        let mut out = Vec::with_capacity(self.windows.len() * self.rows.len());
        for w in &self.windows {
            let mut r = estimator::nalgebra::SVector::<f64, NV>::zeros();
            for i in &w.intervals {
                // The trapezoid over the interval, both ends with its input
                // (one end when they are the same: a static pose's sample).
                let ends = if i.q[0] == i.q[1] && i.v[0] == i.v[1] { 1 } else { 2 };
                for end in 0..ends {
                    let t = estimator::compute_dynamics(&model, &mut ws, &i.q[end], &i.v[end], &i.u)
                        .map_err(|e| e.to_string())?;
                    r += (t.mass_matrix * i.dv - (t.bias + t.ee_jacobian.transpose() * w.f) * i.dt) / ends as f64;
                }
            }
            out.extend(self.rows.iter().map(|&k| r[k]));
        }
        Ok(out)
    }

    pub fn residuals_at(&self, x: &DVector<f64>) -> Result<DVector<f64>, String> {
        let raw = self.raw(x)?;
        let n = self.rows.len();
        Ok(DVector::from_iterator(raw.len(), raw.iter().enumerate().map(|(i, r)| r * self.weights[i % n])))
    }

    /// Each row's residual RMS, unweighted.
    pub fn row_rms(&self, x: &DVector<f64>) -> Result<Vec<f64>, String> {
        let raw = self.raw(x)?;
        let n = self.rows.len();
        let mut sums = vec![0.0; n];
        for (i, r) in raw.iter().enumerate() {
            sums[i % n] += r * r;
        }
        Ok(sums.iter().map(|s| (s / self.windows.len() as f64).sqrt()).collect())
    }

    /// The weighted residual's Jacobian in x by central differences (one-
    /// sided where a step would leave the parameters the model accepts).
    pub fn jacobian_at(&self, x: &DVector<f64>) -> Result<DMatrix<f64>, String> {
        let m = self.windows.len() * self.rows.len();
        let mut jac = DMatrix::<f64>::zeros(m, x.len());
        // The centre only for a one-sided difference, evaluated once.
        let centre = std::cell::OnceCell::new();
        let centre = || -> Result<&DVector<f64>, String> {
            if centre.get().is_none() {
                let _ = centre.set(self.residuals_at(x)?);
            }
            Ok(centre.get().expect("set above"))
        };
        for j in 0..x.len() {
            let h = STEP * x[j].abs().max(1.0);
            let (mut plus, mut minus) = (x.clone(), x.clone());
            plus[j] += h;
            minus[j] -= h;
            let column = match (self.residuals_at(&plus), self.residuals_at(&minus)) {
                (Ok(a), Ok(b)) => (a - b) / (2.0 * h),
                (Ok(a), Err(_)) => (a - centre()?) / h,
                (Err(_), Ok(b)) => (centre()? - b) / h,
                (Err(e), Err(_)) => return Err(e),
            };
            jac.set_column(j, &column);
        }
        Ok(jac)
    }

    /// Minimises from where the problem is; returns the solution, and a
    /// note when the solver stopped short of its convergence tests but
    /// where it stands is still a result (out of evaluations, or no step
    /// improving it: what a combination the log does not determine does).
    pub fn solve(&mut self) -> Result<(DVector<f64>, Option<String>), String> {
        use levenberg_marquardt::TerminationReason as Why;
        let solver = LevenbergMarquardt::new();
        let (solved, report) = solver.minimize(Solver(self));
        let x = solved.0.x.clone();
        match report.termination {
            ref t if t.was_successful() => Ok((x, None)),
            Why::LostPatience | Why::NoImprovementPossible(_) => Ok((
                x,
                Some(format!(
                    "the fit stopped without converging ({:?} after {} evaluations): the estimates are where it \
                     stood; see what the log cannot separate",
                    report.termination, report.number_of_evaluations
                )),
            )),
            Why::User(what) => Err(format!(
                "the fit stopped: its {what} could not be computed at a step ({})",
                self.failure.borrow().as_deref().unwrap_or("no reason given")
            )),
            other => Err(format!("the fit did not converge: {other:?}")),
        }
    }
}

/// The problem as the solver sees it.
struct Solver<'a, G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    &'a mut Problem<G, NQ, NV, NU, NF>,
);

impl<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>
    LeastSquaresProblem<f64, Dyn, Dyn> for Solver<'_, G, NQ, NV, NU, NF>
{
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, x: &DVector<f64>) {
        self.0.x = x.clone();
    }

    fn params(&self) -> DVector<f64> {
        self.0.x.clone()
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        self.0.residuals_at(&self.0.x).map_err(|e| self.0.failure.replace(Some(e))).ok()
    }

    fn jacobian(&self) -> Option<DMatrix<f64>> {
        self.0.jacobian_at(&self.0.x).map_err(|e| self.0.failure.replace(Some(e))).ok()
    }
}
