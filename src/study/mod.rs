//! Batch δ studies (Fig. 3 of the paper): for each δ and seed, learn a
//! rule base, drive it in the shipped environments, and record the number
//! of rules and the closed-loop figures.
//!
//! A study is a list of [`PointKey`]s (δ, seed). Each finished point is a
//! [`StudyPoint`]; `study.json` ([`StudyFile`]) and `study.csv` hold all
//! finished points and are rewritten atomically after each one, so an
//! interrupted study resumes by skipping the points already there. The
//! figures of a point are means over every run of every environment
//! (collided and unfinished runs included; `completed_runs` and
//! `collisions` say how many there were).

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::config::{Config, ConfigError};
use crate::files::write_atomic;
use crate::input::{InputError, read_input};

pub mod job;
pub mod plot;
pub mod point;

pub use job::SharedProblem;
pub use point::{PointOutcome, StudyError, StudyJob};

/// Format tag of `study.json`. Version 2: completed runs go round their
/// route (`sim::route`); a version-1 study counted any return to the start,
/// so it is refused rather than extended.
pub const STUDY_FORMAT: &str = "fuzzy-irl/study/2";

/// The study shipped as `configs/delta_study.toml`: the paper's δ range.
pub const DEFAULT_STUDY: &str = include_str!("../../configs/delta_study.toml");

/// Name the embedded study reports in errors.
pub const DEFAULT_STUDY_NAME: &str = "configs/delta_study.toml (embedded)";

/// What a study runs: its TOML file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudySpec {
    /// The δ values, each in (0, 1).
    pub deltas: Vec<f64>,
    /// Seeds per δ: the learner config's seed, seed + 1, …
    pub seeds: u32,
    /// Simulated runs per environment and point.
    #[serde(default = "default_runs")]
    pub runs_per_env: usize,
    /// The learner configuration (TOML), relative to the study file;
    /// default: the embedded one. `--config` on the command line wins.
    #[serde(default)]
    pub config: Option<std::path::PathBuf>,
    /// The environments every point is driven in: each a shipped one's
    /// name (`a`, `b`, `c`) or an environment file, relative to the study
    /// file; default: the three shipped ones. `--envs`, `--env` and
    /// `--suite` on the command line win.
    #[serde(default)]
    pub envs: Option<Vec<String>>,
}

/// Whether TOML `text` is a study file (it has `deltas`) rather than a
/// learner configuration.
pub fn is_study_toml(text: &str) -> bool {
    text.parse::<toml::Table>()
        .is_ok_and(|t| t.contains_key("deltas"))
}

fn default_runs() -> usize {
    10
}

impl StudySpec {
    /// Parses and checks a study TOML read from `file`.
    pub fn from_toml_str(text: &str, file: &str) -> Result<Self, ConfigError> {
        let spec: StudySpec = toml::from_str(text).map_err(|e| ConfigError::Parse {
            file: file.into(),
            message: e.to_string(),
        })?;
        spec.validate(file)?;
        Ok(spec)
    }

    /// Reads and checks a study TOML.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let (file, text) = read_input(path, crate::input::Limit::CONFIG)?;
        Self::from_toml_str(&text, &file)
    }

    /// The shipped study.
    pub fn embedded_default() -> Result<Self, ConfigError> {
        Self::from_toml_str(DEFAULT_STUDY, DEFAULT_STUDY_NAME)
    }

    /// Checks the values; `file` names where they came from.
    pub fn validate(&self, file: &str) -> Result<(), ConfigError> {
        let bad = |field: &str, expected: String| InputError::expected(file, field, expected);
        if self.deltas.is_empty() {
            return Err(bad("deltas", "at least one δ, got none".into()));
        }
        for (i, d) in self.deltas.iter().enumerate() {
            if !(d.is_finite() && *d > 0.0 && *d < 1.0) {
                return Err(bad(
                    &format!("deltas[{i}]"),
                    format!("a δ with 0 < δ < 1, got {d}"),
                ));
            }
        }
        if self.seeds == 0 {
            return Err(bad("seeds", "at least 1 seed, got 0".into()));
        }
        if self.runs_per_env == 0 {
            return Err(bad("runs_per_env", "at least 1 run, got 0".into()));
        }
        if self.envs.as_ref().is_some_and(Vec::is_empty) {
            return Err(bad("envs", "at least one environment, got none".into()));
        }
        Ok(())
    }

    /// The points of the study, δ-major, for a learner config whose seed is
    /// `first_seed`; δ values repeated in the list appear once.
    pub fn points(&self, first_seed: u64) -> Vec<PointKey> {
        let mut keys = Vec::new();
        for &delta in &self.deltas {
            for s in 0..u64::from(self.seeds) {
                let k = PointKey {
                    delta,
                    seed: first_seed.wrapping_add(s),
                };
                if !keys.contains(&k) {
                    keys.push(k);
                }
            }
        }
        keys
    }
}

