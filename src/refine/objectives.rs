//! The closed-loop fitness of a rule base: every run of the training
//! suite with the same sonar-noise seeds for every individual (common
//! random numbers), summarised as objectives, and the order that ranks
//! them: completed runs first, then a weighted cost of the behaviour.

use std::cmp::Ordering;

use serde::{Deserialize, Serialize};

use crate::controller::FuzzyController;
use crate::fuzzy::{Conjunction, FuzzyRule, RuleBase};
use crate::problem::Variable;
use crate::sim::Environment;
use crate::sim::batch::{BatchSetup, run_seed};
use crate::sim::episode::run_episode;
use crate::sim::route::Route;

/// A map of the suite and the checkpoints of the way round its followed
/// wall.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SuiteMap {
    /// The map.
    pub env: Environment,
    /// The route a completed run goes round ([`crate::sim::route`]).
    pub route: Route,
}

/// An evaluated individual of the refine GA.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Individual {
    /// The genome (capped).
    pub genome: crate::refine::decode::RefineGenome,
    /// Its objectives.
    pub objectives: Objectives,
}

/// What the runs of one rule base on the suite came to.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Objectives {
    /// Runs completed.
    pub completed: u32,
    /// Runs in all.
    pub runs: u32,
    /// Runs driven: `runs`, or fewer when racing stopped the rule base
    /// (the runs not driven count as failed, with none of the route done).
    pub runs_driven: u32,
    /// Runs ended by a collision.
    pub collisions: u32,
    /// Mean over completed runs of the run's mean |RD_t − ref_t|, cm
    /// (`RunMetrics::rd_error_cm`: the paper's reference, half the
    /// passage where it is narrow).
    pub rd_error_cm: f64,
    /// Mean over completed runs of the mean velocity, cm/s.
    pub velocity_cm_s: f64,
    /// Mean over completed runs of the mean velocity change, cm/s.
    pub velocity_change_cm_s: f64,
    /// Mean over runs not completed of the share of the route's
    /// checkpoints passed before the run ended.
    pub progress_of_failed: f64,
    /// Control steps where no rule fired, over all runs.
    pub no_rule_steps: u32,
    /// Rules in the rule base.
    pub rules: u32,
    /// The weighted cost (lower is better) that ranks rule bases with the
    /// same number of completed runs.
    pub cost: f64,
}

/// The weights of the cost: one unit of cost per this much of each beyond
/// its goal (a behaviour that meets a goal costs nothing for it, so
/// driving slower to change velocity less is not rewarded).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CostScales {
    /// Per cm of RD error above `rd_error_goal_cm`.
    pub rd_error_cm: f64,
    /// The RD error below which no cost is counted, cm.
    pub rd_error_goal_cm: f64,
    /// Per cm/s of velocity below `velocity_goal_cm_s`.
    pub velocity_cm_s: f64,
    /// The velocity above which no cost is counted, cm/s.
    pub velocity_goal_cm_s: f64,
    /// Per cm/s of velocity change above `velocity_change_goal_cm_s`.
    pub velocity_change_cm_s: f64,
    /// The velocity change below which no cost is counted, cm/s.
    pub velocity_change_goal_cm_s: f64,
    /// Per rule.
    pub rules: f64,
    /// Per failed run: this much cost times the share of the path not covered.
    pub failed_run: f64,
}

impl Default for CostScales {
    fn default() -> Self {
        Self {
            rd_error_cm: 5.0,
            rd_error_goal_cm: 5.0,
            velocity_cm_s: 5.0,
            velocity_goal_cm_s: 0.85 * 61.0,
            velocity_change_cm_s: 1.0,
            velocity_change_goal_cm_s: 3.0,
            rules: 100.0,
            failed_run: 0.5,
        }
    }
}

