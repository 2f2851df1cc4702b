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

/// Walls laid out for casting a fan of rays from one origin: per segment
/// its first end `a` and its direction `b − a`, each coordinate in an array
/// of its own (the sonar's inner loop, about two thirds of a simulation's
/// time with one cast per ray and segment).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct WallArrays {
    ax: Vec<f64>,
    ay: Vec<f64>,
    ex: Vec<f64>,
    ey: Vec<f64>,
    /// The largest coordinate magnitude of any wall end (at least 1 m).
    extent_m: f64,
}

/// How far (m, times a ray's length: rays are unit vectors), per square
/// metre of the scene's extent `L` (its largest coordinate, at least 1 m),
/// a segment's ends must lie outside a fan's wedge for
/// [`WallArrays::cast_fan`] to skip it. The per-ray computation's cross
/// products carry rounding errors of about `2.2e-16·L²`, which place a
/// computed hit at most about that far (perpendicular to the ray) from a
/// true one; a margin of `1e-9·L²` is millions of times that, so a skipped
/// segment is one that every ray's own computation misses too.
const WEDGE_MARGIN: f64 = 1e-9;

/// The cosine and sine of a sonar cone's half width plus a margin of
/// `1e-7` rad, for [`WallArrays::within_cones`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConeBound {
    /// Cosine of the widened half beam.
    pub cos: f64,
    /// Its sine.
    pub sin: f64,
}

impl ConeBound {
    /// The bound of a cone `half_beam_rad` wide on each side of its axis.
    pub fn new(half_beam_rad: f64) -> Self {
        let (sin, cos) = (half_beam_rad + 1e-7).sin_cos();
        Self { cos, sin }
    }
}

/// How far from a body's centre a wall may be for a ray of `reach` from
/// the body's edge to meet it, with a margin for rounding.
fn reach_limit(radius: f64, reach: f64) -> f64 {
    reach + radius + 1e-6 * (1.0 + reach + radius)
}

/// `a × b`, the z of the cross product.
fn cross(a: &Vec2, b: &Vec2) -> f64 {
    a.x * b.y - a.y * b.x
}

impl WallArrays {
    /// The layout of `walls`.
    pub fn new(walls: &[Segment]) -> Self {
        let mut w = Self::default();
        for s in walls {
            let e = s.b - s.a;
            w.ax.push(s.a.x);
            w.ay.push(s.a.y);
            w.ex.push(e.x);
            w.ey.push(e.y);
        }
        w.extent_m = walls
            .iter()
            .flat_map(|s| [s.a.x, s.a.y, s.b.x, s.b.y])
            .map(f64::abs)
            .fold(1.0, f64::max);
        w
    }

    /// The nearest hit within `max_range` of the rays `origin + t·d` for
    /// the unit vectors `d` in `dirs`: the least (in `f64::total_cmp`'s
    /// order) of [`cast`] over the rays, bit for bit.
    ///
    /// Each ray and segment that is tried is computed with the same
    /// operations as [`Segment::ray_hit`], and `a − origin` and the
    /// numerator of `t` once per segment for the whole fan. When `dirs` go
    /// counterclockwise and span less than a half turn (a sonar cone), a
    /// segment whose two ends lie beyond the margin (see [`WEDGE_MARGIN`])
    /// on the outer side of the fan's first or last ray, or behind the fan,
    /// cannot be hit by any of its rays and is skipped: most of a room's
    /// walls, for a 25° cone.
    pub fn cast_fan(&self, origin: &Vec2, dirs: &[Vec2], max_range: f64) -> Option<f64> {
        self.cast_fan_over(true, 0..self.ax.len(), origin, dirs, max_range)
    }

    /// The segments that a ray of at most `reach` m from any origin within
    /// `radius` m of `centre` can meet (their nearest point within
    /// `reach + radius`, with a margin for rounding), in order, into
    /// `out`: a fan cast over them ([`WallArrays::cast_fan_masked`] with
    /// every mask bit set) gives [`WallArrays::cast_fan`]'s bits for every
    /// such fan, since a segment left out is one no such ray reaches.
    pub fn within(&self, centre: &Vec2, radius: f64, reach: f64, out: &mut Vec<u32>) {
        out.clear();
        let limit = reach_limit(radius, reach);
        for i in 0..self.ax.len() {
            // A NaN distance keeps the segment.
            let d2 = self.nearest_squared(i, centre);
            if d2.is_nan() || d2 <= limit * limit {
                out.push(i as u32);
            }
        }
    }

