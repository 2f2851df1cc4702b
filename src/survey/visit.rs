//! Visits: a behaviour controller driven in a suite's maps, with
//! exploration on its actions, and every control step's perceived cell of
//! the example grid recorded with the true state.

use rand::RngExt;
use rand_xoshiro::Xoshiro256PlusPlus;
use rayon::prelude::*;

use crate::config::Config;
use crate::controller::FuzzyController;
use crate::problem::Variable;
use crate::seed;
use crate::sim::episode::run_episode_observed;
use crate::sim::inputs::InputReader;
use crate::sim::robot::RobotState;
use crate::sim::{Command, Controller, Environment, Perception};

/// A robot that stays within `STALL_RADIUS_M` of a point this long ends
/// its visit run, s: the rest of the run would visit the same cells.
const VISIT_STALL_S: f64 = 20.0;

/// One control step of a visit run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Visit {
    /// The example grid's cell of what the controller perceived
    /// (row-major over the inputs, the full grid's order).
    pub cell: u32,
    /// The seeded priority that decides which visits a full cell keeps
    /// (lowest first).
    pub priority: u64,
    /// The true state at that step, before the command.
    pub robot: RobotState,
}

/// Maps a perception to its cell of the example grid: the controller's
/// own inputs, read as it reads them ([`InputReader`]: RD capped at its
/// universe, DQ of eq. 8, orientation, LV), each at its nearest grid point.
#[derive(Debug, Clone)]
pub struct CellOf {
    inputs: Vec<Variable>,
    reader: InputReader,
    /// Row-major strides of the inputs' grid.
    strides: Vec<usize>,
    /// The input vector, reused.
    x: Vec<f64>,
}

impl CellOf {
    /// The map of `inputs` (the configuration's, in grid order), read by
    /// `reader` (the controller's, over the same inputs).
    pub fn new(inputs: Vec<Variable>, reader: InputReader) -> Self {
        let mut strides = vec![1usize; inputs.len()];
        for j in (0..inputs.len().saturating_sub(1)).rev() {
            strides[j] = strides[j + 1] * inputs[j + 1].steps();
        }
        Self {
            x: vec![0.0; inputs.len()],
            inputs,
            reader,
            strides,
        }
    }

    /// The cell of `p`.
    pub fn cell(&mut self, p: &Perception) -> u32 {
        self.reader.read(p, &mut self.x);
        self.x
            .iter()
            .zip(&self.inputs)
            .zip(&self.strides)
            .map(|((&x, v), &stride)| usize::from(v.nearest_index(x)) * stride)
            .sum::<usize>() as u32
    }
}

/// The behaviour controller of a visit run: the rule base's commands,
/// except that with probability `exploration` per step a uniformly drawn
/// action of the output grid takes over for `hold` steps.
struct Exploring<'a> {
    inner: FuzzyController,
    rng: Xoshiro256PlusPlus,
    exploration: f64,
    hold: u32,
    left: u32,
    command: Command,
    actions: &'a [(f64, f64)],
}

impl Controller for Exploring<'_> {
    fn command(&mut self, p: &Perception) -> Command {
        if self.left > 0 {
            self.left -= 1;
            return self.command;
        }
        // One draw per step whatever happens: the stream's use does not
        // depend on the controller's answers.
        let explore = self.rng.random::<f64>() < self.exploration;
        let pick = self.rng.random_range(0..self.actions.len().max(1));
        if explore && !self.actions.is_empty() {
            let (accel_m_s2, omega_rad_s) = self.actions[pick];
            self.command = Command {
                accel_m_s2,
                omega_rad_s,
                fallback: false,
            };
            self.left = self.hold.saturating_sub(1);
            return self.command;
        }
        self.inner.command(p)
    }
}

/// The streams of visit run `run` of `round` in the map named `map`.
fn streams(
    seed: u64,
    round: u32,
    map: &str,
    run: u32,
) -> (u64, Xoshiro256PlusPlus, Xoshiro256PlusPlus) {
    let key = |what: &str| format!("visit/{what}/{round}/{map}");
    let noise = seed::keyed_stream(seed, &key("noise"), run).random::<u64>();
    (
        noise,
        seed::keyed_stream(seed, &key("explore"), run),
        seed::keyed_stream(seed, &key("priority"), run),
    )
}

/// Drives `controller` (exploring) for `config.examples`' runs in each
/// map, in parallel; the visits come back per map, in run and step order.
/// Every stream is keyed by (the config's seed, `round`, the map's name,
/// the run), so a map's visits do not depend on the maps beside it.
pub fn visit_maps(
    config: &Config,
    envs: &[Environment],
    controller: &FuzzyController,
    round: u32,
) -> Vec<Vec<Visit>> {
    let Some(examples) = &config.examples else {
        return vec![Vec::new(); envs.len()];
    };
    let actions = super::lookahead::action_values(&config.outputs());
    let cells = CellOf::new(config.inputs(), controller.reader().clone());
    let mut setup = config.batch_setup();
    setup.stall_s = Some(VISIT_STALL_S);
    let runs = examples.runs_per_map;
    let jobs: Vec<(usize, u32)> = (0..envs.len())
        .flat_map(|e| (0..runs).map(move |r| (e, r)))
        .collect();
    let per_run: Vec<Vec<Visit>> = jobs
        .par_iter()
        .map(|&(e, run)| {
            let env = &envs[e];
            let (noise, explore, mut priority) = streams(config.seed, round, &env.name, run);
            let mut c = Exploring {
                inner: controller.clone(),
                rng: explore,
                exploration: examples.exploration,
                hold: examples.exploration_steps,
                left: 0,
                command: Command {
                    accel_m_s2: 0.0,
                    omega_rad_s: 0.0,
                    fallback: false,
                },
                actions: &actions,
            };
            let mut visits = Vec::new();
            let mut cells = cells.clone();
            run_episode_observed(
                setup.run_setup(env, None),
                &mut c,
                run as usize,
                noise,
                |robot, p| {
                    visits.push(Visit {
                        cell: cells.cell(p),
                        priority: priority.random::<u64>(),
                        robot: *robot,
                    });
                },
            );
            visits
        })
        .collect();
    let mut out = vec![Vec::new(); envs.len()];
    for (&(e, _), v) in jobs.iter().zip(per_run) {
        out[e].extend(v);
    }
    out
}
