//! The problem a command learns from: the forward model's, or one whose
//! scores come from a table measured in a suite's maps, read from the
//! cache or built (and cached) here.

use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use fuzzy_irl::Config;
use fuzzy_irl::config::ExamplesConfig;
use fuzzy_irl::farm::Farm;
use fuzzy_irl::maps::load_suite;
use fuzzy_irl::problem::Problem;
use fuzzy_irl::sim::Environment;
use fuzzy_irl::survey::cache::{self, Found};
use fuzzy_irl::survey::{MeasuredError, MeasuredTable, problem_of};
#[cfg(feature = "iceoryx2")]
use fuzzy_irl::transport::remote::{CoordinatorLink, RemoteTransport};

use super::{Failure, usage, usage_msg};

/// A shared problem and, when it is measured, its table.
type MeasuredOrNot = (Arc<dyn Problem + Send + Sync>, Option<Arc<MeasuredTable>>);

/// The problem of `config`: with `[examples]`, its measured table from
/// the cache in `cache_dir` (or the default folder), built and cached if
/// it is not there. `from_flag` names `--examples-from` rather than
/// `examples.from` in errors about the suite.
pub(super) fn problem(
    config: &Config,
    cache_dir: Option<&Path>,
    from_flag: bool,
    quiet: bool,
) -> Result<MeasuredOrNot, Failure> {
    let table = match &config.examples {
        None => None,
        Some(_) => Some(Arc::new(table(config, cache_dir, from_flag, quiet)?)),
    };
    problem_with(config, table)
}

/// The problem of `config` scoring by `table` (none: the forward model).
pub(super) fn problem_with(
    config: &Config,
    table: Option<Arc<MeasuredTable>>,
) -> Result<MeasuredOrNot, Failure> {
    let problem = problem_of(config, table.clone())
        .map_err(|e| usage_msg(format!("the measured table: {e}")))?;
    Ok((problem, table))
}

/// Says where a table read from the cache came from.
fn say_cached(config: &Config, path: &Path, table: &MeasuredTable) {
    fuzzy_irl::say!(
        "examples: the table measured in `{}` from the cache ({}: {} cells)",
        config.examples.as_ref().map_or("", |e| e.from.as_str()),
        path.display(),
        table.cells.len()
    );
}

/// `config` learning from a table measured in `suite` (`--examples-from`):
/// its `[examples]` with `from` set, or the defaults for the suite.
pub(super) fn examples_from(
    mut config: Config,
    suite: &str,
) -> Result<Config, fuzzy_irl::config::ConfigError> {
    let kept = config.examples.take();
    config.examples = Some(ExamplesConfig {
        from: suite.to_string(),
        ..kept.unwrap_or_else(|| ExamplesConfig::from_suite(suite))
    });
    config.validate("--examples-from")?;
    Ok(config)
}

/// The maps of `config`'s `[examples]` suite: a usage error naming
/// `--examples-from` (with `from_flag`) or `examples.from` if it cannot be
/// read or has none.
pub(super) fn suite_maps(
    config: &Config,
    from_flag: bool,
) -> Result<(&ExamplesConfig, Vec<Environment>), Failure> {
    let Some(ex) = &config.examples else {
        return Err(usage_msg(
            "the configuration has no [examples] section".into(),
        ));
    };
    let what = if from_flag {
        "--examples-from"
    } else {
        "examples.from"
    };
    let radius = config.simulator.body_radius_m();
    let maps = load_suite(&ex.from, radius).map_err(|e| usage_msg(format!("{what}: {e}")))?;
    if maps.is_empty() {
        return Err(usage_msg(format!(
            "{what}: the suite `{}` has no maps",
            ex.from
        )));
    }
    Ok((ex, maps))
}

/// The measured table of `config`: cached, or built and cached.
pub(super) fn table(
    config: &Config,
    cache_dir: Option<&Path>,
    from_flag: bool,
    quiet: bool,
) -> Result<MeasuredTable, Failure> {
    let (_, maps) = suite_maps(config, from_flag)?;
    table_with(config, &maps, cache_dir, &mut Farm::here(), quiet)
}

/// The measured table of `config` in `maps`: cached, or built (its
/// look-aheads driven by `farm`) and cached; says which.
fn table_with(
    config: &Config,
    maps: &[Environment],
    cache_dir: Option<&Path>,
    farm: &mut Farm<'_>,
    quiet: bool,
) -> Result<MeasuredTable, Failure> {
    let from = config.examples.as_ref().map_or("", |e| e.from.as_str());
    let t0 = Instant::now();
    let (table, found) = cache::load_or_build_with(config, maps, cache_dir, farm, |line| {
        if !quiet || line.starts_with("warning") {
            fuzzy_irl::say!("{line}");
        }
    })
    .map_err(|e| match e {
        MeasuredError::Cache(e) => usage(e),
        e => Failure::from(anyhow::anyhow!("building the measured table: {e}")),
    })?;
    if !quiet {
        match found {
            Found::Cached(p) => say_cached(config, &p, &table),
            Found::Built(_) => fuzzy_irl::say!(
                "examples: measured in `{from}` in {:.1} s: {} cells, {} look-aheads",
                t0.elapsed().as_secs_f64(),
                table.cells.len(),
                table.lookaheads
            ),
        }
    }
    Ok(table)
}

/// The problem of a run with workers ([`problem`]), or, when its measured
/// table is not in the cache, the suite's maps to build it in with the
/// workers' help (`Err`): the cache and the suite are checked before any
/// worker starts.
pub(super) fn problem_or_maps(
    config: &Config,
    cache_dir: Option<&Path>,
    from_flag: bool,
    quiet: bool,
) -> Result<Result<MeasuredOrNot, Vec<Environment>>, Failure> {
    if config.examples.is_none() {
        return problem(config, cache_dir, from_flag, quiet).map(Ok);
    }
    let (_, maps) = suite_maps(config, from_flag)?;
    if let Some(p) = cache::cached_path(cache_dir, config, &maps)
        && let Some(table) = cache::load(&p, config, &maps).map_err(usage)?
    {
        if !quiet {
            say_cached(config, &p, &table);
        }
        return problem_with(config, Some(Arc::new(table))).map(Ok);
    }
    Ok(Err(maps))
}

/// Builds the measured table of `config` in `maps` with its look-aheads
/// on the admitted workers of `transport` (which get ready for them at
/// the first), and caches it. Should every worker die, the look-aheads
/// left run in this process: the same table.
#[cfg(feature = "iceoryx2")]
pub(super) fn table_on_workers<L: CoordinatorLink>(
    transport: &mut RemoteTransport<L>,
    config: &Config,
    maps: &[Environment],
    cache_dir: Option<&Path>,
    quiet: bool,
) -> Result<MeasuredTable, Failure> {
    transport.set_tables_file(None);
    transport.set_tables_bytes(None);
    let mut farm = Farm::on(transport, |why| fuzzy_irl::say!("coordinator: {why}"));
    table_with(config, maps, cache_dir, &mut farm, quiet)
}
