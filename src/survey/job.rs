//! A round's look-aheads as a farmed job ([`crate::farm::Job`]): the
//! job is a [`MeasureJob`] (the configuration, the suite's maps and, when
//! they are followed, the round's rules), a task a [`LookaheadStart`],
//! its answer the scores of every action. The look-aheads are most of a
//! table's build (one per kept visit, each driving every action of the
//! output grid), and each is a pure function of its map, its start and
//! the round's controller, so the table has the same bytes wherever they
//! are driven.

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use super::MeasuredError;
use super::lookahead::{Lookahead, Scratch};
use crate::config::{Config, Continuation};
use crate::controller::FuzzyController;
use crate::farm::{CarryOn, Job, Shares};
use crate::fuzzy::Conjunction;
use crate::rules_file::RulesFile;
use crate::sim::Environment;
use crate::sim::geometry::Vec2;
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

/// What a round's look-aheads need, built from the job once per batch
/// (on a worker, once per share): each map's [`Lookahead`], and the
/// round's controller when they follow it.
#[derive(Debug)]
pub struct Lookaheads {
    per_map: Vec<Lookahead>,
    controller: Option<FuzzyController>,
}

impl Job for MeasureJob {
    const KIND: &'static str = "measure";
    const TASKS: &'static str = "look-aheads";
    type Task = LookaheadStart;
    /// The score of every action of the output grid, as f32.
    type Answer = Vec<f32>;
    type Ready<'a> = Lookaheads;
    /// A thread's buffers, its output row and its copy of the controller.
    type Scratch = (Scratch, Vec<f64>, Option<FuzzyController>);

    fn ready(&self) -> Result<Lookaheads, String> {
        self.check().map_err(|e| e.to_string())?;
        let ex = self
            .config
            .examples
            .as_ref()
            .ok_or_else(|| MeasuredError::NotMeasured.to_string())?;
        let controller = self
            .controller
            .as_ref()
            .map(controller_of)
            .transpose()
            .map_err(|e| e.to_string())?;
        let base = Arc::new(self.config.problem());
        let radius = self.config.simulator.body_radius_m();
        let rd_cap = self.config.batch_setup().rd_cap_m;
        let per_map = self
            .maps
            .iter()
            .map(|map| {
                let mut l = Lookahead::new(
                    base.clone(),
                    map.segments(),
                    radius,
                    rd_cap,
                    ex.horizon_s,
                    ex.score,
                );
                l.brake = ex.then == Continuation::Brake;
                l.front_half_cone_rad =
                    crate::sim::inputs::front_cone_half_rad(&self.config.simulator.sonar);
                l
            })
            .collect();
        Ok(Lookaheads {
            per_map,
            controller,
        })
    }

    fn scratch(ready: &Lookaheads) -> Self::Scratch {
        let n_actions = ready.per_map.first().map_or(0, Lookahead::actions);
        (
            Scratch::default(),
            vec![0.0; n_actions],
            ready.controller.clone(),
        )
    }

    fn run(
        &self,
        ready: &Lookaheads,
        (scratch, out, controller): &mut Self::Scratch,
        start: &LookaheadStart,
        carry_on: &CarryOn<'_>,
    ) -> Result<Vec<f32>, String> {
        carry_on()?;
        let Some(l) = ready.per_map.get(start.map as usize) else {
            return Err(format!(
                "a look-ahead on map {} of a suite of {}",
                start.map,
                ready.per_map.len()
            ));
        };
        l.score_all(&start.robot(), scratch, controller.as_mut(), out);
        Ok(out.iter().map(|&x| x as f32).collect())
    }

    /// A look-ahead takes milliseconds: shares of many, so that a worker
    /// is not mostly waiting for its next message (32 per thread keep an
    /// answer under 0.2 MB, 697 scores of 4 bytes each, at two threads).
    fn shares(&self) -> Shares {
        Shares::PerThread(32)
    }
}
