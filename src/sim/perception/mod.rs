//! From sonar readings to the controller's inputs (paper, section 4): when
//! a side's sonar points fit a straight line (total least squares), the
//! distance and orientation come from that line; otherwise the distance is
//! the minimum reading of that side's sensors and the orientation is that
//! sensor's angle to the direction of travel.
//!
//! Robot frame: x ahead, y left. Distances are from the body's edge.
//! Orientation is positive when approaching the right wall.

use nalgebra::{Matrix2, SymmetricEigen};
use serde::{Deserialize, Serialize};
use smallvec::SmallVec;

use crate::sim::geometry::Vec2;
use crate::sim::sonar::SonarConfig;

/// A side's echoes, `(sensor, range_m)`, on the stack for a ring's usual
/// sizes.
type Echoes = SmallVec<[(usize, f64); 8]>;

/// Echoes placed in the robot's frame, m.
type Points = SmallVec<[Vec2; 8]>;

/// Which sensors serve each side, and the line-fit tolerance.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PerceptionConfig {
    /// Sensors of the right side (indices into the ring), for the minimum.
    pub right_sensors: Vec<usize>,
    /// Sensors of the left side, for the minimum.
    pub left_sensors: Vec<usize>,
    /// Sensors whose points are fitted with a line on the right.
    pub right_line_sensors: Vec<usize>,
    /// Sensors whose points are fitted with a line on the left.
    pub left_line_sensors: Vec<usize>,
    /// Sensors that check a right-hand line fit: an echo clearly nearer than
    /// the fitted wall along their beam (a wall ahead: a concave corner)
    /// rejects the fit.
    #[serde(default)]
    pub right_check_sensors: Vec<usize>,
    /// A side's points fit a line when every point is within this distance
    /// of the least-squares line, m.
    pub line_tolerance_m: f64,
    /// Fewest echoes for a line fit.
    pub min_line_points: usize,
}

impl Default for PerceptionConfig {
    fn default() -> Self {
        // With 16 sensors 22.5 degrees apart. Right: the line is fitted to
        // the sensors beside the robot (-45 to -135 degrees) and checked by
        // those ahead (0 and -22.5): a wall ahead nearer than the fitted one
        // (a concave corner) rejects the fit. The minimum then also looks
        // ahead, so a wall ahead reads as a steep approach. Left: only the
        // distance is used, from the sensors beside the robot (45 to 135
        // degrees), so a wall behind does not read as a corridor.
        Self {
            right_sensors: vec![0, 15, 14, 13, 12, 11, 10, 9],
            left_sensors: vec![2, 3, 4, 5, 6],
            right_line_sensors: vec![14, 13, 12, 11, 10],
            left_line_sensors: vec![2, 3, 4, 5, 6],
            right_check_sensors: vec![0, 15],
            line_tolerance_m: 0.1,
            min_line_points: 3,
        }
    }
}

impl PerceptionConfig {
    /// Checks the values against the ring; returns the field and what was expected.
    pub fn check(&self, sonar: &SonarConfig) -> Result<(), (&'static str, String)> {
        for (field, list) in [
            ("right_sensors", &self.right_sensors),
            ("left_sensors", &self.left_sensors),
            ("right_line_sensors", &self.right_line_sensors),
            ("left_line_sensors", &self.left_line_sensors),
        ] {
            if list.is_empty() {
                return Err((field, "at least one sensor".into()));
            }
            if let Some(k) = list.iter().find(|&&k| k >= sonar.count) {
                return Err((
                    field,
                    format!("sensor indices below {}, got {k}", sonar.count),
                ));
            }
        }
        if let Some(k) = self.right_check_sensors.iter().find(|&&k| k >= sonar.count) {
            return Err((
                "right_check_sensors",
                format!("sensor indices below {}, got {k}", sonar.count),
            ));
        }
        if !(self.line_tolerance_m.is_finite() && self.line_tolerance_m > 0.0) {
            return Err((
                "line_tolerance_m",
                format!("a tolerance > 0, got {}", self.line_tolerance_m),
            ));
        }
        if self.min_line_points < 2 {
            return Err((
                "min_line_points",
                format!("at least 2, got {}", self.min_line_points),
            ));
        }
        Ok(())
    }
}

