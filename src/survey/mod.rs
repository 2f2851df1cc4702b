//! Examples that know the world: a score table measured in the maps of a
//! suite (docs/method.md, "Examples measured in the world").
//!
//! 1. *Visit* ([`visit`]): a behaviour controller is driven in the suite's
//!    maps with exploration on its actions, and every control step's
//!    perceived cell of the example grid is recorded with the true state.
//!    The first round drives the rule base the forward model learns; each
//!    later round the one learned from the table so far (DAgger: the
//!    learner's own states), and every round's visits are kept.
//! 2. *Score* ([`lookahead`]): from a visited true state, every action of
//!    the output grid is driven for the forward model's look-ahead in the
//!    real map with the simulator's motion model, noise-free, and scored
//!    with SF on the true distance, orientation and velocity it reaches,
//!    against the paper's passage-relative reference; a collision scores 0.
//! 3. *Aggregate* ([`MeasuredTable`]): a cell scores each action by the
//!    mean over its visits (at most `visits_per_cell`, those of lowest
//!    seeded priority); an unvisited cell keeps the forward model's SF or
//!    is left out ([`crate::config::Unvisited`]).
//!
//! [`MeasuredProblem`] is the wall-following [`Problem`] whose scores come
//! from the table: the IRL loop, both evaluators, the islands and the
//! workers are unchanged.

pub mod cache;
pub mod job;
pub mod lookahead;
pub mod visit;

use std::collections::HashMap;
use std::sync::Arc;

use crate::config::{Config, ScoreAt};
use crate::farm::{Farm, Job};
use crate::fitness::{Evaluator, EvaluatorKind, FitnessError};
use crate::fuzzy::{Conjunction, RuleBase};
use crate::irl::rounds::InProcess;
use crate::irl::{IrlError, Learner};
use crate::problem::Problem;
pub use crate::problem::world_table::{MeasuredProblem, MeasuredTable, Unvisited};
use crate::rules_file::RulesFile;
use crate::sim::Environment;

pub use job::{LookaheadStart, Lookaheads, MeasureJob, controller_of, follows_controller};
use visit::Visit;

