//! Procedural environments and the fixed training/evaluation split.
//!
//! A map is drawn from a stream derived from `(seed, map index, attempt)`
//! alone, so the same seed gives the same bytes and map `i` does not
//! depend on how many maps are asked for. Each attempt builds a free space
//! ([`shapes`]): rooms with notches, wedges, alcoves, dead ends, stubs,
//! blocks, free-standing walls and doorways; corridor loops 0.8-1.6 m wide
//! with branches and bays; rooms linked by a corridor. It is turned by a
//! random angle half of the time, rounded to the millimetre, and kept only
//! if every corner lies between 60 and 300 degrees (inside the free space),
//! every wall segment is at least 5 cm long, a start pose beside a wall on
//! the right can be placed, and [`check::check_solvable`] passes. The time
//! limit is scaled to the length of the path round the followed wall.
//!
//! The split: [`Suites::embedded`] names the seeds of the `training` and
//! `evaluation` suites (`configs/suites.toml`); the files shipped in
//! `configs/suites/` are exactly what those seeds generate (a test checks
//! it). Every closed-loop choice is made on `training`, and settings of a
//! stage that searched on `training` are compared on the held-out
//! `validation` suite; `evaluation` and the hand-made a, b, c only report.

pub mod check;
pub mod shapes;

use std::fmt;
use std::str::FromStr;

use geo::{MultiPolygon, Orient, Rotate, orient::Direction};
use rand::RngExt;
use serde::{Deserialize, Serialize};

use crate::input::InputError;
use crate::sim::environment::{Start, Wall};
use crate::sim::geometry::{Segment, Vec2, cast};
use crate::sim::{Environment, SimulatorConfig};
pub use check::{
    PASSAGE_TOLERANCE_M, ROUTE_MARGIN_M, SOLVABLE_MARGIN_M, Solvability, Unsolvable,
    check_solvable, narrowest_passage_m, route_of,
};
use shapes::{Follow, Layout};

/// What kind of maps to generate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MapStyle {
    /// Rooms with features, sometimes two joined by a doorway.
    Rooms,
    /// Corridor loops 0.8-1.6 m wide.
    Corridors,
    /// Map `i` is rooms, corridors, or two rooms linked by a corridor, as
    /// `i mod 3` is 0, 1 or 2: every three maps hold one of each.
    Mixed,
}

impl fmt::Display for MapStyle {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Rooms => "rooms",
            Self::Corridors => "corridors",
            Self::Mixed => "mixed",
        })
    }
}

impl FromStr for MapStyle {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "rooms" => Ok(Self::Rooms),
            "corridors" => Ok(Self::Corridors),
            "mixed" => Ok(Self::Mixed),
            other => Err(format!(
                "unknown map style `{other}`, expected rooms, corridors or mixed"
            )),
        }
    }
}

/// The layout one map index gets.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Rooms,
    Corridors,
    Linked,
}

impl Kind {
    fn of(style: MapStyle, index: u32) -> Self {
        match style {
            MapStyle::Rooms => Self::Rooms,
            MapStyle::Corridors => Self::Corridors,
            MapStyle::Mixed => [Self::Rooms, Self::Corridors, Self::Linked][index as usize % 3],
        }
    }

    fn name(self) -> &'static str {
        match self {
            Self::Rooms => "rooms",
            Self::Corridors => "corridors",
            Self::Linked => "rooms linked by a corridor",
        }
    }
}

/// How maps are generated and checked.
#[derive(Debug, Clone, PartialEq)]
pub struct GeneratorSettings {
    /// The robot the maps are for (body radius; `leave_distance_m` for the
    /// reach check).
    pub sim: SimulatorConfig,
    /// Distance from the body's edge to the wall at the start, m (the
    /// controller's reference distance), or half the free width if less.
    pub start_distance_m: f64,
    /// Room the solvability check leaves on each side of the body, m.
    pub margin_m: f64,
    /// Sharpest and widest corner allowed, degrees inside the free space.
    pub corner_range_deg: (f64, f64),
    /// Shortest wall segment allowed, m.
    pub min_segment_m: f64,
    /// The time limit is `base + path length / speed`, rounded up to 10 s.
    pub time_base_s: f64,
    /// See `time_base_s`, m/s.
    pub time_speed_m_s: f64,
    /// Attempts per map before giving up.
    pub max_attempts: u32,
}

