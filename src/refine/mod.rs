//! The rule-cooperation stage: a second GA that selects IRL rules and
//! widens the feet of those it keeps, judged in closed loop on the
//! training suite.
//!
//! - [`decode`]: genome → rule base (selection, widening, the coverage
//!   repair, the rule cap);
//! - [`objectives`]: the closed-loop fitness and its order;
//! - [`search`]: the GA of one island;
//! - [`pareto`]: NSGA-II's ranking (constrained non-domination, crowding);
//! - [`racing`]: the bound that stops a child that cannot win.
//!
//! Islands evolve in lockstep, one generation per step; every
//! `migration_interval` generations island `k`'s best `migrants` replace
//! the worst of island `(k + 1) mod K`. With `R` restarts there are `R`
//! such rings of `K` islands, side by side and never migrating between
//! them, restart `r`'s islands drawing from the seed `S + r`: independent
//! searches, driven in the same batches (so over the same workers) and
//! judged on the same runs. Island `k` of restart `r` draws in generation
//! `g` from `seed::stream((S + r) ^ salt, g, k)` alone, and every
//! individual is driven on the same noise seeds, so the result is a pure
//! function of (rules, suite, settings, seed, K, R): the same bytes
//! whatever the thread count or workers, and after a resume from the
//! checkpoint written after every generation.

mod checkpoint;
pub mod decode;
mod job;
pub mod objectives;
pub mod pareto;
pub mod racing;
pub mod search;
mod settings;

pub use checkpoint::{PassProgress, PassSummary, REFINE_CHECKPOINT_FORMAT, RefineCheckpoint};
pub use racing::Candidate;
pub use settings::{Racing, RefineSettings};

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::farm::Farm;
use crate::problem::{Role, Variable};
use crate::rules_file::RulesFile;
use crate::sim::batch::BatchSetup;
use decode::{BaseRules, OffGrid, RefineGenome};
use objectives::{Objectives, SuiteMap, Trial, evaluate, evaluate_raced};
pub use search::Selection;
use search::{Individual, Ranking, immigrate, initial_genomes, next_genomes};

/// Why a refinement cannot run.
#[derive(Debug, thiserror::Error)]
pub enum RefineError {
    /// A setting is out of range.
    #[error("{field}: expected {expected}")]
    Setting {
        /// The flag or field.
        field: &'static str,
        /// What was expected, and what was found.
        expected: String,
    },
    /// The rules' shoulders are not on their variables' grids, or their
    /// feet not whole steps out.
    #[error("{file}: {at}")]
    OffGrid {
        /// The rules file.
        file: String,
        /// Where (not a `source`: the message says it once).
        at: OffGrid,
    },
    /// The rules are not a wall-following controller.
    #[error(
        "{file}: expected the wall-following variables (RD, DQ, orientation, LV, linear_acceleration, angular_velocity) and at least one rule"
    )]
    NotWallFollowing {
        /// The rules file.
        file: String,
    },
    /// The suite has no map.
    #[error("the suite has no map")]
    EmptySuite,
    /// The rule bases could not be driven (their workers failed, or a
    /// stop signal).
    #[error(transparent)]
    Farm(#[from] crate::farm::FarmError),
    /// The farm gave another number of answers than rule bases.
    #[error("the workers failed: {0}")]
    Workers(String),
    /// A checkpoint could not be written or read.
    #[error(transparent)]
    Checkpoint(#[from] crate::checkpoint_file::CheckpointError),
}

/// The best and the mean of one generation over all islands.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GenerationRecord {
    /// Generation (0: the initial populations).
    pub generation: u32,
    /// The best individual's objectives.
    pub best: Objectives,
    /// Mean completed runs.
    pub mean_completed: f64,
    /// Mean cost.
    pub mean_cost: f64,
    /// Mean rules.
    pub mean_rules: f64,
}

