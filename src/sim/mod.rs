//! A Nomad 200-like robot with a 16-sonar ring in polygon worlds, where
//! controllers are driven and measured as in the paper's section 5
//! (Table 2, Fig. 4). Knows nothing of genetic algorithms: a controller is
//! anything that maps a [`Perception`] to a [`Command`].

pub mod batch;
pub mod environment;
pub mod episode;
pub mod geometry;
pub mod inputs;
pub mod perception;
pub mod robot;
pub mod route;
pub mod sonar;
pub mod svg;

use serde::{Deserialize, Serialize};

pub use environment::{EnvError, Environment};
pub use episode::{Episode, RunMetrics, run_episode};
pub use perception::{Perception, PerceptionConfig};
pub use sonar::SonarConfig;

/// The robot and its sensors (defaults: a Nomad 200). The control period
/// is the learner's `forward_model.control_period_s` and the velocity
/// limit `wall_following.max_velocity_m_s`, so the simulated robot is the
/// one the rules were learned for.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimulatorConfig {
    /// Diameter of the round body, m.
    pub body_diameter_m: f64,
    /// The sonar ring.
    pub sonar: SonarConfig,
    /// How readings become the controller's inputs.
    pub perception: PerceptionConfig,
    /// A run is completed when the robot returns within this distance of
    /// its start after having been farther than `leave_distance_m`, m.
    pub return_distance_m: f64,
    /// See `return_distance_m`, m.
    pub leave_distance_m: f64,
}

impl Default for SimulatorConfig {
    fn default() -> Self {
        Self {
            body_diameter_m: 0.53,
            sonar: SonarConfig::default(),
            perception: PerceptionConfig::default(),
            return_distance_m: 0.75,
            leave_distance_m: 3.0,
        }
    }
}

impl SimulatorConfig {
    /// Radius of the body, m.
    pub fn body_radius_m(&self) -> f64 {
        self.body_diameter_m / 2.0
    }

    /// Checks the values; returns the dotted field (below `simulator`) and
    /// what was expected.
    pub fn check(&self) -> Result<(), (String, String)> {
        if !(self.body_diameter_m.is_finite() && self.body_diameter_m > 0.0) {
            return Err((
                "body_diameter_m".into(),
                format!("a diameter > 0, got {}", self.body_diameter_m),
            ));
        }
        if !(self.return_distance_m > 0.0 && self.leave_distance_m > self.return_distance_m) {
            return Err((
                "leave_distance_m".into(),
                format!(
                    "0 < return_distance_m < leave_distance_m, got {} and {}",
                    self.return_distance_m, self.leave_distance_m
                ),
            ));
        }
        self.sonar
            .check()
            .map_err(|(f, e)| (format!("sonar.{f}"), e))?;
        self.perception
            .check(&self.sonar)
            .map_err(|(f, e)| (format!("perception.{f}"), e))?;
        Ok(())
    }
}

/// What a controller asks of the robot for one control period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command {
    /// Linear acceleration, m/s².
    pub accel_m_s2: f64,
    /// Angular velocity, rad/s (positive: counter-clockwise).
    pub omega_rad_s: f64,
    /// The controller had no rule for this input and used its fallback.
    pub fallback: bool,
}

/// Anything that drives the robot.
pub trait Controller {
    /// The command for the perceived situation.
    fn command(&mut self, p: &Perception) -> Command;
}
