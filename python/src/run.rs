//! `Run`: one run of the simulator stepped from Python (the Gymnasium
//! environment's engine): the library's `sim::episode::Stepper`, so a run
//! driven by a controller's commands is that controller's
//! `fuzzy-irl simulate` run, step for step.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use fuzzy_irl::config::Config;
use fuzzy_irl::problem::wall_following::{Prediction, WallFollowing};
use fuzzy_irl::problem::{Role, Variable};
use fuzzy_irl::sim::batch::run_seed;
use fuzzy_irl::sim::episode::Stepper;
use fuzzy_irl::sim::route::Route;
use fuzzy_irl::sim::{Command, Environment};

use crate::checks::finite;

/// One run in a map: reset, then step with commands until it is over.
#[pyclass(module = "fuzzy_irl._native")]
pub struct Run {
    config: Config,
    problem: WallFollowing,
    env: Environment,
    route: Option<Route>,
    noise_seed: u64,
    run: usize,
    stepper: Stepper,
    /// The two outputs' universes: linear acceleration, angular velocity.
    bounds: [(f64, f64); 2],
}

impl Run {
    fn stepper(&self) -> Stepper {
        let setup = self.config.batch_setup();
        let setup = setup.run_setup(&self.env, self.route.as_ref());
        Stepper::new(setup, run_seed(self.noise_seed, &self.env.name, self.run))
    }

    /// The sensed readings and velocity, and the perception's inputs as a
    /// dict (every quantity the perception computes).
    fn observe<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let p = self.stepper.sense();
        let d = PyDict::new(py);
        d.set_item("readings", self.stepper.readings().to_vec())?;
        d.set_item("velocity", self.stepper.robot().velocity_m_s)?;
        let perceived = PyDict::new(py);
        perceived.set_item("RD", p.rd_m)?;
        perceived.set_item("LD", p.ld_m)?;
        perceived.set_item("FD", p.fd_m)?;
        perceived.set_item("orientation", p.orientation_tenths_deg)?;
        perceived.set_item("LV", p.lv_m_s)?;
        d.set_item("perceived", perceived)?;
        Ok(d)
    }
}

fn output_bounds(variables: &[Variable]) -> PyResult<[(f64, f64); 2]> {
    let find = |name: &str| {
        variables
            .iter()
            .find(|v| v.role == Role::Output && v.name == name)
            .map(|v| (v.lower, v.upper))
            .ok_or_else(|| PyValueError::new_err(format!("the configuration has no output {name}")))
    };
    Ok([find("linear_acceleration")?, find("angular_velocity")?])
}

#[pymethods]
impl Run {
    /// A run in `map` (as `load_map` reads it) with the robot, sonar, SF
    /// and control period of `rules`' configuration (or the embedded
    /// default), its sonar noise that of run `run` of `fuzzy-irl simulate
    /// --seed noise_seed`.
    #[new]
    #[pyo3(signature = (map, noise_seed=1, run=0, rules=None))]
    fn new(map: &str, noise_seed: u64, run: usize, rules: Option<&str>) -> PyResult<Self> {
        let config = match rules {
            Some(path) => crate::Controller::load(path)?.config().clone(),
            None => Config::embedded_default().map_err(|e| PyValueError::new_err(e.to_string()))?,
        };
        let env = crate::env::load_map(map, config.simulator.body_radius_m())?;
        // As `fuzzy-irl simulate` judges it: round its route if it has one.
        let route = fuzzy_irl::maps::route_of(&env, &config.simulator).ok();
        let bounds = output_bounds(&config.variables)?;
        let problem = config.problem();
        let stepper = Stepper::new(
            config.batch_setup().run_setup(&env, route.as_ref()),
            run_seed(noise_seed, &env.name, run),
        );
        Ok(Self {
            stepper,
            config,
            problem,
            env,
            route,
            noise_seed,
            run,
            bounds,
        })
    }