/// Where a refinement stands after a generation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RefineState {
    /// Generations done after the initial one.
    pub generation: u32,
    /// The populations, one per island.
    pub islands: Vec<Vec<Individual>>,
    /// One record per generation done (the initial one included).
    pub history: Vec<GenerationRecord>,
    /// Rule bases driven so far (fully or in part).
    pub evaluations: u64,
    /// Runs driven so far (what the budget counts).
    pub runs_driven: u64,
    /// Runs the input completes on the suite: under [`Selection::Pareto`]
    /// the pick is made among rule bases that complete at least as many
    /// (0 under [`Selection::Ranked`], which does not use it).
    pub floor_completed: u32,
}

/// Everything a refinement is a function of, owned, so it can be sent
/// to a worker process, which then builds the same [`Refiner`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RefineJob {
    /// The rules refined.
    pub rules: RulesFile,
    /// The suite's maps.
    pub maps: Vec<SuiteMap>,
    /// The settings.
    pub settings: RefineSettings,
    /// The seed.
    pub seed: u64,
}

impl RefineJob {
    /// The refiner of this job; `file` names the rules in errors.
    pub fn refiner(&self, file: &str) -> Result<Refiner<'_>, RefineError> {
        Refiner::new(self, file)
    }
}

/// A refinement of one rules file on one suite.
#[derive(Debug)]
pub struct Refiner<'a> {
    /// The job it was built from (what its workers are sent).
    job: &'a RefineJob,
    base: BaseRules,
    inputs: Vec<Variable>,
    outputs: Vec<Variable>,
    trial: Trial<'a>,
    settings: RefineSettings,
    /// The seed as given (restart `r`'s GA streams come from `raw_seed + r`).
    raw_seed: u64,
}

/// Mixed into the seed so the refine streams differ from the IRL stage's.
const REFINE_SALT: u64 = 0x7265_6669_6e65;

impl<'a> Refiner<'a> {
    /// Checks `job`'s inputs and prepares the trial on the robot its
    /// rules were learned for. `file` names the rules in errors.
    fn new(job: &'a RefineJob, file: &str) -> Result<Self, RefineError> {
        let (rules, suite, settings, seed) = (&job.rules, &job.maps[..], job.settings, job.seed);
        let setup: BatchSetup<'a> = job.rules.config.batch_setup();
        settings::check_settings(&settings)?;
        if suite.is_empty() {
            return Err(RefineError::EmptySuite);
        }
        let base = BaseRules::new(rules, settings.search.output_shift_steps).map_err(|source| {
            RefineError::OffGrid {
                file: file.into(),
                at: source,
            }
        })?;
        let inputs = Variable::of_role(&rules.variables, Role::Input);
        let outputs = Variable::of_role(&rules.variables, Role::Output);
        let rule_base = rules.rule_base(crate::fuzzy::Conjunction::Product);
        if base.is_empty() || crate::controller::FuzzyController::new(rule_base).is_none() {
            return Err(RefineError::NotWallFollowing { file: file.into() });
        }
        let trial = Trial {
            suite,
            setup: BatchSetup {
                stall_s: Some(settings.stall_s),
                ..setup
            },
            runs_per_map: settings.runs_per_map,
            noise_seed: seed ^ REFINE_SALT,
            scales: settings.scales,
        };
        Ok(Self {
            job,
            base,
            inputs,
            outputs,
            trial,
            settings,
            raw_seed: seed,
        })
    }

    /// The seed of the sonar-noise streams every rule base is driven on
    /// (run `r` of map `e`: `sim::batch::run_seed(noise_seed, e's name, r)`, as
    /// `simulate --seed noise_seed` drives them).
    pub fn noise_seed(&self) -> u64 {
        self.trial.noise_seed
    }

    /// The settings.
    pub fn settings(&self) -> &RefineSettings {
        &self.settings
    }

    /// The IRL rule base decoded from a genome.
    pub fn base(&self) -> &BaseRules {
        &self.base
    }

    /// Drives the genome's rule base on the trial.
    pub fn evaluate(&self, genome: &[u8]) -> Objectives {
        self.evaluate_on(self.trial.suite, genome)
    }

    /// The input rule base, every rule as the file holds it (no repair),
    /// on the trial.
    pub fn input_objectives(&self) -> Objectives {
        evaluate(
            &self.trial,
            &self.inputs,
            &self.outputs,
            self.base.input_rules(),
        )
    }