/// A reading of the perception other than the project's, to show how a
/// controller fares when its user reads the sonar another way
/// (`simulate --perception`; docs/method.md, "The perception, exactly").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PerceptionVariant {
    /// The project's perception.
    #[default]
    Standard,
    /// The nearest-sensor fallback breaks a tie by the lower sensor
    /// number instead of the sensor lists' order.
    TiesByIndex,
    /// Each sonar's cone is cast from the robot's centre, its range then
    /// less the body's radius (a ring emulated from a centre-mounted
    /// lidar), instead of from the sensor on the body's edge.
    ConeFromCentre,
    /// The line fits place every echo on its beam's axis, with no
    /// re-placement along the cone, and the check sensors test along
    /// their axes.
    AxisPoints,
}

impl PerceptionVariant {
    /// Every variant, the project's first.
    pub const ALL: [PerceptionVariant; 4] = [
        PerceptionVariant::Standard,
        PerceptionVariant::TiesByIndex,
        PerceptionVariant::ConeFromCentre,
        PerceptionVariant::AxisPoints,
    ];

    /// Its name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            PerceptionVariant::Standard => "standard",
            PerceptionVariant::TiesByIndex => "ties-by-index",
            PerceptionVariant::ConeFromCentre => "cone-from-centre",
            PerceptionVariant::AxisPoints => "axis-points",
        }
    }

    /// The variant named `name`.
    pub fn named(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|v| v.name() == name)
    }
}

/// What one side's sensors say.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SideEstimate {
    /// Distance from the body's edge to the wall, m (`INFINITY`: no echo).
    pub distance_m: f64,
    /// Angle of the wall relative to the heading, radians: positive when the
    /// wall ahead comes closer (for the right side: approaching it).
    pub orientation_rad: f64,
    /// Whether it came from a line fit.
    pub fitted: bool,
}

/// The controller's view of the situation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Perception {
    /// Right-hand distance RD, m (`INFINITY` when nothing is seen).
    pub rd_m: f64,
    /// Left-hand distance, m (`INFINITY` when nothing is seen).
    pub ld_m: f64,
    /// Front distance FD, m: the nearest echo of the sonars ahead
    /// ([`crate::sim::inputs::Quantity::Fd`]; `INFINITY` when none).
    pub fd_m: f64,
    /// Orientation to the right wall, tenths of a degree (positive: approaching).
    pub orientation_tenths_deg: f64,
    /// Linear velocity (odometry), m/s.
    pub lv_m_s: f64,
    /// Whether the right wall was a fitted line.
    pub right_fitted: bool,
}

impl Perception {
    /// DQ = left distance / RD, eq. (8), clamped to `[0, dq_max]`.
    pub fn dq(&self, dq_max: f64) -> f64 {
        if !self.ld_m.is_finite() || self.rd_m <= 1e-9 {
            dq_max
        } else {
            (self.ld_m / self.rd_m).clamp(0.0, dq_max)
        }
    }
}

/// Turns readings into a [`Perception`].
#[derive(Debug, Clone)]
pub struct Perceiver {
    config: PerceptionConfig,
    angles_rad: Vec<f64>,
    /// Per sensor: the unit vector of its axis, `(cos, sin)` of its angle.
    axes: Vec<Vec2>,
    body_radius_m: f64,
    half_beam_rad: f64,
    /// Per sensor, the unit vectors of its cone's edges (axis minus and
    /// plus the half beam).
    edges: Vec<(Vec2, Vec2)>,
    /// The sensors whose axes are within
    /// [`crate::sim::inputs::FRONT_HALF_ANGLE_DEG`] of the heading: FD's.
    front: Vec<usize>,
    /// How it reads the echoes.
    variant: PerceptionVariant,
}

