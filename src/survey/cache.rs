//! The on-disk cache of measured tables: a table is a pure function of
//! the configuration (seed included) and the suite's maps, so a later
//! `learn`, `refine`, `study` or `reproduce` of the same ones reads it
//! instead of driving the visits again.
//!
//! A table lives in `DIR/examples-<key>.bin`, `<key>` a hash of the
//! configuration and the maps; the file also holds both in full, and a
//! file whose configuration or maps are not the asked ones is refused (a
//! hash collision, or a file copied by hand), naming the file.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::config::Config;
use crate::input::InputError;
use crate::sim::Environment;
use crate::survey::MeasuredTable;

/// Format version of a cached table (2: the configuration says the
/// forward model's `front_horizon_s`). It is part of a table's file name,
/// so a build of another format neither reads nor overwrites the files of
/// this one: each builds its own.
pub const CACHE_FORMAT: u32 = 2;

/// The environment variable that names the cache folder.
pub const CACHE_ENV: &str = "FUZZY_IRL_CACHE";

/// What a cached table was built from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct CacheFile {
    format: u32,
    config: Config,
    maps: Vec<Environment>,
    table: MeasuredTable,
}

/// The default cache folder: `$FUZZY_IRL_CACHE`, else
/// `$XDG_CACHE_HOME/fuzzy-irl`, else `$HOME/.cache/fuzzy-irl`; `None`
/// when none is set.
pub fn default_dir() -> Option<PathBuf> {
    let var = |k: &str| {
        std::env::var_os(k)
            .filter(|v| !v.is_empty())
            .map(PathBuf::from)
    };
    var(CACHE_ENV)
        .or_else(|| var("XDG_CACHE_HOME").map(|d| d.join("fuzzy-irl")))
        .or_else(|| var("HOME").map(|d| d.join(".cache").join("fuzzy-irl")))
}

/// The file in `dir` that holds the table of `config` in `maps`.
pub fn path_in(dir: &Path, config: &Config, maps: &[Environment]) -> PathBuf {
    let json = serde_json::to_string(&(CACHE_FORMAT, config, maps)).unwrap_or_default();
    let key = crate::seed::fnv1a(json.as_bytes());
    dir.join(format!("examples-{key:016x}.bin"))
}

/// Reads the table at `path` if there is one: `Ok(None)` when the file
/// does not exist, an error naming the file when it is not a table of
/// `config` in `maps`.
pub fn load(
    path: &Path,
    config: &Config,
    maps: &[Environment],
) -> Result<Option<MeasuredTable>, InputError> {
    let file = path.display().to_string();
    let kind = crate::checkpoint_file::Kind {
        what: "a measured table",
        format: CACHE_FORMAT,
        other_format: "; delete it to rebuild",
    };
    let Some(cached): Option<CacheFile> = crate::checkpoint_file::read_if_there(path, kind)? else {
        return Ok(None);
    };
    if cached.config != *config {
        return Err(InputError::expected(
            &file,
            "config",
            "a table built with this configuration; it was built with another (delete it to rebuild)",
        ));
    }
    if cached.maps != maps {
        return Err(InputError::expected(
            &file,
            "maps",
            format!(
                "a table built in the maps of `{}`; it was built in other maps (delete it to rebuild)",
                config.examples.as_ref().map_or("", |e| e.from.as_str())
            ),
        ));
    }
    Ok(Some(cached.table))
}

/// Writes `table` to `path` (temp file, then rename), creating its folder.
pub fn save(
    path: &Path,
    config: &Config,
    maps: &[Environment],
    table: &MeasuredTable,
) -> std::io::Result<()> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)?;
    }
    let file = CacheFile {
        format: CACHE_FORMAT,
        config: config.clone(),
        maps: maps.to_vec(),
        table: table.clone(),
    };
    crate::checkpoint_file::write(path, &file).map_err(|e| match e {
        crate::checkpoint_file::CheckpointError::Io { source, .. } => source,
        other => std::io::Error::other(other.to_string()),
    })
}

/// Where [`load_or_build`] found its table.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Found {
    /// Read from this cached file.
    Cached(PathBuf),
    /// Built here; cached in this file (`None`: no cache folder, or it
    /// could not be written, which `log` heard).
    Built(Option<PathBuf>),
}

/// The measured table of `config` in `maps`: read from the cache in `dir`
/// (or [`default_dir`]) if it is there, else built
/// ([`crate::survey::build_table`], `log` hearing its lines) and cached.
/// A cache that cannot be written costs the next run a build, not this
/// one: `log` hears why.
pub fn load_or_build(
    config: &Config,
    maps: &[Environment],
    dir: Option<&Path>,
    log: impl FnMut(String),
) -> Result<(MeasuredTable, Found), crate::survey::MeasuredError> {
    load_or_build_with(config, maps, dir, &mut crate::farm::Farm::here(), log)
}

/// The file in `dir` (or [`default_dir`]) that caches the table of
/// `config` in `maps`; `None` when there is no cache folder.
pub fn cached_path(dir: Option<&Path>, config: &Config, maps: &[Environment]) -> Option<PathBuf> {
    dir.map(Path::to_path_buf)
        .or_else(default_dir)
        .map(|d| path_in(&d, config, maps))
}

/// [`load_or_build`] with a build's look-aheads driven by `farm` (a run's
/// workers).
pub fn load_or_build_with(
    config: &Config,
    maps: &[Environment],
    dir: Option<&Path>,
    farm: &mut crate::farm::Farm<'_>,
    mut log: impl FnMut(String),
) -> Result<(MeasuredTable, Found), crate::survey::MeasuredError> {
    let path = cached_path(dir, config, maps);
    if let Some(p) = &path
        && let Some(t) = load(p, config, maps)?
    {
        return Ok((t, Found::Cached(p.clone())));
    }
    let table = crate::survey::build_table_with(config, maps, farm, &mut log)?;
    let kept = match path {
        Some(p) => match save(&p, config, maps, &table) {
            Ok(()) => Some(p),
            Err(e) => {
                log(format!(
                    "warning: cannot cache the measured table in {}: {e}",
                    p.display()
                ));
                None
            }
        },
        None => {
            log(format!(
                "warning: no cache folder (set {CACHE_ENV} or HOME): the measured table is not kept"
            ));
            None
        }
    };
    Ok((table, Found::Built(kept)))
}
