//! The perception's tests: each rule on hand geometry.

use super::*;
use crate::sim::geometry::Segment;
use crate::sim::robot::RobotState;
use crate::sim::sonar::SonarRing;
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

const R: f64 = 0.265;

fn perceive(walls: &[Segment], heading_deg: f64, noise: f64) -> Perception {
    let sonar = SonarConfig {
        noise_sd_m: noise,
        ..SonarConfig::default()
    };
    let ring = SonarRing::new(&sonar, R);
    let p = Perceiver::new(&PerceptionConfig::default(), &sonar, R);
    let robot = RobotState {
        position: Vec2::zeros(),
        heading_rad: heading_deg.to_radians(),
        velocity_m_s: 0.4,
    };
    let mut out = Vec::new();
    ring.read(
        walls,
        &robot,
        &mut Xoshiro256PlusPlus::seed_from_u64(5),
        &mut out,
    );
    p.perceive(&out, 0.4)
}

fn wall(y: f64) -> Segment {
    Segment {
        a: Vec2::new(-30.0, y),
        b: Vec2::new(30.0, y),
    }
}

#[test]
fn straight_wall_gives_distance_and_orientation() {
    // Wall 0.8 m to the right of the centre: RD = 0.8 - R.
    for heading in [-20.0, -10.0, 0.0, 10.0, 20.0] {
        let p = perceive(&[wall(-0.8)], heading, 0.0);
        assert!(p.right_fitted, "heading {heading}: {p:?}");
        let expected_rd = 0.8 - R;
        assert!(
            (p.rd_m - expected_rd).abs() < 0.01,
            "heading {heading}: {p:?}"
        );
        // Heading right (negative) approaches the right wall: positive orientation.
        assert!(
            (p.orientation_tenths_deg + heading * 10.0).abs() < 10.0,
            "heading {heading}: {p:?}"
        );
        // On the left, at most the same wall far behind.
        assert!(p.ld_m > 3.0, "heading {heading}: {p:?}");
    }
}

/// A wall across the way at `x_m` ahead of the centre.
fn across(x_m: f64) -> Segment {
    Segment {
        a: Vec2::new(x_m, -30.0),
        b: Vec2::new(x_m, 30.0),
    }
}

#[test]
fn the_front_distance_is_the_nearest_echo_of_the_sonars_ahead() {
    // Straight ahead at 1 m: sensor 0 on the heading sees it at 1 − R.
    let p = perceive(&[across(1.0)], 0.0, 0.0);
    assert!((p.fd_m - (1.0 - R)).abs() < 1e-9, "{p:?}");
    // Nothing ahead (a wall behind only).
    let p = perceive(&[across(-1.0)], 0.0, 0.0);
    assert_eq!(p.fd_m, f64::INFINITY, "{p:?}");
    // A wall beside the robot, parallel to the heading, enters the
    // front cone obliquely: farther than it is to the side.
    let p = perceive(&[wall(-0.8)], 0.0, 0.0);
    assert!(p.fd_m.is_finite() && p.fd_m > p.rd_m + 0.5, "{p:?}");
    // Heading 30° off the wall's normal: sensor 15 (−22.5°) points 7.5°
    // off the normal, its cone holds the normal, and its echo comes
    // along it from where the sensor sits on the body's edge (to the
    // sonar model's spacing of rays in a cone).
    let p = perceive(&[across(1.0)], 30.0, 0.0);
    let expected = 1.0 - R * 7.5f64.to_radians().cos();
    assert!((p.fd_m - expected).abs() < 1e-3, "{p:?} vs {expected}");
    // A wall 60° off the heading is outside the front cone (±35°
    // with the beams): whatever is seen is no nearer than at 30°.
    let p = perceive(&[across(1.0)], 60.0, 0.0);
    assert!(p.fd_m > expected + 0.05, "{p:?}");
}

#[test]
fn noisy_straight_wall_still_fits() {
    let p = perceive(&[wall(-0.8)], 5.0, 0.01);
    assert!(p.right_fitted);
    assert!((p.rd_m - 0.535).abs() < 0.08, "{p:?}");
}

#[test]
fn corridor_gives_both_distances() {
    let p = perceive(&[wall(-0.8), wall(1.2)], 0.0, 0.0);
    assert!((p.rd_m - 0.535).abs() < 0.01, "{p:?}");
    assert!((p.ld_m - 0.935).abs() < 0.01, "{p:?}");
    assert!((p.dq(2.7) - 0.935 / 0.535).abs() < 0.05);
}

