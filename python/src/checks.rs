//! What Python hands in, checked before it reaches the library: each
//! fault a `ValueError` naming the argument, the index and what was
//! expected.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use fuzzy_irl::problem::Variable;
use fuzzy_irl::sim::geometry::{Segment, Vec2};

/// `x`, if it is finite; else a `ValueError` naming `what`.
pub(crate) fn finite(what: &str, x: f64) -> PyResult<f64> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(PyValueError::new_err(format!(
            "{what}: expected a finite number, got {x}"
        )))
    }
}

/// One sonar reading per sensor: a range `>= 0` m, or `None` for no echo.
pub(crate) fn readings_of(readings: &Bound<'_, PyAny>, count: usize) -> PyResult<Vec<Option<f64>>> {
    let values: Vec<Option<f64>> = readings.extract().map_err(|_| {
        PyValueError::new_err(format!(
            "readings: expected a sequence of {count} ranges in metres (float, or None for no echo), got {}",
            readings.get_type().name().map_or_else(|_| "?".into(), |n| n.to_string())
        ))
    })?;
    if values.len() != count {
        return Err(PyValueError::new_err(format!(
            "readings: expected {count} ranges (one per sonar, in the ring's order), got {}",
            values.len()
        )));
    }
    for (k, r) in values.iter().enumerate() {
        if let Some(r) = r
            && !(r.is_finite() && *r >= 0.0)
        {
            return Err(PyValueError::new_err(format!(
                "readings[{k}]: expected a range >= 0 m (or None for no echo), got {r}"
            )));
        }
    }
    Ok(values)
}

/// One row of inputs: a dict by name or a sequence in the inputs' order.
pub(crate) fn row_of(row: &Bound<'_, PyAny>, inputs: &[Variable]) -> PyResult<Vec<f64>> {
    let names: Vec<&str> = inputs.iter().map(|v| v.name.as_str()).collect();
    let values: Vec<f64> = if let Ok(d) = row.cast::<PyDict>() {
        let mut out = Vec::with_capacity(inputs.len());
        for name in &names {
            let v = d.get_item(name)?.ok_or_else(|| {
                PyValueError::new_err(format!(
                    "inputs: expected a value for each of {}, missing {name}",
                    names.join(", ")
                ))
            })?;
            out.push(v.extract::<f64>().map_err(|_| {
                PyValueError::new_err(format!("inputs[{name:?}]: expected a number"))
            })?);
        }
        if d.len() != names.len() {
            return Err(PyValueError::new_err(format!(
                "inputs: expected exactly {}, got {} keys",
                names.join(", "),
                d.len()
            )));
        }
        out
    } else {
        let v: Vec<f64> = row.extract().map_err(|_| {
            PyValueError::new_err(format!(
                "inputs: expected a dict by name or a sequence of {} numbers ({})",
                names.len(),
                names.join(", ")
            ))
        })?;
        if v.len() != names.len() {
            return Err(PyValueError::new_err(format!(
                "inputs: expected {} values ({}), got {}",
                names.len(),
                names.join(", "),
                v.len()
            )));
        }
        v
    };
    for (name, x) in names.iter().zip(&values) {
        finite(&format!("inputs[{name:?}]"), *x)?;
    }
    Ok(values)
}

/// Walls: a `Map`, or a sequence of segments `((x1, y1), (x2, y2))`.
pub(crate) fn segments_of(walls: &Bound<'_, PyAny>) -> PyResult<Vec<Segment>> {
    if let Ok(map) = walls.cast::<crate::Map>() {
        return Ok(map.borrow().env.segments());
    }
    let raw: Vec<((f64, f64), (f64, f64))> = walls.extract().map_err(|_| {
        PyValueError::new_err(
            "walls: expected a Map or a sequence of segments ((x1, y1), (x2, y2)) in metres",
        )
    })?;
    raw.into_iter()
        .enumerate()
        .map(|(i, ((x1, y1), (x2, y2)))| {
            for x in [x1, y1, x2, y2] {
                finite(&format!("walls[{i}]"), x)?;
            }
            Ok(Segment {
                a: Vec2::new(x1, y1),
                b: Vec2::new(x2, y2),
            })
        })
        .collect()
}