impl Default for GeneratorSettings {
    fn default() -> Self {
        Self {
            sim: SimulatorConfig::default(),
            start_distance_m: 0.51,
            margin_m: SOLVABLE_MARGIN_M,
            corner_range_deg: (60.0, 300.0),
            min_segment_m: 0.05,
            time_base_s: 60.0,
            time_speed_m_s: 0.2,
            max_attempts: 500,
        }
    }
}

/// A generated map and what its check found.
#[derive(Debug, Clone)]
pub struct GeneratedMap {
    /// The environment.
    pub env: Environment,
    /// The solvability check's findings.
    pub check: Solvability,
    /// Attempts it took (1: the first draw passed).
    pub attempts: u32,
    /// The generating command's words, for the file's header.
    pub origin: String,
}

/// A map could not be generated or a suite not read.
#[derive(Debug, thiserror::Error)]
pub enum MapError {
    /// A map file is bad.
    #[error(transparent)]
    Input(#[from] InputError),
    /// A suite folder holds no map.
    #[error(
        "{dir}: expected a suite name (training, evaluation, validation; NAME:N for the first N maps of one) or a folder of .toml maps, found no .toml file"
    )]
    Empty {
        /// The folder.
        dir: String,
    },
    /// Neither a suite's name nor a file or folder that exists.
    #[error(
        "{name}: expected a suite name (training, evaluation, validation; NAME:N for the first N maps of one) or a folder of .toml maps, found neither"
    )]
    Unknown {
        /// What was given.
        name: String,
    },
    /// `NAME:N` with a count that is not 1 to [`MAX_SUITE_MAPS`].
    #[error("{name}: expected NAME:N with N a count of maps from 1 to {max}, got `{count}`", max = MAX_SUITE_MAPS)]
    Count {
        /// What was given.
        name: String,
        /// The count part.
        count: String,
    },
    /// Every attempt failed a check.
    #[error(
        "map {index} of seed {seed}: no draw passed the checks in {attempts} attempts (last: {last})"
    )]
    NoMap {
        /// The seed.
        seed: u64,
        /// The map index.
        index: u32,
        /// Attempts made.
        attempts: u32,
        /// Why the last attempt failed.
        last: String,
    },
}

fn round_mm(v: f64) -> f64 {
    (v * 1000.0).round() / 1000.0 + 0.0
}

/// Drops repeated and collinear points of a closed ring.
fn clean_ring(ring: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut pts: Vec<[f64; 2]> = Vec::with_capacity(ring.len());
    for p in ring {
        if pts.last() != Some(p) {
            pts.push(*p);
        }
    }
    while pts.len() > 1 && pts.first() == pts.last() {
        pts.pop();
    }
    loop {
        let n = pts.len();
        if n < 3 {
            return pts;
        }
        let drop = (0..n).find(|&i| {
            let (p, q, r) = (pts[(i + n - 1) % n], pts[i], pts[(i + 1) % n]);
            let u = [q[0] - p[0], q[1] - p[1]];
            let v = [r[0] - q[0], r[1] - q[1]];
            let cross = u[0] * v[1] - u[1] * v[0];
            let (lu, lv) = (u[0].hypot(u[1]), v[0].hypot(v[1]));
            lu < 1e-9
                || lv < 1e-9
                || (cross.abs() < 1e-4 * lu * lv && u[0] * v[0] + u[1] * v[1] > 0.0)
        });
        match drop {
            Some(i) => {
                pts.remove(i);
            }
            None => return pts,
        }
    }
}

/// The walls of a free space: its rings, turned, moved so that the
/// lowest corner is at the origin, rounded to the millimetre and cleaned.
fn walls_of(free: &MultiPolygon, turn_deg: f64) -> Result<Vec<Vec<[f64; 2]>>, String> {
    let [region] = free.0.as_slice() else {
        return Err(format!("the free space has {} parts", free.0.len()));
    };
    let region = region
        .rotate_around_point(turn_deg, geo::Point::new(0.0, 0.0))
        .orient(Direction::Default);
    let raw = check::rings(&region);
    let (mut lo_x, mut lo_y) = (f64::INFINITY, f64::INFINITY);
    for p in raw.iter().flatten() {
        lo_x = lo_x.min(p[0]);
        lo_y = lo_y.min(p[1]);
    }
    Ok(raw
        .iter()
        .map(|r| {
            let moved: Vec<[f64; 2]> = r
                .iter()
                .map(|p| [round_mm(p[0] - lo_x), round_mm(p[1] - lo_y)])
                .collect();
            clean_ring(&moved)
        })
        .collect())
}