#[test]
fn convex_corner_falls_back_to_the_nearest_sensor() {
    // The wall on the right ends just behind the robot and turns away
    // (a convex corner): the right points do not lie on one line.
    let walls = [
        Segment {
            a: Vec2::new(-10.0, -0.8),
            b: Vec2::new(-0.3, -0.8),
        },
        Segment {
            a: Vec2::new(-0.3, -0.8),
            b: Vec2::new(-0.3, -10.0),
        },
    ];
    let sonar = SonarConfig {
        noise_sd_m: 0.0,
        ..SonarConfig::default()
    };
    let p = Perceiver::new(&PerceptionConfig::default(), &sonar, R);
    let ring = SonarRing::new(&sonar, R);
    let robot = RobotState {
        position: Vec2::zeros(),
        heading_rad: 0.0,
        velocity_m_s: 0.4,
    };
    let mut out = Vec::new();
    ring.read(
        &walls,
        &robot,
        &mut Xoshiro256PlusPlus::seed_from_u64(5),
        &mut out,
    );
    let right = p.side(&out, true);
    assert!(!right.fitted, "{right:?} from {out:?}");
    let (k, r) = PerceptionConfig::default()
        .right_sensors
        .iter()
        .filter_map(|&k| out[k].map(|r| (k, r)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap();
    assert_eq!(right.distance_m, r);
    let phi = sonar.sensor_angle_rad(k).abs();
    assert!((right.orientation_rad - (std::f64::consts::FRAC_PI_2 - phi)).abs() < 1e-12);
}

#[test]
fn a_wall_ahead_rejects_the_fit_and_reads_as_a_steep_approach() {
    // Right wall 0.535 m from the body, a wall across the way 0.7 m ahead:
    // the fit is rejected, the right sensor is still the nearest.
    let walls = [
        wall(-0.8),
        Segment {
            a: Vec2::new(0.965, -5.0),
            b: Vec2::new(0.965, 5.0),
        },
    ];
    let p = perceive(&walls, 0.0, 0.0);
    assert!(!p.right_fitted, "{p:?}");
    assert!(
        (p.rd_m - 0.535).abs() < 1e-9 && p.orientation_tenths_deg == 0.0,
        "{p:?}"
    );
    // 0.4 m ahead, the wall ahead is the nearest: a head-on approach.
    let walls = [
        wall(-0.8),
        Segment {
            a: Vec2::new(0.665, -5.0),
            b: Vec2::new(0.665, 5.0),
        },
    ];
    let p = perceive(&walls, 0.0, 0.0);
    assert!(!p.right_fitted, "{p:?}");
    assert!((p.orientation_tenths_deg - 900.0).abs() < 1e-9, "{p:?}");
    // Far ahead (4 m), the same wall does not disturb the fit.
    let far = [
        wall(-0.8),
        Segment {
            a: Vec2::new(4.265, -5.0),
            b: Vec2::new(4.265, 5.0),
        },
    ];
    let p = perceive(&far, 0.0, 0.0);
    assert!(p.right_fitted, "{p:?}");
}

#[test]
fn nothing_seen_is_infinitely_far() {
    let p = perceive(&[], 0.0, 0.0);
    assert!(p.rd_m.is_infinite() && p.ld_m.is_infinite());
    assert_eq!(p.dq(2.7), 2.7);
}

#[test]
fn line_fit_recovers_a_known_line() {
    let pts: Vec<Vec2> = (0..5)
        .map(|i| Vec2::new(i as f64, 2.0 + 0.5 * i as f64))
        .collect();
    let f = fit_line(&pts, 1e-9).unwrap();
    assert!((f.direction.y / f.direction.x - 0.5).abs() < 1e-9);
    assert!((f.distance_to_origin - 2.0 / 1.25f64.sqrt()).abs() < 1e-9);
    let mut bent = pts.clone();
    bent[4].y += 0.5;
    assert!(fit_line(&bent, 0.05).is_none());
}

/// The three other readings of the perception, each on the case that
/// tells it: a tie in the fallback, an oblique wall's fit.
#[test]
fn each_variant_changes_what_it_says_and_nothing_else() {
    let sonar = SonarConfig::default();
    let p = Perceiver::new(&PerceptionConfig::default(), &sonar, R);
    let ties = p.clone().with_variant(PerceptionVariant::TiesByIndex);
    // No fit (two right echoes), sensors 15 and 12 tie at 0.15 m: the
    // list order (0, 15, 14, ...) takes 15 (67.5°), by index 12 (0°).
    let mut r = vec![None; 16];
    r[15] = Some(0.15);
    r[12] = Some(0.15);
    let (a, b) = (p.perceive(&r, 0.0), ties.perceive(&r, 0.0));
    assert!(!a.right_fitted && a.rd_m == b.rd_m);
    assert!((a.orientation_tenths_deg - 675.0).abs() < 1e-9, "{a:?}");
    assert!(b.orientation_tenths_deg.abs() < 1e-9, "{b:?}");
    // Without a tie the two agree.
    r[12] = Some(0.2);
    assert_eq!(p.perceive(&r, 0.0), ties.perceive(&r, 0.0));
    // A straight wall approached at 20°: the re-placement recovers the
    // distance; echoes left on the axes do not.
    let robot = RobotState {
        position: Vec2::zeros(),
        heading_rad: (-20f64).to_radians(),
        velocity_m_s: 0.0,
    };
    let mut readings = Vec::new();
    let mut quiet = sonar.clone();
    quiet.noise_sd_m = 0.0;
    SonarRing::new(&quiet, R).read(
        &[wall(-0.8)],
        &robot,
        &mut Xoshiro256PlusPlus::seed_from_u64(1),
        &mut readings,
    );
    let placed = p.perceive(&readings, 0.0);
    let axis = p
        .clone()
        .with_variant(PerceptionVariant::AxisPoints)
        .perceive(&readings, 0.0);
    assert!((placed.rd_m - (0.8 - R)).abs() < 0.01, "{placed:?}");
    assert!(
        (axis.rd_m - placed.rd_m).abs() > 0.01 || !axis.right_fitted,
        "{axis:?} against {placed:?}"
    );
    assert_eq!(
        PerceptionVariant::named("cone-from-centre"),
        Some(PerceptionVariant::ConeFromCentre)
    );
    assert_eq!(PerceptionVariant::named("nosuch"), None);
}
