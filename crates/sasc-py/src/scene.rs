//! The scene room: the safety context and the renderer's scene, as dicts.

use numpy::prelude::*;
use numpy::PyArray1;
use pyo3::intern;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use sasc_core::env::LanderEnv;
use sasc_core::{Circle, SafetyContext};

use crate::arrays::{array2, circles_array, F64Array};
use crate::error::{arg_err, IntoPyResult};

/// Fills `ctx` from the env's ``info["safety_context"]`` dict, reusing its
/// obstacle buffer.
pub fn fill_context<'py>(d: &Bound<'py, PyAny>, ctx: &mut SafetyContext) -> PyResult<()> {
    let d = d.cast::<PyDict>().map_err(|_| {
        arg_err(
            "context",
            "a dict with ground_y, bounds, obstacles",
            d.get_type().to_string(),
        )
    })?;
    // Interned keys: a fresh Python string per lookup (decode + hash) was a
    // tenth of a Python decide() call.
    let py = d.py();
    let get = |k: &Bound<'py, PyString>| -> PyResult<Bound<'py, PyAny>> {
        d.get_item(k)?.ok_or_else(|| {
            arg_err(
                "context",
                "keys ground_y, bounds, obstacles",
                format!("missing {:?}", k.to_string()),
            )
        })
    };
    let g = get(intern!(py, "ground_y"))?;
    ctx.ground_y = g.extract().map_err(|_| {
        arg_err(
            "context.ground_y",
            "a number",
            g.repr().map_or_else(|_| "?".into(), |r| r.to_string()),
        )
    })?;
    let b = F64Array::new(&get(intern!(py, "bounds"))?, "context.bounds")?;
    b.expect_shape("context.bounds", &[4])?;
    let bv = b.to_vec();
    ctx.bounds = [bv[0], bv[1], bv[2], bv[3]];
    ctx.obstacles.clear();
    let obs = get(intern!(py, "obstacles"))?;
    if !obs.is_none() {
        let o = F64Array::new(&obs, "context.obstacles")?;
        if !(o.shape.len() == 2 && o.shape[1] == 5
            || o.shape.len() == 2 && o.shape[0] == 0
            || o.shape == [0])
        {
            return Err(arg_err(
                "context.obstacles",
                "an array of shape (k, 5): cx, cy, r, vx, vy",
                format!("shape {:?}", o.shape),
            ));
        }
        o.with_slice(|v| {
            for c in v.chunks_exact(5) {
                ctx.obstacles.push(Circle {
                    center: [c[0], c[1]],
                    radius: c[2],
                    velocity: [c[3], c[4]],
                });
            }
        });
    }
    // Optional: whether a leg's contact is a crash (default False).
    ctx.legs_crash = match d.get_item(intern!(py, "legs_crash"))? {
        None => false,
        Some(v) if v.is_none() => false,
        Some(v) => v.extract::<bool>().map_err(|_| {
            arg_err(
                "context.legs_crash",
                "a bool",
                v.repr().map_or_else(|_| "?".into(), |r| r.to_string()),
            )
        })?,
    };
    let mut all = vec![ctx.ground_y];
    all.extend_from_slice(&ctx.bounds);
    sasc_core::error::ensure_finite("context", &all).py()?;
    for c in &ctx.obstacles {
        sasc_core::error::ensure_finite(
            "context.obstacles",
            &[
                c.center[0],
                c.center[1],
                c.radius,
                c.velocity[0],
                c.velocity[1],
            ],
        )
        .py()?;
    }
    Ok(())
}

/// dict(ground_y, bounds (4,), obstacles (k, 5)): what the safety autonomy sees.
pub fn context_dict<'py>(py: Python<'py>, env: &LanderEnv) -> PyResult<Bound<'py, PyDict>> {
    let ctx = env.safety_context();
    let d = PyDict::new(py);
    d.set_item(intern!(py, "ground_y"), ctx.ground_y)?;
    d.set_item(intern!(py, "bounds"), PyArray1::from_slice(py, &ctx.bounds))?;
    d.set_item(intern!(py, "obstacles"), circles_array(py, &ctx.obstacles))?;
    Ok(d)
}

/// What the renderer draws: hull (6, 2), legs (2, 4, 2), obstacles (k, 5),
/// engine (2,), hull_pose (x, y, angle).
pub fn scene_dict<'py>(py: Python<'py>, env: &LanderEnv) -> PyResult<Bound<'py, PyDict>> {
    let lander = env.lander();
    let hull: Vec<f64> = lander.hull_world().iter().flatten().copied().collect();
    let legs: Vec<f64> = lander
        .legs_world()
        .iter()
        .flatten()
        .flatten()
        .copied()
        .collect();
    let (o, a) = lander.hull_origin();
    let d = PyDict::new(py);
    d.set_item("hull", array2(py, 6, 2, &hull))?;
    d.set_item("legs", PyArray1::from_vec(py, legs).reshape([2, 4, 2])?)?;
    d.set_item("obstacles", circles_array(py, &env.obstacles()))?;
    d.set_item("engine", PyArray1::from_slice(py, &env.engine()))?;
    d.set_item("hull_pose", (o[0], o[1], a))?;
    Ok(d)
}
