//! Racing (F-race's idea, Birattari et al. 2002, in a GA): a child stops
//! being driven once the runs it failed show it cannot win, and the runs
//! not driven count as failed with none of their route done. The bound
//! travels with the genome ([`Candidate`]) to whichever pool drives it.

use serde::{Deserialize, Serialize};

use super::decode::RefineGenome;
use super::objectives::Individual;
use super::search::{Selection, ranked};
use super::settings::{Racing, RefineSettings};

/// A rule base to drive, and the racing bound it is driven under.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Candidate {
    /// Its genome.
    pub genome: RefineGenome,
    /// Driving stops once more runs than this have failed ([`bounds`]);
    /// `None`: every run is driven.
    pub max_failed: Option<u32>,
}

impl Candidate {
    /// `genome`, driven on every run.
    pub fn full(genome: RefineGenome) -> Self {
        Self {
            genome,
            max_failed: None,
        }
    }
}

/// The racing bound of each island's children in the generation
/// after `islands` (`None` everywhere with racing off): a child stops
/// once it has failed more runs than this.
///
/// - [`Selection::Ranked`]: the runs the island's best failed. A
///   child stopped there cannot be the island's new best; its runs
///   not driven count as failed, so it ranks below what it might have
///   been, among children that cannot beat the incumbent.
/// - [`Selection::Pareto`]: one more than the most runs any parent
///   failed, when the parents are distinct genomes. A child past it
///   has a larger violation ([`super::pareto::violation`]) than every parent,
///   so every parent dominates it and it cannot survive the
///   environmental selection, nor change the order of those that
///   rank before it: racing gives the populations of a search without
///   it, bit for bit. With copies among the parents, no bound.
pub fn bounds(settings: &RefineSettings, islands: &[Vec<Individual>]) -> Vec<Option<u32>> {
    islands
        .iter()
        .map(|pop| {
            if settings.racing == Racing::Off || pop.is_empty() {
                return None;
            }
            let failed = |i: &Individual| i.objectives.runs - i.objectives.completed;
            match settings.selection {
                Selection::Ranked => ranked(pop).first().map(|&i| failed(&pop[i])),
                Selection::Pareto => {
                    let mut genomes: Vec<&[u8]> = pop.iter().map(|i| i.genome.as_slice()).collect();
                    genomes.sort_unstable();
                    genomes.dedup();
                    (genomes.len() == pop.len())
                        .then(|| pop.iter().map(failed).max().map(|m| m + 1))
                        .flatten()
                }
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::refine::objectives::{Objectives, SuiteMap};

    fn ind(genome: u8, completed: u32) -> Individual {
        Individual {
            genome: vec![genome],
            objectives: Objectives {
                completed,
                runs: 10,
                runs_driven: 10,
                collisions: 0,
                rd_error_cm: 0.0,
                velocity_cm_s: 0.0,
                velocity_change_cm_s: 0.0,
                progress_of_failed: 0.5,
                no_rule_steps: 0,
                rules: 1,
                cost: f64::from(10 - completed),
            },
        }
    }

    #[test]
    fn the_bound_is_the_incumbents_failed_runs_or_one_past_the_worst_parent() {
        let pop = vec![ind(1, 6), ind(2, 9), ind(3, 4)];
        let with = |selection, racing| RefineSettings {
            selection,
            racing,
            ..RefineSettings::default()
        };
        let islands = vec![pop.clone(), Vec::new()];
        assert_eq!(
            bounds(&with(Selection::Ranked, Racing::On), &islands),
            [Some(1), None]
        );
        assert_eq!(
            bounds(&with(Selection::Pareto, Racing::On), &islands),
            [Some(7), None]
        );
        assert_eq!(
            bounds(&with(Selection::Ranked, Racing::Off), &islands),
            [None, None]
        );
        // A copy among the parents: no bound keeps the survivors exact.
        let copies = vec![vec![ind(1, 6), ind(1, 6), ind(3, 4)]];
        assert_eq!(
            bounds(&with(Selection::Pareto, Racing::On), &copies),
            [None]
        );
    }

    /// Driven whole, a raced rule base has the objectives of an unraced
    /// one, bit for bit; with a bound it stops right after the run that
    /// passes it, and the runs not driven count as failed.
    #[test]
    fn a_raced_evaluation_stops_after_the_failure_past_its_bound() {
        let rules = crate::refine::decode::tests::irl_like(12);
        let radius = rules.config.simulator.body_radius_m();
        let maps: Vec<SuiteMap> = crate::sim::Environment::shipped(radius)
            .unwrap()
            .into_iter()
            .map(|env| SuiteMap {
                env,
                route: crate::sim::route::Route::default(),
            })
            .collect();
        let settings = RefineSettings {
            runs_per_map: 2,
            stall_s: 5.0,
            ..RefineSettings::default()
        };
        let job = crate::refine::RefineJob {
            rules,
            maps,
            settings,
            seed: 3,
        };
        let refiner = job.refiner("test").unwrap();
        let genome = refiner.base().genome(&vec![1; refiner.base().len()]);
        let whole = refiner.evaluate(&genome);
        let failed = whole.runs - whole.completed;
        assert!(failed >= 2, "the test needs failures: {whole:?}");
        let unbounded = Candidate::full(genome.clone());
        assert_eq!(refiner.evaluate_candidate(&unbounded), whole);
        let roomy = Candidate {
            genome: genome.clone(),
            max_failed: Some(failed),
        };
        assert_eq!(refiner.evaluate_candidate(&roomy), whole);
        let tight = Candidate {
            genome,
            max_failed: Some(0),
        };
        let cut = refiner.evaluate_candidate(&tight);
        assert!(cut.runs_driven < whole.runs, "{cut:?}");
        assert_eq!(cut.runs, whole.runs);
        assert_eq!(cut.runs - cut.completed, cut.runs - cut.runs_driven + 1);
    }
}
