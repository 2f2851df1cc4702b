//! A Nomad 200-like robot: round body, synchro drive (a translational
//! velocity and a turning rate), velocity kept in `[0, v_max]`.

use crate::sim::geometry::{Segment, Vec2};

/// Pose and velocity of the robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotState {
    /// Centre, world frame, metres.
    pub position: Vec2,
    /// Heading, radians counter-clockwise from +x.
    pub heading_rad: f64,
    /// Translational velocity, m/s.
    pub velocity_m_s: f64,
}

impl RobotState {
    /// Applies a command for one control period `dt_s`: the velocity
    /// becomes `clamp(v + a·dt, 0, v_max)` at once, then the robot moves
    /// along the arc of that velocity and turning rate `omega_rad_s`
    /// (exact integration of the unicycle model).
    pub fn step(&mut self, accel_m_s2: f64, omega_rad_s: f64, dt_s: f64, v_max_m_s: f64) {
        let v = (self.velocity_m_s + accel_m_s2 * dt_s).clamp(0.0, v_max_m_s);
        let th = self.heading_rad;
        let dth = omega_rad_s * dt_s;
        if dth.abs() < 1e-9 {
            self.position += Vec2::new(th.cos(), th.sin()) * (v * dt_s);
        } else {
            let r = v / omega_rad_s;
            self.position +=
                Vec2::new((th + dth).sin() - th.sin(), th.cos() - (th + dth).cos()) * r;
        }
        self.heading_rad = wrap_angle(th + dth);
        self.velocity_m_s = v;
    }

    /// Whether a body of `radius_m` touches a wall.
    pub fn collides(&self, walls: &[Segment], radius_m: f64) -> bool {
        walls.iter().any(|w| w.distance(&self.position) < radius_m)
    }
}

/// An angle in `(−π, π]`.
pub fn wrap_angle(a: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    let mut x = a % two_pi;
    if x <= -std::f64::consts::PI {
        x += two_pi;
    } else if x > std::f64::consts::PI {
        x -= two_pi;
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, PI};

    fn at_origin(v: f64) -> RobotState {
        RobotState {
            position: Vec2::zeros(),
            heading_rad: 0.0,
            velocity_m_s: v,
        }
    }

    #[test]
    fn straight_motion_and_velocity_limits() {
        let mut r = at_origin(0.5);
        r.step(1.0, 0.0, 0.25, 0.61);
        assert!((r.velocity_m_s - 0.61).abs() < 1e-12);
        assert!((r.position.x - 0.61 * 0.25).abs() < 1e-12);
        r.step(-10.0, 0.0, 0.25, 0.61);
        assert_eq!(r.velocity_m_s, 0.0);
    }

    #[test]
    fn quarter_circle_ends_where_geometry_says() {
        // v = 0.5, omega = 0.5: radius 1; a quarter turn takes pi seconds.
        let mut r = at_origin(0.5);
        let n = 100;
        for _ in 0..n {
            r.step(0.0, 0.5, PI / n as f64, 0.61);
        }
        assert!((r.position.x - 1.0).abs() < 1e-9, "{:?}", r.position);
        assert!((r.position.y - 1.0).abs() < 1e-9);
        assert!((r.heading_rad - FRAC_PI_2).abs() < 1e-9);
    }

    #[test]
    fn turning_in_place_and_wrapping() {
        let mut r = at_origin(0.0);
        r.step(0.0, 1.0, 4.0, 0.61);
        assert_eq!(r.position, Vec2::zeros());
        assert!((r.heading_rad - (4.0 - 2.0 * PI)).abs() < 1e-12);
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-12);
    }

    #[test]
    fn collision_is_body_touching_a_wall() {
        let w = [Segment {
            a: Vec2::new(-5.0, 0.3),
            b: Vec2::new(5.0, 0.3),
        }];
        assert!(!at_origin(0.0).collides(&w, 0.265));
        assert!(at_origin(0.0).collides(&w, 0.31));
    }
}