/// One point of a study.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PointKey {
    /// δ.
    pub delta: f64,
    /// The learner's seed.
    pub seed: u64,
}

impl PointKey {
    /// The point's directory name under `DIR/points/`.
    pub fn dir_name(&self) -> String {
        format!("delta-{}-seed-{}", self.delta, self.seed)
    }

    /// Same point (δ equal to 1e-12).
    pub fn same(&self, delta: f64, seed: u64) -> bool {
        (self.delta - delta).abs() < 1e-12 && self.seed == seed
    }
}

/// The figures of one finished point: a row of `study.csv`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StudyPoint {
    /// δ.
    pub delta: f64,
    /// The learner's seed.
    pub seed: u64,
    /// Rules learned.
    pub rules: usize,
    /// Mean velocity change per control iteration, cm/s.
    pub avg_velocity_change_cm_s: f64,
    /// Mean right distance, cm.
    pub avg_rd_cm: f64,
    /// Mean velocity, cm/s.
    pub avg_velocity_cm_s: f64,
    /// Runs that completed their environment.
    pub completed_runs: usize,
    /// Runs in all.
    pub total_runs: usize,
    /// Runs that ended in a collision.
    pub collisions: u32,
    /// Wall time of the learning rounds, s.
    pub learn_wall_s: f64,
}

/// The columns of `study.csv`, in order.
pub const CSV_COLUMNS: [&str; 10] = [
    "delta",
    "seed",
    "rules",
    "avg_velocity_change_cm_s",
    "avg_rd_cm",
    "avg_velocity_cm_s",
    "completed_runs",
    "total_runs",
    "collisions",
    "learn_wall_s",
];

/// The content of `study.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StudyFile {
    /// [`STUDY_FORMAT`].
    pub format: String,
    /// The learner configuration every point starts from (δ and seed are
    /// the point's).
    pub config: Config,
    /// Simulated runs per environment and point.
    pub runs_per_env: usize,
    /// Environments driven.
    pub environments: Vec<String>,
    /// Finished points, ordered by δ then seed.
    pub points: Vec<StudyPoint>,
    /// The points the last invocation was asked for and has not finished
    /// (a stopped study's page names them), ordered by δ then seed; left
    /// out of the file when there is none.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub pending: Vec<PointKey>,
}

impl StudyFile {
    /// An empty study.
    pub fn new(config: Config, runs_per_env: usize, environments: Vec<String>) -> Self {
        Self {
            format: STUDY_FORMAT.into(),
            config,
            runs_per_env,
            environments,
            points: Vec::new(),
            pending: Vec::new(),
        }
    }