impl Perceiver {
    /// A perceiver for a ring of `sonar` on a body of `body_radius_m`.
    pub fn new(config: &PerceptionConfig, sonar: &SonarConfig, body_radius_m: f64) -> Self {
        let half_beam_rad = sonar.beam_width_deg.to_radians() / 2.0;
        let edge = |axis: f64, turn: f64| {
            let ray = axis + turn;
            Vec2::new(ray.cos(), ray.sin())
        };
        Self {
            edges: (0..sonar.count)
                .map(|k| {
                    let a = sonar.sensor_angle_rad(k);
                    (edge(a, -half_beam_rad), edge(a, half_beam_rad))
                })
                .collect(),
            config: config.clone(),
            angles_rad: (0..sonar.count)
                .map(|k| sonar.sensor_angle_rad(k))
                .collect(),
            axes: (0..sonar.count)
                .map(|k| {
                    let a = sonar.sensor_angle_rad(k);
                    Vec2::new(a.cos(), a.sin())
                })
                .collect(),
            front: (0..sonar.count)
                .filter(|&k| {
                    sonar.sensor_angle_rad(k).abs()
                        <= crate::sim::inputs::FRONT_HALF_ANGLE_DEG.to_radians() + 1e-9
                })
                .collect(),
            body_radius_m,
            half_beam_rad,
            variant: PerceptionVariant::Standard,
        }
    }

    /// The same perceiver reading the echoes as `variant` does
    /// ([`PerceptionVariant::ConeFromCentre`] changes the readings, not
    /// the perceiver: see [`crate::sim::sonar::SonarRing`]).
    #[must_use]
    pub fn with_variant(mut self, variant: PerceptionVariant) -> Self {
        self.variant = variant;
        self
    }

