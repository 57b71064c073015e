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

    /// True only for [`PaperBasis`]: a model on it then steps through a
    /// fused kernel (equal to the generic path up to rounding). Other bases
    /// keep the default.
    fn is_paper(&self) -> bool {
        false
    }

    /// Writes psi for `n` consecutive samples column by column:
    /// `out[j * stride + r] = psi_j(x_r, u_r)` with `x_r = states[6r..6r+6]`
    /// and `u_r = actions[2r..2r+2]` (the EDMD accumulation's layout). The
    /// default calls [`Basis::eval`] per sample; bases override it to fill
    /// whole columns at once. Values must equal `eval`'s exactly.
    fn eval_columns(
        &self,
        states: &[f64],
        actions: &[f64],
        n: usize,
        out: &mut [f64],
        stride: usize,
    ) {
        let d = self.dim();
        let mut row = vec![0.0; d];
        for r in 0..n {
            let x: State = states[r * STATE_DIM..(r + 1) * STATE_DIM]
                .try_into()
                .expect("slice of STATE_DIM");
            let u: Action = actions[r * ACTION_DIM..(r + 1) * ACTION_DIM]
                .try_into()
                .expect("slice of ACTION_DIM");
            self.eval(&x, &u, &mut row);
            for (j, v) in row.iter().enumerate() {
                out[j * stride + r] = *v;
            }
        }
    }

    /// Adds W dpsi/dx to `a` and W dpsi/du to `b`, for coefficients `w`
    /// (row-major 6 x dim). `jx`, `ju` are scratch of dim*6 and dim*2. The
    /// default goes through the dense Jacobians; bases with sparse structure
    /// override it (the SAC hot path calls this every horizon step).
    #[allow(clippy::too_many_arguments)]
    fn contract_jacobians(
        &self,
        x: &State,
        u: &Action,
        w: &[f64],
        jx: &mut [f64],
        ju: &mut [f64],
        a: &mut [[f64; 6]; 6],
        b: &mut [[f64; 2]; 6],
    ) {
        let d = self.dim();
        self.jac_x(x, u, jx);
        self.jac_u(x, u, ju);
        for i in 0..STATE_DIM {
            let row = &w[i * d..(i + 1) * d];
            for (k, wk) in row.iter().enumerate() {
                if *wk == 0.0 {
                    continue;
                }
                for j in 0..STATE_DIM {
                    a[i][j] += wk * jx[k * STATE_DIM + j];
                }
                b[i][0] += wk * ju[k * ACTION_DIM];
                b[i][1] += wk * ju[k * ACTION_DIM + 1];
            }
        }
    }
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

    fn is_paper(&self) -> bool {
        true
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

    fn eval_columns(
        &self,
        states: &[f64],
        actions: &[f64],
        n: usize,
        out: &mut [f64],
        stride: usize,
    ) {
        assert!(states.len() >= n * STATE_DIM && actions.len() >= n * ACTION_DIM);
        assert!(n <= stride && out.len() >= (PAPER_DIM - 1) * stride + n);
        // Columns 0..9 and 21..25 per sample (sin_cos is scalar), then the
        // u_k * x_i columns as whole-column products (vectorised); the same
        // operations as `eval`, so the values are bit-identical.
        let (xs, us) = (&states[..n * STATE_DIM], &actions[..n * ACTION_DIM]);
        for r in 0..n {
            let x = &xs[r * STATE_DIM..(r + 1) * STATE_DIM];
            let u = &us[r * ACTION_DIM..(r + 1) * ACTION_DIM];
            let (s, c) = x[2].sin_cos();
            out[r] = 1.0;
            for i in 0..STATE_DIM {
                out[(1 + i) * stride + r] = x[i];
            }
            out[7 * stride + r] = u[0];
            out[8 * stride + r] = u[1];
            out[21 * stride + r] = u[0] * c;
            out[22 * stride + r] = u[0] * s;
            out[23 * stride + r] = u[1] * c;
            out[24 * stride + r] = u[1] * s;
        }
        let (head, tail) = out.split_at_mut(9 * stride);
        for k in 0..ACTION_DIM {
            let uk = &head[(7 + k) * stride..(7 + k) * stride + n];
            for i in 0..STATE_DIM {
                let xi = &head[(1 + i) * stride..(1 + i) * stride + n];
                let o = (k * STATE_DIM + i) * stride;
                for ((dst, a), b) in tail[o..o + n].iter_mut().zip(uk).zip(xi) {
                    *dst = a * b;
                }
            }
        }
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

    #[inline]
    fn contract_jacobians(
        &self,
        x: &State,
        u: &Action,
        w: &[f64],
        _jx: &mut [f64],
        _ju: &mut [f64],
        a: &mut [[f64; 6]; 6],
        b: &mut [[f64; 2]; 6],
    ) {
        let (s, c) = x[2].sin_cos();
        for i in 0..STATE_DIM {
            let r = &w[i * PAPER_DIM..(i + 1) * PAPER_DIM];
            let ai = &mut a[i];
            let mut b0 = r[7] + r[21] * c + r[22] * s;
            let mut b1 = r[8] + r[23] * c + r[24] * s;
            for j in 0..STATE_DIM {
                ai[j] += r[1 + j] + u[0] * r[9 + j] + u[1] * r[15 + j];
                b0 += r[9 + j] * x[j];
                b1 += r[15 + j] * x[j];
            }
            ai[2] += u[0] * (c * r[22] - s * r[21]) + u[1] * (c * r[24] - s * r[23]);
            b[i][0] += b0;
            b[i][1] += b1;
        }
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

    /// Central differences of `f` (`d` outputs at the point `at`) against `jac`
    /// (d x N, row-major).
    fn assert_jacobian<const N: usize>(
        what: &str,
        at: [f64; N],
        d: usize,
        jac: &[f64],
        f: impl Fn(&[f64; N], &mut [f64]),
    ) {
        let (mut p, mut m) = (vec![0.0; d], vec![0.0; d]);
        let h = 1e-6;
        for j in 0..N {
            let (mut ap, mut am) = (at, at);
            ap[j] += h;
            am[j] -= h;
            f(&ap, &mut p);
            f(&am, &mut m);
            for i in 0..d {
                let fd = (p[i] - m[i]) / (2.0 * h);
                assert!(
                    (fd - jac[i * N + j]).abs() < 1e-7,
                    "{what} term {i} dim {j}"
                );
            }
        }
    }

    #[test]
    fn jacobians_match_finite_differences() {
        let b = PaperBasis;
        let x = [0.3, -1.2, 0.4, 0.7, -0.2, 0.9];
        let u = [0.6, -0.8];
        let d = b.dim();
        let (mut jx, mut ju) = (vec![0.0; d * 6], vec![0.0; d * 2]);
        b.jac_x(&x, &u, &mut jx);
        b.jac_u(&x, &u, &mut ju);
        assert_jacobian("x", x, d, &jx, |xs, out| b.eval(xs, &u, out));
        assert_jacobian("u", u, d, &ju, |us, out| b.eval(&x, us, out));
        assert_eq!(b.term_names().len(), d);
    }

    /// A basis that only has the generic `contract_jacobians`.
    #[derive(Debug)]
    struct Generic;
    impl Basis for Generic {
        fn name(&self) -> &str {
            "generic"
        }
        fn dim(&self) -> usize {
            PAPER_DIM
        }
        fn term_names(&self) -> Vec<String> {
            PaperBasis.term_names()
        }
        fn eval(&self, x: &State, u: &Action, out: &mut [f64]) {
            PaperBasis.eval(x, u, out)
        }
        fn jac_x(&self, x: &State, u: &Action, out: &mut [f64]) {
            PaperBasis.jac_x(x, u, out)
        }
        fn jac_u(&self, x: &State, u: &Action, out: &mut [f64]) {
            PaperBasis.jac_u(x, u, out)
        }
    }

    #[test]
    fn column_evaluation_equals_eval_bit_for_bit() {
        let n = 7;
        let states: Vec<f64> = (0..n * 6)
            .map(|k| ((k * 29 % 53) as f64 - 26.0) / 7.0)
            .collect();
        let actions: Vec<f64> = (0..n * 2)
            .map(|k| ((k * 17 % 23) as f64 - 11.0) / 11.0)
            .collect();
        let stride = 9;
        let (mut fast, mut slow) = (vec![0.0; 25 * stride], vec![0.0; 25 * stride]);
        PaperBasis.eval_columns(&states, &actions, n, &mut fast, stride);
        Generic.eval_columns(&states, &actions, n, &mut slow, stride);
        assert_eq!(fast, slow);
        let mut row = vec![0.0; 25];
        let x: State = states[12..18].try_into().unwrap();
        PaperBasis.eval(&x, &[actions[4], actions[5]], &mut row);
        assert!((0..25).all(|j| slow[j * stride + 2] == row[j]));
    }

    #[test]
    fn specialised_contraction_matches_generic() {
        let w: Vec<f64> = (0..6 * PAPER_DIM)
            .map(|k| ((k * 37 % 101) as f64 - 50.0) / 50.0)
            .collect();
        let x = [0.3, -1.2, 0.4, 0.7, -0.2, 0.9];
        let u = [0.6, -0.8];
        let (mut jx, mut ju) = (vec![0.0; PAPER_DIM * 6], vec![0.0; PAPER_DIM * 2]);
        let (mut a1, mut b1) = ([[0.0; 6]; 6], [[0.0; 2]; 6]);
        let (mut a2, mut b2) = ([[0.0; 6]; 6], [[0.0; 2]; 6]);
        PaperBasis.contract_jacobians(&x, &u, &w, &mut jx, &mut ju, &mut a1, &mut b1);
        Generic.contract_jacobians(&x, &u, &w, &mut jx, &mut ju, &mut a2, &mut b2);
        for i in 0..6 {
            for j in 0..6 {
                assert!((a1[i][j] - a2[i][j]).abs() < 1e-12);
            }
            for j in 0..2 {
                assert!((b1[i][j] - b2[i][j]).abs() < 1e-12);
            }
        }
    }
}