    /// Starts the run again (the same noise) and senses: a dict of
    /// `readings` (None: no echo), `velocity` and `perceived`.
    fn reset<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        self.stepper = self.stepper();
        self.observe(py)
    }

    /// Applies the command for one control period; a dict of `reward`
    /// (SF of the step, eqs. 9–12, against its reference), `terminated`
    /// (a collision or a completed lap), `truncated` (out of time),
    /// `collided`, `completed`, `rd_m`, `ld_m`, `reference_m`,
    /// `rd_error_m`, and the next observation (as `reset`'s).
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        linear_acceleration: f64,
        angular_velocity: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        if self.stepper.over() {
            return Err(PyValueError::new_err(
                "step: the run is over; reset it first",
            ));
        }
        let [(a_lo, a_hi), (w_lo, w_hi)] = self.bounds;
        let a = finite("linear_acceleration", linear_acceleration)?;
        let w = finite("angular_velocity", angular_velocity)?;
        if !(a_lo..=a_hi).contains(&a) || !(w_lo..=w_hi).contains(&w) {
            return Err(PyValueError::new_err(format!(
                "action: expected linear_acceleration in [{a_lo}, {a_hi}] m/s² and angular_velocity in [{w_lo}, {w_hi}] rad/s (the outputs' universes), got ({a}, {w})"
            )));
        }
        let outcome = self.stepper.apply(&Command {
            accel_m_s2: a,
            omega_rad_s: w,
            fallback: false,
        });
        let s = outcome.sides;
        let cap = self.config.batch_setup().rd_cap_m;
        let (_, target_velocity_m_s) = self.problem.targets(s.rd_m + s.ld_m, s.ld_m < cap);
        let reward = self.problem.score_prediction(&Prediction {
            rd_m: s.rd_m,
            velocity_m_s: self.stepper.robot().velocity_m_s,
            orientation_tenths_deg: s.orientation_rad.to_degrees() * 10.0,
            collided: self.stepper.collided(),
            reference_m: outcome.reference_m,
            target_velocity_m_s,
        });
        // The readings where the step ended (a run that is over senses
        // once more: its metrics and path do not depend on it).
        let d = self.observe(py)?;
        d.set_item("reward", reward)?;
        d.set_item(
            "terminated",
            self.stepper.collided() || self.stepper.completed(),
        )?;
        d.set_item("truncated", self.stepper.timed_out())?;
        d.set_item("collided", self.stepper.collided())?;
        d.set_item("completed", self.stepper.completed())?;
        d.set_item("rd_m", s.rd_m)?;
        d.set_item("ld_m", s.ld_m)?;
        d.set_item("reference_m", outcome.reference_m)?;
        d.set_item("rd_error_m", (s.rd_m - outcome.reference_m).abs())?;
        Ok(d)
    }

    /// The run's metrics so far, as `metrics.json` has a run's.
    fn metrics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let m = self.stepper.metrics(self.run);
        let d = PyDict::new(py);
        d.set_item("env", &m.env)?;
        d.set_item("run", m.run)?;
        d.set_item("completed", m.completed)?;
        d.set_item("collisions", m.collisions)?;
        d.set_item("time_s", m.time_s)?;
        d.set_item("avg_rd_cm", m.avg_rd_cm)?;
        d.set_item("rd_error_cm", m.rd_error_cm)?;
        d.set_item("avg_velocity_cm_s", m.avg_velocity_cm_s)?;
        d.set_item("avg_velocity_change_cm_s", m.avg_velocity_change_cm_s)?;
        d.set_item("steps", m.steps)?;
        d.set_item("route_share", m.route_share)?;
        Ok(d)
    }

    /// The robot's true pose `(x_m, y_m, heading_rad)`.
    #[getter]
    fn pose(&self) -> (f64, f64, f64) {
        let r = self.stepper.robot();
        (r.position.x, r.position.y, r.heading_rad)
    }

    /// Whether the run is over.
    #[getter]
    fn over(&self) -> bool {
        self.stepper.over()
    }

    /// Control steps done.
    #[getter]
    fn steps(&self) -> usize {
        self.stepper.steps()
    }

    /// The control period, s.
    #[getter]
    fn control_period_s(&self) -> f64 {
        self.config.forward_model.control_period_s
    }

    /// The velocity limit, m/s.
    #[getter]
    fn max_velocity_m_s(&self) -> f64 {
        self.config.wall_following.max_velocity_m_s
    }

    /// The outputs' universes: `((a_lo, a_hi), (w_lo, w_hi))`.
    #[getter]
    fn action_bounds(&self) -> ((f64, f64), (f64, f64)) {
        (self.bounds[0], self.bounds[1])
    }

    /// The sonar's number of sensors and longest range, m.
    #[getter]
    fn sonar_shape(&self) -> (usize, f64) {
        (
            self.config.simulator.sonar.count,
            self.config.simulator.sonar.max_range_m,
        )
    }

    /// The map's name and time limit, s.
    #[getter]
    fn map_name(&self) -> &str {
        &self.env.name
    }

    /// The path so far, one point per control step (the start first), m.
    fn path(&self) -> Vec<(f64, f64)> {
        self.stepper.path().iter().map(|p| (p.x, p.y)).collect()
    }
}
