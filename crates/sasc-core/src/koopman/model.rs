//! A fitted Koopman model x' = F(x, u) = x + W psi(x, u), its Jacobians,
//! rollouts, prediction errors and the JSON file format.

use std::sync::Arc;

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use super::basis::{basis_by_name, Basis};
use super::kernel::PaperKernel;
use crate::error::{ensure_finite, Result, SascError};
use crate::limits::{ensure_range, MODEL_DT_RANGE};
use crate::scene::{Action, State, ACTION_DIM, STATE_DIM};

/// What the model's input `u` is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ModelInput {
    /// The commanded action in [-1, 1]^2 (dead zones are inside the model).
    Action,
    /// The engine command actually applied: main in {0} U [0.5, 1], side in
    /// {0} U +-[0.5, 1]. Sharper model; SAC maps its output back to actions.
    Engine,
}

impl ModelInput {
    /// `"action"` or `"engine"`.
    pub fn as_str(self) -> &'static str {
        match self {
            ModelInput::Action => "action",
            ModelInput::Engine => "engine",
        }
    }

    /// Parses `"action"` / `"engine"`.
    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "action" => Ok(ModelInput::Action),
            "engine" => Ok(ModelInput::Engine),
            _ => Err(SascError::arg(
                "input",
                "\"action\" or \"engine\"",
                format!("{s:?}"),
            )),
        }
    }
}

/// How a model was fitted (stored with it).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitMeta {
    pub n_samples: usize,
    pub n_trajectories: usize,
    pub ridge: f64,
    pub input: ModelInput,
    /// Terms kept per state row by a sparse fit (None: dense fit).
    #[serde(default)]
    pub kept: Option<Vec<Vec<bool>>>,
}

/// On-disk JSON format (version 1). See docs/control.md.
#[derive(Debug, Serialize, Deserialize)]
struct ModelFile {
    format: String,
    version: u32,
    basis: String,
    state_dim: usize,
    action_dim: usize,
    basis_dim: usize,
    dt: f64,
    terms: Vec<String>,
    /// 6 rows of `basis_dim` coefficients: x' = x + W psi(x, u).
    w: Vec<Vec<f64>>,
    meta: FitMeta,
}

/// Scratch buffers for allocation-free evaluation.
#[derive(Debug, Clone)]
pub struct Workspace {
    psi: Vec<f64>,
    jx: Vec<f64>,
    ju: Vec<f64>,
}

/// Discrete-time learned dynamics.
#[derive(Debug, Clone)]
pub struct KoopmanModel {
    basis: Arc<dyn Basis>,
    dt: f64,
    /// Row-major 6 x dim.
    w: Vec<f64>,
    meta: FitMeta,
    /// Regrouped coefficients when the basis is the paper's (fast path).
    kernel: Option<Box<PaperKernel>>,
}

impl KoopmanModel {
    /// Builds a model from a 6 x dim coefficient matrix.
    pub fn from_parts(
        basis: Arc<dyn Basis>,
        dt: f64,
        w: DMatrix<f64>,
        meta: FitMeta,
    ) -> Result<Self> {
        let [dt_lo, dt_hi] = MODEL_DT_RANGE;
        ensure_range("dt", dt, dt_lo, dt_hi, " s")?;
        let d = basis.dim();
        if w.nrows() != STATE_DIM || w.ncols() != d {
            return Err(SascError::arg(
                "w",
                format!("shape (6, {d})"),
                format!("({}, {})", w.nrows(), w.ncols()),
            ));
        }
        let mut flat = vec![0.0; STATE_DIM * d];
        for i in 0..STATE_DIM {
            for j in 0..d {
                flat[i * d + j] = w[(i, j)];
            }
        }
        ensure_finite("w", &flat)?;
        let kernel = basis.is_paper().then(|| Box::new(PaperKernel::new(&flat)));
        Ok(KoopmanModel {
            basis,
            dt,
            w: flat,
            meta,
            kernel,
        })
    }

    /// Sampling period (s).
    pub fn dt(&self) -> f64 {
        self.dt
    }
    /// The basis.
    pub fn basis(&self) -> &dyn Basis {
        &*self.basis
    }
    /// Fit metadata.
    pub fn meta(&self) -> &FitMeta {
        &self.meta
    }
    /// What `u` means for this model.
    pub fn input(&self) -> ModelInput {
        self.meta.input
    }
    /// Coefficients W (row-major 6 x dim) of x' = x + W psi(x, u).
    pub fn coefficients(&self) -> &[f64] {
        &self.w
    }

