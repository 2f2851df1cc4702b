//! Maps by name, suite place or file, as the command line resolves them.

use std::path::Path;

use pyo3::exceptions::{PyFileNotFoundError, PyValueError};
use pyo3::prelude::*;

use fuzzy_irl::maps::load_suite;
use fuzzy_irl::sim::Environment;
use fuzzy_irl::sim::environment::SHIPPED;

/// `a`, `b`, `c`; `SUITE:K`, map K (from 0) of a suite; or a TOML file.
pub(crate) fn load_map(name_or_path: &str, body_radius_m: f64) -> PyResult<Environment> {
    let value = |e: &dyn std::fmt::Display| PyValueError::new_err(e.to_string());
    let shipped = format!("/{name_or_path}.toml");
    if let Some((file, text)) = SHIPPED.iter().find(|(f, _)| f.ends_with(&shipped)) {
        return Environment::from_toml_str(text, file, body_radius_m).map_err(|e| value(&e));
    }
    let path = Path::new(name_or_path);
    if path.is_file() {
        return Environment::load(path, body_radius_m).map_err(|e| value(&e));
    }
    if let Some((suite, k)) = name_or_path.rsplit_once(':')
        && let Ok(k) = k.parse::<usize>()
    {
        let maps = load_suite(suite, body_radius_m).map_err(|e| value(&e))?;
        let n = maps.len();
        return maps.into_iter().nth(k).ok_or_else(|| {
            PyValueError::new_err(format!(
                "{name_or_path}: the suite `{suite}` has {n} maps (0 to {}), got {k}",
                n.saturating_sub(1)
            ))
        });
    }
    Err(PyFileNotFoundError::new_err(format!(
        "{name_or_path}: expected a, b, c, SUITE:K (map K of a suite such as evaluation) or a map file (TOML); there is no such file"
    )))
}
