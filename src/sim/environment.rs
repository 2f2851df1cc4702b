//! Environments: polyline walls in metres and a start pose, read from TOML.
//!
//! ```toml
//! name = "b"
//! max_time_s = 400.0
//! [start]
//! x_m = 1.0
//! y_m = 1.0
//! heading_deg = 90.0
//! [[wall]]
//! points_m = [[0.0, 0.0], [12.0, 0.0], [12.0, 8.0]]
//! closed = false
//! ```
//! Headings are degrees counter-clockwise from +x. `closed = true` joins the
//! last point to the first. Unknown keys are rejected.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::input::{InputError, read_input};
use crate::sim::geometry::{Segment, Vec2};

/// An error in an environment file: which file, which field, why.
pub type EnvError = InputError;

/// The start pose.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Start {
    /// x, metres.
    pub x_m: f64,
    /// y, metres.
    pub y_m: f64,
    /// Heading, degrees counter-clockwise from +x.
    pub heading_deg: f64,
}

/// One polyline wall.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Wall {
    /// Vertices, metres: each exactly `[x, y]` (a third coordinate is
    /// an error, not ignored).
    #[serde(deserialize_with = "points_2d")]
    pub points_m: Vec<[f64; 2]>,
    /// Join the last vertex to the first.
    #[serde(default)]
    pub closed: bool,
}

/// Reads a list of `[x, y]` points, refusing any other number of
/// coordinates (serde's fixed-size arrays ignore a third one in TOML).
/// Each point is read as a 2-tuple, so binary encodings (the refine
/// stage's messages) read as before.
fn points_2d<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Vec<[f64; 2]>, D::Error> {
    struct Point([f64; 2]);
    impl<'de> Deserialize<'de> for Point {
        fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
            struct V;
            impl<'de> serde::de::Visitor<'de> for V {
                type Value = Point;
                fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                    f.write_str("a point [x, y]")
                }
                fn visit_seq<A: serde::de::SeqAccess<'de>>(
                    self,
                    mut seq: A,
                ) -> Result<Point, A::Error> {
                    use serde::de::Error;
                    let x = seq
                        .next_element()?
                        .ok_or_else(|| A::Error::invalid_length(0, &self))?;
                    let y = seq
                        .next_element()?
                        .ok_or_else(|| A::Error::invalid_length(1, &self))?;
                    let mut extra = 0usize;
                    while seq.next_element::<serde::de::IgnoredAny>()?.is_some() {
                        extra += 1;
                    }
                    if extra > 0 {
                        return Err(A::Error::custom(format!(
                            "expected a point [x, y], got {} coordinates",
                            2 + extra
                        )));
                    }
                    Ok(Point([x, y]))
                }
            }
            d.deserialize_tuple(2, V)
        }
    }
    let points: Vec<Point> = Vec::deserialize(d)?;
    Ok(points.into_iter().map(|p| p.0).collect())
}

/// The longest run a map may ask for, s.
pub const MAX_TIME_S: f64 = 86_400.0;

/// The most wall points a map may have (with 4 MiB per map file, the
/// limit of [`crate::input::Limit::MAP`]).
pub const MAX_WALL_POINTS: usize = 100_000;

/// An environment as written in its file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Environment {
    /// Short name, used for output files.
    pub name: String,
    /// Time limit of a run, s.
    pub max_time_s: f64,
    /// Start pose.
    pub start: Start,
    /// The walls.
    pub wall: Vec<Wall>,
    /// Optional description. (No `skip_serializing_if`: the same value
    /// crosses process boundaries in bincode, which needs every field; TOML
    /// leaves a `None` out by itself.)
    #[serde(default)]
    pub description: Option<String>,
}

/// The environments shipped in `configs/environments/` (embedded), as
/// (file name, text).
pub const SHIPPED: [(&str, &str); 3] = [
    (
        "configs/environments/a.toml",
        include_str!("../../configs/environments/a.toml"),
    ),
    (
        "configs/environments/b.toml",
        include_str!("../../configs/environments/b.toml"),
    ),
    (
        "configs/environments/c.toml",
        include_str!("../../configs/environments/c.toml"),
    ),
];

