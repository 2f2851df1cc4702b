//! A worker's tasks ([`TasksMsg`]): the rule bases of a refinement driven
//! on this process's threads, or a study's points learned and driven one
//! at a time; each answer kept for the batch, so a share the coordinator
//! sends again (it took a message for lost) is answered from what was
//! done, not done twice.

use std::collections::HashMap;
use std::sync::Arc;

use super::*;
use crate::problem::Problem;
use crate::refine::RefineJob;
use crate::study::{PointKey, StudyJob};
use crate::survey::MeasureJob;
use crate::transport::messages::Task;

/// The job a worker got ready for.
pub(super) enum Prepared {
    /// A refinement: its suite and rules.
    Refine(Box<RefineJob>),
    /// A study, with the problem its points share (`None` with
    /// `[examples]`: each point measures its own table).
    Study(Box<StudyJob>, Option<Arc<dyn Problem + Send + Sync>>),
    /// A measured table's look-aheads: the configuration, the suite's
    /// maps (and the round's rules when they are followed), checked.
    Measure(Box<MeasureJob>),
}

impl std::fmt::Debug for Prepared {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Refine(_) => f.write_str("Prepared::Refine"),
            Self::Study(..) => f.write_str("Prepared::Study"),
            Self::Measure(_) => f.write_str("Prepared::Measure"),
        }
    }
}

impl Prepared {
    /// A study checked: its configuration valid, its problem built.
    pub(super) fn study(job: Box<StudyJob>) -> Result<Self, RemoteError> {
        job.config
            .validate("<coordinator>")
            .map_err(|e| RemoteError::Setup(e.to_string()))?;
        if job.envs.len() != job.routes.len() || job.envs.is_empty() {
            return Err(RemoteError::Setup(
                "a study needs environments, each with its route".into(),
            ));
        }
        if job.config.examples.is_some() == job.examples_maps.is_empty() {
            return Err(RemoteError::Setup(
                "a measured study ([examples]) needs its suite's maps, and only it may carry them"
                    .into(),
            ));
        }
        let problem = match job.config.examples {
            Some(_) => None,
            None => Some(Arc::new(job.config.problem()) as Arc<dyn Problem + Send + Sync>),
        };
        Ok(Self::Study(job, problem))
    }
}

/// The answers a worker sent in one batch, by index.
#[derive(Debug, Default)]
pub(super) struct Answered {
    batch: u64,
    workload: u64,
    answers: HashMap<u32, Answer>,
}

