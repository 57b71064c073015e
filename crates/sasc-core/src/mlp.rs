//! Inference of behaviour-cloned policies (pi_il) exported from torch.
//!
//! The network is the paper's classifier (Section 4.2.3): the 6-D state,
//! normalised with the training set's statistics, goes through dense layers
//! with ReLU; the output layer gives logits over the discretised control
//! values. Training lives in Python (`sasc.imitation.train`); this module only
//! runs the forward pass, so that a learnt policy can act inside Rust loops
//! (and from Python without the GIL) at a fraction of torch's per-call cost.
//!
//! # Export format (`sasc-mlp`, version 1)
//!
//! One JSON object, written by `sasc.imitation.export.export_mlp`:
//!
//! ```json
//! {
//!   "format": "sasc-mlp", "version": 1,
//!   "input_mean": [6 numbers], "input_std": [6 numbers],
//!   "values": [-1.0, -0.5, 0.0, 0.5, 1.0],
//!   "head": "factored",            // or "joint"
//!   "layers": [
//!     {"in": 6, "out": 32, "weight": [out*in numbers, row-major], "bias": [out numbers]},
//!     ...
//!   ]
//! }
//! ```
//!
//! ReLU follows every layer but the last. With `"head": "factored"` the last
//! layer has `2 * n` outputs (n = number of values): logits of the main axis,
//! then of the side axis, each decoded by its own argmax. With `"joint"` it
//! has `n * n` outputs; class `k` is `(values[k / n], values[k % n])`.
//! Numbers are the f32 weights written as decimal floats; they are computed
//! here in f64.

use serde::Deserialize;

use crate::error::{ensure_finite, Result, SascError};
use crate::scene::{Action, State, ACTION_DIM, STATE_DIM};

/// States per block of the batched forward pass.
const BLOCK: usize = 16;

/// Format tag of an exported network.
pub const FORMAT: &str = "sasc-mlp";
/// Version of the export format this module reads.
pub const VERSION: u32 = 1;

/// How the output logits map to the two action axes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Head {
    /// Two independent softmax heads of `n` classes (main, then side).
    Factored,
    /// One softmax head of `n * n` classes over (main, side) pairs.
    Joint,
}

impl Head {
    fn parse(s: &str) -> Result<Head> {
        match s {
            "factored" => Ok(Head::Factored),
            "joint" => Ok(Head::Joint),
            other => Err(SascError::Format(format!(
                "head must be \"factored\" or \"joint\", got {other:?}"
            ))),
        }
    }

    /// Number of logits for `n` discrete values per axis.
    pub fn n_outputs(self, n: usize) -> usize {
        match self {
            Head::Factored => ACTION_DIM * n,
            Head::Joint => n * n,
        }
    }
}

/// One dense layer `y = W x + b`, `W` row-major `(out, in)`.
#[derive(Debug, Clone, PartialEq)]
pub struct Dense {
    pub n_in: usize,
    pub n_out: usize,
    pub weight: Vec<f64>,
    pub bias: Vec<f64>,
}

impl Dense {
    /// Forward pass for a block of `B` states stored feature-major: input
    /// `x[i * B + s]` is feature `i` of state `s`, output likewise. The inner
    /// loop runs over the `B` states with independent accumulators, so it
    /// vectorises; each state's sum is accumulated in input order, whatever `B`
    /// is, so a batch gives bit-identical logits to single calls.
    fn forward_block<const B: usize>(&self, x: &[f64], y: &mut Vec<f64>, relu: bool) {
        y.clear();
        y.resize(self.n_out * B, 0.0);
        for ((row, bias), out) in self
            .weight
            .chunks_exact(self.n_in)
            .zip(&self.bias)
            .zip(y.chunks_exact_mut(B))
        {
            let mut acc = [*bias; B];
            for (w, xi) in row.iter().zip(x.chunks_exact(B)) {
                for s in 0..B {
                    acc[s] += w * xi[s];
                }
            }
            for s in 0..B {
                out[s] = if relu { acc[s].max(0.0) } else { acc[s] };
            }
        }
    }
}

#[derive(Deserialize)]
struct RawLayer {
    #[serde(rename = "in")]
    n_in: usize,
    #[serde(rename = "out")]
    n_out: usize,
    weight: Vec<f64>,
    bias: Vec<f64>,
}

#[derive(Deserialize)]
struct RawMlp {
    format: String,
    version: u32,
    input_mean: Vec<f64>,
    input_std: Vec<f64>,
    values: Vec<f64>,
    head: String,
    layers: Vec<RawLayer>,
}

/// A behaviour-cloned policy network: normalisation, dense ReLU layers, and
/// argmax decoding to the discretised action.
#[derive(Debug, Clone, PartialEq)]
pub struct Mlp {
    mean: [f64; STATE_DIM],
    std: [f64; STATE_DIM],
    values: Vec<f64>,
    head: Head,
    layers: Vec<Dense>,
}

