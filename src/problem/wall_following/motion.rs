//! The motion part of the forward model: how the robot moves over the
//! look-ahead relative to a straight wall on its right, for a start
//! orientation and velocity and an action. It does not depend on RD, DQ,
//! LD or FD, so it is computed once per grid (orientation, LV,
//! acceleration, angular velocity) and cached.

use rayon::prelude::*;

use super::{TENTHS_DEG_PER_RAD, WallFollowing};

/// How the robot moves over the look-ahead, relative to a straight wall on
/// its right: lateral displacement towards that wall (positive: closer).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motion {
    /// Lateral displacement at the end, m.
    pub lateral_end_m: f64,
    /// Largest lateral displacement along the path (closest to the right wall), m.
    pub lateral_max_m: f64,
    /// Smallest lateral displacement along the path (closest to the left wall), m.
    pub lateral_min_m: f64,
    /// Velocity at the end, m/s.
    pub velocity_end_m_s: f64,
    /// Heading relative to the wall at the end, rad (positive: approaching).
    pub theta_end_rad: f64,
    /// The largest displacement along the wall within the front horizon
    /// (`forward_model.front_horizon_s`), m: how far the body reaches
    /// towards a wall ahead. Computed only when FD is an input (0 otherwise).
    pub forward_m: f64,
}

/// Every grid motion with its orientation term.
#[derive(Debug, Clone)]
pub(super) struct MotionCache {
    /// [`Motion`] of every grid (orientation, LV, acceleration, angular
    /// velocity), row-major in that order.
    pub(super) motions: Vec<Motion>,
    /// [`WallFollowing::orientation_term`] of every motion, in the same order.
    pub(super) orientation_terms: Vec<f64>,
}

/// The sines (and, with a wall ahead, the cosines) of the heading at every
/// midpoint of the integration, for one (θ₀, ω).
pub(super) struct Headings {
    sines: Vec<f64>,
    cosines: Vec<f64>,
}

impl WallFollowing {
    /// The motion cache: built by [`crate::problem::Problem::prepare_scoring`]
    /// on every core, or here, on this thread, on first use.
    pub(super) fn motions(&self) -> &MotionCache {
        self.motion_cache
            .get_or_init(|| self.build_motion_cache(false))
    }

    /// The grid values of the motion's four variables (orientation, LV,
    /// acceleration, angular velocity); an orientation or LV that is not
    /// an input has the one value of the nominal situation
    /// ([`WallFollowing::nominal`]).
    pub(super) fn motion_values(&self) -> [Vec<f64>; 4] {
        self.motion_steps_vars().map(|(var, nominal)| match var {
            Some(v) => (0..v.steps() as u16).map(|i| v.value(i)).collect(),
            None => vec![nominal],
        })
    }

    /// Every grid motion, row-major over (orientation, LV, acceleration,
    /// angular velocity), on every core if `parallel` (each motion is a
    /// pure function of its four values; the same bits either way).
    pub(super) fn build_motion_cache(&self, parallel: bool) -> MotionCache {
        let steps = self.motion_steps;
        let values = self.motion_values();
        let total: usize = steps.iter().product();
        let heading = |k: usize| {
            let (i, l) = (k / steps[3], k % steps[3]);
            self.headings(values[0][i] / TENTHS_DEG_PER_RAD, values[3][l])
        };
        let n_headings = steps[0] * steps[3];
        let headings: Vec<Headings> = if parallel {
            (0..n_headings).into_par_iter().map(heading).collect()
        } else {
            (0..n_headings).map(heading).collect()
        };
        // Velocity profiles per (LV, acceleration), few and cheap.
        let profiles: Vec<(Vec<f64>, f64)> = (0..steps[1] * steps[2])
            .map(|k| self.velocity_profile(values[1][k / steps[2]], values[2][k % steps[2]]))
            .collect();
        let motion = |mut k: usize| {
            let mut idx = [0usize; 4];
            for d in (0..4).rev() {
                idx[d] = k % steps[d];
                k /= steps[d];
            }
            let (velocities, v_end) = &profiles[idx[1] * steps[2] + idx[2]];
            self.integrate_profile(
                values[0][idx[0]] / TENTHS_DEG_PER_RAD,
                values[3][idx[3]],
                velocities,
                *v_end,
                &headings[idx[0] * steps[3] + idx[3]],
            )
        };
        let motions: Vec<Motion> = if parallel {
            (0..total).into_par_iter().map(motion).collect()
        } else {
            (0..total).map(motion).collect()
        };
        let orientation_terms = motions
            .iter()
            .map(|m| self.orientation_term(m.theta_end_rad * TENTHS_DEG_PER_RAD))
            .collect();
        MotionCache {
            motions,
            orientation_terms,
        }
    }

    /// The cached motion when all four values lie exactly on their grids
    /// (an orientation or LV that is not an input must be its nominal value).
    pub(super) fn cached_motion(&self, values: [f64; 4]) -> Option<&Motion> {
        let mut index = 0usize;
        for ((var, nominal), x) in self.motion_steps_vars().into_iter().zip(values) {
            match var {
                Some(var) => {
                    let i = var.nearest_index(x);
                    if var.value(i) != x {
                        return None;
                    }
                    index = index * var.steps() + usize::from(i);
                }
                None if x.to_bits() == nominal.to_bits() => {}
                None => return None,
            }
        }
        self.motions().motions.get(index)
    }