    /// One side's estimate from `readings` (one per sensor). `right` selects
    /// the side: orientation signs are mirrored for the left.
    pub fn side(&self, readings: &[Option<f64>], right: bool) -> SideEstimate {
        let c = &self.config;
        let (sensors, line) = if right {
            (&c.right_sensors, &c.right_line_sensors)
        } else {
            (&c.left_sensors, &c.left_line_sensors)
        };
        let echoes_of = |set: &[usize]| -> Echoes {
            set.iter()
                .filter_map(|&k| readings.get(k).copied().flatten().map(|r| (k, r)))
                .collect()
        };
        let echoes = echoes_of(sensors);
        let line_echoes = echoes_of(line);
        if line_echoes.len() >= c.min_line_points {
            let checks = if right {
                echoes_of(&c.right_check_sensors)
            } else {
                SmallVec::new()
            };
            if let Some(fit) = self
                .fit_side(&line_echoes)
                .filter(|f| checks.iter().all(|&(k, r)| !self.nearer_than_line(f, k, r)))
            {
                let distance_m = (fit.distance_to_origin - self.body_radius_m).max(0.0);
                // Direction pointing ahead; its angle from the heading.
                let d = if fit.direction.x < 0.0 {
                    -fit.direction
                } else {
                    fit.direction
                };
                let psi = d.y.atan2(d.x);
                return SideEstimate {
                    distance_m,
                    orientation_rad: if right { psi } else { -psi },
                    fitted: true,
                };
            }
        }
        let nearest = if self.variant == PerceptionVariant::TiesByIndex {
            echoes
                .iter()
                .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)))
        } else {
            // A tie goes to the first in the list's order.
            echoes.iter().min_by(|a, b| a.1.total_cmp(&b.1))
        };
        match nearest {
            Some(&(k, r)) => {
                // A sensor at angle phi sees the wall it faces: 90 degrees minus
                // its angle from the heading is how steeply it is approached
                // (90 degrees for the sensor straight ahead).
                let phi = self.angles_rad[k].abs();
                SideEstimate {
                    distance_m: r,
                    orientation_rad: std::f64::consts::FRAC_PI_2 - phi,
                    fitted: false,
                }
            }
            None => SideEstimate {
                distance_m: f64::INFINITY,
                orientation_rad: 0.0,
                fitted: false,
            },
        }
    }

    /// Whether sensor `k`'s echo `r` is clearly nearer than the fitted line
    /// along its cone (something stands between the robot and that wall).
    /// The unit vector of sensor `k`'s cone nearest the angle `beta_rad`:
    /// its axis turned towards `beta_rad` by at most the half beam. A
    /// turn cut at the cone's edge takes the edge's vector computed once
    /// in [`Perceiver::new`], the same bits as its own sine and cosine.
    fn ray_towards(&self, k: usize, beta_rad: f64) -> Vec2 {
        let axis = self.angles_rad[k];
        let off = crate::sim::robot::wrap_angle(beta_rad - axis);
        let turn = off.clamp(-self.half_beam_rad, self.half_beam_rad);
        let (below, above) = self.edges[k];
        if turn == -self.half_beam_rad {
            below
        } else if turn == self.half_beam_rad {
            above
        } else {
            let ray = axis + turn;
            Vec2::new(ray.cos(), ray.sin())
        }
    }

    fn nearer_than_line(&self, fit: &LineFit, k: usize, r: f64) -> bool {
        let from = self.axes[k] * self.body_radius_m;
        // Normal from the robot's centre towards the line.
        let mut n = Vec2::new(-fit.direction.y, fit.direction.x);
        if n.dot(&fit.point) < 0.0 {
            n = -n;
        }
        let u = if self.variant == PerceptionVariant::AxisPoints {
            self.axes[k]
        } else {
            self.ray_towards(k, n.y.atan2(n.x))
        };
        // The echo, placed along that ray, is on the robot's side of the
        // line by more than the tolerance (measured across the line, so a
        // grazing beam's long range does not magnify small angle errors).
        let gap = fit.distance_to_origin - n.dot(&from);
        gap - r * n.dot(&u) > self.config.line_tolerance_m
    }

    /// Fits a line to one side's echoes `(sensor, range)`. A sonar reports
    /// the nearest echo within its cone, which for a straight wall comes
    /// from the ray in the cone closest to the wall's normal. So points are
    /// first placed on the beam axes, a line is fitted, then each point is
    /// re-placed along the ray of its cone closest to that line's normal and
    /// the line refitted (three times). The tolerance applies to the last fit.
    fn fit_side(&self, echoes: &[(usize, f64)]) -> Option<LineFit> {
        let place = |normal_angle: Option<f64>, points: &mut Points| {
            points.clear();
            points.extend(echoes.iter().map(|&(k, r)| {
                let dir = match normal_angle {
                    Some(beta) => self.ray_towards(k, beta),
                    None => self.axes[k],
                };
                self.axes[k] * self.body_radius_m + dir * r
            }));
        };
        let mut points = Points::new();
        place(None, &mut points);
        let mut fit = fit_line(&points, f64::INFINITY)?;
        // Which side of the robot the echoes are on.
        let centroid_side = points.iter().fold(Vec2::zeros(), |a, p| a + p);
        let refits = if self.variant == PerceptionVariant::AxisPoints {
            0
        } else {
            3
        };
        for _ in 0..refits {
            // The normal from the robot's centre towards the line.
            let mut n = Vec2::new(-fit.direction.y, fit.direction.x);
            if n.dot(&centroid_side) < 0.0 {
                n = -n;
            }
            place(Some(n.y.atan2(n.x)), &mut points);
            fit = fit_line(&points, f64::INFINITY)?;
        }
        (fit.max_residual <= self.config.line_tolerance_m).then_some(fit)
    }

    /// The controller's inputs from a full set of readings and the odometry.
    pub fn perceive(&self, readings: &[Option<f64>], velocity_m_s: f64) -> Perception {
        let right = self.side(readings, true);
        let left = self.side(readings, false);
        let fd_m = self
            .front
            .iter()
            .filter_map(|&k| readings.get(k).copied().flatten())
            .fold(f64::INFINITY, f64::min);
        Perception {
            rd_m: right.distance_m,
            ld_m: left.distance_m,
            fd_m,
            orientation_tenths_deg: right.orientation_rad.to_degrees() * 10.0,
            lv_m_s: velocity_m_s,
            right_fitted: right.fitted,
        }
    }
}