impl<L: WorkerLink> Worker<'_, L> {
    /// Does the tasks of `m` and sends their answers; `Some` ends the
    /// worker (told to stop, or its coordinator gone, mid-point).
    pub(super) fn do_tasks(&mut self, m: &TasksMsg) -> Result<Option<WorkerExit>, RemoteError> {
        let who = self.who.clone();
        if (self.answered.batch, self.answered.workload) != (m.batch, m.workload) {
            self.answered = Answered {
                batch: m.batch,
                workload: m.workload,
                answers: HashMap::new(),
            };
        }
        let job = self.job.take();
        let result = match &job {
            None => Err(RemoteError::Setup("no job was prepared".into())),
            Some((digest, _)) if *digest != m.workload => {
                Err(RemoteError::Setup("they belong to another job".into()))
            }
            Some((_, prepared)) => self.answers(prepared, m),
        };
        self.job = job;
        match result {
            Ok(answers) => {
                self.link.send(
                    Channel::Result,
                    &WorkerMsg::Answers(AnswersMsg {
                        worker: self.index,
                        batch: m.batch,
                        answers,
                    }),
                )?;
                // The same tasks sent again while these were done (the
                // coordinator took a message for lost) are answered by
                // what was just sent.
                self.inbox
                    .retain(|x| !matches!(x, CoordMsg::Tasks(t) if t == m));
                Ok(None)
            }
            Err(RemoteError::CoordinatorGone) => Ok(Some(WorkerExit::CoordinatorGone)),
            Err(RemoteError::Superseded) => Ok(self.inbox_ends()),
            Err(RemoteError::Interrupted) => Err(RemoteError::Interrupted),
            Err(e) => {
                crate::fault::crash_if_worker_drops();
                crate::say!("{who}: dropped the tasks of batch {}: {e}", m.batch);
                Ok(None)
            }
        }
    }

    /// The answers to `m`'s tasks: those given before from what was
    /// done, the others done now.
    fn answers(
        &mut self,
        prepared: &Prepared,
        m: &TasksMsg,
    ) -> Result<Vec<(u32, Answer)>, RemoteError> {
        let todo: Vec<&(u32, Task)> = m
            .tasks
            .iter()
            .filter(|(i, _)| !self.answered.answers.contains_key(i))
            .collect();
        let fresh: Vec<(u32, Answer)> = match prepared {
            Prepared::Refine(job) => drive(job, &todo)?,
            Prepared::Measure(job) => {
                crate::fault::stall_if_named("worker-mid-lookahead", Some(self.index));
                look_ahead(job, &todo)?
            }
            Prepared::Study(job, problem) => {
                let mut out = Vec::new();
                for (i, t) in &todo {
                    let Task::Point(k) = t else {
                        return Err(RemoteError::Setup("a rule base for a study".into()));
                    };
                    let answer = match self.point(job, problem.as_ref(), *k) {
                        Ok(outcome) => Answer::Point(Box::new(outcome)),
                        // The point's own failure: said to the coordinator,
                        // which ends the study with it (sent again, it
                        // would fail the same way).
                        Err(RemoteError::Setup(why)) => {
                            crate::say!(
                                "{}: point δ {} seed {} failed: {why}",
                                self.who,
                                k.delta,
                                k.seed
                            );
                            Answer::Failed(format!("δ {} seed {}: {why}", k.delta, k.seed))
                        }
                        Err(e) => return Err(e),
                    };
                    out.push((*i, answer));
                }
                out
            }
        };
        self.answered.answers.extend(fresh);
        Ok(m.tasks
            .iter()
            .filter_map(|(i, _)| self.answered.answers.get(i).map(|a| (*i, a.clone())))
            .collect())
    }

    /// Learns and drives point `k` of `job`. Between rounds, it looks
    /// whether the coordinator is gone or has told this worker to stop
    /// (or dismissed it): then the point is abandoned.
    fn point(
        &mut self,
        job: &StudyJob,
        problem: Option<&Arc<dyn Problem + Send + Sync>>,
        k: PointKey,
    ) -> Result<crate::study::PointOutcome, RemoteError> {
        let setup = |e: String| RemoteError::Setup(e);
        let problem = match problem {
            Some(p) => p.clone(),
            None => {
                let config = job.point_config(k).map_err(|e| setup(e.to_string()))?;
                // Only warnings, as a point's table in the study's own
                // process.
                let who = self.who.clone();
                let (table, _) = crate::survey::cache::load_or_build(
                    &config,
                    &job.examples_maps,
                    job.table_cache.as_deref(),
                    |line| {
                        if line.starts_with("warning") {
                            crate::say!("{who}: {line}");
                        }
                    },
                )
                .map_err(|e| setup(format!("the point's measured table: {e}")))?;
                config
                    .problem_with(Some(Arc::new(table)))
                    .map_err(|e| setup(format!("the measured table: {e}")))?
            }
        };
        let mut ended: Option<RemoteError> = None;
        let outcome = job.run_point(k, problem, || {
            crate::fault::stall_if_named("worker-mid-point", Some(self.index));
            if self.watch.gone(self.link) {
                ended = Some(RemoteError::CoordinatorGone);
            } else if crate::interrupt::requested() {
                ended = Some(RemoteError::Interrupted);
            } else {
                match self.link.drain::<CoordMsg>(Channel::Coord, &self.who) {
                    Ok(fresh) => self.inbox.extend(fresh),
                    Err(e) => ended = Some(e),
                }
                if ended.is_none() && self.inbox_ends().is_some() {
                    ended = Some(RemoteError::Superseded);
                }
            }
            match &ended {
                Some(e) => Err(e.to_string()),
                None => Ok(()),
            }
        });
        match (outcome, ended) {
            (_, Some(e)) => Err(e),
            (Ok(o), None) => Ok(o),
            (Err(e), None) => Err(setup(e.to_string())),
        }
    }

    /// How this worker ends if its inbox holds a stop or its dismissal.
    fn inbox_ends(&self) -> Option<WorkerExit> {
        self.inbox.iter().find_map(|m| match m {
            CoordMsg::Stop => Some(WorkerExit::Stopped),
            CoordMsg::Dismiss { worker, secret } if *worker == self.index && *secret == self.secret => {
                crate::say!(
                    "{}: dismissed: the coordinator took this worker for dead (stopped or silent too long) and gave its work to others",
                    self.who
                );
                Some(WorkerExit::Dismissed)
            }
            _ => None,
        })
    }
}

/// Drives the rule bases among `todo` on the prepared refinement, as many
/// at once as this process has threads.
fn drive(job: &RefineJob, todo: &[&(u32, Task)]) -> Result<Vec<(u32, Answer)>, RemoteError> {
    use rayon::prelude::*;
    let refiner = job
        .refiner("<coordinator's rules>")
        .map_err(|e| RemoteError::Setup(e.to_string()))?;
    let mut genomes = Vec::with_capacity(todo.len());
    for (i, t) in todo {
        match t {
            Task::Drive(c) if refiner.accepts(&c.genome) => genomes.push((*i, c)),
            Task::Drive(_) => {
                return Err(RemoteError::Setup(format!(
                    "genome {i} does not fit the refinement"
                )));
            }
            _ => return Err(RemoteError::Setup("another task for a refinement".into())),
        }
    }
    Ok(genomes
        .par_iter()
        .map(|(i, c)| (*i, Answer::Objectives(refiner.evaluate_candidate(c))))
        .collect())
}

/// Drives the look-aheads among `todo` on the prepared table's build, on
/// this process's threads.
fn look_ahead(job: &MeasureJob, todo: &[&(u32, Task)]) -> Result<Vec<(u32, Answer)>, RemoteError> {
    let mut starts = Vec::with_capacity(todo.len());
    for (_, t) in todo {
        let Task::Lookahead(s) = t else {
            return Err(RemoteError::Setup("another task for a look-ahead".into()));
        };
        starts.push(*s);
    }
    let scores = job
        .score(&starts)
        .map_err(|e| RemoteError::Setup(e.to_string()))?;
    Ok(todo
        .iter()
        .zip(scores)
        .map(|((i, _), s)| (*i, Answer::Scores(s)))
        .collect())
}