/// Places the start beside a wall segment of the followed ring(s), at
/// `start_distance_m` from the body's edge (or mid-way across a narrower
/// passage), heading along the wall with it on the right.
fn place_start<R: rand::Rng + ?Sized>(
    rings: &[Vec<[f64; 2]>],
    follow: Follow,
    settings: &GeneratorSettings,
    rng: &mut R,
) -> Result<Start, String> {
    let radius = settings.sim.body_radius_m();
    let per_ring: Vec<Vec<Segment>> = rings
        .iter()
        .map(|r| {
            (0..r.len())
                .map(|k| {
                    let (a, b) = (r[k], r[(k + 1) % r.len()]);
                    Segment {
                        a: Vec2::new(a[0], a[1]),
                        b: Vec2::new(b[0], b[1]),
                    }
                })
                .collect()
        })
        .collect();
    let segments: Vec<Segment> = per_ring.iter().flatten().copied().collect();
    let wanted: Vec<usize> = match follow {
        Follow::Exterior => vec![0],
        Follow::Interior if rings.len() > 1 => (1..rings.len()).collect(),
        _ => (0..rings.len()).collect(),
    };
    let candidates: Vec<Segment> = wanted
        .iter()
        .flat_map(|&i| per_ring[i].iter().copied())
        .filter(|s| s.length() >= 2.5)
        .collect();
    if candidates.is_empty() {
        return Err("no wall segment of 2.5 m or more to start beside".into());
    }
    let s = candidates[rng.random_range(0..candidates.len())];
    let along = (s.b - s.a) / s.length();
    let left = Vec2::new(-along.y, along.x);
    let wall_point = s.a + (s.b - s.a) * (0.3 + 0.4 * rng.random::<f64>());
    let across = cast(&segments, &(wall_point + left * 1e-6), &left, 50.0).unwrap_or(50.0);
    let centre_offset = (radius + settings.start_distance_m).min(across / 2.0);
    let p = wall_point + left * centre_offset;
    let p = Vec2::new(round_mm(p.x), round_mm(p.y));
    let nearest = segments
        .iter()
        .map(|w| w.distance(&p))
        .fold(f64::INFINITY, f64::min);
    if nearest < radius + settings.margin_m || nearest < centre_offset - 2e-3 {
        return Err(format!(
            "the start would be {nearest:.2} m from a wall other than the one it follows"
        ));
    }
    Ok(Start {
        x_m: p.x,
        y_m: p.y,
        heading_deg: round_mm(along.y.atan2(along.x).to_degrees()),
    })
}

/// One draw: a layout, walls, a start, and the checks.
fn attempt(
    seed: u64,
    index: u32,
    attempt: u32,
    kind: Kind,
    name: &str,
    settings: &GeneratorSettings,
) -> Result<(Environment, Solvability), String> {
    let mut rng = crate::seed::stream(seed, index, attempt);
    let Layout {
        free,
        follow,
        features,
    } = match kind {
        Kind::Rooms => shapes::rooms(&mut rng),
        Kind::Corridors => shapes::corridors(&mut rng),
        Kind::Linked => shapes::room_corridor_room(&mut rng),
    };
    let turn_deg = if rng.random_bool(0.5) {
        360.0 * rng.random::<f64>()
    } else {
        0.0
    };
    let rings = walls_of(&free, turn_deg)?;
    let (lo, hi) = settings.corner_range_deg;
    for r in &rings {
        if r.len() < 3 {
            return Err("a ring collapsed to fewer than 3 points".into());
        }
        for a in check::corner_angles_deg(r) {
            if !(lo - 0.5..=hi + 0.5).contains(&a) {
                return Err(format!("a corner of {a:.1} degrees"));
            }
        }
    }
    let start = place_start(&rings, follow, settings, &mut rng)?;
    let mut env = Environment {
        name: name.to_string(),
        max_time_s: 1.0,
        start,
        wall: rings
            .into_iter()
            .map(|points_m| Wall {
                points_m,
                closed: true,
            })
            .collect(),
        description: Some(format!("{}: {}", kind.name(), features.join(", "))),
    };
    if let Some(s) = env
        .segments()
        .iter()
        .find(|s| s.length() < settings.min_segment_m)
    {
        return Err(format!("a wall segment of {:.3} m", s.length()));
    }
    env.validate(name, settings.sim.body_radius_m())
        .map_err(|e| e.to_string())?;
    let check = check_solvable(&env, &settings.sim, settings.margin_m).map_err(|e| e.0)?;
    let t = settings.time_base_s + check.path_length_m / settings.time_speed_m_s;
    env.max_time_s = (t / 10.0).ceil() * 10.0;
    Ok((env, check))
}