    /// Reads `study.json`.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let (file, text) = read_input(path, crate::input::Limit::JSON)?;
        Self::from_json_str(&text, &file)
    }

    /// Parses and checks the text of a `study.json` read from `file`.
    pub fn from_json_str(text: &str, file: &str) -> Result<Self, ConfigError> {
        let s: StudyFile = serde_json::from_str(text).map_err(|e| ConfigError::Parse {
            file: file.into(),
            message: format!("not a fuzzy-irl study: {e}"),
        })?;
        if s.format != STUDY_FORMAT {
            return Err(InputError::expected(
                file,
                "format",
                format!("{STUDY_FORMAT:?}, got {:?}", s.format),
            ));
        }
        Ok(s)
    }

    /// Whether this study can take `other`'s points: same learner config
    /// (but δ and seed), runs and environments. The reason if not.
    pub fn compatible(
        &self,
        config: &Config,
        runs_per_env: usize,
        envs: &[String],
    ) -> Result<(), String> {
        let strip = |c: &Config| {
            let mut c = c.clone();
            c.delta = 0.5;
            c.seed = 0;
            c
        };
        if strip(&self.config) != strip(config) {
            return Err("it was made with a different learner configuration".into());
        }
        if self.runs_per_env != runs_per_env {
            return Err(format!(
                "it was made with {} runs per environment, not {runs_per_env}",
                self.runs_per_env
            ));
        }
        if self.environments != envs {
            return Err(format!(
                "it was made with the environments {:?}, not {envs:?}",
                self.environments
            ));
        }
        Ok(())
    }

    /// Whether point `k` is finished.
    pub fn has(&self, k: &PointKey) -> bool {
        self.points.iter().any(|p| k.same(p.delta, p.seed))
    }

    /// Sets the points asked for and not yet finished: of `keys`, those
    /// not in the file, by δ then seed.
    pub fn set_pending(&mut self, keys: &[PointKey]) {
        let mut pending: Vec<PointKey> = keys.iter().filter(|k| !self.has(k)).copied().collect();
        pending.sort_by(|a, b| a.delta.total_cmp(&b.delta).then(a.seed.cmp(&b.seed)));
        self.pending = pending;
    }

    /// Adds a finished point, keeping the order (and no longer pending).
    pub fn insert(&mut self, p: StudyPoint) {
        self.pending.retain(|k| !k.same(p.delta, p.seed));
        self.points
            .retain(|q| !(q.seed == p.seed && (q.delta - p.delta).abs() < 1e-12));
        self.points.push(p);
        self.points
            .sort_by(|a, b| a.delta.total_cmp(&b.delta).then(a.seed.cmp(&b.seed)));
    }

    /// `study.csv`.
    pub fn csv(&self) -> String {
        let mut s = CSV_COLUMNS.join(",");
        s.push('\n');
        for p in &self.points {
            s.push_str(&format!(
                "{},{},{},{},{},{},{},{},{},{}\n",
                p.delta,
                p.seed,
                p.rules,
                p.avg_velocity_change_cm_s,
                p.avg_rd_cm,
                p.avg_velocity_cm_s,
                p.completed_runs,
                p.total_runs,
                p.collisions,
                p.learn_wall_s
            ));
        }
        s
    }

    /// Writes `study.json`, `study.csv` and `fig3.svg` into `dir`, each
    /// atomically.
    pub fn save(&self, dir: &Path) -> std::io::Result<()> {
        let json = serde_json::to_string_pretty(self).map_err(std::io::Error::other)?;
        for (name, bytes) in [
            ("study.json", json.into_bytes()),
            ("study.csv", self.csv().into_bytes()),
            ("fig3.svg", plot::fig3_svg(self).into_bytes()),
        ] {
            let path = dir.join(name);
            write_atomic(&path, &bytes).map_err(|e| {
                std::io::Error::new(e.kind(), format!("cannot write {}: {e}", path.display()))
            })?;
        }
        Ok(())
    }
}