/// How the inputs are computed from the sonar ring of `sim`, one line
/// each, for the headers of the FLL and FCL exports: the rules of
/// docs/method.md's "The perception, exactly", with this configuration's
/// sensors and values.
pub fn summary(
    sim: &crate::sim::SimulatorConfig,
    control_period_s: f64,
    max_velocity_m_s: f64,
) -> Vec<String> {
    let (s, c) = (&sim.sonar, &sim.perception);
    let list = |v: &[usize]| {
        v.iter()
            .map(usize::to_string)
            .collect::<Vec<_>>()
            .join(", ")
    };
    let front: Vec<usize> = (0..s.count)
        .filter(|&k| {
            s.sensor_angle_rad(k).abs()
                <= crate::sim::inputs::FRONT_HALF_ANGLE_DEG.to_radians() + 1e-9
        })
        .collect();
    vec![
        "Perception (fuzzy-irl docs/method.md, \"The perception, exactly\"); the Python package fuzzy_irl computes it.".into(),
        format!(
            "Ring: {} sonars, sensor k's axis at k * {} deg counter-clockwise from the heading (0 ahead), on the body's edge {} m from the centre; ranges in m from there; each a {} deg cone of {} rays, nearest hit; {}..{} m, no echo beyond.",
            s.count,
            s.spacing_deg,
            sim.body_radius_m(),
            s.beam_width_deg,
            s.rays_per_beam,
            s.min_range_m,
            s.max_range_m
        ),
        format!(
            "RD, orientation: a total-least-squares line through the echoes of sensors {} (at least {}), placed on the beam axes, then 3 times re-placed along the ray of each cone nearest the line's normal and refitted; accepted if every point is within {} m and no echo of sensors {} is nearer than the line by more than that. RD = line distance - {} m; orientation = the line's angle to the heading, positive approaching, in TENTHS OF A DEGREE.",
            list(&c.right_line_sensors),
            c.min_line_points,
            c.line_tolerance_m,
            list(&c.right_check_sensors),
            sim.body_radius_m()
        ),
        format!(
            "Otherwise RD = the nearest echo of sensors {} (a tie: the first in that order) and orientation = 90 deg - |that sensor's angle|; no echo: RD at its universe's top, orientation 0.",
            list(&c.right_sensors)
        ),
        format!(
            "LD: the same fit on sensors {} (no check), else their nearest echo. DQ = LD / RD in [0, DQ's top] (the top without LD). FD = the nearest echo of sensors {}. Distances capped at their universe's top; LV = odometry, m/s.",
            list(&c.left_line_sensors),
            list(&front)
        ),
        format!(
            "Command: (linear acceleration m/s^2, angular velocity rad/s, counter-clockwise) for {control_period_s} s: v = clamp(v + a * {control_period_s}, 0, {max_velocity_m_s}), then the arc; no rule fired: (0, 0)."
        ),
    ]
}

/// A least-squares line through points.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineFit {
    /// Unit direction.
    pub direction: Vec2,
    /// A point of the line (the points' centroid).
    pub point: Vec2,
    /// Distance from the origin (the robot's centre) to the line.
    pub distance_to_origin: f64,
    /// Largest distance of a point from the line.
    pub max_residual: f64,
}

/// Total least squares: the line through the centroid along the principal
/// axis of the points' scatter; `None` if a point is farther than
/// `tolerance_m` from it or the points do not span a direction.
pub fn fit_line(points: &[Vec2], tolerance_m: f64) -> Option<LineFit> {
    if points.len() < 2 {
        return None;
    }
    let n = points.len() as f64;
    let c = points.iter().fold(Vec2::zeros(), |acc, p| acc + p) / n;
    let mut cov = Matrix2::zeros();
    for p in points {
        let d = p - c;
        cov += d * d.transpose();
    }
    let eig = SymmetricEigen::new(cov);
    let (major, minor) = if eig.eigenvalues[0] >= eig.eigenvalues[1] {
        (0, 1)
    } else {
        (1, 0)
    };
    if eig.eigenvalues[major] <= 1e-12 {
        return None;
    }
    let direction: Vec2 = eig.eigenvectors.column(major).into_owned();
    let normal: Vec2 = eig.eigenvectors.column(minor).into_owned();
    let max_residual = points
        .iter()
        .map(|p| (p - c).dot(&normal).abs())
        .fold(0.0, f64::max);
    (max_residual <= tolerance_m).then_some(LineFit {
        direction,
        point: c,
        distance_to_origin: c.dot(&normal).abs(),
        max_residual,
    })
}

#[cfg(test)]
mod tests;