    /// Drives a candidate's rule base on the trial, stopping at its
    /// racing bound.
    pub fn evaluate_candidate(&self, c: &Candidate) -> Objectives {
        self.drive(self.trial.suite, &c.genome, c.max_failed)
    }

    /// Drives the genome's rule base on `maps` with the trial's runs,
    /// noise seed and weights, stopping at `max_failed` failed runs.
    fn drive(&self, maps: &[SuiteMap], genome: &[u8], max_failed: Option<u32>) -> Objectives {
        let d = self.base.decode(genome);
        let trial = Trial {
            suite: maps,
            ..self.trial
        };
        evaluate_raced(
            &trial,
            &self.inputs,
            &self.outputs,
            self.base.fuzzy_rules(&d),
            max_failed,
        )
    }

    /// Runs a rule base has on the trial (every map's runs).
    pub fn runs_per_base(&self) -> u64 {
        (self.trial.suite.len() * self.trial.runs_per_map) as u64
    }

    fn evaluate_all(
        &self,
        farm: &mut Farm<'_>,
        candidates: Vec<Candidate>,
    ) -> Result<Vec<Individual>, RefineError> {
        let objectives = farm.map(self.job, self, &candidates)?;
        if objectives.len() != candidates.len() {
            return Err(RefineError::Workers(format!(
                "{} objectives for {} rule bases",
                objectives.len(),
                candidates.len()
            )));
        }
        Ok(candidates
            .into_iter()
            .zip(objectives)
            .map(|(c, objectives)| Individual {
                genome: c.genome,
                objectives,
            })
            .collect())
    }

    /// Whether `genome` could be one of this refinement's: its length, a
    /// selection gene per rule of at most `1 + max_widen`, output genes
    /// within the shift (a check for genomes that crossed a process
    /// boundary).
    pub fn accepts(&self, genome: &[u8]) -> bool {
        let n = self.base.len();
        let widen = 1 + self.settings.search.max_widen;
        genome.len() == self.base.genome_len()
            && genome[..n].iter().all(|&g| g <= widen)
            && genome[n..]
                .iter()
                .all(|&g| u16::from(g) <= 2 * u16::from(self.settings.search.output_shift_steps))
    }

    fn record(&self, generation: u32, islands: &[Vec<Individual>]) -> GenerationRecord {
        let all: Vec<&Individual> = islands.iter().flatten().collect();
        let n = all.len().max(1) as f64;
        let best = best_of(islands).map(|i| i.objectives);
        GenerationRecord {
            generation,
            best: best.unwrap_or_else(|| self.input_objectives()),
            mean_completed: all
                .iter()
                .map(|i| f64::from(i.objectives.completed))
                .sum::<f64>()
                / n,
            mean_cost: all.iter().map(|i| i.objectives.cost).sum::<f64>() / n,
            mean_rules: all
                .iter()
                .map(|i| f64::from(i.objectives.rules))
                .sum::<f64>()
                / n,
        }
    }

    /// The initial populations, evaluated on `farm`.
    pub fn init(&self, farm: &mut Farm<'_>) -> Result<RefineState, RefineError> {
        let all = self.settings.islands * self.settings.restarts;
        let genomes: Vec<Vec<RefineGenome>> = (0..all as usize)
            .map(|i| {
                let mut rng = self.stream(i, 0);
                let island = (i as u32) % self.settings.islands;
                initial_genomes(&self.base, &self.settings.search, island, &mut rng)
            })
            .collect();
        let sizes: Vec<usize> = genomes.iter().map(Vec::len).collect();
        let candidates = genomes.into_iter().flatten().map(Candidate::full).collect();
        let mut flat = self.evaluate_all(farm, candidates)?.into_iter();
        let islands: Vec<Vec<Individual>> = sizes
            .iter()
            .map(|&s| flat.by_ref().take(s).collect())
            .collect();
        let evaluations = sizes.iter().sum::<usize>() as u64;
        let runs_driven = driven(islands.iter().flatten());
        let history = vec![self.record(0, &islands)];
        let floor_completed = match self.settings.selection {
            Selection::Ranked => 0,
            Selection::Pareto => self.input_objectives().completed,
        };
        Ok(RefineState {
            generation: 0,
            islands,
            history,
            evaluations,
            runs_driven,
            floor_completed,
        })
    }