    /// Fresh scratch buffers for this model's basis.
    pub fn workspace(&self) -> Workspace {
        let d = self.basis.dim();
        Workspace {
            psi: vec![0.0; d],
            jx: vec![0.0; d * STATE_DIM],
            ju: vec![0.0; d * ACTION_DIM],
        }
    }

    /// One step F(x, u), allocation-free.
    #[inline]
    pub fn step_ws(&self, x: &State, u: &Action, ws: &mut Workspace) -> State {
        if let Some(k) = &self.kernel {
            return k.step(x, x[2].sin_cos(), u);
        }
        let d = self.basis.dim();
        self.basis.eval(x, u, &mut ws.psi);
        let mut out = *x;
        for (i, o) in out.iter_mut().enumerate() {
            let row = &self.w[i * d..(i + 1) * d];
            *o += row.iter().zip(&ws.psi).map(|(a, b)| a * b).sum::<f64>();
        }
        out
    }

    /// One step with Jacobians A = dF/dx (6x6) and B = dF/du (6x2).
    #[inline]
    pub fn step_jac_ws(
        &self,
        x: &State,
        u: &Action,
        ws: &mut Workspace,
    ) -> (State, [[f64; 6]; 6], [[f64; 2]; 6]) {
        if let Some(k) = &self.kernel {
            let (mut at, mut b) = ([[0.0; 6]; 6], [[0.0; 2]; 6]);
            let next = k.step_jac_into(x, x[2].sin_cos(), u, &mut at, &mut b);
            let a = std::array::from_fn(|i| std::array::from_fn(|j| at[j][i]));
            return (next, a, b);
        }
        let next = self.step_ws(x, u, ws);
        let mut a = [[0.0; 6]; 6];
        let mut b = [[0.0; 2]; 6];
        for (i, row) in a.iter_mut().enumerate() {
            row[i] = 1.0;
        }
        self.basis
            .contract_jacobians(x, u, &self.w, &mut ws.jx, &mut ws.ju, &mut a, &mut b);
        (next, a, b)
    }

    /// [`Self::step_ws`] given `sc` = (sin x[2], cos x[2]), which a caller
    /// that also evaluates a cost at `x` has already computed. Always
    /// inlined, so SAC's AVX2 build compiles the kernel with AVX2 too.
    #[inline(always)]
    pub fn step_sc(&self, x: &State, sc: (f64, f64), u: &Action, ws: &mut Workspace) -> State {
        match &self.kernel {
            Some(k) => k.step(x, sc, u),
            None => self.step_ws(x, u, ws),
        }
    }

    /// One step given `sc` = (sin x[2], cos x[2]), with A^T written into
    /// `at` (`at[j][i] = dF_i/dx_j`) and B into `b`: the layout SAC's adjoint
    /// reads (rho_k = A_k^T rho_{k+1}), without returning 54 numbers by value.
    #[inline(always)]
    pub fn step_jac_into(
        &self,
        x: &State,
        sc: (f64, f64),
        u: &Action,
        ws: &mut Workspace,
        at: &mut [[f64; 6]; 6],
        b: &mut [[f64; 2]; 6],
    ) -> State {
        if let Some(k) = &self.kernel {
            return k.step_jac_into(x, sc, u, at, b);
        }
        let (next, a, bb) = self.step_jac_ws(x, u, ws);
        *at = std::array::from_fn(|j| std::array::from_fn(|i| a[i][j]));
        *b = bb;
        next
    }

    /// One step F(x, u).
    pub fn predict(&self, x: &State, u: &Action) -> State {
        self.step_ws(x, u, &mut self.workspace())
    }

    /// Jacobians (A, B) at (x, u).
    pub fn jacobians(&self, x: &State, u: &Action) -> ([[f64; 6]; 6], [[f64; 2]; 6]) {
        let (_, a, b) = self.step_jac_ws(x, u, &mut self.workspace());
        (a, b)
    }

    /// States x0, x1, ..., x_T under the given inputs.
    pub fn rollout(&self, x0: &State, actions: &[Action]) -> Vec<State> {
        let mut ws = self.workspace();
        let mut out = Vec::with_capacity(actions.len() + 1);
        let mut x = *x0;
        out.push(x);
        for u in actions {
            x = self.step_ws(&x, u, &mut ws);
            out.push(x);
        }
        out
    }

