//! `fuzzy_irl._native`: the library's controller, perception, sonar and
//! maps for Python (PyO3). Nothing here computes what the library
//! computes: each call goes to the same code the simulator runs, and each
//! error carries the message the command line prints.

use std::path::PathBuf;

use pyo3::exceptions::{PyFileNotFoundError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

use fuzzy_irl::controller::FuzzyController;
use fuzzy_irl::fuzzy::Conjunction;
use fuzzy_irl::problem::{Role, Variable};
use fuzzy_irl::rules_file::RulesFile;
use fuzzy_irl::sim::geometry::{Segment, Vec2};
use fuzzy_irl::sim::perception::Perceiver;
use fuzzy_irl::sim::robot::RobotState;
use fuzzy_irl::sim::sonar::SonarRing;
use fuzzy_irl::sim::{Controller as _, Environment, Perception, SimulatorConfig, SonarConfig};

mod checks;
mod env;
mod run;

use checks::{finite, readings_of};

/// A variable as Python sees it: a dict with `name`, `role`, `unit`,
/// `lower`, `upper`, `precision`.
fn variable_dict<'py>(py: Python<'py>, v: &Variable) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("name", &v.name)?;
    d.set_item(
        "role",
        match v.role {
            Role::Input => "input",
            Role::Output => "output",
        },
    )?;
    d.set_item("unit", &v.unit)?;
    d.set_item("lower", v.lower)?;
    d.set_item("upper", v.upper)?;
    d.set_item("precision", v.precision)?;
    Ok(d)
}

/// Variables as a list of [`variable_dict`]s.
fn variable_list<'py>(py: Python<'py>, vars: &[Variable]) -> PyResult<Bound<'py, PyList>> {
    let dicts: Vec<_> = vars
        .iter()
        .map(|v| variable_dict(py, v))
        .collect::<PyResult<_>>()?;
    PyList::new(py, dicts)
}

/// A learned rule base with the perception it was learned for: the
/// project's controller, step for step the simulator's.
#[pyclass(module = "fuzzy_irl._native")]
pub struct Controller {
    file: RulesFile,
    controller: FuzzyController,
    perceiver: Perceiver,
    sim: SimulatorConfig,
    path: String,
    x: Vec<f64>,
}

impl Controller {
    /// The perception of `readings` (checked) at `velocity`.
    fn perception(&self, readings: &Bound<'_, PyAny>, velocity: f64) -> PyResult<Perception> {
        let readings = readings_of(readings, self.sim.sonar.count)?;
        let velocity = finite("velocity", velocity)?;
        Ok(self.perceiver.perceive(&readings, velocity))
    }

    /// Loads `path` (for the Gymnasium environment).
    pub(crate) fn load(path: &str) -> PyResult<Self> {
        let p = PathBuf::from(path);
        let file = RulesFile::load(&p).map_err(|e| {
            if p.exists() {
                PyValueError::new_err(e.to_string())
            } else {
                PyFileNotFoundError::new_err(e.to_string())
            }
        })?;
        let controller = FuzzyController::new(file.rule_base(Conjunction::Product)).ok_or_else(|| {
            PyValueError::new_err(format!(
                "{path}: expected rules whose inputs are perceived quantities and whose outputs are linear_acceleration and angular_velocity"
            ))
        })?;
        let sim = file.config.simulator.clone();
        let perceiver = Perceiver::new(&sim.perception, &sim.sonar, sim.body_radius_m());
        let n = controller.rule_base().inputs.len();
        Ok(Self {
            file,
            controller,
            perceiver,
            sim,
            path: path.to_string(),
            x: vec![0.0; n],
        })
    }

    /// The simulator's configuration the rules were learned with.
    pub(crate) fn simulator(&self) -> &SimulatorConfig {
        &self.sim
    }

    /// The configuration the rules were learned with.
    pub(crate) fn config(&self) -> &fuzzy_irl::config::Config {
        &self.file.config
    }
}

#[pymethods]
impl Controller {
    /// Reads a `rules.json` written by `fuzzy-irl learn` or `refine`.
    #[staticmethod]
    fn from_file(path: PathBuf) -> PyResult<Self> {
        Self::load(&path.display().to_string())
    }

    /// The file it was read from.
    #[getter]
    fn path(&self) -> &str {
        &self.path
    }

    /// The number of rules.
    #[getter]
    fn rule_count(&self) -> usize {
        self.controller.rule_base().rules.len()
    }