impl Environment {
    /// The shipped environments, parsed and checked.
    pub fn shipped(body_radius_m: f64) -> Result<Vec<Self>, EnvError> {
        SHIPPED
            .iter()
            .map(|(file, text)| Self::from_toml_str(text, file, body_radius_m))
            .collect()
    }

    /// Parses and checks an environment; `file` names it in errors and
    /// `body_radius_m` is the robot's, for the start-inside-a-wall check.
    pub fn from_toml_str(text: &str, file: &str, body_radius_m: f64) -> Result<Self, EnvError> {
        let env: Environment = toml::from_str(text).map_err(|e| EnvError::Parse {
            file: file.into(),
            message: e.to_string().trim_end().to_string(),
        })?;
        env.validate(file, body_radius_m)?;
        Ok(env)
    }

    /// Reads, parses and checks an environment file.
    pub fn load(path: &Path, body_radius_m: f64) -> Result<Self, EnvError> {
        let (file, text) = read_input(path, crate::input::Limit::MAP)?;
        Self::from_toml_str(&text, &file, body_radius_m)
    }

    /// The start position.
    pub fn start_position(&self) -> Vec2 {
        Vec2::new(self.start.x_m, self.start.y_m)
    }

    /// Every wall segment.
    pub fn segments(&self) -> Vec<Segment> {
        let mut out = Vec::new();
        for w in &self.wall {
            let pts: Vec<Vec2> = w.points_m.iter().map(|p| Vec2::new(p[0], p[1])).collect();
            for pair in pts.windows(2) {
                out.push(Segment {
                    a: pair[0],
                    b: pair[1],
                });
            }
            if w.closed && pts.len() > 2 {
                out.push(Segment {
                    a: pts[pts.len() - 1],
                    b: pts[0],
                });
            }
        }
        out
    }