/// The means of a point's runs: (velocity change, RD, velocity, completed,
/// collisions).
pub fn run_means(runs: &[crate::sim::RunMetrics]) -> (f64, f64, f64, usize, u32) {
    let n = runs.len().max(1) as f64;
    let mean = |f: fn(&crate::sim::RunMetrics) -> f64| runs.iter().map(f).sum::<f64>() / n;
    (
        mean(|r| r.avg_velocity_change_cm_s),
        mean(|r| r.avg_rd_cm),
        mean(|r| r.avg_velocity_cm_s),
        runs.iter().filter(|r| r.completed).count(),
        runs.iter().map(|r| r.collisions).sum(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_study_spans_the_papers_range() {
        let s = StudySpec::embedded_default().unwrap();
        assert_eq!(s.deltas.first(), Some(&0.06));
        assert!(s.deltas.iter().any(|&d| d >= 0.85));
        assert!(s.deltas.windows(2).all(|w| w[0] < w[1]));
        assert!(is_study_toml(DEFAULT_STUDY));
        assert!(!is_study_toml(crate::config::DEFAULT_CONFIG_TOML));
    }

    #[test]
    fn bad_study_files_name_the_field() {
        for (text, field) in [
            ("deltas = []\nseeds = 1\n", "deltas"),
            ("deltas = [0.1, 1.5]\nseeds = 1\n", "deltas[1]"),
            ("deltas = [0.1]\nseeds = 0\n", "seeds"),
            (
                "deltas = [0.1]\nseeds = 1\nruns_per_env = 0\n",
                "runs_per_env",
            ),
        ] {
            let e = StudySpec::from_toml_str(text, "s.toml")
                .unwrap_err()
                .to_string();
            assert!(
                e.contains(&format!("field `{field}`")) && e.starts_with("s.toml"),
                "{e}"
            );
        }
        let e = StudySpec::from_toml_str("deltas = [0.1]\nseeds = 1\nsede = 2\n", "s.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("sede"), "{e}");
    }

    #[test]
    fn points_are_delta_major_and_unique() {
        let s = StudySpec {
            deltas: vec![0.1, 0.2, 0.1],
            seeds: 2,
            runs_per_env: 1,
            config: None,
            envs: None,
        };
        let p = s.points(5);
        assert_eq!(p.len(), 4);
        assert_eq!((p[0].delta, p[0].seed), (0.1, 5));
        assert_eq!((p[1].delta, p[1].seed), (0.1, 6));
        assert_eq!((p[2].delta, p[2].seed), (0.2, 5));
    }

    #[test]
    fn a_saved_study_loads_back_bit_for_bit() {
        let dir = tempfile::tempdir().unwrap();
        let mut f = StudyFile::new(Config::embedded_default().unwrap(), 3, vec!["a".into()]);
        // Values whose shortest decimal needs 17 digits: a parser that is
        // off by one ulp would change them on every resume.
        for (i, x) in [1.3458008217264195, 0.1 + 0.2, 55.400434434977804, 1.0 / 3.0]
            .into_iter()
            .enumerate()
        {
            f.insert(StudyPoint {
                delta: 0.1 * (i + 1) as f64,
                seed: 1,
                rules: i,
                avg_velocity_change_cm_s: x,
                avg_rd_cm: x * 7.0,
                avg_velocity_cm_s: x / 3.0,
                completed_runs: 1,
                total_runs: 3,
                collisions: 0,
                learn_wall_s: x * 1e-3,
            });
        }
        f.save(dir.path()).unwrap();
        assert_eq!(StudyFile::load(&dir.path().join("study.json")).unwrap(), f);
    }

    #[test]
    fn csv_has_the_columns_and_one_row_per_point() {
        let mut f = StudyFile::new(Config::embedded_default().unwrap(), 1, vec!["a".into()]);
        for (d, s) in [(0.2, 1), (0.1, 1), (0.2, 1)] {
            f.insert(StudyPoint {
                delta: d,
                seed: s,
                rules: 3,
                avg_velocity_change_cm_s: 1.5,
                avg_rd_cm: 40.0,
                avg_velocity_cm_s: 50.0,
                completed_runs: 1,
                total_runs: 1,
                collisions: 0,
                learn_wall_s: 0.5,
            });
        }
        let csv = f.csv();
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines[0], CSV_COLUMNS.join(","));
        assert_eq!(lines.len(), 3, "{csv}");
        assert!(lines[1].starts_with("0.1,1,3,1.5,40,50,1,1,0,0.5"));
        assert!(f.has(&PointKey {
            delta: 0.2,
            seed: 1
        }));
        assert!(!f.has(&PointKey {
            delta: 0.2,
            seed: 2
        }));
    }
}
