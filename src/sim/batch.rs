//! Many runs over several environments, in parallel, and their summary
//! (mean and standard deviation per environment, as in Table 2).

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::sim::episode::{Episode, RunMetrics, RunSetup, run_episode};
use crate::sim::route::Route;
use crate::sim::{Controller, Environment, SimulatorConfig};
use rand::Rng;

/// Mean and standard deviation of one metric.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Stat {
    /// Mean.
    #[serde(deserialize_with = "crate::sim::episode::f64_or_nan")]
    pub mean: f64,
    /// Population standard deviation.
    #[serde(deserialize_with = "crate::sim::episode::f64_or_nan")]
    pub std: f64,
}

impl Stat {
    /// Of a list of values (0, 0 for none).
    pub fn of(values: &[f64]) -> Self {
        if values.is_empty() {
            return Self {
                mean: 0.0,
                std: 0.0,
            };
        }
        let n = values.len() as f64;
        let mean = values.iter().sum::<f64>() / n;
        let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
        Self {
            mean,
            std: var.sqrt(),
        }
    }
}

/// The runs of one environment, summarised.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EnvSummary {
    /// Environment name.
    pub env: String,
    /// Number of runs.
    pub runs: usize,
    /// Runs completed.
    pub completed_runs: usize,
    /// Runs ended by a collision.
    pub collisions: u32,
    /// Simulated time, s.
    pub time_s: Stat,
    /// Mean right distance, cm.
    pub avg_rd_cm: Stat,
    /// Mean |RD − ref| per step, cm (`RunMetrics::rd_error_cm`).
    #[serde(default)]
    pub rd_error_cm: Stat,
    /// Mean velocity, cm/s.
    pub avg_velocity_cm_s: Stat,
    /// Mean velocity change per control iteration, cm/s.
    pub avg_velocity_change_cm_s: Stat,
    /// Control iterations.
    pub steps: Stat,
    /// Iterations without a firing rule, summed over runs.
    pub no_rule_steps: usize,
    /// Share of the route's checkpoints passed, when the runs had a route.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub route_share: Option<Stat>,
}

/// Summarises the runs of `env`.
pub fn summarize(env: &str, runs: &[RunMetrics]) -> EnvSummary {
    let col = |f: fn(&RunMetrics) -> f64| Stat::of(&runs.iter().map(f).collect::<Vec<_>>());
    EnvSummary {
        env: env.into(),
        runs: runs.len(),
        completed_runs: runs.iter().filter(|r| r.completed).count(),
        collisions: runs.iter().map(|r| r.collisions).sum(),
        time_s: col(|r| r.time_s),
        avg_rd_cm: col(|r| r.avg_rd_cm),
        rd_error_cm: col(|r| r.rd_error_cm),
        avg_velocity_cm_s: col(|r| r.avg_velocity_cm_s),
        avg_velocity_change_cm_s: col(|r| r.avg_velocity_change_cm_s),
        steps: col(|r| r.steps as f64),
        no_rule_steps: runs.iter().map(|r| r.no_rule_steps).sum(),
        route_share: runs
            .iter()
            .map(|r| r.route_share)
            .collect::<Option<Vec<f64>>>()
            .filter(|v| !v.is_empty())
            .map(|v| Stat::of(&v)),
    }
}

/// What every run of a batch shares.
#[derive(Debug, Clone, Copy)]
pub struct BatchSetup<'a> {
    /// Robot and sensors.
    pub sim: &'a SimulatorConfig,
    /// Control period, s.
    pub control_period_s: f64,
    /// Velocity limit, m/s.
    pub max_velocity_m_s: f64,
    /// Cap of the right (and left) distance, m.
    pub rd_cap_m: f64,
    /// See [`RunSetup::reference_m`].
    pub reference_m: f64,
    /// See [`RunSetup::stall_s`].
    pub stall_s: Option<f64>,
    /// See [`RunSetup::perception`].
    pub perception: crate::sim::perception::PerceptionVariant,
}

