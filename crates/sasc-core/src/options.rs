//! The controller's options by name: the serde form of its four config
//! structs ([`SacConfig`](crate::sac::SacConfig),
//! [`SafetyCost`](crate::cost::SafetyCost),
//! [`UnsafePredicate`](crate::allocator::UnsafePredicate),
//! [`Allocator`](crate::allocator::Allocator)), laid side by side in field
//! order. This is the one schema: the binding converts keyword arguments
//! through it, and the Python types and docs/control.md's table are tested
//! against the names it lists.

use serde::de::DeserializeOwned;
use serde::{Deserializer, Serialize, Serializer};
use serde_json::{Map, Value};

use crate::error::{Result, SascError};
use crate::shared::ControllerConfig;

/// Options by name (in the structs' field order).
pub type Options = Map<String, Value>;

/// One struct's fields as a map.
fn fields<T: Serialize>(section: &T) -> Result<Options> {
    match serde_json::to_value(section) {
        Ok(Value::Object(m)) => Ok(m),
        other => Err(SascError::State(format!(
            "a controller config section did not serialise to a map: {other:?}"
        ))),
    }
}

/// The four sections' fields, in [`ControllerConfig`]'s order.
fn sections(c: &ControllerConfig) -> Result<[Options; 4]> {
    Ok([
        fields(&c.sac)?,
        fields(&c.cost)?,
        fields(&c.predicate)?,
        fields(&c.allocator)?,
    ])
}

impl ControllerConfig {
    /// Every option with its value.
    pub fn options(&self) -> Result<Options> {
        Ok(sections(self)?.into_iter().flatten().collect())
    }

    /// The option names, in order.
    pub fn option_names() -> Vec<String> {
        Self::default()
            .options()
            .map(|m| m.keys().cloned().collect())
            .unwrap_or_default()
    }

    /// This configuration with `opts` laid over it. An unknown name is
    /// refused with the list of valid ones; a value of the wrong type names
    /// its option and what it takes. Values are not range-checked here (the
    /// controller's constructor does that).
    pub fn with_options(&self, opts: &Options) -> Result<Self> {
        let base = sections(self)?;
        let mut new = base.clone();
        for (k, v) in opts {
            let section = new.iter_mut().find(|s| s.contains_key(k)).ok_or_else(|| {
                SascError::arg(
                    k,
                    format!("one of {}", Self::option_names().join(", ")),
                    "an unknown option",
                )
            })?;
            section.insert(k.clone(), v.clone());
        }
        let [sac, cost, predicate, allocator] = new;
        Ok(ControllerConfig {
            sac: parse(sac, &base[0])?,
            cost: parse(cost, &base[1])?,
            predicate: parse(predicate, &base[2])?,
            allocator: parse(allocator, &base[3])?,
        })
    }
}

/// Reads one section; on failure, finds the option to blame by laying each
/// changed value alone over `base` (serde's message does not name the field).
fn parse<T: DeserializeOwned>(new: Options, base: &Options) -> Result<T> {
    let err = match serde_json::from_value(Value::Object(new.clone())) {
        Ok(t) => return Ok(t),
        Err(e) => e,
    };
    let alone = |k: &str, v: Value| {
        let mut m = base.clone();
        m.insert(k.to_owned(), v);
        serde_json::from_value::<T>(Value::Object(m))
    };
    for (k, v) in new.iter().filter(|(k, v)| base.get(*k) != Some(*v)) {
        if let Err(e) = alone(k, v.clone()) {
            let (mut expected, got) = describe(&e.to_string());
            if let Some(Value::Array(a)) = base.get(k) {
                // serde says "fewer elements in array" past the end: name the length.
                expected = format!("a list of {} numbers", a.len());
            }
            if alone(k, Value::Null).is_ok() {
                expected.push_str(" or None");
            }
            return Err(SascError::arg(k, expected, got));
        }
    }
    Err(SascError::arg(
        "options",
        "a valid configuration",
        err.to_string(),
    ))
}

/// (expected, got) in the words of the Python API, from serde's message
/// ("invalid type: string \"x\", expected f64").
fn describe(msg: &str) -> (String, String) {
    let (got, expected) = msg
        .split_once(", expected ")
        .unwrap_or((msg, "a valid value"));
    let got = ["invalid type: ", "invalid value: ", "unknown variant "]
        .iter()
        .fold(got, |g, p| g.strip_prefix(p).unwrap_or(g));
    let got = match got.strip_prefix("invalid length ") {
        Some(n) => format!("{n} values"),
        None => got.to_owned(),
    };
    let expected = match expected {
        "f64" => "a number",
        "usize" | "u32" | "u64" => "an integer >= 0",
        "i32" | "i64" => "an integer",
        "a boolean" => "a bool",
        e => e,
    };
    (expected.to_owned(), got)
}