    /// The input variables, in order: dicts of `name`, `role`, `unit`,
    /// `lower`, `upper`, `precision`.
    #[getter]
    fn inputs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        variable_list(py, &self.controller.rule_base().inputs)
    }

    /// The output variables, in order (as `inputs`).
    #[getter]
    fn outputs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        variable_list(py, &self.controller.rule_base().outputs)
    }

    /// The sonar ring the rules were learned with.
    #[getter]
    fn sonar(&self) -> Sonar {
        Sonar::of(&self.sim)
    }

    /// The control period the rules were learned for, s.
    #[getter]
    fn control_period_s(&self) -> f64 {
        self.file.config.forward_model.control_period_s
    }

    /// The inputs the controller reads from `readings` (one range per
    /// sonar, in the ring's order, m from the transducer; `None` for no
    /// echo) at `velocity` (m/s): a dict of input name to value, in the
    /// inputs' units (orientation in tenths of a degree).
    fn perceive<'py>(
        &mut self,
        py: Python<'py>,
        readings: &Bound<'py, PyAny>,
        velocity: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let p = self.perception(readings, velocity)?;
        self.controller.reader().read(&p, &mut self.x);
        let d = PyDict::new(py);
        for (v, x) in self.controller.rule_base().inputs.iter().zip(&self.x) {
            d.set_item(&v.name, *x)?;
        }
        Ok(d)
    }

    /// The command for `readings` at `velocity`: `(linear_acceleration
    /// m/s², angular_velocity rad/s)`, the simulator's (0, 0 when no rule
    /// fires).
    fn act(&mut self, readings: &Bound<'_, PyAny>, velocity: f64) -> PyResult<(f64, f64)> {
        let p = self.perception(readings, velocity)?;
        let c = self.controller.command(&p);
        Ok((c.accel_m_s2, c.omega_rad_s))
    }

    /// The rule base on one row of inputs (a dict by name, or a sequence
    /// in the inputs' order), as `fuzzy-irl eval` computes it: a dict of
    /// each output and `fired` (outputs 0 when no rule fires).
    fn evaluate<'py>(
        &self,
        py: Python<'py>,
        inputs: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let rb = self.controller.rule_base();
        let x = checks::row_of(inputs, &rb.inputs)?;
        let mut y = vec![0.0; rb.outputs.len()];
        let fired = rb.infer(&x, &mut y);
        let d = PyDict::new(py);
        for (v, y) in rb.outputs.iter().zip(&y) {
            d.set_item(&v.name, if fired { *y } else { 0.0 })?;
        }
        d.set_item("fired", fired)?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        let names: Vec<&str> = self
            .controller
            .rule_base()
            .inputs
            .iter()
            .map(|v| v.name.as_str())
            .collect();
        format!(
            "Controller({:?}: {} rules, inputs {})",
            self.path,
            self.rule_count(),
            names.join(", ")
        )
    }
}

/// The sonar ring: its geometry, from the configuration the rules were
/// learned with (or the default), and its readings in a map.
#[pyclass(module = "fuzzy_irl._native")]
#[derive(Clone)]
pub struct Sonar {
    config: SonarConfig,
    body_radius_m: f64,
}

impl Sonar {
    fn of(sim: &SimulatorConfig) -> Self {
        Self {
            config: sim.sonar.clone(),
            body_radius_m: sim.body_radius_m(),
        }
    }
}

#[pymethods]
impl Sonar {
    /// The default ring (the Nomad 200's 16 sonars), or a rules file's.
    #[new]
    #[pyo3(signature = (rules=None))]
    fn new(rules: Option<PathBuf>) -> PyResult<Self> {
        match rules {
            None => Ok(Self::of(&SimulatorConfig::default())),
            Some(p) => Ok(Self::of(
                Controller::load(&p.display().to_string())?.simulator(),
            )),
        }
    }

    /// Number of sensors.
    #[getter]
    fn count(&self) -> usize {
        self.config.count
    }

    /// Each sensor's axis, rad counter-clockwise from the heading (sensor
    /// 0 ahead, then counter-clockwise), in the order `readings` take.
    #[getter]
    fn angles_rad(&self) -> Vec<f64> {
        (0..self.config.count)
            .map(|k| self.config.sensor_angle_rad(k))
            .collect()
    }

    /// Where the sensors sit: on the body's edge, this far from the
    /// centre, m. Ranges are from there.
    #[getter]
    fn mount_radius_m(&self) -> f64 {
        self.body_radius_m
    }