    /// The squared distance from `centre` to segment `i`'s nearest point.
    fn nearest_squared(&self, i: usize, centre: &Vec2) -> f64 {
        let (ex, ey) = (self.ex[i], self.ey[i]);
        let (wx, wy) = (centre.x - self.ax[i], centre.y - self.ay[i]);
        let len2 = ex * ex + ey * ey;
        let u = if len2 > 0.0 {
            ((wx * ex + wy * ey) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let (dx, dy) = (wx - u * ex, wy - u * ey);
        dx * dx + dy * dy
    }

    /// [`WallArrays::within`], and for each segment kept the bitmask of
    /// the cones of a sonar ring it can lie in (bit `k` for `axes[k]`):
    /// every ray of cone `k` starts on the circle of `radius` round
    /// `centre` at the polar angle of `axes[k]` (world-frame unit vectors)
    /// and points at most a half beam from it, so each of its points is
    /// seen from `centre` within that half beam of the axis; a segment
    /// whose arc (seen from `centre`) lies beyond it, by the margin of
    /// [`ConeBound`], meets none of the cone's rays. A segment that comes within `radius` of `centre`, or
    /// a scene too wide for the margin, gets every bit. At most 64 axes.
    ///
    /// [`WallArrays::cast_fan_masked`] over the segments with bit `k` set
    /// gives [`WallArrays::cast_fan`]'s bits for cone `k`'s fan: a segment
    /// left out is one that no ray of the fan meets, nor comes within
    /// rounding of meeting.
    #[allow(clippy::too_many_arguments)]
    pub fn within_cones(
        &self,
        centre: &Vec2,
        radius: f64,
        reach: f64,
        axes: &[Vec2],
        bound: ConeBound,
        out: &mut Vec<u32>,
        masks: &mut Vec<u64>,
    ) {
        out.clear();
        masks.clear();
        let count = axes.len().min(64);
        let every = if count == 64 {
            u64::MAX
        } else {
            (1u64 << count) - 1
        };
        let (mut axis_x, mut axis_y) = ([0.0; 64], [0.0; 64]);
        for (k, a) in axes.iter().take(count).enumerate() {
            (axis_x[k], axis_y[k]) = (a.x, a.y);
        }
        let ConeBound {
            cos: cos_h,
            sin: sin_h,
        } = bound;
        // Rounding in the angles below is about 1e-16 of the scene's
        // extent over `radius`: far below the margin up to 1 km.
        let sharp = self.extent_m.max(centre.x.abs()).max(centre.y.abs()) <= 1e3
            && radius > 0.0
            && cos_h.is_finite()
            && sin_h.is_finite();
        let inside = radius * (1.0 + 1e-6);
        let limit = reach_limit(radius, reach);
        for i in 0..self.ax.len() {
            // As `within`.
            let d2 = self.nearest_squared(i, centre);
            if !(d2.is_nan() || d2 <= limit * limit) {
                continue;
            }
            let (ex, ey) = (self.ex[i], self.ey[i]);
            let (wx, wy) = (centre.x - self.ax[i], centre.y - self.ay[i]);
            out.push(i as u32);
            if !(sharp && d2 > inside * inside) {
                masks.push(every);
                continue;
            }
            // The ends' directions from `centre`, and their sum `s`: the
            // arc between them (less than a half turn, the segment being
            // off `centre`) is centred on `s`, its half width `h` has
            // cos h = |s| / 2, and cone `k` can meet it when the angle from
            // `s` to its axis is at most h plus the widened half beam:
            // axis · s ≥ |s| cos(h + b) = q/2 · cos b − √(q − q²/4) · sin b
            // for q = |s|², less a margin.
            let (pax, pay) = (-wx, -wy);
            let (pbx, pby) = (pax + ex, pay + ey);
            let ia = 1.0 / (pax * pax + pay * pay).sqrt();
            let ib = 1.0 / (pbx * pbx + pby * pby).sqrt();
            let (sx, sy) = (pax * ia + pbx * ib, pay * ia + pby * ib);
            let q = sx * sx + sy * sy;
            if q.is_nan() || q <= 1e-6 {
                masks.push(every);
                continue;
            }
            let threshold = 0.5 * q * cos_h - (q - 0.25 * q * q).max(0.0).sqrt() * sin_h - 2e-9;
            let mut mask = 0u64;
            for k in 0..count {
                mask |= u64::from(axis_x[k] * sx + axis_y[k] * sy >= threshold) << k;
            }
            masks.push(mask);
        }
    }

    /// [`WallArrays::cast_fan`] over the segments of `among` (indices into
    /// the layout, ascending, as [`WallArrays::within`] and
    /// [`WallArrays::within_cones`] give them) whose mask in `masks` has
    /// `bit` set, without the wedge test (the masks have culled).
    pub fn cast_fan_masked(
        &self,
        among: &[u32],
        masks: &[u64],
        bit: u64,
        origin: &Vec2,
        dirs: &[Vec2],
        max_range: f64,
    ) -> Option<f64> {
        let indices = among
            .iter()
            .zip(masks)
            .filter(|&(_, m)| m & bit != 0)
            .map(|(&i, _)| i as usize);
        self.cast_fan_over(false, indices, origin, dirs, max_range)
    }

    fn cast_fan_over(
        &self,
        try_wedge: bool,
        indices: impl Iterator<Item = usize>,
        origin: &Vec2,
        dirs: &[Vec2],
        max_range: f64,
    ) -> Option<f64> {
        let (Some(first), Some(last)) = (dirs.first(), dirs.last()) else {
            return None;
        };
        // The wedge from `first` counterclockwise to `last`, if the rays
        // make one (each ray inside it, less than a half turn wide).
        let wedge = cross(first, last) >= 0.0
            && (first.dot(last) > 0.0 || dirs.len() == 1)
            && dirs
                .iter()
                .all(|d| cross(first, d) >= 0.0 && cross(d, last) >= 0.0);
        let middle = first + last;
        let extent = self
            .extent_m
            .max(1.0)
            .max(origin.x.abs())
            .max(origin.y.abs());
        let margin = WEDGE_MARGIN * extent * extent;
        // Not finite (a scene beyond 1e154 m): no skipping.
        let wedge = wedge && margin.is_finite() && try_wedge;
        // The least hit so far as the bits of `t` read as an `i64`: valid
        // hits are `-0.0` (`i64::MIN`) or `≥ +0.0` (bits increasing with
        // the value), so the least key is the least hit in
        // `f64::total_cmp`'s order; no hit is `i64::MAX`. Taken without a
        // branch per ray.
        let mut best = i64::MAX;
        for i in indices {
            let (ex, ey) = (self.ex[i], self.ey[i]);
            let wx = self.ax[i] - origin.x;
            let wy = self.ay[i] - origin.y;
            if wedge {
                let wa = Vec2::new(wx, wy);
                let wb = Vec2::new(wx + ex, wy + ey);
                // Non-short-circuit `&` and `|`: one well-predicted branch.
                let right_of_first = (cross(first, &wa) < -margin) & (cross(first, &wb) < -margin);
                let left_of_last = (cross(last, &wa) > margin) & (cross(last, &wb) > margin);
                let behind = (middle.dot(&wa) < -margin) & (middle.dot(&wb) < -margin);
                if right_of_first | left_of_last | behind {
                    continue;
                }
            }
            let t_num = wx * ey - wy * ex;
            for d in dirs {
                let denom = d.x * ey - d.y * ex;
                let t = t_num / denom;
                let u = (wx * d.y - wy * d.x) / denom;
                let hit = (denom.abs() >= 1e-12)
                    & (t >= 0.0)
                    & (0.0..=1.0).contains(&u)
                    & (t <= max_range);
                let key = if hit { t.to_bits() as i64 } else { i64::MAX };
                best = best.min(key);
            }
        }
        (best != i64::MAX).then(|| f64::from_bits(best as u64))
    }
}

/// The angles (rad) of a beam's `rays` from its axis, evenly spread from
/// `-half_beam_rad` to `half_beam_rad` (one ray: on the axis).
pub fn ray_offsets_rad(rays: usize, half_beam_rad: f64) -> impl Iterator<Item = f64> {
    (0..rays).map(move |i| {
        if rays == 1 {
            0.0
        } else {
            -half_beam_rad + 2.0 * half_beam_rad * i as f64 / (rays - 1) as f64
        }
    })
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

    /// `n` segments with both ends uniform in the square of half side
    /// `half_m` round the origin.
    fn random_walls(rng: &mut impl rand::RngExt, n: usize, half_m: f64) -> Vec<Segment> {
        (0..n)
            .map(|_| {
                seg(
                    rng.random_range(-half_m..half_m),
                    rng.random_range(-half_m..half_m),
                    rng.random_range(-half_m..half_m),
                    rng.random_range(-half_m..half_m),
                )
            })
            .collect()
    }

    /// The fan cast is the per-ray cast, bit for bit, on random walls and
    /// rays (hits, misses, rays from the segments' own lines, and ranges
    /// that cut hits off), and so is the fan cast over the walls within
    /// reach.
    #[test]
    fn a_fan_cast_is_the_least_of_the_per_ray_casts_bit_for_bit() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(7);
        let (mut hits, mut misses, mut culled) = (0, 0, 0);
        for case in 0..5000 {
            let n = rng.random_range(0..40);
            let mut walls = random_walls(&mut rng, n, 5.0);
            let origin = Vec2::new(rng.random_range(-3.0..3.0), rng.random_range(-3.0..3.0));
            if case % 10 == 0 && n > 0 {
                // The origin on a wall's line, and a wall through it.
                walls.push(seg(origin.x - 1.0, origin.y, origin.x + 1.0, origin.y));
            }
            let rays = rng.random_range(1..8);
            let base: f64 = rng.random_range(-4.0..4.0);
            let dirs: Vec<Vec2> = (0..rays)
                .map(|k| unit(base + 0.05 * k as f64 + if case % 7 == 0 { 0.0 } else { 1e-3 }))
                .collect();
            if case % 5 == 0 {
                // Walls that end on the fan's edge rays, or just beside them.
                for (d, k) in [(dirs[0], 1.0), (dirs[rays - 1], -1.0)] {
                    let r: f64 = rng.random_range(0.5..4.0);
                    let tip = origin + d * r;
                    let side = Vec2::new(-d.y, d.x) * k;
                    let nudge = [0.0, 1e-12, -1e-12, 1e-8][case % 4];
                    let end = tip + side * nudge;
                    let out = end - side * rng.random_range(0.1..2.0);
                    walls.push(Segment { a: end, b: out });
                    walls.push(Segment { a: out, b: end });
                }
            }
            let range = if case % 3 == 0 { 1.5 } else { 6.5 };
            // A scene kilometres wide, seen from far from the origin.
            let (walls, origin, range) = if case % 11 == 0 {
                let shift = Vec2::new(2500.0, -1800.0);
                let far: Vec<Segment> = walls
                    .iter()
                    .map(|w| Segment {
                        a: w.a * 300.0 + shift,
                        b: w.b * 300.0 + shift,
                    })
                    .collect();
                (far, origin * 300.0 + shift, range * 300.0)
            } else {
                (walls, origin, range)
            };
            let per_ray = dirs
                .iter()
                .filter_map(|d| cast(&walls, &origin, d, range))
                .min_by(f64::total_cmp);
            let arrays = WallArrays::new(&walls);
            let fan = arrays.cast_fan(&origin, &dirs, range);
            assert_eq!(
                per_ray.map(f64::to_bits),
                fan.map(f64::to_bits),
                "case {case}"
            );
            // Over the walls within reach of a body round the origin only
            // (the origin on its edge): the same bits.
            let radius: f64 = rng.random_range(0.0..0.5);
            let centre = origin - unit(rng.random_range(-4.0..4.0)) * radius;
            let mut near = Vec::new();
            arrays.within(&centre, radius, range, &mut near);
            culled += walls.len() - near.len();
            let every = vec![1u64; near.len()];
            let among = arrays.cast_fan_masked(&near, &every, 1, &origin, &dirs, range);
            assert_eq!(
                fan.map(f64::to_bits),
                among.map(f64::to_bits),
                "case {case}, near"
            );
            if fan.is_some() {
                hits += 1;
            } else {
                misses += 1;
            }
        }
        assert!(hits > 500 && misses > 100, "{hits} hits, {misses} misses");
        assert!(culled > 10_000, "only {culled} walls were out of reach");
    }

    /// Over the walls within a ring's reach, each cone's fan cast over the
    /// walls of its mask is the fan cast over every wall, bit for bit: on
    /// random walls (some through the body, some ending on a cone's edge
    /// seen from the centre), rings and headings.
    #[test]
    fn a_cone_s_cast_over_its_masked_walls_is_its_cast_over_every_wall() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(11);
        let (mut hits, mut left_out) = (0, 0usize);
        for case in 0..3000 {
            let centre = Vec2::new(rng.random_range(-3.0..3.0), rng.random_range(-3.0..3.0));
            let radius: f64 = rng.random_range(0.05..0.5);
            let count = rng.random_range(4..=16);
            let spacing: f64 = rng.random_range(0.2..(std::f64::consts::TAU / count as f64));
            let half: f64 = rng.random_range(0.0..1.4);
            let rays = rng.random_range(1..=7);
            let heading: f64 = rng.random_range(-4.0..4.0);
            let n = rng.random_range(0..30);
            let mut walls = random_walls(&mut rng, n, 6.0);
            if case % 4 == 0 {
                // A wall through the body.
                let d = unit(rng.random_range(-4.0..4.0));
                walls.push(Segment {
                    a: centre - d,
                    b: centre + d * radius * 0.5,
                });
            }
            let axes: Vec<Vec2> = (0..count)
                .map(|k| unit(heading + k as f64 * spacing))
                .collect();
            if case % 3 == 0 {
                // Walls that end on a cone's edge seen from the centre.
                let k = rng.random_range(0..count);
                for sign in [-1.0, 1.0] {
                    let edge = unit(heading + k as f64 * spacing + sign * half);
                    let tip = centre + edge * rng.random_range(0.6..5.0);
                    let out = tip + unit(rng.random_range(-4.0..4.0)) * rng.random_range(0.1..2.0);
                    walls.push(Segment { a: tip, b: out });
                }
            }
            let arrays = WallArrays::new(&walls);
            let (mut near, mut masks) = (Vec::new(), Vec::new());
            let reach = 6.5;
            arrays.within_cones(
                &centre,
                radius,
                reach,
                &axes,
                ConeBound::new(half),
                &mut near,
                &mut masks,
            );
            assert_eq!(near.len(), masks.len());
            for (k, axis) in axes.iter().enumerate() {
                let origin = centre + axis * radius;
                let base = heading + k as f64 * spacing;
                let dirs: Vec<Vec2> = ray_offsets_rad(rays, half)
                    .map(|off| unit(base + off))
                    .collect();
                let all = arrays.cast_fan(&origin, &dirs, reach);
                let masked = arrays.cast_fan_masked(&near, &masks, 1 << k, &origin, &dirs, reach);
                assert_eq!(
                    all.map(f64::to_bits),
                    masked.map(f64::to_bits),
                    "case {case}, cone {k}"
                );
                hits += usize::from(all.is_some());
                left_out += masks.iter().filter(|m| *m & (1 << k) == 0).count();
            }
        }
        assert!(hits > 5000, "{hits} hits");
        assert!(
            left_out > 100_000,
            "only {left_out} walls left out of a cone"
        );
    }

    #[test]
    fn distance_to_segment_interior_and_ends() {
        let s = seg(0.0, 0.0, 4.0, 0.0);
        assert_eq!(s.distance(&Vec2::new(2.0, 3.0)), 3.0);
        assert_eq!(s.distance(&Vec2::new(7.0, 4.0)), 5.0);
        assert_eq!(s.length(), 4.0);
    }
}