impl Objectives {
    /// Ranks two rule bases: more completed runs first, then fewer
    /// collisions, then the lower cost, then fewer rules.
    pub fn rank(&self, other: &Self) -> Ordering {
        other
            .completed
            .cmp(&self.completed)
            .then(self.collisions.cmp(&other.collisions))
            .then(self.cost.total_cmp(&other.cost))
            .then(self.rules.cmp(&other.rules))
    }

    /// Pareto dominance over (completed ↑, collisions ↓, cost ↓, rules ↓):
    /// `self` is no worse in any of them and better in one.
    pub fn dominates(&self, other: &Self) -> bool {
        let no_worse = self.completed >= other.completed
            && self.collisions <= other.collisions
            && self.cost <= other.cost
            && self.rules <= other.rules;
        let better = self.completed > other.completed
            || self.collisions < other.collisions
            || self.cost < other.cost
            || self.rules < other.rules;
        no_worse && better
    }

    /// True when `self` ranks strictly before `other`.
    pub fn beats(&self, other: &Self) -> bool {
        self.rank(other) == Ordering::Less
    }
}

/// What every evaluation shares.
#[derive(Debug, Clone, Copy)]
pub struct Trial<'a> {
    /// The suite.
    pub suite: &'a [SuiteMap],
    /// The robot and its runs (with a stall limit).
    pub setup: BatchSetup<'a>,
    /// Runs per map.
    pub runs_per_map: usize,
    /// Seed of the sonar-noise streams, the same for every individual.
    pub noise_seed: u64,
    /// The cost's weights.
    pub scales: CostScales,
}

/// Drives `rules` on every run of the trial and sums up.
pub fn evaluate(
    trial: &Trial<'_>,
    inputs: &[Variable],
    outputs: &[Variable],
    rules: Vec<FuzzyRule>,
) -> Objectives {
    evaluate_raced(trial, inputs, outputs, rules, None)
}

/// Drives `rules` on the runs of the trial, run 0 of every map first,
/// then run 1 of every map, and so on; with `max_failed`, stops once more
/// runs than that have failed (racing: [`crate::refine`]). The runs
/// driven are summed up in the trial's order (map by map), so a rule base
/// driven on every run has the same objectives, bit for bit, whatever
/// the bound.
pub fn evaluate_raced(
    trial: &Trial<'_>,
    inputs: &[Variable],
    outputs: &[Variable],
    rules: Vec<FuzzyRule>,
    max_failed: Option<u32>,
) -> Objectives {
    let n_rules = rules.len() as u32;
    let rule_base = RuleBase {
        inputs: inputs.to_vec(),
        outputs: outputs.to_vec(),
        rules,
        conjunction: Conjunction::Product,
    };
    let Some(controller) = FuzzyController::new(rule_base) else {
        // Not wall-following variables: nothing completes.
        return summarise(trial, n_rules, &[]);
    };
    let per_map = trial.runs_per_map;
    let mut slots: Vec<Option<RunOutcome>> = Vec::new();
    slots.resize_with(trial.suite.len() * per_map, || None);
    let mut failed = 0u32;
    'race: for r in 0..per_map {
        for (e, map) in trial.suite.iter().enumerate() {
            let mut c = controller.clone();
            let ep = run_episode(
                trial.setup.run_setup(&map.env, Some(&map.route)),
                &mut c,
                r,
                run_seed(trial.noise_seed, &map.env.name, r),
            );
            let m = ep.metrics;
            failed += u32::from(!m.completed);
            slots[e * per_map + r] = Some(RunOutcome {
                completed: m.completed,
                collided: m.collisions > 0,
                rd_error_cm: m.rd_error_cm,
                velocity_cm_s: m.avg_velocity_cm_s,
                velocity_change_cm_s: m.avg_velocity_change_cm_s,
                progress: m.route_share.unwrap_or(0.0),
                no_rule_steps: m.no_rule_steps as u32,
            });
            if max_failed.is_some_and(|bound| failed > bound) {
                break 'race;
            }
        }
    }
    let runs: Vec<RunOutcome> = slots.into_iter().flatten().collect();
    summarise(trial, n_rules, &runs)
}