impl<'a> BatchSetup<'a> {
    /// The setup of a run in `env`, judged against `route` if given.
    pub fn run_setup(&self, env: &'a Environment, route: Option<&'a Route>) -> RunSetup<'a> {
        RunSetup {
            env,
            route,
            sim: self.sim,
            control_period_s: self.control_period_s,
            max_velocity_m_s: self.max_velocity_m_s,
            rd_cap_m: self.rd_cap_m,
            reference_m: self.reference_m,
            stall_s: self.stall_s,
            perception: self.perception,
        }
    }
}

/// The sonar-noise seed of run `run` in the environment named `env` under
/// `seed`: keyed by the map's name, not its place in a list, so a map's
/// figures do not depend on which maps are driven with it.
pub fn run_seed(seed: u64, env: &str, run: usize) -> u64 {
    crate::seed::keyed_stream(seed, env, run as u32).next_u64()
}

/// Runs `runs` episodes in each environment, in parallel; run `r` of
/// environment `e` draws its sonar noise from a stream derived from
/// `(seed, e's name, r)` ([`run_seed`]) and is judged against `routes[e]`
/// (none: no route, as for an environment without one). `make` builds a fresh controller per
/// run. Episodes come back grouped by environment, in run order.
pub fn run_batch<C: Controller>(
    envs: &[Environment],
    routes: &[Option<Route>],
    setup: BatchSetup<'_>,
    runs: usize,
    seed: u64,
    make: impl Fn() -> C + Sync,
) -> Vec<Vec<Episode>> {
    envs.iter()
        .enumerate()
        .map(|(e, env)| {
            let route = routes.get(e).and_then(Option::as_ref);
            (0..runs)
                .into_par_iter()
                .map(|r| {
                    let mut c = make();
                    run_episode(
                        setup.run_setup(env, route),
                        &mut c,
                        r,
                        run_seed(seed, &env.name, r),
                    )
                })
                .collect()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_nan_statistic_reads_back_as_nan_and_a_number_as_itself() {
        let s = Stat {
            mean: f64::NAN,
            std: 2.5,
        };
        let json = serde_json::to_string(&s).unwrap();
        assert_eq!(json, r#"{"mean":null,"std":2.5}"#);
        let back: Stat = serde_json::from_str(&json).unwrap();
        assert!(back.mean.is_nan());
        assert_eq!(back.std, 2.5);
        assert!(serde_json::from_str::<Stat>(r#"{"mean":"x","std":1}"#).is_err());
    }

    #[test]
    fn stats_are_population_mean_and_std() {
        let s = Stat::of(&[1.0, 3.0]);
        assert_eq!((s.mean, s.std), (2.0, 1.0));
        assert_eq!(Stat::of(&[]).mean, 0.0);
    }

    /// A map's runs are the same driven alone and after other maps: their
    /// noise is keyed by the map's name, not its place in the list.
    #[test]
    fn a_maps_runs_do_not_depend_on_the_maps_beside_it() {
        let config = crate::Config::embedded_default().unwrap();
        let envs = Environment::shipped(config.simulator.body_radius_m()).unwrap();
        let base = || config.baseline();
        let setup = config.batch_setup();
        let c = envs.iter().find(|e| e.name == "c").unwrap().clone();
        let alone = run_batch(std::slice::from_ref(&c), &[], setup, 2, 7, base);
        let listed = run_batch(&envs, &[], setup, 2, 7, base);
        let at = envs.iter().position(|e| e.name == "c").unwrap();
        assert!(at > 0, "c must not lead the list for this test");
        let metrics = |eps: &[Episode]| eps.iter().map(|e| e.metrics.clone()).collect::<Vec<_>>();
        assert_eq!(metrics(&alone[0]), metrics(&listed[at]));
        // And the seed still matters.
        let other = run_batch(std::slice::from_ref(&c), &[], setup, 2, 8, base);
        assert_ne!(metrics(&alone[0]), metrics(&other[0]));
    }
}