fn format_err(msg: impl Into<String>) -> SascError {
    SascError::Format(msg.into())
}

impl Mlp {
    /// Parses an export (see the module docs) and checks every shape.
    ///
    /// Errors: [`SascError::Format`] when the JSON does not parse, has another
    /// format tag or version, or the layer shapes do not chain from 6 inputs
    /// to the head's number of outputs; weights must be finite and standard
    /// deviations positive.
    pub fn from_json(text: &str) -> Result<Mlp> {
        let raw: RawMlp = serde_json::from_str(text)
            .map_err(|e| format_err(format!("not a sasc-mlp JSON export: {e}")))?;
        if raw.format != FORMAT {
            return Err(format_err(format!(
                "format must be {FORMAT:?}, got {:?}",
                raw.format
            )));
        }
        if raw.version != VERSION {
            return Err(format_err(format!(
                "version must be {VERSION}, got {}",
                raw.version
            )));
        }
        let head = Head::parse(&raw.head)?;
        let mean = to_state("input_mean", &raw.input_mean)?;
        let std = to_state("input_std", &raw.input_std)?;
        if std.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
            return Err(format_err("input_std must be finite and > 0"));
        }
        if raw.values.len() < 2 || raw.values.iter().any(|v| !v.is_finite()) {
            return Err(format_err("values must hold at least 2 finite numbers"));
        }
        if raw.layers.is_empty() {
            return Err(format_err("layers must not be empty"));
        }
        let mut n_prev = STATE_DIM;
        let mut layers = Vec::with_capacity(raw.layers.len());
        for (i, l) in raw.layers.into_iter().enumerate() {
            if l.n_in != n_prev {
                return Err(format_err(format!(
                    "layer {i} takes {} inputs but the previous layer gives {n_prev}",
                    l.n_in
                )));
            }
            if l.n_out == 0 || l.weight.len() != l.n_in * l.n_out || l.bias.len() != l.n_out {
                return Err(format_err(format!(
                    "layer {i}: weight must have {}x{} and bias {} numbers, got {} and {}",
                    l.n_out,
                    l.n_in,
                    l.n_out,
                    l.weight.len(),
                    l.bias.len()
                )));
            }
            if l.weight.iter().chain(&l.bias).any(|v| !v.is_finite()) {
                return Err(format_err(format!("layer {i} has non-finite weights")));
            }
            n_prev = l.n_out;
            layers.push(Dense {
                n_in: l.n_in,
                n_out: l.n_out,
                weight: l.weight,
                bias: l.bias,
            });
        }
        let want = head.n_outputs(raw.values.len());
        if n_prev != want {
            return Err(format_err(format!(
                "last layer must give {want} logits for a {:?} head over {} values, got {n_prev}",
                head,
                raw.values.len()
            )));
        }
        Ok(Mlp {
            mean,
            std,
            values: raw.values,
            head,
            layers,
        })
    }

    /// Number of logits per state.
    pub fn n_outputs(&self) -> usize {
        self.head.n_outputs(self.values.len())
    }

    /// The discrete values of each action axis.
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// The output head layout.
    pub fn head(&self) -> Head {
        self.head
    }

    /// The layer widths, input first (e.g. `[6, 32, 64, 64, 10]`).
    pub fn widths(&self) -> Vec<usize> {
        std::iter::once(STATE_DIM)
            .chain(self.layers.iter().map(|l| l.n_out))
            .collect()
    }

    /// Logits (pre-softmax) for one state. Errors if the state is not finite.
    pub fn logits(&self, state: &State) -> Result<Vec<f64>> {
        ensure_finite("state", state)?;
        let (mut a, mut b) = (Vec::new(), Vec::new());
        self.logits_block::<1>(state, &mut a, &mut b);
        Ok(a)
    }

    /// Forward pass of `B` states (row-major in `states`, `B * 6` values) with
    /// caller-owned scratch; the logits end up feature-major in `a`
    /// (`a[o * B + s]`).
    fn logits_block<const B: usize>(&self, states: &[f64], a: &mut Vec<f64>, b: &mut Vec<f64>) {
        a.clear();
        a.resize(STATE_DIM * B, 0.0);
        for (s, row) in states.chunks_exact(STATE_DIM).enumerate() {
            for i in 0..STATE_DIM {
                a[i * B + s] = (row[i] - self.mean[i]) / self.std[i];
            }
        }
        let last = self.layers.len() - 1;
        for (i, layer) in self.layers.iter().enumerate() {
            layer.forward_block::<B>(a, b, i < last);
            std::mem::swap(a, b);
        }
    }

    /// Decodes logits to the discretised action (argmax per head; the first
    /// maximum wins, as in torch's `argmax`).
    pub fn decode(&self, logits: &[f64]) -> Action {
        let n = self.values.len();
        match self.head {
            Head::Factored => [
                self.values[argmax(&logits[..n])],
                self.values[argmax(&logits[n..2 * n])],
            ],
            Head::Joint => {
                let k = argmax(logits);
                [self.values[k / n], self.values[k % n]]
            }
        }
    }

    /// The policy's action for one state. Errors if the state is not finite.
    pub fn act(&self, state: &State) -> Result<Action> {
        Ok(self.decode(&self.logits(state)?))
    }

    /// Actions for a batch of states, flat row-major `(n, 6)` in, `(n, 2)` out.
    pub fn act_batch(&self, states: &[f64]) -> Result<Vec<f64>> {
        let logits = self.logits_batch(states)?;
        let k = self.n_outputs();
        let mut out = Vec::with_capacity(logits.len() / k * ACTION_DIM);
        for row in logits.chunks_exact(k) {
            out.extend_from_slice(&self.decode(row));
        }
        Ok(out)
    }

    /// Logits for a batch of states, flat row-major `(n, 6)` in,
    /// `(n, n_outputs)` out.
    pub fn logits_batch(&self, states: &[f64]) -> Result<Vec<f64>> {
        if !states.len().is_multiple_of(STATE_DIM) {
            return Err(SascError::arg(
                "states",
                format!("a multiple of {STATE_DIM} values (n, {STATE_DIM})"),
                format!("{} values", states.len()),
            ));
        }
        ensure_finite("states", states)?;
        let k = self.n_outputs();
        let mut out = Vec::with_capacity(states.len() / STATE_DIM * k);
        let (mut a, mut b) = (Vec::new(), Vec::new());
        let mut block = [0.0; STATE_DIM * BLOCK];
        for chunk in states.chunks(STATE_DIM * BLOCK) {
            // The last block is padded with copies of its first state, then cut.
            let n = chunk.len() / STATE_DIM;
            block[..chunk.len()].copy_from_slice(chunk);
            for s in n..BLOCK {
                block.copy_within(0..STATE_DIM, s * STATE_DIM);
            }
            self.logits_block::<BLOCK>(&block, &mut a, &mut b);
            for s in 0..n {
                out.extend((0..k).map(|o| a[o * BLOCK + s]));
            }
        }
        Ok(out)
    }
}