struct RunOutcome {
    completed: bool,
    collided: bool,
    rd_error_cm: f64,
    velocity_cm_s: f64,
    velocity_change_cm_s: f64,
    progress: f64,
    no_rule_steps: u32,
}

fn summarise(trial: &Trial<'_>, rules: u32, runs: &[RunOutcome]) -> Objectives {
    let total = (trial.suite.len() * trial.runs_per_map) as u32;
    let done: Vec<&RunOutcome> = runs.iter().filter(|r| r.completed).collect();
    let failed: Vec<&RunOutcome> = runs.iter().filter(|r| !r.completed).collect();
    let mean = |xs: &[&RunOutcome], f: fn(&RunOutcome) -> f64| {
        if xs.is_empty() {
            0.0
        } else {
            xs.iter().map(|r| f(r)).sum::<f64>() / xs.len() as f64
        }
    };
    let rd_error_cm = mean(&done, |r| r.rd_error_cm);
    let velocity_cm_s = mean(&done, |r| r.velocity_cm_s);
    let velocity_change_cm_s = mean(&done, |r| r.velocity_change_cm_s);
    let progress_of_failed = mean(&failed, |r| r.progress);
    let s = &trial.scales;
    let unfinished: f64 = failed.iter().map(|r| 1.0 - r.progress).sum::<f64>()
        + (total as usize).saturating_sub(runs.len()) as f64;
    let behaviour = if done.is_empty() {
        // Nothing completed: the worst behaviour the cost can say.
        3.0
    } else {
        (rd_error_cm - s.rd_error_goal_cm).max(0.0) / s.rd_error_cm
            + (s.velocity_goal_cm_s - velocity_cm_s).max(0.0) / s.velocity_cm_s
            + (velocity_change_cm_s - s.velocity_change_goal_cm_s).max(0.0) / s.velocity_change_cm_s
    };
    Objectives {
        completed: done.len() as u32,
        runs: total,
        runs_driven: runs.len() as u32,
        collisions: runs.iter().filter(|r| r.collided).count() as u32,
        rd_error_cm,
        velocity_cm_s,
        velocity_change_cm_s,
        progress_of_failed,
        no_rule_steps: runs.iter().map(|r| r.no_rule_steps).sum(),
        rules,
        cost: behaviour + f64::from(rules) / s.rules + s.failed_run * unfinished,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn obj(completed: u32, collisions: u32, cost: f64, rules: u32) -> Objectives {
        Objectives {
            completed,
            runs: 10,
            runs_driven: 10,
            collisions,
            rd_error_cm: 0.0,
            velocity_cm_s: 0.0,
            velocity_change_cm_s: 0.0,
            progress_of_failed: 0.0,
            no_rule_steps: 0,
            rules,
            cost,
        }
    }

    #[test]
    fn dominance_needs_no_worse_everywhere_and_better_somewhere() {
        let a = obj(5, 0, 1.0, 50);
        assert!(a.dominates(&obj(5, 0, 1.0, 60)));
        assert!(a.dominates(&obj(4, 0, 1.0, 50)));
        assert!(!a.dominates(&a));
        // Fewer rules for a higher cost: a trade-off, neither dominates.
        let b = obj(5, 0, 2.0, 30);
        assert!(!a.dominates(&b) && !b.dominates(&a));
    }

    #[test]
    fn completion_ranks_first_then_collisions_then_cost_then_rules() {
        assert!(obj(5, 3, 9.0, 200).beats(&obj(4, 0, 0.1, 10)));
        assert!(obj(5, 0, 9.0, 200).beats(&obj(5, 1, 0.1, 10)));
        assert!(obj(5, 0, 1.0, 200).beats(&obj(5, 0, 1.1, 10)));
        assert!(obj(5, 0, 1.0, 10).beats(&obj(5, 0, 1.0, 11)));
        assert!(!obj(5, 0, 1.0, 10).beats(&obj(5, 0, 1.0, 10)));
    }
}