/// Map `index` of `seed` in `style`, named `name`.
pub fn generate_map(
    seed: u64,
    index: u32,
    style: MapStyle,
    name: &str,
    settings: &GeneratorSettings,
) -> Result<GeneratedMap, MapError> {
    let kind = Kind::of(style, index);
    let mut last = String::new();
    for a in 0..settings.max_attempts {
        match attempt(seed, index, a, kind, name, settings) {
            Ok((env, check)) => {
                return Ok(GeneratedMap {
                    env,
                    check,
                    attempts: a + 1,
                    origin: format!("seed {seed}, style {style}, map {index}, attempt {a}"),
                });
            }
            Err(why) => last = why,
        }
    }
    Err(MapError::NoMap {
        seed,
        index,
        attempts: settings.max_attempts,
        last,
    })
}

/// Maps `0..count` of `seed` in `style`, named `{prefix}-{index:02}`.
pub fn generate_maps(
    seed: u64,
    count: u32,
    style: MapStyle,
    prefix: &str,
    settings: &GeneratorSettings,
) -> Result<Vec<GeneratedMap>, MapError> {
    use rayon::prelude::*;
    (0..count)
        .into_par_iter()
        .map(|i| generate_map(seed, i, style, &format!("{prefix}-{i:02}"), settings))
        .collect()
}

fn fmt_m(v: f64) -> String {
    format!("{:.3}", v + 0.0)
}

/// The map as a TOML environment file, in the format
/// [`Environment::from_toml_str`] reads, with a comment saying where it
/// came from and what its check found.
pub fn to_toml(map: &GeneratedMap) -> String {
    let env = &map.env;
    let c = &map.check;
    let mut s = String::new();
    s.push_str(&format!(
        "# Generated by `fuzzy-irl maps generate` ({}).\n# Path round the followed wall {:.1} m; corners {:.0} to {:.0} degrees; shortest wall {:.2} m.\n",
        map.origin, c.path_length_m, c.min_corner_deg, c.max_corner_deg, c.shortest_segment_m
    ));
    s.push_str(&format!("name = \"{}\"\n", env.name));
    if let Some(d) = &env.description {
        s.push_str(&format!("description = \"{}\"\n", d.replace('"', "'")));
    }
    s.push_str(&format!("max_time_s = {:.1}\n\n", env.max_time_s));
    s.push_str(&format!(
        "[start]\nx_m = {}\ny_m = {}\nheading_deg = {}\n",
        fmt_m(env.start.x_m),
        fmt_m(env.start.y_m),
        fmt_m(env.start.heading_deg)
    ));
    for w in &env.wall {
        s.push_str("\n[[wall]]\npoints_m = [");
        for (k, p) in w.points_m.iter().enumerate() {
            if k > 0 {
                s.push_str(if k % 4 == 0 { ",\n            " } else { ", " });
            }
            s.push_str(&format!("[{}, {}]", fmt_m(p[0]), fmt_m(p[1])));
        }
        s.push_str(&format!("]\nclosed = {}\n", w.closed));
    }
    s
}

/// How one suite is generated.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SuiteSpec {
    /// The seed of its maps.
    pub seed: u64,
    /// How many maps.
    pub count: u32,
    /// Their style.
    pub style: MapStyle,
    /// Map names are `{prefix}-{index:02}`.
    pub prefix: String,
}

/// The fixed split: which seeds make the training and evaluation suites.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Suites {
    /// Every closed-loop choice is made on these maps.
    pub training: SuiteSpec,
    /// These only report.
    pub evaluation: SuiteSpec,
    /// Held-out maps of the training side: two settings of a stage that
    /// ran on `training` are compared here (their runs judge no rule base
    /// inside a search); never reported as a result.
    pub validation: SuiteSpec,
}

/// The embedded `configs/suites.toml`.
pub const SUITES_TOML: &str = include_str!("../../configs/suites.toml");

/// The most maps `NAME:N` may ask for.
pub const MAX_SUITE_MAPS: u32 = 1000;

