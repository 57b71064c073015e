//! Lifting functions psi(x, u) for EDMD, with analytic Jacobians.

use crate::scene::{Action, State, ACTION_DIM, STATE_DIM};

/// A dictionary of observables psi(x, u) over the state and the input.
///
/// Implementations must be control-affine in `u` (every term is linear in
/// `u` or independent of it) for SAC's closed-form schedule to be exact; the
/// Jacobians are row-major: `jac_x[i * STATE_DIM + j] = d psi_i / d x_j`.
pub trait Basis: Send + Sync + std::fmt::Debug {
    /// Name written into saved models (`"paper"` for [`PaperBasis`]).
    fn name(&self) -> &str;
    /// Number of terms.
    fn dim(&self) -> usize;
    /// Human-readable name of each term, e.g. `"u1*x3"`.
    fn term_names(&self) -> Vec<String>;
    /// Writes psi(x, u) into `out` (length `dim()`).
    fn eval(&self, x: &State, u: &Action, out: &mut [f64]);
    /// Writes d psi / dx (dim x 6, row-major) into `out`.
    fn jac_x(&self, x: &State, u: &Action, out: &mut [f64]);
    /// Writes d psi / du (dim x 2, row-major) into `out`.
    fn jac_u(&self, x: &State, u: &Action, out: &mut [f64]);
}

/// The paper's 25 observables:
/// `[1, x1..x6, u1, u2, u1*x1..u1*x6, u2*x1..u2*x6, u1 cos x3, u1 sin x3,
///   u2 cos x3, u2 sin x3]`, where x3 = theta.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PaperBasis;

/// Number of terms of [`PaperBasis`].
pub const PAPER_DIM: usize = 25;

impl Basis for PaperBasis {
    fn name(&self) -> &str {
        "paper"
    }

    fn dim(&self) -> usize {
        PAPER_DIM
    }

    fn term_names(&self) -> Vec<String> {
        let mut n = vec!["1".to_string()];
        n.extend((1..=6).map(|i| format!("x{i}")));
        n.push("u1".into());
        n.push("u2".into());
        for k in 1..=2 {
            n.extend((1..=6).map(|i| format!("u{k}*x{i}")));
        }
        n.extend(
            ["u1*cos(x3)", "u1*sin(x3)", "u2*cos(x3)", "u2*sin(x3)"]
                .iter()
                .map(|s| s.to_string()),
        );
        n
    }

    #[inline]
    fn eval(&self, x: &State, u: &Action, out: &mut [f64]) {
        let (s, c) = x[2].sin_cos();
        out[0] = 1.0;
        out[1..7].copy_from_slice(x);
        out[7] = u[0];
        out[8] = u[1];
        for i in 0..STATE_DIM {
            out[9 + i] = u[0] * x[i];
            out[15 + i] = u[1] * x[i];
        }
        out[21] = u[0] * c;
        out[22] = u[0] * s;
        out[23] = u[1] * c;
        out[24] = u[1] * s;
    }

    #[inline]
    fn jac_x(&self, x: &State, u: &Action, out: &mut [f64]) {
        let (s, c) = x[2].sin_cos();
        out[..PAPER_DIM * STATE_DIM].fill(0.0);
        for i in 0..STATE_DIM {
            out[(1 + i) * STATE_DIM + i] = 1.0;
            out[(9 + i) * STATE_DIM + i] = u[0];
            out[(15 + i) * STATE_DIM + i] = u[1];
        }
        out[21 * STATE_DIM + 2] = -u[0] * s;
        out[22 * STATE_DIM + 2] = u[0] * c;
        out[23 * STATE_DIM + 2] = -u[1] * s;
        out[24 * STATE_DIM + 2] = u[1] * c;
    }

    #[inline]
    fn jac_u(&self, x: &State, _u: &Action, out: &mut [f64]) {
        let (s, c) = x[2].sin_cos();
        out[..PAPER_DIM * ACTION_DIM].fill(0.0);
        out[7 * ACTION_DIM] = 1.0;
        out[8 * ACTION_DIM + 1] = 1.0;
        for i in 0..STATE_DIM {
            out[(9 + i) * ACTION_DIM] = x[i];
            out[(15 + i) * ACTION_DIM + 1] = x[i];
        }
        out[21 * ACTION_DIM] = c;
        out[22 * ACTION_DIM] = s;
        out[23 * ACTION_DIM + 1] = c;
        out[24 * ACTION_DIM + 1] = s;
    }
}

/// Looks up a built-in basis by the name stored in a model file.
pub fn basis_by_name(name: &str) -> Option<std::sync::Arc<dyn Basis>> {
    match name {
        "paper" => Some(std::sync::Arc::new(PaperBasis)),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jacobians_match_finite_differences() {
        let b = PaperBasis;
        let x = [0.3, -1.2, 0.4, 0.7, -0.2, 0.9];
        let u = [0.6, -0.8];
        let d = b.dim();
        let (mut jx, mut ju) = (vec![0.0; d * 6], vec![0.0; d * 2]);
        b.jac_x(&x, &u, &mut jx);
        b.jac_u(&x, &u, &mut ju);
        let (mut p, mut m) = (vec![0.0; d], vec![0.0; d]);
        let h = 1e-6;
        for j in 0..6 {
            let (mut xp, mut xm) = (x, x);
            xp[j] += h;
            xm[j] -= h;
            b.eval(&xp, &u, &mut p);
            b.eval(&xm, &u, &mut m);
            for i in 0..d {
                let fd = (p[i] - m[i]) / (2.0 * h);
                assert!((fd - jx[i * 6 + j]).abs() < 1e-7, "x term {i} dim {j}");
            }
        }
        for j in 0..2 {
            let (mut up, mut um) = (u, u);
            up[j] += h;
            um[j] -= h;
            b.eval(&x, &up, &mut p);
            b.eval(&x, &um, &mut m);
            for i in 0..d {
                let fd = (p[i] - m[i]) / (2.0 * h);
                assert!((fd - ju[i * 2 + j]).abs() < 1e-7, "u term {i} dim {j}");
            }
        }
        assert_eq!(b.term_names().len(), d);
    }
}
