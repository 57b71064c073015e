//! EDMD recovers dynamics in the span of its basis exactly, accumulates
//! incrementally without pairing across trajectories, refuses degenerate data
//! clearly, and its models survive a JSON round trip.

mod common_model;

use common_model::{data, fitted, truth, DT};
use sasc_core::koopman::{Edmd, KoopmanModel, ModelInput, PaperBasis};
use sasc_core::SascError;
use std::sync::Arc;

fn edmd() -> Edmd {
    Edmd::new(Arc::new(PaperBasis), DT, ModelInput::Engine).unwrap()
}

#[test]
fn recovers_a_system_in_the_basis_span() {
    let m = fitted();
    let x = [10.0, 8.0, 0.3, 0.5, -1.0, 0.2];
    let u = [0.7, -0.4];
    let p = m.predict(&x, &u);
    let t = truth(&x, &u);
    for i in 0..6 {
        assert!((p[i] - t[i]).abs() < 1e-9, "dim {i}: {} vs {}", p[i], t[i]);
    }
    let held_out: Vec<_> = data(2, 100, 99);
    let refs: Vec<(&[f64], &[f64])> = held_out
        .iter()
        .map(|(s, a)| (s.as_slice(), a.as_slice()))
        .collect();
    let (rmse, windows) = m.prediction_rmse(&refs, 50).unwrap();
    assert_eq!(windows, 2 * 51);
    assert!(rmse.iter().all(|e| *e < 1e-6), "{rmse:?}");
}

#[test]
fn jacobians_are_exact_for_the_known_system() {
    let m = fitted();
    let x = [10.0, 8.0, 0.3, 0.5, -1.0, 0.2];
    let u = [0.7, -0.4];
    let (a, b) = m.jacobians(&x, &u);
    let (s, c) = x[2].sin_cos();
    assert!((a[3][2] - DT * (-15.0 * u[0] * c)).abs() < 1e-8);
    assert!((a[4][2] - DT * (-15.0 * u[0] * s)).abs() < 1e-8);
    assert!((b[4][0] - DT * 15.0 * c).abs() < 1e-8);
    assert!((b[5][1] + DT * 4.0).abs() < 1e-8);
    assert!((a[0][3] - DT).abs() < 1e-9 && (a[0][0] - 1.0).abs() < 1e-9);
}

#[test]
fn incremental_equals_one_pass_and_trajectories_are_not_joined() {
    let d = data(3, 150, 3);
    let mut inc = edmd();
    for (s, a) in &d {
        inc.add_trajectory(s, a).unwrap();
    }
    assert_eq!(inc.n_samples(), 450);
    assert_eq!(inc.n_trajectories(), 3);
    // Rebuild the same fit from a different chunking of the same trajectories.
    let mut other = edmd();
    for (s, a) in d.iter().rev() {
        other.add_trajectory(s, a).unwrap();
    }
    let (w1, w2) = (inc.fit(0.0).unwrap(), other.fit(0.0).unwrap());
    for (p, q) in w1.coefficients().iter().zip(w2.coefficients()) {
        assert!((p - q).abs() < 1e-9);
    }
}

#[test]
fn degenerate_data_is_refused_with_a_message() {
    let e = edmd();
    let err = e.fit(0.0).unwrap_err();
    assert!(
        matches!(err, SascError::Fit(ref m) if m.contains("at least 25")),
        "{err}"
    );
    let mut e = edmd();
    assert!(matches!(
        e.add_trajectory(&[0.0; 6], &[]),
        Err(SascError::InvalidArgument { .. })
    ));
    assert!(matches!(
        e.add_trajectory(&[0.0; 18], &[0.0; 2]),
        Err(SascError::InvalidArgument { .. })
    ));
    let (mut s, a) = data(1, 100, 5).remove(0);
    s[40] = f64::NAN;
    let err = e.add_trajectory(&s, &a).unwrap_err();
    assert!(err.to_string().contains("finite"), "{err}");
    // Engines never fired: the u-terms are zero columns.
    let (s, _) = data(1, 100, 5).remove(0);
    e.add_trajectory(&s, &[0.0; 200]).unwrap();
    let err = e.fit(0.0).unwrap_err();
    assert!(
        err.to_string().contains("constant") || err.to_string().contains("rank"),
        "{err}"
    );
    let m = e.fit(1e-6).expect("ridge regularises");
    assert!(m.coefficients().iter().all(|v| v.is_finite()));
}

