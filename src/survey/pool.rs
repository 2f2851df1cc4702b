//! Who drives a round's look-aheads ([`LookaheadPool`]): this process's
//! threads ([`OnThreads`]), or the workers of a run
//! (`RemoteTransport`'s pool, in the transport layer, over the same
//! [`score_starts`]). The look-aheads are most of a table's build (one
//! per kept visit, each driving every action of the output grid), and each
//! is a pure function of its map, its start and the round's controller, so
//! the table has the same bytes wherever they are driven.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::MeasuredError;
use super::lookahead::{Lookahead, Scratch};
use crate::config::{Config, Continuation};
use crate::controller::FuzzyController;
use crate::fuzzy::Conjunction;
use crate::rules_file::RulesFile;
use crate::sim::Environment;
use crate::sim::geometry::{Segment, Vec2};
use crate::sim::robot::RobotState;

/// Where one look-ahead starts: a map of the suite (its index) and a
/// visited true state.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LookaheadStart {
    /// The map, an index into the suite's maps.
    pub map: u32,
    /// The robot's centre, m.
    pub x_m: f64,
    /// The robot's centre, m.
    pub y_m: f64,
    /// Heading, rad.
    pub heading_rad: f64,
    /// Velocity, m/s.
    pub velocity_m_s: f64,
}

impl LookaheadStart {
    /// The start on map `map` from `robot`.
    pub fn new(map: u32, robot: &RobotState) -> Self {
        Self {
            map,
            x_m: robot.position.x,
            y_m: robot.position.y,
            heading_rad: robot.heading_rad,
            velocity_m_s: robot.velocity_m_s,
        }
    }

    /// The robot state it starts from.
    pub fn robot(&self) -> RobotState {
        RobotState {
            position: Vec2::new(self.x_m, self.y_m),
            heading_rad: self.heading_rad,
            velocity_m_s: self.velocity_m_s,
        }
    }
}

/// What a worker needs to drive look-aheads of a table's build: the
/// configuration, the suite's maps and, with `then = "controller"`, the
/// round's rule base.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MeasureJob {
    /// The configuration (with its `[examples]`).
    pub config: Config,
    /// The suite's maps, in the order [`LookaheadStart::map`] counts.
    pub maps: Vec<Environment>,
    /// The round's rule base, when the look-aheads follow it
    /// (`then = "controller"`); else `None`, one job for every round.
    pub controller: Option<RulesFile>,
}

impl MeasureJob {
    /// Checks what a worker was sent: the configuration valid and with
    /// `[examples]`, maps, and a controller exactly when one is followed.
    pub fn check(&self) -> Result<(), MeasuredError> {
        self.config
            .validate("<coordinator>")
            .map_err(|e| MeasuredError::Table(e.to_string()))?;
        let ex = self
            .config
            .examples
            .as_ref()
            .ok_or(MeasuredError::NotMeasured)?;
        if self.maps.is_empty() {
            return Err(MeasuredError::NoMaps(ex.from.clone()));
        }
        if follows_controller(&self.config) != self.controller.is_some() {
            return Err(MeasuredError::Table(
                "a controller goes with the look-aheads exactly when they follow it".into(),
            ));
        }
        Ok(())
    }

    /// The scores of every action from each of `starts`, on this
    /// process's threads ([`score_starts`]).
    pub fn score(&self, starts: &[LookaheadStart]) -> Result<Vec<Vec<f32>>, MeasuredError> {
        let controller = self.controller.as_ref().map(controller_of).transpose()?;
        score_starts(&self.config, &self.maps, controller.as_ref(), starts)
    }
}

/// Whether `config`'s look-aheads follow the round's controller after the
/// action's turn (`then = "controller"`).
pub fn follows_controller(config: &Config) -> bool {
    config
        .examples
        .as_ref()
        .is_some_and(|ex| ex.then == Continuation::Controller)
}

/// The controller a round's rules drive (the default conjunction, as
/// they were learned).
pub fn controller_of(rules: &RulesFile) -> Result<FuzzyController, MeasuredError> {
    FuzzyController::new(rules.rule_base(Conjunction::default())).ok_or(MeasuredError::NoController)
}

/// Who drives a round's look-aheads.
pub trait LookaheadPool {
    /// The scores of every action from each of `starts`, in order, as
    /// f32. `controller` is the round's rule base (as a file: a worker is
    /// sent it), which the look-aheads follow with `then = "controller"`.
    fn score(
        &mut self,
        controller: &RulesFile,
        starts: &[LookaheadStart],
    ) -> Result<Vec<Vec<f32>>, MeasuredError>;
}

/// A table's look-aheads on this process's threads.
#[derive(Debug, Clone, Copy)]
pub struct OnThreads<'a> {
    /// The configuration (with its `[examples]`).
    pub config: &'a Config,
    /// The suite's maps.
    pub maps: &'a [Environment],
}

impl LookaheadPool for OnThreads<'_> {
    fn score(
        &mut self,
        controller: &RulesFile,
        starts: &[LookaheadStart],
    ) -> Result<Vec<Vec<f32>>, MeasuredError> {
        let c = if follows_controller(self.config) {
            Some(controller_of(controller)?)
        } else {
            None
        };
        score_starts(self.config, self.maps, c.as_ref(), starts)
    }
}

/// Drives the look-aheads of `config`'s `[examples]` from each of
/// `starts` in `maps`, on every core, `controller` followed after the
/// action's turn when given: the scores of every action, as f32. The same
/// bytes whatever the thread count or the order of `starts`.
pub fn score_starts(
    config: &Config,
    maps: &[Environment],
    controller: Option<&FuzzyController>,
    starts: &[LookaheadStart],
) -> Result<Vec<Vec<f32>>, MeasuredError> {
    let ex = config.examples.as_ref().ok_or(MeasuredError::NotMeasured)?;
    if let Some(s) = starts.iter().find(|s| s.map as usize >= maps.len()) {
        return Err(MeasuredError::Table(format!(
            "a look-ahead on map {} of a suite of {}",
            s.map,
            maps.len()
        )));
    }
    let base = config.problem();
    let radius = config.simulator.body_radius_m();
    let rd_cap = config.batch_setup().rd_cap_m;
    let walls: Vec<Vec<Segment>> = maps.iter().map(Environment::segments).collect();
    let lookaheads: Vec<Lookahead<'_>> = walls
        .iter()
        .map(|w| {
            let mut l = Lookahead::new(&base, w, radius, rd_cap, ex.horizon_s, ex.score);
            l.brake = ex.then == Continuation::Brake;
            l
        })
        .collect();
    let n_actions = lookaheads.first().map_or(0, Lookahead::actions);
    Ok(starts
        .par_iter()
        .map_init(
            || {
                (
                    Scratch::default(),
                    vec![0.0; n_actions],
                    controller.cloned(),
                )
            },
            |(scratch, out, c), s| {
                lookaheads[s.map as usize].score_all(&s.robot(), scratch, c.as_mut(), out);
                out.iter().map(|&x| x as f32).collect()
            },
        )
        .collect())
}