/// Serde form of a look-ahead where 0 means off: `None` (off) reads as 0, and
/// a look-ahead that is off is written as `None`, the value that says so.
pub mod zero_is_off {
    use super::*;
    use serde::Deserialize;

    pub fn serialize<S: Serializer>(v: &f64, s: S) -> std::result::Result<S::Ok, S::Error> {
        (*v > 0.0).then_some(*v).serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> std::result::Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(0.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn opts(v: Value) -> Options {
        v.as_object().cloned().unwrap()
    }

    #[test]
    fn names_are_every_field_in_order_once() {
        let names = ControllerConfig::option_names();
        assert_eq!(names.len(), 45);
        assert_eq!(names[0], "horizon");
        assert_eq!(names.last().unwrap(), "rescue_pulse");
        let mut sorted = names.clone();
        sorted.sort();
        sorted.dedup();
        assert_eq!(sorted.len(), names.len());
    }

    #[test]
    fn options_round_trip_for_every_preset() {
        for p in crate::shared::PRESETS {
            let c = ControllerConfig::preset(p).unwrap();
            let back = ControllerConfig::default()
                .with_options(&c.options().unwrap())
                .unwrap();
            assert_eq!(back, c, "{p}");
        }
    }

    #[test]
    fn values_are_laid_over_and_none_is_off() {
        let c = ControllerConfig::default()
            .with_options(&opts(json!({
                "horizon": 2, "r": [0.5, 2.0], "nominal": "hover", "tilt": 0.5,
                "recover": null, "lookahead": null, "obstacle_lookahead": 0.3,
                "on_disagree": "project", "hull": false, "backtracks": 2
            })))
            .unwrap();
        assert_eq!(c.sac.horizon, 2.0);
        assert_eq!(c.sac.r, [0.5, 2.0]);
        assert_eq!(c.sac.nominal, crate::sac::Nominal::Hover);
        assert_eq!(c.predicate.tilt, Some(0.5));
        assert_eq!(c.predicate.recover, None);
        assert_eq!(c.predicate.lookahead, 0.0);
        assert_eq!(c.predicate.obstacle_lookahead, 0.3);
        assert!(!c.cost.hull);
        assert_eq!(c.sac.backtracks, 2);
        let o = c.options().unwrap();
        assert_eq!(o["lookahead"], Value::Null);
        assert_eq!(o["obstacle_lookahead"], json!(0.3));
    }

    #[test]
    fn errors_name_the_option_and_what_it_takes() {
        let err = |v: Value| {
            ControllerConfig::default()
                .with_options(&opts(v))
                .unwrap_err()
                .to_string()
        };
        let e = err(json!({"horizn": 1.0}));
        assert!(e.starts_with("invalid argument `horizn`: expected one of horizon, gamma"));
        assert!(e.ends_with("got an unknown option"), "{e}");
        let e = err(json!({"gamma": -1.0, "horizon": "long"}));
        assert_eq!(
            e,
            "invalid argument `horizon`: expected a number, got string \"long\""
        );
        assert!(err(json!({"tilt": "x"})).contains("`tilt`: expected a number or None"));
        assert!(err(json!({"lookahead": true})).contains("`lookahead`: expected a number or None"));
        assert!(err(json!({"backtracks": -1})).contains("`backtracks`: expected an integer >= 0"));
        assert!(err(json!({"order": 1.5})).contains("`order`: expected an integer"));
        assert!(err(json!({"hull": 1})).contains("`hull`: expected a bool"));
        let e = err(json!({"r": [1.0, 2.0, 3.0]}));
        assert!(
            e.ends_with("`r`: expected a list of 2 numbers, got 3 values"),
            "{e}"
        );
        assert!(err(json!({"r": 1.0})).contains("`r`: expected a list of 2 numbers"));
        let e = err(json!({"nominal": "bang"}));
        assert!(
            e.contains("`nominal`: expected one of `zero`, `hover`"),
            "{e}"
        );
        assert!(err(json!({"on_disagree": 3})).contains("`on_disagree`"));
    }
}
