//! Named numeric parameters over serde structs.
//!
//! The core's parameter structs ([`DubinsParams`](l4kde_core::system::dubins::DubinsParams),
//! [`RrtParams`](l4kde_core::plan::rrt::RrtParams), ...) derive `Serialize`
//! and `Deserialize`. That is all the shell needs to set any of their fields
//! by name (from a scene file, `--set name=value` or `--param name=value`)
//! and to list every resolved value in a report, without a hand-written
//! table per struct: the struct is serialised to a JSON object, the named
//! entry replaced, and the object deserialised back, so the struct's own
//! field types decide what is accepted (an integer field refuses `2.5`).
//!
//! ```
//! use l4kde::params::{named_values, set_named};
//! use l4kde_core::plan::rrt::RrtParams;
//! let mut p = RrtParams::default();
//! set_named(&mut p, "control_samples", 4.0).unwrap();
//! assert_eq!(p.control_samples, 4);
//! assert!(set_named(&mut p, "control_samples", 2.5).is_err());
//! assert!(set_named(&mut p, "nonsense", 1.0).unwrap_err().contains("goal_bias"));
//! assert_eq!(named_values(&p).len(), 2);
//! ```

use serde::de::DeserializeOwned;
use serde::Serialize;
use serde_json::{Map, Value};

/// The fields of `params` as a JSON object (name → value), in field order
/// of the serialised struct (sorted by name, as `serde_json` maps are).
pub fn named_values<T: Serialize>(params: &T) -> Map<String, Value> {
    match serde_json::to_value(params) {
        Ok(Value::Object(m)) => m,
        _ => Map::new(),
    }
}

/// The field names of `params`, comma separated (for error messages).
pub fn names<T: Serialize>(params: &T) -> String {
    named_values(params)
        .keys()
        .map(String::as_str)
        .collect::<Vec<_>>()
        .join(", ")
}

/// A JSON number for `value`: an integer when `value` is integral (so that
/// integer fields accept it), a float otherwise.
pub fn number(value: f64) -> Value {
    if value.fract() == 0.0 && value.abs() < 9.0e15 {
        Value::from(value as i64)
    } else {
        serde_json::Number::from_f64(value).map_or(Value::Null, Value::Number)
    }
}

/// Sets the field `name` of `params` to `value`.
///
/// Fails, leaving `params` unchanged, when `name` is not a field (the
/// message lists the fields) or when the field's type refuses the value.
/// A boolean field takes 0 or 1. A field of a nested struct is named by
/// its path (`sst.goal_bias`), and also by its last part alone when that
/// is not ambiguous (`goal_bias`). Range checks are the job of the
/// struct's consumer (the core validates system parameters when it builds
/// the system).
pub fn set_named<T: Serialize + DeserializeOwned>(
    params: &mut T,
    name: &str,
    value: f64,
) -> Result<(), String> {
    if !value.is_finite() {
        return Err(format!("must be a finite number (got {value})"));
    }
    set_named_value(params, name, number(value))
}

/// [`set_named`] with any JSON value (a string for an enum field, an
/// array for a point).
pub fn set_named_value<T: Serialize + DeserializeOwned>(
    params: &mut T,
    name: &str,
    value: Value,
) -> Result<(), String> {
    let mut map = named_values(params);
    let path = resolve(&map, name).ok_or_else(|| {
        format!(
            "unknown parameter `{name}`; known: {}",
            leaf_names(&map).join(", ")
        )
    })?;
    let shown = value.to_string();
    let slot = slot_mut(&mut map, &path).ok_or_else(|| format!("unknown parameter `{name}`"))?;
    *slot = match (&*slot, value) {
        (Value::Bool(_), Value::Number(n)) => match n.as_f64() {
            Some(0.0) => Value::Bool(false),
            Some(1.0) => Value::Bool(true),
            _ => return Err(format!("must be true or false, 1 or 0 (got {n})")),
        },
        (_, v) => v,
    };
    match serde_json::from_value::<T>(Value::Object(map)) {
        Ok(p) => {
            *params = p;
            Ok(())
        }
        Err(e) => Err(format!("{e} (got {shown})")),
    }
}

