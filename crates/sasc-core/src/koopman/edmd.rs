//! Streaming EDMD: accumulate normal equations trajectory by trajectory, then
//! solve once (optionally with ridge, optionally sparsified by STLSQ).
//!
//! The model is fitted in residual form, x' = x + W psi(x, u): regressing the
//! increment on psi is the same least-squares problem as EDMD's state rows
//! K_x (K_x = W + [0 I 0] for a basis that contains x), but ridge then shrinks
//! towards "no change" instead of towards x' = 0. Only the state rows are
//! fitted: the input-lifted rows of K would need the next input, which does not
//! exist at an episode's last step, and are never used for prediction because
//! the input is exogenous (the row-wise problems are independent).

use std::sync::Arc;

use nalgebra::{DMatrix, DMatrixView, SymmetricEigen};

use super::basis::Basis;
use super::model::{FitMeta, KoopmanModel, ModelInput};
use crate::error::{ensure_finite, Result, SascError};
use crate::scene::{ACTION_DIM, STATE_DIM};

/// Rows per block of the blocked accumulation (one gemm per block).
const BLOCK: usize = 2048;
/// Above this many transitions in one call, accumulate on two threads.
const PARALLEL_MIN: usize = 40_000;

/// Running sums of one accumulation.
#[derive(Debug, Clone)]
struct Sums {
    g: DMatrix<f64>,
    a: DMatrix<f64>,
    sum_psi: Vec<f64>,
    n: usize,
}

impl Sums {
    fn zeros(d: usize) -> Self {
        Sums {
            g: DMatrix::zeros(d, d),
            a: DMatrix::zeros(d, STATE_DIM),
            sum_psi: vec![0.0; d],
            n: 0,
        }
    }

    fn add(&mut self, o: &Sums) {
        self.g += &o.g;
        self.a += &o.a;
        for (s, v) in self.sum_psi.iter_mut().zip(&o.sum_psi) {
            *s += v;
        }
        self.n += o.n;
    }
}

/// Accumulates transitions `t0..t1` of one trajectory (flat arrays).
///
/// Each block of psi rows is written row-major straight from `Basis::eval`,
/// which is the column-major d x rows matrix Q; then G += Q Q^T and
/// A += Q Y^T go through nalgebra's `gemm` (matrixmultiply, strided views;
/// `gemm_tr` would fall back to column dot products).
fn accumulate(basis: &dyn Basis, states: &[f64], actions: &[f64], t0: usize, t1: usize) -> Sums {
    let d = basis.dim();
    let mut sums = Sums::zeros(d);
    let mut psi = vec![0.0; BLOCK * d];
    let mut dx = vec![0.0; BLOCK * STATE_DIM];
    let mut t = t0;
    while t < t1 {
        let rows = (t1 - t).min(BLOCK);
        for r in 0..rows {
            let k = t + r;
            let x: [f64; STATE_DIM] = states[k * STATE_DIM..(k + 1) * STATE_DIM]
                .try_into()
                .expect("slice of STATE_DIM");
            let u: [f64; ACTION_DIM] = actions[k * ACTION_DIM..(k + 1) * ACTION_DIM]
                .try_into()
                .expect("slice of ACTION_DIM");
            let row = &mut psi[r * d..(r + 1) * d];
            basis.eval(&x, &u, row);
            for (s, v) in sums.sum_psi.iter_mut().zip(row.iter()) {
                *s += v;
            }
            let next = &states[(k + 1) * STATE_DIM..(k + 2) * STATE_DIM];
            for i in 0..STATE_DIM {
                dx[r * STATE_DIM + i] = next[i] - x[i];
            }
        }
        let q = DMatrixView::from_slice(&psi[..rows * d], d, rows);
        let qt = DMatrixView::from_slice_with_strides(&psi[..rows * d], rows, d, d, 1);
        let yt = DMatrixView::from_slice_with_strides(
            &dx[..rows * STATE_DIM],
            rows,
            STATE_DIM,
            STATE_DIM,
            1,
        );
        sums.g.gemm(1.0, &q, &qt, 1.0);
        sums.a.gemm(1.0, &q, &yt, 1.0);
        sums.n += rows;
        t += rows;
    }
    sums
}

