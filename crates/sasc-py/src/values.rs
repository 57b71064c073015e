//! Python values <-> the core's serde values (`serde_json::Value`): one
//! generic conversion, so that the core's serde structs are the only schema.

use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use sasc_core::SascError;
use serde_json::{Map, Number, Value};

use crate::error::to_py;

fn refuse(name: &str, expected: &str, obj: &Bound<'_, PyAny>) -> PyErr {
    let got = obj.repr().map_or_else(|_| "?".into(), |r| r.to_string());
    to_py(SascError::arg(name, expected, got))
}

/// A Python value as a serde value; errors name `name`. Numpy scalars and
/// arrays go through `tolist()`; non-finite floats are refused (no option
/// takes one, and JSON has none).
pub fn to_value(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Value> {
    to_value_inner(obj, name, true)
}

fn to_value_inner(obj: &Bound<'_, PyAny>, name: &str, numpy: bool) -> PyResult<Value> {
    if obj.is_none() {
        return Ok(Value::Null);
    }
    if let Ok(b) = obj.cast::<PyBool>() {
        return Ok(Value::Bool(b.is_true()));
    }
    if obj.is_instance_of::<PyInt>() {
        if let Ok(i) = obj.extract::<i64>() {
            return Ok(i.into());
        }
        return obj
            .extract::<u64>()
            .map(Value::from)
            .map_err(|_| refuse(name, "an integer within 64 bits", obj));
    }
    if let Ok(f) = obj.cast::<PyFloat>() {
        return Number::from_f64(f.value())
            .map(Value::Number)
            .ok_or_else(|| refuse(name, "a finite number", obj));
    }
    if let Ok(s) = obj.cast::<PyString>() {
        return Ok(Value::String(s.to_str()?.to_owned()));
    }
    if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        return obj
            .try_iter()?
            .enumerate()
            .map(|(i, item)| to_value_inner(&item?, &format!("{name}[{i}]"), true))
            .collect::<PyResult<Vec<_>>>()
            .map(Value::Array);
    }
    if numpy && obj.hasattr("tolist")? {
        return to_value_inner(&obj.call_method0("tolist")?, name, false);
    }
    Err(refuse(name, "a number, bool, str, list or None", obj))
}

/// A dict with string keys as serde options; each value is named by its key.
pub fn to_map(d: &Bound<'_, PyDict>) -> PyResult<Map<String, Value>> {
    d.iter()
        .map(|(k, v)| {
            let k: String = k
                .extract()
                .map_err(|_| refuse("option name", "a str", &k))?;
            let v = to_value(&v, &k)?;
            Ok((k, v))
        })
        .collect()
}

/// A serde value as a Python value (maps as dicts, in order).
pub fn to_py_value<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => PyBool::new(py, *b).to_owned().into_any(),
        Value::Number(n) => match (n.as_i64(), n.as_u64(), n.as_f64()) {
            (Some(i), _, _) => i.into_pyobject(py)?.into_any(),
            (_, Some(u), _) => u.into_pyobject(py)?.into_any(),
            (_, _, f) => f.unwrap_or(f64::NAN).into_pyobject(py)?.into_any(),
        },
        Value::String(s) => PyString::new(py, s).into_any(),
        Value::Array(a) => {
            let items = a
                .iter()
                .map(|x| to_py_value(py, x))
                .collect::<PyResult<Vec<_>>>()?;
            PyList::new(py, items)?.into_any()
        }
        Value::Object(m) => to_py_dict(py, m)?.into_any(),
    })
}

/// A serde map as a Python dict, in order.
pub fn to_py_dict<'py>(py: Python<'py>, m: &Map<String, Value>) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in m {
        d.set_item(k, to_py_value(py, v)?)?;
    }
    Ok(d)
}