/// Every settable field as a dotted path (`sst.goal_bias`), in order.
fn leaf_names(map: &Map<String, Value>) -> Vec<String> {
    let mut out = Vec::new();
    for (k, v) in map {
        match v {
            Value::Object(inner) => {
                out.extend(leaf_names(inner).into_iter().map(|n| format!("{k}.{n}")))
            }
            _ => out.push(k.clone()),
        }
    }
    out
}

/// The dotted path that `name` designates: itself, or the one path whose
/// last part it is.
fn resolve(map: &Map<String, Value>, name: &str) -> Option<Vec<String>> {
    let leaves = leaf_names(map);
    let found = if leaves.iter().any(|l| l == name) {
        Some(name.to_string())
    } else {
        let suffix = format!(".{name}");
        let mut hits = leaves.iter().filter(|l| l.ends_with(&suffix));
        match (hits.next(), hits.next()) {
            (Some(one), None) => Some(one.clone()),
            _ => None,
        }
    };
    found.map(|f| f.split('.').map(str::to_string).collect())
}

/// The value at a dotted path.
fn slot_mut<'m>(map: &'m mut Map<String, Value>, path: &[String]) -> Option<&'m mut Value> {
    let (first, rest) = path.split_first()?;
    let v = map.get_mut(first)?;
    if rest.is_empty() {
        return Some(v);
    }
    match v {
        Value::Object(inner) => slot_mut(inner, rest),
        _ => None,
    }
}

/// Parses `name=value` as given on the command line.
pub fn parse_assignment(s: &str) -> Result<(String, f64), String> {
    let (name, value) = s
        .split_once('=')
        .ok_or_else(|| format!("expected NAME=VALUE, got `{s}`"))?;
    let name = name.trim();
    if name.is_empty() {
        return Err(format!("expected NAME=VALUE, got `{s}`"));
    }
    let value: f64 = match value.trim() {
        "true" => 1.0,
        "false" => 0.0,
        v => v
            .parse()
            .map_err(|_| format!("`{v}` is not a number (in `{s}`)"))?,
    };
    if !value.is_finite() {
        return Err(format!(
            "`{}` is not allowed: NaN and infinities are not parameter values (in `{s}`)",
            value_text(s)
        ));
    }
    Ok((name.to_string(), value))
}

/// The value part of `name=value`.
fn value_text(s: &str) -> &str {
    s.split_once('=').map_or(s, |(_, v)| v.trim())
}

#[cfg(test)]
mod tests {
    use super::*;
    use l4kde_core::system::dubins::DubinsParams;

    #[test]
    fn sets_floats_and_refuses_unknown_names() {
        let mut p = DubinsParams::default();
        set_named(&mut p, "turn_rate", 0.5).unwrap();
        set_named(&mut p, "speed_max", 2.0).unwrap();
        assert_eq!(p.turn_rate, 0.5);
        assert_eq!(p.speed_max, 2.0);
        let e = set_named(&mut p, "turnrate", 1.0).unwrap_err();
        assert!(e.contains("turn_rate") && e.contains("car_radius"), "{e}");
        assert!(set_named(&mut p, "turn_rate", f64::NAN).is_err());
        assert_eq!(p.turn_rate, 0.5, "unchanged after a failure");
    }

    #[test]
    fn parses_assignments() {
        assert_eq!(
            parse_assignment("turn_rate=0.5").unwrap(),
            ("turn_rate".to_string(), 0.5)
        );
        assert!(parse_assignment("turn_rate").is_err());
        assert!(parse_assignment("=1").is_err());
        assert!(parse_assignment("a=b").is_err());
        for bad in [
            "turn_rate=nan",
            "turn_rate=inf",
            "turn_rate=-inf",
            "x=1e999",
        ] {
            let e = parse_assignment(bad).unwrap_err();
            assert!(e.contains("NaN and infinities"), "{bad}: {e}");
        }
    }
}
