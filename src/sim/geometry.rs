//! Plane geometry of walls: segments, ray casts, distances (metres).

use nalgebra::Vector2;

/// A point or direction in the world frame, metres.
pub type Vec2 = Vector2<f64>;

/// A wall segment from `a` to `b`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    /// One end.
    pub a: Vec2,
    /// The other end.
    pub b: Vec2,
}

impl Segment {
    /// Length of the segment.
    pub fn length(&self) -> f64 {
        (self.b - self.a).norm()
    }

    /// Distance along the ray `origin + t·dir` (unit `dir`, `t ≥ 0`) to the
    /// segment, if the ray hits it.
    pub fn ray_hit(&self, origin: &Vec2, dir: &Vec2) -> Option<f64> {
        let e = self.b - self.a;
        let denom = dir.x * e.y - dir.y * e.x;
        if denom.abs() < 1e-12 {
            return None;
        }
        let w = self.a - origin;
        let t = (w.x * e.y - w.y * e.x) / denom;
        let u = (w.x * dir.y - w.y * dir.x) / denom;
        (t >= 0.0 && (0.0..=1.0).contains(&u)).then_some(t)
    }

    /// The point of the segment nearest to `p`.
    pub fn closest_point(&self, p: &Vec2) -> Vec2 {
        let e = self.b - self.a;
        let len2 = e.norm_squared();
        if len2 == 0.0 {
            return self.a;
        }
        let s = ((p - self.a).dot(&e) / len2).clamp(0.0, 1.0);
        self.a + e * s
    }

    /// Distance from `p` to the segment.
    pub fn distance(&self, p: &Vec2) -> f64 {
        (p - self.closest_point(p)).norm()
    }
}

/// Nearest hit of a ray among `walls`, within `max_range`.
pub fn cast(walls: &[Segment], origin: &Vec2, dir: &Vec2, max_range: f64) -> Option<f64> {
    walls
        .iter()
        .filter_map(|w| w.ray_hit(origin, dir))
        .filter(|&t| t <= max_range)
        .min_by(f64::total_cmp)
}

/// The unit vector at `angle_rad` from +x.
pub fn unit(angle_rad: f64) -> Vec2 {
    Vec2::new(angle_rad.cos(), angle_rad.sin())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn seg(ax: f64, ay: f64, bx: f64, by: f64) -> Segment {
        Segment {
            a: Vec2::new(ax, ay),
            b: Vec2::new(bx, by),
        }
    }

    #[test]
    fn ray_hits_a_segment_in_front_only() {
        let s = seg(2.0, -3.0, 2.0, 3.0);
        let o = Vec2::zeros();
        assert!((s.ray_hit(&o, &unit(0.0)).unwrap() - 2.0).abs() < 1e-12);
        let diag = s.ray_hit(&o, &unit(std::f64::consts::FRAC_PI_4)).unwrap();
        assert!((diag - 2.0 * 2f64.sqrt()).abs() < 1e-12);
        assert!(s.ray_hit(&o, &unit(std::f64::consts::PI)).is_none());
        assert!(s.ray_hit(&o, &unit(1.2)).is_none(), "passes above the end");
        assert!(
            s.ray_hit(&o, &unit(std::f64::consts::FRAC_PI_2)).is_none(),
            "parallel"
        );
    }

    #[test]
    fn cast_takes_the_nearest_hit_within_range() {
        let walls = [seg(3.0, -1.0, 3.0, 1.0), seg(1.5, -1.0, 1.5, 1.0)];
        let o = Vec2::zeros();
        assert_eq!(cast(&walls, &o, &unit(0.0), 6.5), Some(1.5));
        assert_eq!(cast(&walls, &o, &unit(0.0), 1.0), None);
    }

    #[test]
    fn distance_to_segment_interior_and_ends() {
        let s = seg(0.0, 0.0, 4.0, 0.0);
        assert_eq!(s.distance(&Vec2::new(2.0, 3.0)), 3.0);
        assert_eq!(s.distance(&Vec2::new(7.0, 4.0)), 5.0);
        assert_eq!(s.length(), 4.0);
    }
}