#[test]
fn sparse_fit_finds_the_true_terms() {
    let mut e = edmd();
    for (s, a) in data(8, 200, 11) {
        e.add_trajectory(&s, &a).unwrap();
    }
    let (m, rep) = e.fit_sparse(0.0, 1e-6, 10).unwrap();
    let kept = |row: usize| -> Vec<&str> {
        rep.terms
            .iter()
            .zip(&rep.kept[row])
            .filter(|(_, k)| **k)
            .map(|(t, _)| t.as_str())
            .collect()
    };
    assert_eq!(kept(0), vec!["x4"]);
    assert_eq!(kept(3), vec!["u1*sin(x3)"]);
    assert_eq!(kept(4), vec!["1", "u1*cos(x3)"]);
    assert_eq!(kept(5), vec!["u2"]);
    let x = [10.0, 8.0, 0.3, 0.5, -1.0, 0.2];
    let p = m.predict(&x, &[0.5, 0.5]);
    let t = truth(&x, &[0.5, 0.5]);
    assert!(p.iter().zip(&t).all(|(a, b)| (a - b).abs() < 1e-9));
}

#[test]
fn json_round_trip_and_bad_files() {
    let m = fitted();
    let text = m.to_json();
    let back = KoopmanModel::from_json(&text).unwrap();
    assert_eq!(back.coefficients(), m.coefficients());
    assert_eq!(back.input(), ModelInput::Engine);
    assert!(matches!(
        KoopmanModel::from_json("{}"),
        Err(SascError::Format(_))
    ));
    let wrong = text.replace("\"basis\": \"paper\"", "\"basis\": \"rbf\"");
    assert!(
        matches!(KoopmanModel::from_json(&wrong), Err(SascError::Format(ref s)) if s.contains("unknown basis"))
    );
}

/// A user-supplied basis (no `eval_columns` override): exercises the generic
/// accumulation path with a dimension that is not the paper's.
#[derive(Debug)]
struct Affine;
impl sasc_core::koopman::Basis for Affine {
    fn name(&self) -> &str {
        "affine"
    }
    fn dim(&self) -> usize {
        9
    }
    fn term_names(&self) -> Vec<String> {
        (0..9).map(|i| format!("t{i}")).collect()
    }
    fn eval(&self, x: &[f64; 6], u: &[f64; 2], out: &mut [f64]) {
        out[0] = 1.0;
        out[1..7].copy_from_slice(x);
        out[7..9].copy_from_slice(u);
    }
    fn jac_x(&self, _x: &[f64; 6], _u: &[f64; 2], out: &mut [f64]) {
        out[..54].fill(0.0);
        for i in 0..6 {
            out[(1 + i) * 6 + i] = 1.0;
        }
    }
    fn jac_u(&self, _x: &[f64; 6], _u: &[f64; 2], out: &mut [f64]) {
        out[..18].fill(0.0);
        out[14] = 1.0;
        out[17] = 1.0;
    }
}