    /// Checks values and geometry.
    pub fn validate(&self, file: &str, body_radius_m: f64) -> Result<(), EnvError> {
        let bad = |field: String, reason: String| EnvError::Invalid {
            file: file.into(),
            field,
            reason,
        };
        if self.name.trim().is_empty()
            || !self
                .name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c))
        {
            return Err(bad(
                "name".into(),
                format!(
                    "expected a non-empty name of letters, digits, '-', '_' or '.' (it names output files), got {:?}",
                    self.name
                ),
            ));
        }
        if !(self.max_time_s.is_finite() && self.max_time_s > 0.0) {
            return Err(bad(
                "max_time_s".into(),
                format!("expected a finite time > 0, got {}", self.max_time_s),
            ));
        }
        if self.max_time_s > MAX_TIME_S {
            return Err(bad(
                "max_time_s".into(),
                format!(
                    "expected at most {MAX_TIME_S} s (a day), got {}",
                    self.max_time_s
                ),
            ));
        }
        let points: usize = self.wall.iter().map(|w| w.points_m.len()).sum();
        if points > MAX_WALL_POINTS {
            return Err(bad(
                "wall".into(),
                format!("expected at most {MAX_WALL_POINTS} wall points in a map, got {points}"),
            ));
        }
        for (field, v) in [
            ("start.x_m", self.start.x_m),
            ("start.y_m", self.start.y_m),
            ("start.heading_deg", self.start.heading_deg),
        ] {
            if !v.is_finite() {
                return Err(bad(
                    field.into(),
                    format!("expected a finite number, got {v}"),
                ));
            }
        }
        if self.wall.is_empty() {
            return Err(bad("wall".into(), "expected at least one [[wall]]".into()));
        }
        self.validate_walls(file)?;
        self.validate_start(file, body_radius_m)
    }

    /// Checks every wall's points: enough of them, finite, no segment of
    /// zero length.
    fn validate_walls(&self, file: &str) -> Result<(), EnvError> {
        let bad = |field: String, reason: String| EnvError::Invalid {
            file: file.into(),
            field,
            reason,
        };
        for (i, w) in self.wall.iter().enumerate() {
            let need = if w.closed { 3 } else { 2 };
            if w.points_m.len() < need {
                return Err(bad(
                    format!("wall[{i}].points_m"),
                    format!(
                        "expected at least {need} points for a{} wall, got {}",
                        if w.closed { " closed" } else { "n open" },
                        w.points_m.len()
                    ),
                ));
            }
            for (k, p) in w.points_m.iter().enumerate() {
                if !(p[0].is_finite() && p[1].is_finite()) {
                    return Err(bad(
                        format!("wall[{i}].points_m[{k}]"),
                        format!("expected finite coordinates, got {p:?}"),
                    ));
                }
            }
            let n = w.points_m.len();
            let last = if w.closed { n } else { n - 1 };
            for k in 0..last {
                let (p, q) = (w.points_m[k], w.points_m[(k + 1) % n]);
                if ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt() < 1e-6 {
                    return Err(bad(
                        format!("wall[{i}].points_m[{}]", (k + 1) % n),
                        format!("zero-length segment: the point {q:?} repeats the one before it"),
                    ));
                }
            }
        }
        Ok(())
    }

    /// Checks that the robot's body at the start touches no wall.
    fn validate_start(&self, file: &str, body_radius_m: f64) -> Result<(), EnvError> {
        let bad = |field: String, reason: String| EnvError::Invalid {
            file: file.into(),
            field,
            reason,
        };
        let start = self.start_position();
        for (i, w) in self.wall.iter().enumerate() {
            let single = Environment {
                wall: vec![w.clone()],
                ..self.clone()
            };
            if let Some(d) = single
                .segments()
                .iter()
                .map(|s| s.distance(&start))
                .min_by(f64::total_cmp)
                && d < body_radius_m
            {
                return Err(bad(
                    "start".into(),
                    format!(
                        "the robot's body (radius {body_radius_m} m) at ({}, {}) overlaps wall[{i}] ({d:.3} m from its centre)",
                        self.start.x_m, self.start.y_m
                    ),
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const OK: &str = r#"
name = "t"
max_time_s = 100.0
[start]
x_m = 1.0
y_m = 1.0
heading_deg = 90.0
[[wall]]
points_m = [[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0]]
closed = true
"#;

    fn field(text: &str) -> String {
        match Environment::from_toml_str(text, "e.toml", 0.265) {
            Err(EnvError::Invalid { field, .. }) => field,
            other => panic!("expected Invalid, got {other:?}"),
        }
    }

    #[test]
    fn shipped_environments_parse() {
        let envs = Environment::shipped(0.265).unwrap();
        let names: Vec<&str> = envs.iter().map(|e| e.name.as_str()).collect();
        assert_eq!(names, ["a", "b", "c"]);
        // (b): the block's perimeter is 50 m (the path around it about 54 m).
        let block: f64 = Environment {
            wall: vec![envs[1].wall[0].clone()],
            ..envs[1].clone()
        }
        .segments()
        .iter()
        .map(Segment::length)
        .sum();
        assert!((block - 50.0).abs() < 1e-9);
    }

    #[test]
    fn parses_and_closes_polylines() {
        let e = Environment::from_toml_str(OK, "e.toml", 0.265).unwrap();
        assert_eq!(e.segments().len(), 4);
        let open = OK.replace("closed = true", "closed = false");
        let e = Environment::from_toml_str(&open, "e.toml", 0.265).unwrap();
        assert_eq!(e.segments().len(), 3);
    }

    #[test]
    fn errors_name_the_field() {
        assert_eq!(
            field(&OK.replace("max_time_s = 100.0", "max_time_s = -1.0")),
            "max_time_s"
        );
        assert_eq!(
            field(&OK.replace(
                "[[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0]]",
                "[[0.0, 0.0]]"
            )),
            "wall[0].points_m"
        );
        assert_eq!(
            field(&OK.replace("[4.0, 0.0], [4.0, 4.0]", "[4.0, 0.0], [4.0, 0.0]")),
            "wall[0].points_m[2]"
        );
        assert_eq!(field(&OK.replace("x_m = 1.0", "x_m = 0.1")), "start");
        assert_eq!(field(&OK.replace("name = \"t\"", "name = \"a/b\"")), "name");
    }

    #[test]
    fn unknown_keys_and_bad_types_are_parse_errors() {
        for text in [
            OK.replace("closed = true", "closed = true\ncolour = 3"),
            OK.replace("x_m = 1.0", "x_m = \"one\""),
            OK.replace("[start]", "[strat]"),
        ] {
            let err = Environment::from_toml_str(&text, "e.toml", 0.265).unwrap_err();
            assert!(matches!(err, EnvError::Parse { .. }), "{err}");
            assert!(err.to_string().starts_with("e.toml:"));
        }
    }
}
