//! The Mlp forward pass computes normalise -> dense/ReLU -> argmax exactly, batch equals per-state, and malformed exports are refused.

use sasc_core::mlp::Mlp;
use sasc_core::SascError;

/// A small 6 -> 3 -> 10 network with hand-picked weights.
fn export() -> serde_json::Value {
    let mut w1 = vec![0.0; 3 * 6];
    w1[0] = 1.0; // h0 = x0'
    w1[6 + 1] = -1.0; // h1 = -x1'
    w1[2 * 6 + 2] = 2.0; // h2 = 2 x2' + 0.5
    let mut w2 = vec![0.0; 10 * 3];
    // main logits (0..5) favour class 4 with h0, class 0 with h1
    w2[4 * 3] = 1.0;
    w2[0] = -1.0;
    w2[1] = 1.0;
    // side logits (5..10) favour class 7 with h2
    w2[7 * 3 + 2] = 1.0;
    serde_json::json!({
        "format": "sasc-mlp", "version": 1,
        "input_mean": [1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        "input_std": [2.0, 1.0, 1.0, 1.0, 1.0, 1.0],
        "values": [-1.0, -0.5, 0.0, 0.5, 1.0], "head": "factored",
        "layers": [
            {"in": 6, "out": 3, "weight": w1, "bias": [0.0, 0.0, 0.5]},
            {"in": 3, "out": 10, "weight": w2, "bias": [0.0, 0.0, 0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]}
        ]
    })
}

fn relu(x: f64) -> f64 {
    x.max(0.0)
}

#[test]
fn logits_match_hand_computation() {
    let m = Mlp::from_json(&export().to_string()).unwrap();
    assert_eq!(m.widths(), vec![6, 3, 10]);
    let s = [5.0, -3.0, 0.25, 0.0, 0.0, 0.0];
    let h = [relu((5.0 - 1.0) / 2.0), relu(3.0), relu(2.0 * 0.25 + 0.5)];
    let l = m.logits(&s).unwrap();
    let mut want = vec![0.0; 10];
    want[0] = -h[0] + h[1];
    want[2] = 0.1;
    want[4] = h[0];
    want[7] = h[2];
    for (a, b) in l.iter().zip(&want) {
        assert!((a - b).abs() < 1e-12, "{l:?} vs {want:?}");
    }
    // main: logits[0] = 1.0 vs logits[4] = 2.0 -> class 4 = 1.0; side: class 7 -> 0.0
    assert_eq!(m.act(&s).unwrap(), [1.0, 0.0]);
    assert!(l.iter().all(|v| v.is_finite()));
}

#[test]
fn batch_equals_single_calls() {
    let m = Mlp::from_json(&export().to_string()).unwrap();
    let states: Vec<f64> = (0..42)
        .map(|i| ((i * 37 % 11) as f64 - 5.0) * 0.7)
        .collect();
    let batch = m.act_batch(&states).unwrap();
    let logits = m.logits_batch(&states).unwrap();
    for (i, row) in states.chunks_exact(6).enumerate() {
        let s: [f64; 6] = row.try_into().unwrap();
        assert_eq!(m.act(&s).unwrap().as_slice(), &batch[2 * i..2 * i + 2]);
        assert_eq!(
            m.logits(&s).unwrap().as_slice(),
            &logits[10 * i..10 * i + 10]
        );
    }
}

#[test]
fn bad_states_are_argument_errors() {
    let m = Mlp::from_json(&export().to_string()).unwrap();
    let err = m.act(&[f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0]).unwrap_err();
    assert!(matches!(err, SascError::InvalidArgument { .. }), "{err}");
    let err = m.act_batch(&[0.0; 7]).unwrap_err();
    assert!(matches!(err, SascError::InvalidArgument { .. }), "{err}");
}

#[test]
fn malformed_exports_are_format_errors() {
    type Edit = Box<dyn Fn(&mut serde_json::Value)>;
    let cases: Vec<Edit> = vec![
        Box::new(|v| v["format"] = "other".into()),
        Box::new(|v| v["version"] = 2.into()),
        Box::new(|v| v["head"] = "joint".into()),
        Box::new(|v| v["input_std"][0] = 0.0.into()),
        Box::new(|v| v["input_mean"] = serde_json::json!([0.0, 0.0])),
        Box::new(|v| v["layers"][1]["in"] = 4.into()),
        Box::new(|v| v["layers"][0]["bias"] = serde_json::json!([0.0])),
        Box::new(|v| v["layers"] = serde_json::json!([])),
    ];
    for (i, f) in cases.iter().enumerate() {
        let mut v = export();
        f(&mut v);
        let err = Mlp::from_json(&v.to_string()).unwrap_err();
        assert!(matches!(err, SascError::Format(_)), "case {i}: {err}");
    }
    assert!(matches!(
        Mlp::from_json("not json").unwrap_err(),
        SascError::Format(_)
    ));
}