    /// Each sensor's cone, full width, rad.
    #[getter]
    fn beam_width_rad(&self) -> f64 {
        self.config.beam_width_deg.to_radians()
    }

    /// Rays cast per cone (the nearest echo of them is the reading).
    #[getter]
    fn rays_per_beam(&self) -> usize {
        self.config.rays_per_beam
    }

    /// The shortest range a sensor reports, m (nearer echoes read this).
    #[getter]
    fn min_range_m(&self) -> f64 {
        self.config.min_range_m
    }

    /// The longest range, m (farther: no echo, `None`).
    #[getter]
    fn max_range_m(&self) -> f64 {
        self.config.max_range_m
    }

    /// The standard deviation of the Gaussian noise on a range, m.
    #[getter]
    fn noise_sd_m(&self) -> f64 {
        self.config.noise_sd_m
    }

    /// The ring's readings at `pose` `(x_m, y_m, heading_rad)` among
    /// `walls` (a `Map`, or a sequence of segments `((x1, y1), (x2,
    /// y2))`): one range per sensor, `None` for no echo. Noise-free unless
    /// `noise_seed` is given (then the simulator's noise, from that seed).
    #[pyo3(signature = (walls, pose, noise_seed=None))]
    fn readings(
        &self,
        walls: &Bound<'_, PyAny>,
        pose: (f64, f64, f64),
        noise_seed: Option<u64>,
    ) -> PyResult<Vec<Option<f64>>> {
        let segments = checks::segments_of(walls)?;
        let (x, y, heading) = pose;
        let robot = RobotState {
            position: Vec2::new(finite("pose[0]", x)?, finite("pose[1]", y)?),
            heading_rad: finite("pose[2]", heading)?,
            velocity_m_s: 0.0,
        };
        let mut config = self.config.clone();
        if noise_seed.is_none() {
            config.noise_sd_m = 0.0;
        }
        let ring = SonarRing::new(&config, self.body_radius_m);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(noise_seed.unwrap_or(0));
        let mut out = Vec::with_capacity(config.count);
        ring.read(&segments, &robot, &mut rng, &mut out);
        Ok(out)
    }

    fn __repr__(&self) -> String {
        format!(
            "Sonar({} sensors, mount radius {} m, cone {}°, range {}–{} m)",
            self.config.count,
            self.body_radius_m,
            self.config.beam_width_deg,
            self.config.min_range_m,
            self.config.max_range_m
        )
    }
}

/// A map: its walls, start and time limit.
#[pyclass(module = "fuzzy_irl._native")]
#[derive(Clone)]
pub struct Map {
    pub(crate) env: Environment,
}

#[pymethods]
impl Map {
    /// Its name.
    #[getter]
    fn name(&self) -> &str {
        &self.env.name
    }

    /// A run's time limit, s.
    #[getter]
    fn max_time_s(&self) -> f64 {
        self.env.max_time_s
    }

    /// The start pose `(x_m, y_m, heading_rad)`.
    #[getter]
    fn start(&self) -> (f64, f64, f64) {
        let s = &self.env.start;
        (s.x_m, s.y_m, s.heading_deg.to_radians())
    }

    /// The walls as segments `((x1, y1), (x2, y2))`, m.
    #[getter]
    fn walls(&self) -> Vec<((f64, f64), (f64, f64))> {
        self.env
            .segments()
            .iter()
            .map(|s: &Segment| ((s.a.x, s.a.y), (s.b.x, s.b.y)))
            .collect()
    }

    fn __repr__(&self) -> String {
        format!(
            "Map({:?}: {} wall segments, {} s)",
            self.env.name,
            self.env.segments().len(),
            self.env.max_time_s
        )
    }
}

/// A map: `a`, `b` or `c` (the shipped ones), `SUITE:K` (map K, from 0, of
/// a suite such as `evaluation`), or a map file (TOML).
#[pyfunction]
fn load_map(name_or_path: &str) -> PyResult<Map> {
    env::load_map(name_or_path, SimulatorConfig::default().body_radius_m()).map(|env| Map { env })
}

/// The compiled part of the `fuzzy_irl` package.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Controller>()?;
    m.add_class::<Sonar>()?;
    m.add_class::<Map>()?;
    m.add_class::<run::Run>()?;
    m.add_function(wrap_pyfunction!(load_map, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