    /// Whether every generation is done, or the budget spent (counting
    /// none driven by earlier passes).
    pub fn done(&self, state: &RefineState) -> bool {
        self.done_after(state, 0)
    }

    /// Whether every generation is done, or the budget spent by this pass
    /// with `earlier` runs driven by the passes before it.
    pub fn done_after(&self, state: &RefineState, earlier: u64) -> bool {
        state.generation >= self.settings.generations
            || self
                .settings
                .budget_spent(earlier + state.runs_driven, self.runs_per_base())
    }

    /// One generation on every island (its children evaluated on `farm`),
    /// then the migration if one is due. On an error `state` is unchanged.
    pub fn step(&self, state: &mut RefineState, farm: &mut Farm<'_>) -> Result<(), RefineError> {
        let g = state.generation + 1;
        let elitism = match self.settings.selection {
            Selection::Ranked => self.settings.search.elitism,
            Selection::Pareto => 0,
        };
        let next: Vec<Vec<Result<Individual, RefineGenome>>> = state
            .islands
            .iter()
            .enumerate()
            .map(|(i, pop)| {
                let mut rng = self.stream(i, g);
                let ranking = self.ranking(pop);
                next_genomes(
                    &self.base,
                    pop,
                    &ranking,
                    elitism,
                    &self.settings.search,
                    &mut rng,
                )
            })
            .collect();
        let bounds = racing::bounds(&self.settings, &state.islands);
        let children: Vec<Candidate> = next
            .iter()
            .zip(&bounds)
            .flat_map(|(pop, &max_failed)| {
                pop.iter().filter_map(move |x| {
                    x.as_ref().err().map(|genome| Candidate {
                        genome: genome.clone(),
                        max_failed,
                    })
                })
            })
            .collect();
        let n_children = children.len() as u64;
        let evaluated = self.evaluate_all(farm, children)?;
        state.evaluations += n_children;
        state.runs_driven += driven(&evaluated);
        let mut evaluated = evaluated.into_iter();
        let parents = std::mem::take(&mut state.islands);
        state.islands = next
            .into_iter()
            .zip(parents)
            .map(|(pop, parents)| {
                let children: Vec<Individual> = pop
                    .into_iter()
                    .filter_map(|x| match x {
                        Ok(elite) => Some(elite),
                        Err(_) => evaluated.next(),
                    })
                    .collect();
                match self.settings.selection {
                    Selection::Ranked => children,
                    // NSGA-II's environmental selection: parents and
                    // children ranked together, the better half kept.
                    Selection::Pareto => {
                        let merged: Vec<Individual> = parents.into_iter().chain(children).collect();
                        let keep = self.settings.search.population;
                        self.ranking(&merged)
                            .order
                            .into_iter()
                            .take(keep)
                            .map(|i| merged[i].clone())
                            .collect()
                    }
                }
            })
            .collect();
        // The ring of each restart's K islands.
        let k = self.settings.islands as usize;
        let interval = self.settings.migration_interval;
        if k > 1 && interval > 0 && g.is_multiple_of(interval) && g < self.settings.generations {
            let emigrants: Vec<Vec<Individual>> = state
                .islands
                .iter()
                .map(|pop| {
                    self.ranking(pop)
                        .order
                        .into_iter()
                        .take(self.settings.migrants)
                        .map(|i| pop[i].clone())
                        .collect()
                })
                .collect();
            for (from, group) in emigrants.iter().enumerate() {
                let to = &mut state.islands[from / k * k + (from % k + 1) % k];
                let order = self.ranking(to).order;
                immigrate(to, &order, group);
            }
        }
        state.generation = g;
        let record = self.record(g, &state.islands);
        state.history.push(record);
        Ok(())
    }