fn to_state(name: &str, v: &[f64]) -> Result<State> {
    if v.len() != STATE_DIM || v.iter().any(|x| !x.is_finite()) {
        return Err(format_err(format!(
            "{name} must hold {STATE_DIM} finite numbers, got {}",
            v.len()
        )));
    }
    Ok(v.try_into().expect("checked length"))
}

fn argmax(v: &[f64]) -> usize {
    let mut best = 0;
    for (i, x) in v.iter().enumerate() {
        if *x > v[best] {
            best = i;
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    fn identity_export(head: &str, n_out: usize) -> String {
        // One layer 6 -> n_out whose row j copies input j % 6.
        let mut w = vec![0.0; n_out * 6];
        for j in 0..n_out {
            w[j * 6 + j % 6] = 1.0;
        }
        serde_json::json!({
            "format": "sasc-mlp", "version": 1,
            "input_mean": vec![0.0; 6], "input_std": vec![1.0; 6],
            "values": [-1.0, -0.5, 0.0, 0.5, 1.0], "head": head,
            "layers": [{"in": 6, "out": n_out, "weight": w, "bias": vec![0.0; n_out]}]
        })
        .to_string()
    }

    #[test]
    fn argmax_takes_first_maximum() {
        assert_eq!(argmax(&[1.0, 3.0, 3.0, 0.0]), 1);
    }

    #[test]
    fn factored_head_decodes_each_axis() {
        let m = Mlp::from_json(&identity_export("factored", 10)).unwrap();
        // logits: [s0..s5, s0..s3]; main = argmax(s0..s4), side = argmax(s5,s0..s3)
        let a = m.act(&[0.0, 0.0, 0.0, 5.0, 0.0, 0.0]).unwrap();
        assert_eq!(a, [0.5, 1.0]);
    }

    #[test]
    fn joint_head_decodes_pairs() {
        let n_out = 25;
        let mut w = vec![0.0; n_out * 6];
        w[13 * 6] = 1.0; // class 13 = (values[2], values[3]) follows x
        let text = serde_json::json!({
            "format": "sasc-mlp", "version": 1,
            "input_mean": vec![0.0; 6], "input_std": vec![1.0; 6],
            "values": [-1.0, -0.5, 0.0, 0.5, 1.0], "head": "joint",
            "layers": [{"in": 6, "out": n_out, "weight": w, "bias": vec![0.0; n_out]}]
        })
        .to_string();
        let m = Mlp::from_json(&text).unwrap();
        assert_eq!(m.act(&[2.0, 0.0, 0.0, 0.0, 0.0, 0.0]).unwrap(), [0.0, 0.5]);
    }

    #[test]
    fn rejects_wrong_output_width() {
        let err = Mlp::from_json(&identity_export("joint", 10)).unwrap_err();
        assert!(matches!(err, SascError::Format(_)), "{err}");
    }
}
