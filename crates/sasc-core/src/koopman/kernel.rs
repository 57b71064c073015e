//! Fast path of a model on the paper's basis (the SAC hot loop).
//!
//! With psi = [1, x, u1, u2, u1 x, u2 x, u1 cos x3, u1 sin x3, u2 cos x3,
//! u2 sin x3], the model x' = x + W psi regroups into
//! `x' = x + P f0(x) + u1 Q f(x) + u2 R f(x)` with f0 = [1, x] and
//! f = [1, x, cos x3, sin x3]. The columns of P, Q, R are stored as 8-lane
//! vectors (6 states, 2 zero pads) so each term is one vectorisable AXPY,
//! and B = dF/du falls out of the step itself: B = [Q f, R f].

use crate::scene::{Action, State, STATE_DIM};

use super::basis::PAPER_DIM;

type Lane = [f64; 8];

#[inline(always)]
fn axpy(acc: &mut Lane, a: f64, col: &Lane) {
    for (o, c) in acc.iter_mut().zip(col) {
        *o += a * c;
    }
}

/// W regrouped by input factor, column-major (see the module doc).
#[derive(Debug, Clone, PartialEq)]
pub struct PaperKernel {
    /// Columns of the input-free part over f0 = [1, x1..x6].
    p: [Lane; 7],
    /// Columns multiplying u1 over f = [1, x1..x6, cos x3, sin x3].
    q: [Lane; 9],
    /// Columns multiplying u2 over f.
    r: [Lane; 9],
}

impl PaperKernel {
    /// Regroups row-major 6 x 25 coefficients of the paper basis.
    pub fn new(w: &[f64]) -> Self {
        assert_eq!(w.len(), STATE_DIM * PAPER_DIM);
        let col = |j: usize| {
            let mut c = [0.0; 8];
            for (i, v) in c.iter_mut().take(STATE_DIM).enumerate() {
                *v = w[i * PAPER_DIM + j];
            }
            c
        };
        // Term indices of the paper basis (basis.rs): 0 one, 1..7 x,
        // 7 u1, 8 u2, 9..15 u1 x, 15..21 u2 x, 21..25 u1 c, u1 s, u2 c, u2 s.
        let q_terms = [7, 9, 10, 11, 12, 13, 14, 21, 22];
        let r_terms = [8, 15, 16, 17, 18, 19, 20, 23, 24];
        PaperKernel {
            p: std::array::from_fn(col),
            q: q_terms.map(col),
            r: r_terms.map(col),
        }
    }

    /// The three groups at `x`: (P f0 + x, Q f, R f), given and returning
    /// (sin, cos) of x3.
    #[inline(always)]
    fn groups(&self, x: &State, (s, c): (f64, f64)) -> (Lane, Lane, Lane, f64, f64) {
        let mut p = self.p[0];
        let mut q = self.q[0];
        let mut r = self.r[0];
        for (j, xj) in x.iter().enumerate() {
            axpy(&mut p, *xj, &self.p[1 + j]);
            axpy(&mut q, *xj, &self.q[1 + j]);
            axpy(&mut r, *xj, &self.r[1 + j]);
        }
        axpy(&mut q, c, &self.q[7]);
        axpy(&mut q, s, &self.q[8]);
        axpy(&mut r, c, &self.r[7]);
        axpy(&mut r, s, &self.r[8]);
        for (pj, xj) in p.iter_mut().zip(x) {
            *pj += xj;
        }
        (p, q, r, s, c)
    }

    /// F(x, u) given `sc` = (sin x3, cos x3).
    #[inline(always)]
    pub fn step(&self, x: &State, sc: (f64, f64), u: &Action) -> State {
        let (p, q, r, _, _) = self.groups(x, sc);
        std::array::from_fn(|i| p[i] + u[0] * q[i] + u[1] * r[i])
    }

    /// F(x, u) given (sin x3, cos x3), writing A^T (`at[j][i] = dF_i/dx_j`, the columns of A) and
    /// B = dF/du (rows).
    #[inline(always)]
    pub fn step_jac_into(
        &self,
        x: &State,
        sc: (f64, f64),
        u: &Action,
        at: &mut [[f64; 6]; 6],
        b: &mut [[f64; 2]; 6],
    ) -> State {
        let (p, q, r, s, c) = self.groups(x, sc);
        for i in 0..STATE_DIM {
            b[i] = [q[i], r[i]];
        }
        // Column j of A: e_j + P_{1+j} + u1 Q_{1+j} + u2 R_{1+j}; theta adds
        // the derivative of the cos/sin terms.
        for (j, aj) in at.iter_mut().enumerate() {
            let mut col = self.p[1 + j];
            axpy(&mut col, u[0], &self.q[1 + j]);
            axpy(&mut col, u[1], &self.r[1 + j]);
            if j == 2 {
                axpy(&mut col, -u[0] * s, &self.q[7]);
                axpy(&mut col, u[0] * c, &self.q[8]);
                axpy(&mut col, -u[1] * s, &self.r[7]);
                axpy(&mut col, u[1] * c, &self.r[8]);
            }
            col[j] += 1.0;
            aj.copy_from_slice(&col[..STATE_DIM]);
        }
        std::array::from_fn(|i| p[i] + u[0] * q[i] + u[1] * r[i])
    }
}
