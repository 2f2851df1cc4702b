//! The problem a command learns from: the forward model's, or one whose
//! scores come from a table measured in a suite's maps, read from the
//! cache or built (and cached) here.

use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use fuzzy_irl::Config;
use fuzzy_irl::config::ExamplesConfig;
use fuzzy_irl::maps::load_suite;
use fuzzy_irl::measured::cache::{self, Found};
use fuzzy_irl::measured::{MeasuredError, MeasuredTable, problem_of};
use fuzzy_irl::problem::Problem;
use fuzzy_irl::sim::Environment;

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
    let problem = problem_of(config, table.clone())
        .map_err(|e| usage_msg(format!("the measured table: {e}")))?;
    Ok((problem, table))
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
    let (ex, maps) = suite_maps(config, from_flag)?;
    let t0 = Instant::now();
    let (table, found) = cache::load_or_build(config, &maps, cache_dir, |line| {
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
            Found::Cached(p) => fuzzy_irl::say!(
                "examples: the table measured in `{}` from the cache ({}: {} cells)",
                ex.from,
                p.display(),
                table.cells.len()
            ),
            Found::Built(_) => fuzzy_irl::say!(
                "examples: measured in `{}` in {:.1} s: {} cells, {} look-aheads",
                ex.from,
                t0.elapsed().as_secs_f64(),
                table.cells.len(),
                table.lookaheads
            ),
        }
    }
    Ok(table)
}
