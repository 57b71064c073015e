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

use nalgebra::{DMatrix, SymmetricEigen};

use super::basis::Basis;
use super::model::{FitMeta, KoopmanModel, ModelInput};
use crate::error::{ensure_finite, Result, SascError};
use crate::limits::{ensure_range, MODEL_DT_RANGE};
use crate::scene::{ACTION_DIM, STATE_DIM};

mod gram;

/// Transitions per chunk: each chunk is summed on its own (by whichever
/// thread takes it) and chunks are merged in index order, so the sums are
/// bit-identical for any number of threads.
const CHUNK: usize = 8192;
/// At most this many accumulation threads per trajectory.
const MAX_THREADS: usize = 8;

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

    fn add(&mut self, o: &gram::ChunkSums) {
        self.g += &o.g;
        self.a += &o.a;
        for (s, v) in self.sum_psi.iter_mut().zip(&o.sum_psi) {
            *s += v;
        }
        self.n += o.n;
    }
}

/// Number of worker threads for `chunks` chunks.
fn threads_for(chunks: usize) -> usize {
    let hw = std::thread::available_parallelism().map_or(1, |n| n.get());
    hw.min(MAX_THREADS).min(chunks).max(1)
}

/// Adds all transitions of one trajectory to `sums`, chunk by chunk in
/// order; chunks are computed on `threads` threads (taken from a shared
/// counter, so the load balances) but merged in index order.
fn accumulate_into(
    sums: &mut Sums,
    basis: &dyn Basis,
    states: &[f64],
    actions: &[f64],
    t: usize,
    threads: usize,
) {
    let n_chunks = t.div_ceil(CHUNK);
    let chunk =
        |c: usize| gram::accumulate(basis, states, actions, c * CHUNK, ((c + 1) * CHUNK).min(t));
    if threads <= 1 || n_chunks <= 1 {
        for c in 0..n_chunks {
            sums.add(&chunk(c));
        }
        return;
    }
    let next = std::sync::atomic::AtomicUsize::new(0);
    let mut parts: Vec<Option<gram::ChunkSums>> = vec![None; n_chunks];
    std::thread::scope(|s| {
        let work = || {
            let mut mine = Vec::new();
            loop {
                let c = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                if c >= n_chunks {
                    return mine;
                }
                mine.push((c, chunk(c)));
            }
        };
        let handles: Vec<_> = (1..threads).map(|_| s.spawn(work)).collect();
        for (c, p) in work() {
            parts[c] = Some(p);
        }
        for h in handles {
            for (c, p) in h.join().expect("accumulation thread") {
                parts[c] = Some(p);
            }
        }
    });
    for p in parts {
        sums.add(&p.expect("every chunk is computed"));
    }
}