    /// Root-mean-square error per state dimension of `steps`-step open-loop
    /// predictions from every start of every trajectory (flat arrays as in
    /// [`super::Edmd::add_trajectory`]); also returns the number of windows.
    pub fn prediction_rmse(
        &self,
        trajectories: &[(&[f64], &[f64])],
        steps: usize,
    ) -> Result<([f64; 6], usize)> {
        if steps == 0 {
            return Err(SascError::arg("steps", "a horizon >= 1 step", "0"));
        }
        let mut ws = self.workspace();
        let mut se = [0.0; 6];
        let mut count = 0usize;
        for (k, (s, a)) in trajectories.iter().enumerate() {
            if s.len() % STATE_DIM != 0
                || a.len() != (s.len() / STATE_DIM).saturating_sub(1) * ACTION_DIM
            {
                return Err(SascError::arg(
                    "trajectories",
                    "states (T+1, 6) with actions (T, 2)",
                    format!(
                        "trajectory {k}: {} state values, {} action values",
                        s.len(),
                        a.len()
                    ),
                ));
            }
            let t = a.len() / ACTION_DIM;
            for t0 in 0..(t + 1).saturating_sub(steps) {
                let mut x: State = s[t0 * 6..t0 * 6 + 6].try_into().expect("6");
                for q in t0..t0 + steps {
                    x = self.step_ws(&x, &[a[2 * q], a[2 * q + 1]], &mut ws);
                }
                for i in 0..6 {
                    se[i] += (x[i] - s[(t0 + steps) * 6 + i]).powi(2);
                }
                count += 1;
            }
        }
        if count == 0 {
            return Err(SascError::arg(
                "trajectories",
                format!("at least one trajectory longer than {steps} steps"),
                "none",
            ));
        }
        Ok((se.map(|v| (v / count as f64).sqrt()), count))
    }

    /// Serialises to the documented JSON format.
    pub fn to_json(&self) -> String {
        let d = self.basis.dim();
        let f = ModelFile {
            format: "sasc-koopman".into(),
            version: 1,
            basis: self.basis.name().into(),
            state_dim: STATE_DIM,
            action_dim: ACTION_DIM,
            basis_dim: d,
            dt: self.dt,
            terms: self.basis.term_names(),
            w: (0..STATE_DIM)
                .map(|i| self.w[i * d..(i + 1) * d].to_vec())
                .collect(),
            meta: self.meta.clone(),
        };
        serde_json::to_string_pretty(&f).expect("model serialises")
    }

    /// Parses the JSON format written by [`Self::to_json`].
    pub fn from_json(text: &str) -> Result<Self> {
        let f: ModelFile =
            serde_json::from_str(text).map_err(|e| SascError::Format(e.to_string()))?;
        if f.format != "sasc-koopman" || f.version != 1 {
            return Err(SascError::Format(format!(
                "expected format \"sasc-koopman\" version 1, got {:?} version {}",
                f.format, f.version
            )));
        }
        let basis = basis_by_name(&f.basis).ok_or_else(|| {
            SascError::Format(format!("unknown basis {:?} (known: \"paper\")", f.basis))
        })?;
        let d = basis.dim();
        if f.state_dim != STATE_DIM || f.action_dim != ACTION_DIM || f.basis_dim != d {
            return Err(SascError::Format(format!(
                "dimensions ({}, {}, {}) do not match basis {:?} ({STATE_DIM}, {ACTION_DIM}, {d})",
                f.state_dim, f.action_dim, f.basis_dim, f.basis
            )));
        }
        if f.w.len() != STATE_DIM || f.w.iter().any(|r| r.len() != d) {
            return Err(SascError::Format(format!(
                "`w` must be {STATE_DIM} rows of {d} numbers"
            )));
        }
        let terms = basis.term_names();
        if f.terms != terms {
            return Err(SascError::Format(format!(
                "`terms` do not match basis {:?}: expected {} terms {:?}, got {} terms {:?}",
                f.basis,
                terms.len(),
                terms,
                f.terms.len(),
                f.terms
            )));
        }
        let w = DMatrix::from_fn(STATE_DIM, d, |i, j| f.w[i][j]);
        KoopmanModel::from_parts(basis, f.dt, w, f.meta)
            .map_err(|e| SascError::Format(e.to_string()))
    }
}
