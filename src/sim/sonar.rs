//! A ring of ultrasonic sensors: each beam is a cone modelled by several
//! rays (the nearest hit wins), with Gaussian range noise from a seeded
//! stream. A reading beyond the range is "no echo".

use rand::Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

use crate::sim::geometry::{ConeBound, Segment, Vec2, WallArrays, ray_offsets_rad, unit};
use crate::sim::robot::RobotState;

/// Most rays per beam (`rays_per_beam`).
pub const MAX_RAYS: usize = 64;

/// The most sensors of a ring (`count`), one bit each in a cone mask.
pub const MAX_SENSORS: usize = 64;

/// Scratch of [`SonarRing::read_arrays`]: the walls within the sonar's
/// reach this step and the cones each can lie in, kept by the caller so
/// that a run's steps allocate nothing.
#[derive(Debug, Clone, Default)]
pub struct SonarScratch {
    near: Vec<u32>,
    masks: Vec<u64>,
}

/// Sonar ring parameters (defaults: a Nomad 200's 16 Polaroid sensors).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SonarConfig {
    /// Number of sensors; sensor `k` points at `k · spacing_deg` from the
    /// heading (counter-clockwise: sensor 0 ahead, 4 left, 12 right).
    pub count: usize,
    /// Angle between neighbouring sensors, degrees.
    pub spacing_deg: f64,
    /// Shortest measurable range, m (closer echoes read as this).
    pub min_range_m: f64,
    /// Longest measurable range, m (farther: no echo).
    pub max_range_m: f64,
    /// Full width of a beam's cone, degrees.
    pub beam_width_deg: f64,
    /// Rays per beam, spread evenly over the cone.
    pub rays_per_beam: usize,
    /// Standard deviation of the Gaussian range noise, m.
    pub noise_sd_m: f64,
}

impl Default for SonarConfig {
    fn default() -> Self {
        Self {
            count: 16,
            spacing_deg: 22.5,
            min_range_m: 0.15,
            max_range_m: 6.5,
            beam_width_deg: 25.0,
            rays_per_beam: 5,
            noise_sd_m: 0.01,
        }
    }
}

impl SonarConfig {
    /// Checks the values; returns the offending field and what was expected.
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        if self.count < 4 || self.count > MAX_SENSORS {
            return Err((
                "count",
                format!("4 to {MAX_SENSORS} sensors, got {}", self.count),
            ));
        }
        if !(self.spacing_deg.is_finite() && self.spacing_deg > 0.0) {
            return Err((
                "spacing_deg",
                format!("an angle > 0, got {}", self.spacing_deg),
            ));
        }
        if !(self.min_range_m >= 0.0
            && self.min_range_m < self.max_range_m
            && self.max_range_m.is_finite())
        {
            return Err((
                "max_range_m",
                format!(
                    "0 <= min_range_m < max_range_m, got {} and {}",
                    self.min_range_m, self.max_range_m
                ),
            ));
        }
        if !(self.beam_width_deg >= 0.0 && self.beam_width_deg < 180.0) {
            return Err((
                "beam_width_deg",
                format!("a width in [0, 180), got {}", self.beam_width_deg),
            ));
        }
        if self.rays_per_beam < 1 || self.rays_per_beam > MAX_RAYS {
            return Err((
                "rays_per_beam",
                format!("1 to {MAX_RAYS} rays, got {}", self.rays_per_beam),
            ));
        }
        if !(self.noise_sd_m >= 0.0 && self.noise_sd_m.is_finite()) {
            return Err((
                "noise_sd_m",
                format!("a standard deviation >= 0, got {}", self.noise_sd_m),
            ));
        }
        Ok(())
    }

    /// Angle of sensor `k` from the heading, radians.
    pub fn sensor_angle_rad(&self, k: usize) -> f64 {
        crate::sim::robot::wrap_angle((k as f64 * self.spacing_deg).to_radians())
    }
}

/// A ring of sonars mounted on the body's edge.
#[derive(Debug, Clone)]
pub struct SonarRing {
    config: SonarConfig,
    body_radius_m: f64,
    /// Per sensor: its axis in the robot's frame (a unit vector, x ahead,
    /// y left) and the directions of its rays in that frame.
    beams: Vec<(Vec2, Vec<Vec2>)>,
    /// Every ray's angle from its beam's axis is within this bound.
    bound: ConeBound,
    noise: Option<Normal<f64>>,
}

/// `v` turned by the angle whose cosine and sine are `cos`, `sin`.
fn turned(v: &Vec2, cos: f64, sin: f64) -> Vec2 {
    Vec2::new(cos * v.x - sin * v.y, sin * v.x + cos * v.y)
}