/// True when every value is finite (vectorisable: x * 0 is NaN exactly for
/// infinities and NaN; the finer check with its message runs only on failure).
fn all_finite(values: &[f64]) -> bool {
    let mut acc = [0.0_f64; 4];
    let mut it = values.chunks_exact(4);
    for c in &mut it {
        for l in 0..4 {
            acc[l] += c[l] * 0.0;
        }
    }
    let tail: f64 = it.remainder().iter().map(|v| v * 0.0).sum();
    (acc[0] + acc[1] + acc[2] + acc[3] + tail) == 0.0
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
        let [dt_lo, dt_hi] = MODEL_DT_RANGE;
        ensure_range("dt", dt, dt_lo, dt_hi, " s")?;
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
        if !all_finite(states) {
            ensure_finite("states", states)?;
        }
        if !all_finite(actions) {
            ensure_finite("actions", actions)?;
        }
        let threads = threads_for(t.div_ceil(CHUNK));
        accumulate_into(&mut self.sums, &*self.basis, states, actions, t, threads);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::koopman::basis::PaperBasis;
    use nalgebra::DMatrixView;

    /// The previous implementation (dense gemm per block of 2048 rows), kept
    /// as the reference the tiled symmetric accumulation must reproduce.
    fn reference(basis: &dyn Basis, states: &[f64], actions: &[f64]) -> Sums {
        const B: usize = 2048;
        let d = basis.dim();
        let t1 = actions.len() / ACTION_DIM;
        let mut sums = Sums::zeros(d);
        let mut psi = vec![0.0; B * d];
        let mut dx = vec![0.0; B * STATE_DIM];
        let mut t = 0;
        while t < t1 {
            let rows = (t1 - t).min(B);
            for r in 0..rows {
                let k = t + r;
                let x: [f64; 6] = states[k * 6..k * 6 + 6].try_into().unwrap();
                let u: [f64; 2] = actions[k * 2..k * 2 + 2].try_into().unwrap();
                let row = &mut psi[r * d..(r + 1) * d];
                basis.eval(&x, &u, row);
                for (s, v) in sums.sum_psi.iter_mut().zip(row.iter()) {
                    *s += v;
                }
                for i in 0..6 {
                    dx[r * 6 + i] = states[(k + 1) * 6 + i] - x[i];
                }
            }
            let q = DMatrixView::from_slice(&psi[..rows * d], d, rows);
            let qt = DMatrixView::from_slice_with_strides(&psi[..rows * d], rows, d, d, 1);
            let yt = DMatrixView::from_slice_with_strides(&dx[..rows * 6], rows, 6, 6, 1);
            sums.g.gemm(1.0, &q, &qt, 1.0);
            sums.a.gemm(1.0, &q, &yt, 1.0);
            sums.n += rows;
            t += rows;
        }
        sums
    }

    /// Seeded trajectory of `t` transitions with states of mixed scale.
    fn trajectory(t: usize, seed: u64) -> (Vec<f64>, Vec<f64>) {
        let mut rng = crate::rng::Rng::new(seed);
        let s = (0..(t + 1) * 6)
            .map(|k| rng.uniform(-1.0, 1.0) * [10.0, 8.0, 0.5, 2.0, 3.0, 1.0][k % 6])
            .collect();
        let a = (0..t * 2).map(|_| rng.uniform(-1.0, 1.0)).collect();
        (s, a)
    }

    fn sums_of(states: &[f64], actions: &[f64], threads: usize) -> Sums {
        let mut s = Sums::zeros(PaperBasis.dim());
        accumulate_into(
            &mut s,
            &PaperBasis,
            states,
            actions,
            actions.len() / 2,
            threads,
        );
        s
    }

    #[test]
    fn tiled_sums_equal_the_dense_gemm_reference() {
        // Lengths hit a partial lane group, a partial block and several chunks.
        for (t, seed) in [
            (1, 1),
            (3, 2),
            (130, 3),
            (CHUNK + 77, 4),
            (3 * CHUNK + 5, 5),
        ] {
            let (s, a) = trajectory(t, seed);
            let r = reference(&PaperBasis, &s, &a);
            let n = sums_of(&s, &a, 2);
            assert_eq!(n.n, r.n);
            let close = |p: f64, q: f64| (p - q).abs() <= 1e-9 * q.abs().max(1e-3);
            for (p, q) in n.g.iter().zip(r.g.iter()).chain(n.a.iter().zip(r.a.iter())) {
                assert!(close(*p, *q), "t={t}: {p} vs {q}");
            }
            for (p, q) in n.sum_psi.iter().zip(&r.sum_psi) {
                assert!(close(*p, *q), "t={t}: sum {p} vs {q}");
            }
            assert_eq!(n.g, n.g.transpose(), "G is symmetric");
        }
    }

    #[test]
    fn sums_are_bit_identical_for_any_thread_count() {
        let (s, a) = trajectory(5 * CHUNK + 1000, 9);
        let one = sums_of(&s, &a, 1);
        for threads in [2, 3, 8] {
            let many = sums_of(&s, &a, threads);
            assert_eq!(one.g, many.g, "{threads} threads");
            assert_eq!(one.a, many.a, "{threads} threads");
            assert_eq!(one.sum_psi, many.sum_psi, "{threads} threads");
        }
    }

    #[test]
    fn all_finite_spots_every_non_finite_value() {
        let mut v = vec![1.5; 11];
        assert!(all_finite(&v));
        for k in [0, 5, 10] {
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                let old = v[k];
                v[k] = bad;
                assert!(!all_finite(&v), "index {k}: {bad}");
                v[k] = old;
            }
        }
    }
}
