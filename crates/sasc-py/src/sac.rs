//! The sac room's one rule Python needs: the env's action -> engine mapping.

use pyo3::prelude::*;

/// action_to_engine(main: float, side: float) -> (main_power, signed_side_power)
///
/// The engine command the env (Gymnasium's continuous lander) applies for a
/// stick command: main fires only for main > 0, at (min(main, 1) + 1) / 2;
/// the side engines only for |side| > 0.5, at min(|side|, 1) with side's sign.
#[pyfunction]
fn action_to_engine(main: f64, side: f64) -> (f64, f64) {
    let e = sasc_core::sac::action_to_engine(&[main, side]);
    (e[0], e[1])
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(action_to_engine, m)?)?;
    Ok(())
}
