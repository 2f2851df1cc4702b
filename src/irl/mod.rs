//! The Iterative Rule Learning loop (paper, section 3, steps 1–4): each
//! round the islands evolve a rule, the coordinator commits the best one,
//! penalises it by marking the examples it covers, and repeats until every
//! example is covered.
//!
//! Termination: every round commits a rule covering at least one
//! uncovered example. The islands' best normally does (elitism keeps the
//! initial one-example rules, which are valid because an example always
//! accepts its best action); if it does not (e.g. `elitism = 0`), the
//! coordinator commits the rule made from the first uncovered example and
//! its best action. So a run ends after at most one round per example.

pub mod checkpoint;
pub mod remote;
pub mod report;
pub mod rounds;
pub mod run;

use serde::{Deserialize, Serialize};

use crate::coverage::CoverageMask;
use crate::fitness::Evaluator;
use crate::genome::ScoredRule;
use crate::irl::rounds::{RoundStart, Transport, TransportError};

/// Errors of the learning loop.
#[derive(Debug, thiserror::Error)]
pub enum IrlError {
    /// The transport failed.
    #[error(transparent)]
    Transport(#[from] TransportError),
    /// Saved state does not belong to this problem.
    #[error("state does not match the problem: {0}")]
    Mismatch(String),
    /// The commit observer (e.g. the checkpoint writer) failed.
    #[error("{0}")]
    Observer(String),
    /// An invariant of the algorithm did not hold (a bug, reported rather
    /// than applied): nothing was committed.
    #[error("internal error: {0}")]
    Invariant(String),
}

/// Everything the coordinator holds between rounds: enough to resume.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LearnState {
    /// The next round's number.
    pub round: u32,
    /// Examples covered by the committed rules.
    pub covered: CoverageMask,
    /// Committed rules in order; `ff` is the number of examples each newly
    /// covered when committed.
    pub rules: Vec<ScoredRule>,
    /// Rule evaluations spent so far, over all islands.
    pub rule_evaluations: u64,
}

impl LearnState {
    /// The state before the first round.
    pub fn new(n_examples: usize) -> Self {
        Self {
            round: 0,
            covered: CoverageMask::new(n_examples),
            rules: Vec::new(),
            rule_evaluations: 0,
        }
    }
}

/// Why a run stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Stop {
    /// Every example is covered: the rule base is a solution.
    Complete,
    /// The rule limit was reached first.
    MaxRules,
}

/// The coordinator of one learning run.
#[derive(Debug)]
pub struct Learner<'a, T> {
    eval: &'a Evaluator,
    transport: T,
    state: LearnState,
    max_rules: Option<usize>,
}

impl<'a, T: Transport> Learner<'a, T> {
    /// A fresh run.
    pub fn new(eval: &'a Evaluator, transport: T) -> Self {
        let state = LearnState::new(eval.examples().len());
        Self {
            eval,
            transport,
            state,
            max_rules: None,
        }
    }

    /// Continues from saved state; fails if it does not fit the problem.
    pub fn resume(eval: &'a Evaluator, transport: T, state: LearnState) -> Result<Self, IrlError> {
        if state.covered.len() != eval.examples().len() {
            return Err(IrlError::Mismatch(format!(
                "state.covered: the saved mask has {} examples, the problem {}",
                state.covered.len(),
                eval.examples().len()
            )));
        }
        if let Some(bad) = state
            .rules
            .iter()
            .find(|r| !eval.layout().is_valid(&r.genes))
        {
            return Err(IrlError::Mismatch(format!(
                "state.rules: a saved rule's genome {:?} does not fit the problem's grid",
                bad.genes
            )));
        }
        Ok(Self {
            eval,
            transport,
            state,
            max_rules: None,
        })
    }

    /// Stop after `n` committed rules (counting resumed ones).
    #[must_use]
    pub fn max_rules(mut self, n: Option<usize>) -> Self {
        self.max_rules = n;
        self
    }

    /// The current state.
    pub fn state(&self) -> &LearnState {
        &self.state
    }

    /// Whether the run is over, and why.
    pub fn stopped(&self) -> Option<Stop> {
        if self.state.covered.is_complete() {
            Some(Stop::Complete)
        } else if self.max_rules.is_some_and(|m| self.state.rules.len() >= m) {
            Some(Stop::MaxRules)
        } else {
            None
        }
    }

    /// Runs one round and commits its rule.
    pub fn step(&mut self) -> Result<&ScoredRule, IrlError> {
        let start = RoundStart {
            round: self.state.round,
            covered: self.state.covered.clone(),
        };
        let results = self.transport.run_round(&start)?;
        let mut best: Option<&ScoredRule> = None;
        for r in &results {
            if r.round != start.round {
                return Err(TransportError::Protocol(format!(
                    "island {} answered round {} during round {}",
                    r.island, r.round, start.round
                ))
                .into());
            }
            self.state.rule_evaluations += r.evaluations;
            if self.eval.layout().is_valid(&r.best.genes) && best.is_none_or(|b| r.best.beats(b)) {
                best = Some(&r.best);
            }
        }
        let covered = &self.state.covered;
        let mut genes = best.map(|b| b.genes.clone());
        let mut fitness = genes.as_deref().map(|g| self.eval.fitness_on(covered, g));
        if !fitness.is_some_and(|f| f.valid && f.ff > 0) {
            let first = covered.first_uncovered().unwrap_or(0);
            let seed = self.eval.seed_genome(first);
            fitness = Some(self.eval.fitness_on(covered, &seed));
            genes = Some(seed);
        }
        let genes = genes.unwrap_or_default();
        self.state.rule_evaluations += 2;
        let asf = self.eval.asf(&genes);
        // The rule's FF is the number of examples it newly covers: checked
        // before anything is committed, in every build.
        let fired = self.eval.fired_examples(&genes);
        let newly = fired.iter().filter(|&&l| !covered.is_covered(l)).count() as u32;
        let ff = fitness.map(|f| f.ff);
        if ff != Some(newly) {
            return Err(IrlError::Invariant(format!(
                "round {}: the rule newly covers {newly} examples but its FF is {ff:?}",
                self.state.round
            )));
        }
        for l in fired {
            self.state.covered.cover(l);
        }
        let index = self.state.rules.len();
        self.state.rules.push(ScoredRule {
            genes,
            ff: newly,
            asf,
        });
        self.state.round += 1;
        Ok(&self.state.rules[index])
    }

    /// Runs rounds until every example is covered or the rule limit is
    /// reached, calling `on_commit` after each committed rule.
    pub fn run(
        &mut self,
        mut on_commit: impl FnMut(&LearnState) -> Result<(), String>,
    ) -> Result<Stop, IrlError> {
        loop {
            if let Some(stop) = self.stopped() {
                return Ok(stop);
            }
            self.step()?;
            on_commit(&self.state).map_err(IrlError::Observer)?;
        }
    }

    /// Ends the run, giving back the state.
    pub fn into_state(self) -> LearnState {
        self.state
    }

    /// Ends the run, giving back the state and the transport.
    pub fn into_parts(self) -> (LearnState, T) {
        (self.state, self.transport)
    }
}

#[cfg(test)]
mod tests;