impl Suites {
    /// The embedded split.
    pub fn embedded() -> Result<Self, InputError> {
        let s: Suites = toml::from_str(SUITES_TOML).map_err(|e| InputError::Parse {
            file: "configs/suites.toml".into(),
            message: e.to_string().trim_end().to_string(),
        })?;
        if s.training.seed == s.evaluation.seed {
            return Err(InputError::expected(
                "configs/suites.toml",
                "evaluation.seed",
                "a seed other than the training suite's",
            ));
        }
        if [s.training.seed, s.evaluation.seed].contains(&s.validation.seed) {
            return Err(InputError::expected(
                "configs/suites.toml",
                "validation.seed",
                "a seed other than the training and evaluation suites'",
            ));
        }
        Ok(s)
    }

    /// The spec of suite `name` (`training`, `evaluation` or
    /// `validation`).
    pub fn get(&self, name: &str) -> Option<&SuiteSpec> {
        match name {
            "training" => Some(&self.training),
            "evaluation" => Some(&self.evaluation),
            "validation" => Some(&self.validation),
            _ => None,
        }
    }

    /// What `name` names: a suite (`training`, …), or `NAME:N`, the first
    /// `N` maps of that suite's stream. A map depends only on the seed and
    /// its index, so `training:36` is the 12 maps of `training` and the
    /// next 24 of the same seed, disjoint from the other suites (their
    /// seeds differ). `Ok(None)`: not a suite's name (a path, perhaps).
    pub fn resolve(&self, name: &str) -> Result<Option<SuiteSpec>, MapError> {
        if let Some(spec) = self.get(name) {
            return Ok(Some(spec.clone()));
        }
        let Some((base, count)) = name.rsplit_once(':') else {
            return Ok(None);
        };
        let Some(spec) = self.get(base) else {
            return Ok(None);
        };
        match count.parse::<u32>() {
            Ok(n) if (1..=MAX_SUITE_MAPS).contains(&n) => Ok(Some(SuiteSpec {
                count: n,
                ..spec.clone()
            })),
            _ => Err(MapError::Count {
                name: name.to_string(),
                count: count.to_string(),
            }),
        }
    }
}

impl SuiteSpec {
    /// Generates the suite's maps.
    pub fn generate(&self, settings: &GeneratorSettings) -> Result<Vec<GeneratedMap>, MapError> {
        generate_maps(self.seed, self.count, self.style, &self.prefix, settings)
    }
}

/// The maps of a suite: `training`, `validation` or `evaluation`
/// (generated from the embedded seeds), `NAME:N` ([`Suites::resolve`]), a folder (its `.toml` files in name order) or one
/// map file, each checked for a body of `body_radius_m`. A named suite is
/// always generated with the default [`GeneratorSettings`], so it is the
/// same maps whatever robot a rules file configures. Names must differ
/// (they name output files).
pub fn load_suite(name_or_path: &str, body_radius_m: f64) -> Result<Vec<Environment>, MapError> {
    let radius = body_radius_m;
    if let Some(spec) = Suites::embedded()?.resolve(name_or_path)? {
        let maps = spec.generate(&GeneratorSettings::default())?;
        for m in &maps {
            m.env
                .validate(&format!("suite {name_or_path}: {}", m.env.name), radius)?;
        }
        return Ok(maps.into_iter().map(|m| m.env).collect());
    }
    let path = std::path::Path::new(name_or_path);
    if path.is_file() {
        return Ok(vec![Environment::load(path, radius)?]);
    }
    if !path.exists() {
        return Err(MapError::Unknown {
            name: name_or_path.to_string(),
        });
    }
    let entries = std::fs::read_dir(path).map_err(|source| InputError::Io {
        file: name_or_path.to_string(),
        source,
    })?;
    let mut files: Vec<std::path::PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(MapError::Empty {
            dir: name_or_path.to_string(),
        });
    }
    let envs = files
        .iter()
        .map(|f| Environment::load(f, radius))
        .collect::<Result<Vec<_>, _>>()?;
    for (i, e) in envs.iter().enumerate() {
        if envs[..i].iter().any(|f| f.name == e.name) {
            return Err(InputError::Invalid {
                file: files[i].display().to_string(),
                field: "name".into(),
                reason: format!(
                    "expected a name no other map of {name_or_path} has, got {:?}",
                    e.name
                ),
            }
            .into());
        }
    }
    Ok(envs)
}

#[cfg(test)]
mod tests;