    /// The draws of island `i` (restart `i / K`, its island `i mod K`) in
    /// generation `g`: `seed::stream((seed + restart) ^ salt, g, island)`,
    /// so restart 0 draws what a search without restarts draws.
    fn stream(&self, i: usize, g: u32) -> rand_xoshiro::Xoshiro256PlusPlus {
        let k = self.settings.islands as usize;
        let restart = (i / k) as u64;
        let seed = self.raw_seed.wrapping_add(restart) ^ REFINE_SALT;
        crate::seed::stream(seed, g, (i % k) as u32)
    }

    /// Each restart's best individual's objectives, restart 0 first.
    pub fn restart_bests(&self, state: &RefineState) -> Vec<Objectives> {
        state
            .islands
            .chunks(self.settings.islands as usize)
            .filter_map(|c| best_of(c).map(|i| i.objectives))
            .collect()
    }

    /// The ranking of a population under the settings' selection.
    fn ranking(&self, pop: &[Individual]) -> Ranking {
        Ranking::of(pop, self.settings.selection, &self.settings.scales)
    }

    /// Under [`Selection::Pareto`]: the individuals of every island that
    /// no other dominates ([`pareto::Point::dominates`]) and that complete
    /// at least the input's runs, distinct genomes, best first (empty
    /// under [`Selection::Ranked`]).
    pub fn pareto_front(&self, state: &RefineState) -> Vec<Individual> {
        if self.settings.selection != Selection::Pareto {
            return Vec::new();
        }
        let all: Vec<Individual> = state.islands.iter().flatten().cloned().collect();
        pareto::feasible_front(&all, &self.settings.scales, state.floor_completed)
            .into_iter()
            .map(|i| all[i].clone())
            .collect()
    }

    /// Drives the genome's rule base on another suite (`maps`), with the
    /// trial's runs, noise seed and weights: how a pick is made on the
    /// validation suite.
    pub fn evaluate_on(&self, maps: &[SuiteMap], genome: &[u8]) -> Objectives {
        self.drive(maps, genome, None)
    }

    /// The trade-off front of the populations: the distinct objectives no
    /// other individual dominates ([`Objectives::dominates`]: completed
    /// runs, collisions, cost, rules), fewest rules first. The search
    /// itself ranks by [`Objectives::rank`]; the front shows what fewer
    /// rules would cost.
    pub fn front(&self, state: &RefineState) -> Vec<Objectives> {
        let all: Vec<&Objectives> = state
            .islands
            .iter()
            .flatten()
            .map(|i| &i.objectives)
            .collect();
        let mut front: Vec<Objectives> = Vec::new();
        for o in &all {
            if !all.iter().any(|p| p.dominates(o)) && !front.contains(o) {
                front.push(**o);
            }
        }
        front.sort_by(|a, b| a.rules.cmp(&b.rules).then(a.cost.total_cmp(&b.cost)));
        front
    }

    /// The best individual over all islands (the first island's on ties).
    pub fn best<'s>(&self, state: &'s RefineState) -> Option<&'s Individual> {
        best_of(&state.islands)
    }

    /// The rules file of a genome: the input file with the kept rules,
    /// their feet moved, and the coverage recomputed (every example of
    /// the grid fires a rule after the repair).
    pub fn rules_file(&self, input: &RulesFile, genome: &[u8]) -> RulesFile {
        let d = self.base.decode(genome);
        let mut out = input.clone();
        out.rules = self.base.records(&d);
        out.examples_covered = out.examples_total;
        out.complete = true;
        out
    }
}

/// The runs the individuals' objectives were driven on.
fn driven<'i>(individuals: impl IntoIterator<Item = &'i Individual>) -> u64 {
    individuals
        .into_iter()
        .map(|i| u64::from(i.objectives.runs_driven))
        .sum()
}

/// The best individual of the populations (the earlier one on ties).
fn best_of(islands: &[Vec<Individual>]) -> Option<&Individual> {
    islands.iter().flatten().reduce(|a, b| {
        if b.objectives.beats(&a.objectives) {
            b
        } else {
            a
        }
    })
}