/// Why a measured table could not be built.
#[derive(Debug, thiserror::Error)]
pub enum MeasuredError {
    /// The configuration has no `[examples]` section.
    #[error("the configuration has no [examples] section")]
    NotMeasured,
    /// The suite has no maps.
    #[error("examples.from: the suite `{0}` has no maps")]
    NoMaps(String),
    /// Building a behaviour controller's evaluator failed.
    #[error(transparent)]
    Fitness(#[from] FitnessError),
    /// Learning a behaviour controller failed.
    #[error(transparent)]
    Irl(#[from] IrlError),
    /// A learned rule base cannot drive the robot.
    #[error("a learned rule base has no wall-following variables")]
    NoController,
    /// The table does not fit the configuration's grids.
    #[error("the measured table: {0}")]
    Table(String),
    /// A cached table could not be read (or is not this one).
    #[error(transparent)]
    Cache(#[from] crate::input::InputError),
    /// The look-aheads could not be driven (their workers failed, or a
    /// stop signal).
    #[error("the look-aheads: {0}")]
    Farm(#[from] crate::farm::FarmError),
}

/// The problem `config` describes, shared: the forward model's, or, with
/// `table`, the measured one ([`Config::problem_with`]).
pub fn problem_of(
    config: &Config,
    table: Option<Arc<MeasuredTable>>,
) -> Result<Arc<dyn Problem + Send + Sync>, String> {
    config.problem_with(table)
}

/// The evaluator kind a problem of `config` needs: `scan` when unvisited
/// cells are left out (the examples are not the full grid) or when the
/// grid has more examples than the `grid` evaluator's tables hold (65,535:
/// a five-input grid), else `kind`.
pub fn evaluator_kind(config: &Config, kind: EvaluatorKind) -> EvaluatorKind {
    let examples: usize = config
        .inputs()
        .iter()
        .map(crate::problem::Variable::steps)
        .product();
    match &config.examples {
        Some(ex) if ex.unvisited == Unvisited::Omit => EvaluatorKind::Scan,
        _ if examples > crate::fitness::GRID_MAX_EXAMPLES => EvaluatorKind::Scan,
        _ => kind,
    }
}

/// Learns a rule base for `problem` (of `config`) in this process, with
/// the `grid` evaluator on a full grid and `scan` otherwise: the
/// learner's bytes whatever the thread count.
pub fn learn_rule_base(
    problem: Arc<dyn Problem + Send + Sync>,
    config: &Config,
) -> Result<RuleBase, MeasuredError> {
    Ok(learn_rules_file(problem, config)?.rule_base(Conjunction::default()))
}

/// [`learn_rule_base`], as the rules file it writes.
pub fn learn_rules_file(
    problem: Arc<dyn Problem + Send + Sync>,
    config: &Config,
) -> Result<RulesFile, MeasuredError> {
    let examples = problem.examples();
    let kind = if examples.is_full_grid() && examples.len() <= crate::fitness::GRID_MAX_EXAMPLES {
        EvaluatorKind::Grid
    } else {
        EvaluatorKind::Scan
    };
    let eval = Evaluator::build_shared(problem.clone(), config.delta, kind)?;
    let mut learner = Learner::new(&eval, InProcess::new(&eval, config));
    learner.run(|_| Ok(()))?;
    let state = learner.into_state();
    let file = RulesFile::new(
        problem.name(),
        config,
        &eval,
        problem.inputs(),
        problem.outputs(),
        &state.rules,
        state.covered.covered(),
    );
    Ok(file)
}

/// A visit's place: round, map, step of the map's visits.
type VisitId = (u32, u32, u32);

/// Builds the measured table of `config`'s `[examples]` in `envs` (the
/// suite's maps): rounds of visits, each round's behaviour controller
/// learned in this process, look-aheads on every core. `log` hears a
/// line per round. The same bytes whatever the thread count.
pub fn build_table(
    config: &Config,
    envs: &[Environment],
    log: impl FnMut(String),
) -> Result<MeasuredTable, MeasuredError> {
    build_table_with(config, envs, &mut Farm::here(), log)
}

/// [`build_table`] with the look-aheads driven by `farm` (a run's
/// workers: the same bytes). The visits and each round's learning stay
/// here.
pub fn build_table_with(
    config: &Config,
    envs: &[Environment],
    farm: &mut Farm<'_>,
    mut log: impl FnMut(String),
) -> Result<MeasuredTable, MeasuredError> {
    let ex = config.examples.as_ref().ok_or(MeasuredError::NotMeasured)?;
    if envs.is_empty() {
        return Err(MeasuredError::NoMaps(ex.from.clone()));
    }
    let base = config.problem();
    let n_actions = crate::problem::ActionGrid::new(base.outputs()).len();
    let mut rules = learn_rules_file(Arc::new(base.clone()), config)?;
    let mut visits: Vec<Vec<Vec<Visit>>> = Vec::new();
    let mut scored: HashMap<VisitId, Vec<f32>> = HashMap::new();
    let mut table = None;
    for round in 0..ex.rounds {
        let controller = controller_of(&rules)?;
        let visiting = std::time::Instant::now();
        visits.push(visit::visit_maps(config, envs, &controller, round));
        let visited_s = visiting.elapsed().as_secs_f64();
        let (recorded, kept) = kept_visits(&visits, ex.visits_per_cell);
        // Followed by the controller, a look-ahead's value is the round's
        // controller's: every kept visit is scored again.
        if follows_controller(config) {
            scored.clear();
        }
        let fresh: Vec<VisitId> = kept
            .iter()
            .map(|&(_, id)| id)
            .filter(|id| !scored.contains_key(id))
            .collect();
        let starts: Vec<LookaheadStart> = fresh
            .iter()
            .map(|&(r, m, i)| {
                LookaheadStart::new(m, &visits[r as usize][m as usize][i as usize].robot)
            })
            .collect();
        let driven = std::time::Instant::now();
        let job = MeasureJob {
            config: config.clone(),
            maps: envs.to_vec(),
            controller: follows_controller(config).then(|| rules.clone()),
        };
        let ready = job.ready().map_err(MeasuredError::Table)?;
        let new_scores = farm.map(&job, &ready, &starts)?;
        let driven_s = driven.elapsed().as_secs_f64();
        if new_scores.len() != fresh.len() || new_scores.iter().any(|s| s.len() != n_actions) {
            return Err(MeasuredError::Table(format!(
                "{} look-aheads driven for {} asked, or of another length than {n_actions} actions",
                new_scores.len(),
                fresh.len()
            )));
        }
        scored.extend(fresh.iter().copied().zip(new_scores));
        let mut t = aggregate(&kept, &scored, n_actions, recorded);
        if ex.score == ScoreAt::ForwardModel {
            times_forward_model(&mut t, &base);
        }
        log(format!(
            "examples: round {} of {}: {recorded} visits in all ({visited_s:.1} s), {} cells visited, {} look-aheads ({} new: {driven_s:.1} s)",
            round + 1,
            ex.rounds,
            t.cells.len(),
            kept.len(),
            starts.len()
        ));
        let t = Arc::new(t);
        if round + 1 < ex.rounds {
            let problem = problem_of(config, Some(t.clone())).map_err(MeasuredError::Table)?;
            rules = learn_rules_file(problem, config)?;
        }
        table = Some(t);
    }
    table
        .map(|t| Arc::try_unwrap(t).unwrap_or_else(|t| (*t).clone()))
        .ok_or(MeasuredError::NotMeasured)
}

/// Every visit of `visits` (by round, map, step) in its cell, and the
/// kept ones: each cell's `per_cell` of lowest priority, sorted by cell.
/// Also how many were recorded.
fn kept_visits(visits: &[Vec<Vec<Visit>>], per_cell: u32) -> (u64, Vec<(u32, VisitId)>) {
    let mut all: Vec<(u32, u64, VisitId)> = visits
        .iter()
        .enumerate()
        .flat_map(|(r, per_map)| {
            per_map.iter().enumerate().flat_map(move |(m, vs)| {
                vs.iter()
                    .enumerate()
                    .map(move |(i, v)| (v.cell, v.priority, (r as u32, m as u32, i as u32)))
            })
        })
        .collect();
    let recorded = all.len() as u64;
    all.sort_unstable();
    let mut kept: Vec<(u32, VisitId)> = Vec::new();
    let (mut cell_now, mut in_cell) = (None, 0u32);
    for &(cell, _, id) in &all {
        if cell_now != Some(cell) {
            (cell_now, in_cell) = (Some(cell), 0);
        }
        if in_cell < per_cell {
            kept.push((cell, id));
        }
        in_cell += 1;
    }
    (recorded, kept)
}

/// Multiplies each row of `t` (the share of safe look-aheads) by the
/// forward model's SF of its cell and action (`score = "forward_model"`).
fn times_forward_model(
    t: &mut MeasuredTable,
    base: &crate::problem::wall_following::WallFollowing,
) {
    let examples = base.examples();
    let grid = crate::problem::ActionGrid::new(base.outputs());
    let mut action = vec![0u16; base.outputs().len()];
    let n = t.actions as usize;
    for (r, &cell) in t.cells.iter().enumerate() {
        for a in 0..n {
            grid.decode(a, &mut action);
            t.scores[r * n + a] *= base.score_grid(examples.example(cell as usize), &action);
        }
    }
}

/// The per-cell means of the kept visits' scores (`kept` sorted by cell).
fn aggregate(
    kept: &[(u32, VisitId)],
    scored: &HashMap<VisitId, Vec<f32>>,
    n_actions: usize,
    recorded: u64,
) -> MeasuredTable {
    let mut t = MeasuredTable {
        cells: Vec::new(),
        visits: Vec::new(),
        actions: n_actions as u32,
        scores: Vec::new(),
        visits_recorded: recorded,
        lookaheads: kept.len() as u64,
    };
    let mut k = 0;
    while k < kept.len() {
        let cell = kept[k].0;
        let end = k + kept[k..].iter().take_while(|e| e.0 == cell).count();
        let mut sum = vec![0.0f64; n_actions];
        for (_, id) in &kept[k..end] {
            if let Some(s) = scored.get(id) {
                for (acc, &x) in sum.iter_mut().zip(s) {
                    *acc += f64::from(x);
                }
            }
        }
        let n = (end - k) as f64;
        t.cells.push(cell);
        t.visits.push((end - k) as u32);
        t.scores.extend(sum.iter().map(|s| s / n));
        k = end;
    }
    t
}

#[cfg(test)]
mod tests;