#[test]
fn long_trajectories_and_custom_bases_fit_exactly() {
    // 30k transitions: several accumulation chunks, summed on several threads.
    let long = data(1, 30_000, 11);
    let mut e = edmd();
    e.add_trajectory(&long[0].0, &long[0].1).unwrap();
    let m = e.fit(0.0).unwrap();
    let x = [10.0, 8.0, 0.3, 0.5, -1.0, 0.2];
    let u = [0.7, -0.4];
    let (p, t) = (m.predict(&x, &u), truth(&x, &u));
    assert!((0..6).all(|i| (p[i] - t[i]).abs() < 1e-9), "{p:?} vs {t:?}");

    // A linear system x' = x + dt (M x + B u + c) is in the span of Affine.
    let mut s = vec![0.5, 1.0, -0.2, 0.1, 0.3, -0.1];
    let mut a = Vec::new();
    let mut r = 0.37_f64;
    for k in 0..20_000 {
        r = (r * 3.9 * (1.0 - r)).clamp(1e-6, 1.0 - 1e-6); // chaotic, deterministic
        let uk = [2.0 * r - 1.0, ((k % 7) as f64 - 3.0) / 3.0];
        let xk: Vec<f64> = s[s.len() - 6..].to_vec();
        let next: Vec<f64> = (0..6)
            .map(|i| {
                let f = -0.3 * xk[i]
                    + 0.1 * xk[(i + 1) % 6]
                    + [1.0, 0.0, 0.5, 0.0, -2.0, 0.3][i] * uk[0]
                    + 0.2 * uk[1]
                    + 0.05 * i as f64;
                xk[i] + DT * f
            })
            .collect();
        s.extend(next);
        a.extend(uk);
    }
    let mut e = Edmd::new(Arc::new(Affine), DT, ModelInput::Engine).unwrap();
    e.add_trajectory(&s, &a).unwrap();
    let m = e.fit(0.0).unwrap();
    let w = m.coefficients();
    assert!((w[4 * 9 + 7] - DT * -2.0).abs() < 1e-9, "{}", w[4 * 9 + 7]);
    assert!((w[9 + 3] - DT * 0.1).abs() < 1e-9 && (w[9 + 2] + DT * 0.3).abs() < 1e-9);
    assert!((w[5 * 9] - DT * 0.25).abs() < 1e-9, "{}", w[5 * 9]);
}

/// The paper basis under another name: models on it take the generic path.
#[derive(Debug)]
struct PaperGeneric;
impl sasc_core::koopman::Basis for PaperGeneric {
    fn name(&self) -> &str {
        "paper-generic"
    }
    fn dim(&self) -> usize {
        PaperBasis.dim()
    }
    fn term_names(&self) -> Vec<String> {
        PaperBasis.term_names()
    }
    fn eval(&self, x: &[f64; 6], u: &[f64; 2], out: &mut [f64]) {
        PaperBasis.eval(x, u, out)
    }
    fn jac_x(&self, x: &[f64; 6], u: &[f64; 2], out: &mut [f64]) {
        PaperBasis.jac_x(x, u, out)
    }
    fn jac_u(&self, x: &[f64; 6], u: &[f64; 2], out: &mut [f64]) {
        PaperBasis.jac_u(x, u, out)
    }
}

#[test]
fn paper_fast_path_equals_the_generic_path() {
    use sasc_core::koopman::Basis;
    let m = fitted();
    let w = nalgebra::DMatrix::from_row_slice(6, 25, m.coefficients());
    let g = KoopmanModel::from_parts(Arc::new(PaperGeneric), m.dt(), w, m.meta().clone()).unwrap();
    let (mut wf, mut wg) = (m.workspace(), g.workspace());
    let mut r = common_model::Lcg(5);
    for _ in 0..500 {
        let x = r.state(
            [0.0, 0.0, -3.0, -5.0, -5.0, -2.0],
            [20.0, 15.0, 3.0, 5.0, 5.0, 2.0],
        );
        let u = [r.range(0.0, 1.0), r.range(-1.0, 1.0)];
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * (1.0 + a.abs());
        let (pf, af, bf) = m.step_jac_ws(&x, &u, &mut wf);
        let (pg, ag, bg) = g.step_jac_ws(&x, &u, &mut wg);
        for i in 0..6 {
            assert!(close(pf[i], pg[i]), "F[{i}] {} vs {}", pf[i], pg[i]);
            assert!(
                close(bf[i][0], bg[i][0]) && close(bf[i][1], bg[i][1]),
                "B row {i}"
            );
            for j in 0..6 {
                assert!(
                    close(af[i][j], ag[i][j]),
                    "A[{i}][{j}] {} vs {}",
                    af[i][j],
                    ag[i][j]
                );
            }
        }
        let (mut at, mut b) = ([[0.0; 6]; 6], [[0.0; 2]; 6]);
        let p = m.step_jac_into(&x, x[2].sin_cos(), &u, &mut wf, &mut at, &mut b);
        assert_eq!(p, pf);
        assert!((0..6).all(|i| (0..6).all(|j| at[j][i] == af[i][j])) && b == bf);
        assert_eq!(
            m.step_sc(&x, x[2].sin_cos(), &u, &mut wf),
            m.step_ws(&x, &u, &mut wf)
        );
    }
    assert!(PaperBasis.is_paper() && !PaperGeneric.is_paper());
}