    /// The motion part of the prediction, which does not depend on the
    /// distances: heading `θ(t) = θ₀ − ω·min(t, turn_s)`, velocity
    /// `v(t) = clamp(v₀ + a·t, 0, v_max)` (with `hold_acceleration`; else `a`
    /// acts for one control period only), integrated with the midpoint rule
    /// in steps of at most 50 ms over `control_period_s + horizon_s`.
    pub fn motion(
        &self,
        theta0_rad: f64,
        v0_m_s: f64,
        accel_m_s2: f64,
        omega_rad_s: f64,
    ) -> Motion {
        let headings = self.headings(theta0_rad, omega_rad_s);
        let (velocities, v_end) = self.velocity_profile(v0_m_s, accel_m_s2);
        self.integrate_profile(theta0_rad, omega_rad_s, &velocities, v_end, &headings)
    }

    /// The look-ahead `control_period_s + horizon_s`, its number of
    /// midpoint steps (at most 50 ms each) and their length.
    pub(super) fn integration_steps(&self) -> (f64, usize, f64) {
        let total = self.model.control_period_s + self.model.horizon_s;
        let n = (total / 0.05).ceil().max(1.0) as usize;
        (total, n, total / n as f64)
    }

    /// How many of the integration's midpoints lie within the front
    /// horizon (all of them without one).
    fn front_steps(&self) -> usize {
        let (total, n, dt) = self.integration_steps();
        match self.model.front_horizon_s {
            Some(h) if h < total => ((h / dt) - 1e-9).ceil().max(0.0) as usize,
            _ => n,
        }
    }

    /// The heading at time `t` of a turn at `omega_rad_s` from `theta0_rad`.
    fn heading_at(&self, theta0_rad: f64, omega_rad_s: f64, t: f64) -> f64 {
        let (total, _, _) = self.integration_steps();
        let turn = self.model.turn_s.min(total);
        let aligning = self.model.turn_until_parallel && theta0_rad * omega_rad_s > 0.0;
        if aligning {
            // Turning towards parallel: stop there.
            let th = theta0_rad - omega_rad_s * t;
            if theta0_rad > 0.0 {
                th.max(0.0)
            } else {
                th.min(0.0)
            }
        } else {
            theta0_rad - omega_rad_s * t.min(turn)
        }
    }

    /// The heading's sines at every midpoint of the integration (and, when
    /// FD is an input, its cosines over the front horizon): they depend on
    /// (θ₀, ω) alone, so the motion cache shares them across every
    /// (LV, acceleration).
    fn headings(&self, theta0_rad: f64, omega_rad_s: f64) -> Headings {
        let (_, n, dt) = self.integration_steps();
        let heading = |i: usize| {
            let tm = (i as f64 + 0.5) * dt;
            self.heading_at(theta0_rad, omega_rad_s, tm)
        };
        let n_front = if self.axes.fd.is_some() {
            self.front_steps()
        } else {
            0
        };
        Headings {
            sines: (0..n).map(|i| heading(i).sin()).collect(),
            cosines: (0..n_front).map(|i| heading(i).cos()).collect(),
        }
    }

    /// The velocity at every midpoint of the integration and at its end,
    /// from `v0_m_s` under `accel_m_s2`: it depends on (LV, acceleration)
    /// alone, so the motion cache shares it across every (θ₀, ω).
    fn velocity_profile(&self, v0_m_s: f64, accel_m_s2: f64) -> (Vec<f64>, f64) {
        let vmax = self.sf.max_velocity_m_s;
        let t_ctrl = self.model.control_period_s;
        let (total, n, dt) = self.integration_steps();
        let accel_until = if self.model.hold_acceleration {
            total
        } else {
            t_ctrl
        };
        let v0 = v0_m_s.clamp(0.0, vmax);
        let velocity = |t: f64| (v0 + accel_m_s2 * t.min(accel_until)).clamp(0.0, vmax);
        let midpoints = (0..n).map(|i| velocity((i as f64 + 0.5) * dt)).collect();
        (midpoints, velocity(total))
    }

    /// The motion from the velocity profile (`velocities` at the
    /// midpoints, `v_end` at the end) and the heading's sines and cosines.
    fn integrate_profile(
        &self,
        theta0_rad: f64,
        omega_rad_s: f64,
        velocities: &[f64],
        v_end: f64,
        headings: &Headings,
    ) -> Motion {
        let (total, _, dt) = self.integration_steps();
        let (mut lateral, mut max, mut min) = (0.0f64, 0.0f64, 0.0f64);
        for (&v, &sin) in velocities.iter().zip(&headings.sines) {
            lateral += v * sin * dt;
            max = max.max(lateral);
            min = min.min(lateral);
        }
        // The farthest the body reaches towards a wall ahead.
        let (mut forward, mut forward_m) = (0.0f64, 0.0f64);
        for (&v, &cos) in velocities.iter().zip(&headings.cosines) {
            forward += v * cos * dt;
            forward_m = forward_m.max(forward);
        }
        Motion {
            lateral_end_m: lateral,
            lateral_max_m: max,
            lateral_min_m: min,
            velocity_end_m_s: v_end,
            theta_end_rad: self.heading_at(theta0_rad, omega_rad_s, total),
            forward_m,
        }
    }
}