/// Incremental EDMD over a basis.
#[derive(Debug, Clone)]
pub struct Edmd {
    basis: Arc<dyn Basis>,
    dt: f64,
    input: ModelInput,
    sums: Sums,
    n_traj: usize,
}

/// Which terms STLSQ kept, per state row.
#[derive(Debug, Clone, PartialEq)]
pub struct SparsityReport {
    /// Term names of the basis.
    pub terms: Vec<String>,
    /// `kept[i][j]`: term j is used by state row i.
    pub kept: Vec<Vec<bool>>,
}

impl Edmd {
    /// Creates an empty accumulator. `dt` is the sampling period (s) of the
    /// data; `input` says whether the inputs are the commanded actions or the
    /// applied engine commands.
    pub fn new(basis: Arc<dyn Basis>, dt: f64, input: ModelInput) -> Result<Self> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(SascError::arg(
                "dt",
                "a positive finite period (s)",
                dt.to_string(),
            ));
        }
        let d = basis.dim();
        Ok(Edmd {
            basis,
            dt,
            input,
            sums: Sums::zeros(d),
            n_traj: 0,
        })
    }

    /// Number of transitions accumulated so far.
    pub fn n_samples(&self) -> usize {
        self.sums.n
    }

    /// Number of trajectories accumulated so far.
    pub fn n_trajectories(&self) -> usize {
        self.n_traj
    }

    /// Adds one trajectory: `states` holds T+1 rows of 6 (flat, row-major),
    /// `actions` T rows of 2. Transitions never cross trajectories.
    pub fn add_trajectory(&mut self, states: &[f64], actions: &[f64]) -> Result<()> {
        if !states.len().is_multiple_of(STATE_DIM) || states.len() < 2 * STATE_DIM {
            return Err(SascError::arg(
                "states",
                "shape (T+1, 6) with T >= 1",
                format!("{} values", states.len()),
            ));
        }
        let t = states.len() / STATE_DIM - 1;
        if actions.len() != t * ACTION_DIM {
            return Err(SascError::arg(
                "actions",
                format!("shape ({t}, 2) to match states ({}, 6)", t + 1),
                format!("{} values", actions.len()),
            ));
        }
        ensure_finite("states", states)?;
        ensure_finite("actions", actions)?;
        let basis = &*self.basis;
        let part = if t >= PARALLEL_MIN {
            let mid = t / 2;
            std::thread::scope(|s| {
                let h = s.spawn(|| accumulate(basis, states, actions, mid, t));
                let mut p = accumulate(basis, states, actions, 0, mid);
                p.add(&h.join().expect("accumulation thread"));
                p
            })
        } else {
            accumulate(basis, states, actions, 0, t)
        };
        self.sums.add(&part);
        self.n_traj += 1;
        Ok(())
    }

    /// Normalised Gram matrix and right-hand side, after checking the data.
    fn normal_equations(&self, ridge: f64) -> Result<(DMatrix<f64>, DMatrix<f64>)> {
        if !(ridge.is_finite() && ridge >= 0.0) {
            return Err(SascError::arg(
                "ridge",
                "a finite value >= 0",
                ridge.to_string(),
            ));
        }
        let d = self.basis.dim();
        let n = self.sums.n;
        if n < d {
            return Err(SascError::Fit(format!(
                "need at least {d} transitions (one per basis term), got {n}"
            )));
        }
        let nf = n as f64;
        let g = &self.sums.g / nf;
        let a = &self.sums.a / nf;
        if ridge == 0.0 {
            let names = self.basis.term_names();
            let constant: Vec<&str> = (0..d)
                .filter(|&j| {
                    let m = self.sums.sum_psi[j] / nf;
                    g[(j, j)] - m * m <= 1e-12 * g[(j, j)].max(1e-300)
                })
                .map(|j| names[j].as_str())
                .collect();
            if constant.len() > 1 {
                return Err(SascError::Fit(format!(
                    "basis terms {constant:?} are constant over the data (collinear); \
                     vary the inputs/states or pass ridge > 0"
                )));
            }
            // Condition number of the correlation-scaled Gram matrix.
            let s: Vec<f64> = (0..d).map(|j| g[(j, j)].sqrt().max(1e-300)).collect();
            let c = DMatrix::from_fn(d, d, |i, j| g[(i, j)] / (s[i] * s[j]));
            let ev = SymmetricEigen::new(c).eigenvalues;
            let (lo, hi) = ev
                .iter()
                .fold((f64::INFINITY, 0.0_f64), |(l, h), &v| (l.min(v), h.max(v)));
            if lo.is_nan() || lo <= 1e-13 * hi {
                return Err(SascError::Fit(format!(
                    "rank-deficient data: scaled Gram matrix eigenvalues span [{lo:.3e}, {hi:.3e}]; \
                     collect more varied data or pass ridge > 0"
                )));
            }
        }
        let mut gr = g;
        for j in 0..d {
            gr[(j, j)] += ridge;
        }
        Ok((gr, a))
    }

    fn meta(&self, ridge: f64, kept: Option<Vec<Vec<bool>>>) -> FitMeta {
        FitMeta {
            n_samples: self.sums.n,
            n_trajectories: self.n_traj,
            ridge,
            input: self.input,
            kept,
        }
    }

    /// Least-squares fit (ridge `>= 0` on the normalised Gram matrix).
    pub fn fit(&self, ridge: f64) -> Result<KoopmanModel> {
        let (g, a) = self.normal_equations(ridge)?;
        let w = solve(&g, &a)?;
        KoopmanModel::from_parts(self.basis.clone(), self.dt, w, self.meta(ridge, None))
    }

    /// Sparse fit by sequentially thresholded least squares: a term is
    /// dropped from a state row when its RMS contribution |w_ij| * rms(psi_j)
    /// falls below `threshold * dt` (i.e. `threshold` in state units per
    /// second), then the row is re-solved on the remaining terms.
    pub fn fit_sparse(
        &self,
        ridge: f64,
        threshold: f64,
        iterations: usize,
    ) -> Result<(KoopmanModel, SparsityReport)> {
        if !(threshold.is_finite() && threshold >= 0.0) {
            return Err(SascError::arg(
                "threshold",
                "a finite value >= 0",
                threshold.to_string(),
            ));
        }
        let (g, a) = self.normal_equations(ridge)?;
        let d = self.basis.dim();
        let mut w = solve(&g, &a)?;
        let rms: Vec<f64> = (0..d)
            .map(|j| (g[(j, j)] - ridge).max(0.0).sqrt())
            .collect();
        let mut kept = vec![vec![true; d]; STATE_DIM];
        for _ in 0..iterations.max(1) {
            let mut changed = false;
            for (i, row) in kept.iter_mut().enumerate() {
                for j in 0..d {
                    if row[j] && (w[(i, j)] * rms[j]).abs() < threshold * self.dt {
                        row[j] = false;
                        changed = true;
                    }
                }
                let idx: Vec<usize> = (0..d).filter(|&j| row[j]).collect();
                for j in 0..d {
                    w[(i, j)] = 0.0;
                }
                if idx.is_empty() {
                    continue;
                }
                let gs = DMatrix::from_fn(idx.len(), idx.len(), |p, q| g[(idx[p], idx[q])]);
                let asub = DMatrix::from_fn(idx.len(), 1, |p, _| a[(idx[p], i)]);
                let sol = solve(&gs, &asub)?;
                for (p, &j) in idx.iter().enumerate() {
                    w[(i, j)] = sol[(0, p)];
                }
            }
            if !changed {
                break;
            }
        }
        let report = SparsityReport {
            terms: self.basis.term_names(),
            kept: kept.clone(),
        };
        let model =
            KoopmanModel::from_parts(self.basis.clone(), self.dt, w, self.meta(ridge, Some(kept)))?;
        Ok((model, report))
    }
}

/// Solves G W^T = A by Cholesky; returns W (rows = state dims).
fn solve(g: &DMatrix<f64>, a: &DMatrix<f64>) -> Result<DMatrix<f64>> {
    let chol = g.clone().cholesky().ok_or_else(|| {
        SascError::Fit("Gram matrix is not positive definite; pass ridge > 0".into())
    })?;
    let wt = chol.solve(a);
    if wt.iter().any(|v| !v.is_finite()) {
        return Err(SascError::Fit(
            "solution is not finite; pass ridge > 0".into(),
        ));
    }
    Ok(wt.transpose())
}