impl SonarRing {
    /// A ring on a body of `body_radius_m`, from a checked configuration.
    pub fn new(config: &SonarConfig, body_radius_m: f64) -> Self {
        let half = config.beam_width_deg.to_radians() / 2.0;
        let offsets: Vec<f64> = ray_offsets_rad(config.rays_per_beam, half).collect();
        let beams = (0..config.count)
            .map(|k| {
                let axis = config.sensor_angle_rad(k);
                (unit(axis), offsets.iter().map(|o| unit(axis + o)).collect())
            })
            .collect();
        let noise = (config.noise_sd_m > 0.0)
            .then(|| Normal::new(0.0, config.noise_sd_m).ok())
            .flatten();
        Self {
            config: config.clone(),
            body_radius_m,
            beams,
            bound: ConeBound::new(half),
            noise,
        }
    }

    /// The configuration.
    pub fn config(&self) -> &SonarConfig {
        &self.config
    }

    /// Reads every sensor: range from the transducer in metres, `None` for
    /// no echo. Writes into `out` (one entry per sensor).
    pub fn read<R: Rng + ?Sized>(
        &self,
        walls: &[Segment],
        robot: &RobotState,
        rng: &mut R,
        out: &mut Vec<Option<f64>>,
    ) {
        self.read_arrays(
            &WallArrays::new(walls),
            robot,
            rng,
            out,
            &mut SonarScratch::default(),
        );
    }

    /// [`SonarRing::read`] on walls already laid out for casting (a run
    /// lays them out once); `near` is scratch for the walls within the
    /// sonar's reach this step, kept by the caller so that a run's steps
    /// allocate nothing.
    pub fn read_arrays<R: Rng + ?Sized>(
        &self,
        walls: &WallArrays,
        robot: &RobotState,
        rng: &mut R,
        out: &mut Vec<Option<f64>>,
        scratch: &mut SonarScratch,
    ) {
        let SonarScratch { near, masks } = scratch;
        out.clear();
        let c = &self.config;
        // The robot-frame directions turned by the heading: one sine and
        // cosine per reading instead of one per ray.
        let (sin, cos) = robot.heading_rad.sin_cos();
        let mut dirs = [Vec2::zeros(); MAX_RAYS];
        let mut axes = [Vec2::zeros(); MAX_SENSORS];
        let count = self.beams.len().min(MAX_SENSORS);
        for (slot, (axis, _)) in axes.iter_mut().zip(&self.beams) {
            *slot = turned(axis, cos, sin);
        }
        // The walls any beam can reach this step, and the cones each can
        // lie in.
        walls.within_cones(
            &robot.position,
            self.body_radius_m,
            c.max_range_m,
            &axes[..count],
            self.bound,
            near,
            masks,
        );
        for (k, (_, rays)) in self.beams.iter().enumerate().take(count) {
            let origin = robot.position + axes[k] * self.body_radius_m;
            let n = rays.len().min(MAX_RAYS);
            for (slot, d) in dirs.iter_mut().zip(rays) {
                *slot = turned(d, cos, sin);
            }
            let nearest = walls.cast_fan_masked(
                near.as_slice(),
                masks.as_slice(),
                1u64 << k,
                &origin,
                &dirs[..n],
                c.max_range_m,
            );
            let reading = nearest.and_then(|r| {
                let noisy = r + self.noise.map_or(0.0, |n| n.sample(rng));
                (noisy <= c.max_range_m).then(|| noisy.max(c.min_range_m))
            });
            out.push(reading);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;

    #[test]
    fn readings_see_a_wall_on_the_right_and_nothing_beyond_range() {
        let walls = [Segment {
            a: Vec2::new(-20.0, -1.0),
            b: Vec2::new(20.0, -1.0),
        }];
        let cfg = SonarConfig {
            noise_sd_m: 0.0,
            ..SonarConfig::default()
        };
        let ring = SonarRing::new(&cfg, 0.265);
        let robot = RobotState {
            position: Vec2::zeros(),
            heading_rad: 0.0,
            velocity_m_s: 0.0,
        };
        let mut out = Vec::new();
        ring.read(
            &walls,
            &robot,
            &mut Xoshiro256PlusPlus::seed_from_u64(1),
            &mut out,
        );
        assert_eq!(out.len(), 16);
        // Sensor 12 points right (-90 degrees): 1 m minus the body radius.
        assert!((out[12].unwrap() - 0.735).abs() < 1e-9, "{:?}", out[12]);
        // The cone's edge rays make the oblique sensors read short of the axis.
        let axis_45 = (1.0 - 0.265 * 45f64.to_radians().sin()) / 45f64.to_radians().sin();
        assert!(out[14].unwrap() < axis_45);
        // Ahead, the cone's lowest ray (-12.5 degrees) reaches the wall at 1/sin(12.5).
        assert!((out[0].unwrap() - 1.0 / 12.5f64.to_radians().sin()).abs() < 1e-9);
        // Left: nothing within 6.5 m.
        assert_eq!(out[4], None);
        for r in out.iter().flatten() {
            assert!(*r >= 0.15 && *r <= 6.5);
        }
    }
}
