//! Numpy <-> Rust arrays, for every room of the binding: arguments read as
//! float64 with the shape checked and the argument named, results written as
//! fresh C-contiguous arrays.

use numpy::prelude::*;
use numpy::{PyArray1, PyArray2, PyArrayDyn};
use pyo3::prelude::*;
use sasc_core::{Action, Circle, SascError, State};

use crate::error::{to_py, IntoPyResult};

/// "(2,)", "(n, 6)": a shape as numpy prints it.
fn shape_str<T: ToString>(shape: &[T]) -> String {
    match shape {
        [n] => format!("({},)", n.to_string()),
        s => format!(
            "({})",
            s.iter()
                .map(|d| d.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// Numpy dtype kinds that convert to float64 without losing meaning: bool,
/// signed and unsigned integers, floats. Strings ("0.5"), datetimes and
/// complex numbers (numpy would drop the imaginary part) are refused.
const REAL_KINDS: &str = "biuf";

/// A C-contiguous float64 view (or converted copy) of an array-like, with its shape.
pub struct F64Array<'py> {
    arr: Bound<'py, PyArrayDyn<f64>>,
    pub shape: Vec<usize>,
}

impl<'py> F64Array<'py> {
    /// A C-contiguous float64 array is taken as a view (no numpy call: a few
    /// us per argument on the per-step paths); anything else goes through
    /// `numpy.asarray`, real dtypes only, copied to float64.
    pub fn new(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<Self> {
        if let Ok(arr) = obj.cast::<PyArrayDyn<f64>>() {
            if arr.is_c_contiguous() {
                let shape = arr.shape().to_vec();
                return Ok(F64Array {
                    arr: arr.clone(),
                    shape,
                });
            }
        }
        let repr = || {
            obj.repr()
                .map(|r| r.to_string())
                .unwrap_or_else(|_| "an unconvertible object".to_string())
        };
        let refuse =
            |got: String| to_py(SascError::arg(name, "a real (bool/int/float) array", got));
        let np = obj.py().import("numpy")?;
        let raw = np
            .call_method1("asarray", (obj,))
            .map_err(|_| refuse(repr()))?;
        let dtype = raw.getattr("dtype")?;
        let kind: String = dtype.getattr("kind")?.extract()?;
        if !REAL_KINDS.contains(kind.as_str()) {
            return Err(refuse(format!("dtype {}: {}", dtype.str()?, repr())));
        }
        let arr = np
            .call_method1("ascontiguousarray", (raw, "float64"))?
            .cast_into::<PyArrayDyn<f64>>()?;
        let shape = arr.shape().to_vec();
        Ok(F64Array { arr, shape })
    }

    /// Requires exactly `shape`.
    pub fn expect_shape(&self, name: &str, shape: &[usize]) -> PyResult<()> {
        if self.shape == shape {
            return Ok(());
        }
        Err(to_py(SascError::arg(
            name,
            format!("shape {}", shape_str(shape)),
            shape_str(&self.shape),
        )))
    }

    /// Requires shape (rows, cols) (`cols` fixed, `rows` any); returns rows.
    pub fn expect_2d(&self, name: &str, cols: usize) -> PyResult<usize> {
        match self.shape[..] {
            [rows, c] if c == cols => Ok(rows),
            _ => Err(to_py(SascError::arg(
                name,
                format!("shape {}", shape_str(&["n".to_string(), cols.to_string()])),
                shape_str(&self.shape),
            ))),
        }
    }

    /// The data, row-major.
    pub fn to_vec(&self) -> Vec<f64> {
        self.with_slice(<[f64]>::to_vec)
    }

    /// Runs `f` on the data slice.
    pub fn with_slice<T>(&self, f: impl FnOnce(&[f64]) -> T) -> T {
        let ro = self.arr.readonly();
        // C-contiguous by construction, so the slice exists.
        f(ro.as_slice().unwrap_or(&[]))
    }
}

/// States (rows, 6) and inputs (rows - `fewer`, 2) read together: the
/// inputs' row count is checked against the states'. Returns the input rows.
pub fn states_and_inputs<'py>(
    states: (&Bound<'py, PyAny>, &str),
    inputs: (&Bound<'py, PyAny>, &str),
    fewer: usize,
) -> PyResult<(F64Array<'py>, F64Array<'py>, usize)> {
    let (s, a) = (
        F64Array::new(states.0, states.1)?,
        F64Array::new(inputs.0, inputs.1)?,
    );
    let n = s.expect_2d(states.1, sasc_core::STATE_DIM)?;
    let m = a.expect_2d(inputs.1, sasc_core::ACTION_DIM)?;
    if m + fewer != n {
        let expected = match fewer {
            0 => format!("{n} rows like {}", states.1),
            _ => format!(
                "{} rows (one fewer than {})",
                n.saturating_sub(fewer),
                states.1
            ),
        };
        return Err(to_py(SascError::arg(
            inputs.1,
            expected,
            format!("{m} rows"),
        )));
    }
    Ok((s, a, m))
}

/// A float64 array-like of exactly `shape`, copied.
pub fn read_f64(obj: &Bound<'_, PyAny>, name: &str, shape: &[usize]) -> PyResult<Vec<f64>> {
    let a = F64Array::new(obj, name)?;
    a.expect_shape(name, shape)?;
    Ok(a.to_vec())
}

/// `N` finite values of shape (N,).
fn read_finite<const N: usize>(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<[f64; N]> {
    let v = read_f64(obj, name, &[N])?;
    sasc_core::error::ensure_finite(name, &v).py()?;
    let mut out = [0.0; N];
    out.copy_from_slice(&v);
    Ok(out)
}

/// A finite state vector (6,) from any array-like.
pub fn state_arg(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<State> {
    read_finite(obj, name)
}

/// A finite action vector (2,) from any array-like.
pub fn action_arg(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Action> {
    read_finite(obj, name)
}

/// An env action (2,), finiteness left to the env. Fast path (no numpy
/// call): a 1-D float32/float64 array of length 2; everything else goes
/// through [`read_f64`] (same conversions and error messages).
pub fn read_action(obj: &Bound<'_, PyAny>) -> PyResult<Action> {
    if let Ok(a) = obj.cast::<PyArray1<f32>>() {
        if let (2, Some(x), Some(y)) = (a.len(), a.get_owned([0]), a.get_owned([1])) {
            // float32 -> float64 widening is exact (as numpy's astype).
            return Ok([x as f64, y as f64]);
        }
    } else if let Ok(a) = obj.cast::<PyArray1<f64>>() {
        if let (2, Some(x), Some(y)) = (a.len(), a.get_owned([0]), a.get_owned([1])) {
            return Ok([x, y]);
        }
    }
    let a = read_f64(obj, "action", &[2])?;
    Ok([a[0], a[1]])
}

/// A fresh C-contiguous float64 array of shape (rows, cols) holding `data`.
pub fn array2<'py>(
    py: Python<'py>,
    rows: usize,
    cols: usize,
    data: &[f64],
) -> Bound<'py, PyArray2<f64>> {
    debug_assert_eq!(data.len(), rows * cols);
    // SAFETY: the array was just created (nobody else sees it), is
    // C-contiguous and has exactly rows * cols elements, all written here.
    unsafe {
        let a = PyArray2::<f64>::new(py, [rows, cols], false);
        std::ptr::copy_nonoverlapping(data.as_ptr(), a.data(), data.len());
        a
    }
}

/// A fresh float64 array of any `shape` holding `data` (row-major).
pub fn array_nd<'py>(
    py: Python<'py>,
    shape: &[usize],
    data: Vec<f64>,
) -> PyResult<Bound<'py, PyAny>> {
    Ok(PyArray1::from_vec(py, data).reshape(shape)?.into_any())
}

/// One obstacle as the row (cx, cy, r, vx, vy).
pub fn circle_row(c: &Circle) -> [f64; 5] {
    [
        c.center[0],
        c.center[1],
        c.radius,
        c.velocity[0],
        c.velocity[1],
    ]
}

/// Obstacles as an array (k, 5) of rows (cx, cy, r, vx, vy).
pub fn circles_array<'py>(py: Python<'py>, cs: &[Circle]) -> Bound<'py, PyArray2<f64>> {
    let flat: Vec<f64> = cs.iter().flat_map(circle_row).collect();
    array2(py, cs.len(), 5, &flat)
}
