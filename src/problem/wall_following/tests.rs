use super::rows::*;
use super::*;
use crate::config::Config;

fn problem() -> WallFollowing {
    Config::embedded_default().unwrap().problem()
}

/// A column of SF by rows (vectorised, AVX2 where there is AVX2) has
/// the bits of SF example by example, and the portable row the bits of
/// the dispatched one, on the paper's grid for a spread of actions.
#[test]
fn sf_by_rows_has_the_bits_of_sf_one_by_one() {
    let p = problem();
    p.prepare_scoring();
    let actions = crate::problem::ActionGrid::new(p.outputs());
    let mut action = vec![0u16; p.outputs().len()];
    let mut column = vec![0.0; p.examples().len()];
    for a in (0..actions.len()).step_by(29) {
        actions.decode(a, &mut action);
        p.score_examples(&action, &mut column);
        for (l, &s) in column.iter().enumerate() {
            let one = p.score_grid(p.examples().example(l), &action);
            assert_eq!(s.to_bits(), one.to_bits(), "action {a}, example {l}");
        }
        let [ia, iw] = p.output_pos.map(|i| usize::from(action[i]));
        let rows = MotionRows::of_action(p.motions(), p.motion_steps, ia, iw);
        let consts = RowConstants {
            zero_on_collision: true,
            ..p.row_constants()
        };
        let n = rows.lateral_end_m.len();
        for situation in &p.situations {
            let (mut wide, mut portable) = (vec![0.0; n], vec![0.0; n]);
            sf_row(situation, &rows, &consts, &mut wide);
            sf_row_portable(situation, &rows, &consts, &mut portable);
            assert!(
                wide.iter()
                    .zip(&portable)
                    .all(|(x, y)| x.to_bits() == y.to_bits())
            );
        }
    }
}

#[test]
fn perfect_state_scores_one() {
    let p = problem();
    // At the reference distance, parallel, at full speed, doing nothing.
    let s = p.score(&[0.51, 2.7, 0.0, 0.61], &[0.0, 0.0]);
    assert!((s - 1.0).abs() < 1e-12, "{s}");
}

#[test]
fn turning_away_from_an_approach_is_better_than_turning_into_it() {
    let p = problem();
    let toward = p.score(&[0.6, 2.7, 200.0, 0.5], &[0.0, -0.5]);
    let away = p.score(&[0.6, 2.7, 200.0, 0.5], &[0.0, 0.5]);
    assert!(away > toward, "{away} vs {toward}");
}

#[test]
fn driving_into_the_wall_collides_and_stops() {
    let p = problem();
    let pr = p.predict(0.2, 2.7, 450.0, 0.6, 1.0, -1.0);
    assert!(pr.collided);
    assert_eq!((pr.rd_m, pr.velocity_m_s), (0.0, 0.0));
}

#[test]
fn corridor_halves_the_reference_and_slows_down() {
    let p = problem();
    // RD 0.4, LD 0.3*0.4... use DQ 1.2: LD 0.48, width 0.88 < 1.02.
    let pr = p.predict(0.4, 1.2, 0.0, 0.5, 0.0, 0.0);
    assert!((pr.reference_m - 0.44).abs() < 1e-12);
    assert!(pr.target_velocity_m_s < 0.61);
    let open = p.predict(0.4, 2.7, 0.0, 0.5, 0.0, 0.0);
    assert_eq!(open.reference_m, 0.51);
}

#[test]
fn scores_lie_in_unit_interval_on_the_whole_grid() {
    let p = problem();
    let ex = p.examples();
    assert_eq!(ex.len(), 27_360);
    let mut x = [0.0; 4];
    for l in (0..ex.len()).step_by(97) {
        for (j, &i) in ex.example(l).iter().enumerate() {
            x[j] = p.inputs()[j].value(i);
        }
        for a in [-1.0, 0.0, 1.0] {
            for w in [-1.0, 0.0, 1.0] {
                let s = p.score(&x, &[a, w]);
                assert!((0.0..=1.0).contains(&s), "{s}");
                // The cached motion gives exactly the direct prediction.
                let direct = p.score_prediction(&p.predict(x[0], x[1], x[2], x[3], a, w));
                assert_eq!(s.to_bits(), direct.to_bits());
                let idx = [
                    p.outputs()[0].nearest_index(a),
                    p.outputs()[1].nearest_index(w),
                ];
                assert_eq!(p.score_grid(ex.example(l), &idx).to_bits(), s.to_bits());
            }
        }
    }
}

/// The motion as first written: one sine per midpoint, no sharing.
fn motion_by_the_definition(p: &WallFollowing, th0: f64, v0: f64, a: f64, w: f64) -> Motion {
    let vmax = p.sf.max_velocity_m_s;
    let t_ctrl = p.model.control_period_s;
    let total = t_ctrl + p.model.horizon_s;
    let turn = p.model.turn_s.min(total);
    let until = if p.model.hold_acceleration {
        total
    } else {
        t_ctrl
    };
    let v0 = v0.clamp(0.0, vmax);
    let velocity = |t: f64| (v0 + a * t.min(until)).clamp(0.0, vmax);
    let aligning = p.model.turn_until_parallel && th0 * w > 0.0;
    let heading = |t: f64| {
        if aligning {
            let th = th0 - w * t;
            if th0 > 0.0 { th.max(0.0) } else { th.min(0.0) }
        } else {
            th0 - w * t.min(turn)
        }
    };
    let n = (total / 0.05).ceil().max(1.0) as usize;
    let dt = total / n as f64;
    let (mut lateral, mut max, mut min) = (0.0f64, 0.0f64, 0.0f64);
    for i in 0..n {
        let tm = (i as f64 + 0.5) * dt;
        lateral += velocity(tm) * heading(tm).sin() * dt;
        max = max.max(lateral);
        min = min.min(lateral);
    }
    Motion {
        lateral_end_m: lateral,
        lateral_max_m: max,
        lateral_min_m: min,
        velocity_end_m_s: velocity(total),
        theta_end_rad: heading(total),
    }
}

/// The motion cache (sines shared per (θ₀, ω)) holds, bit for bit, the
/// motions of the definition, on the default model and on one that
/// turns until parallel; built on every core (round 0) or lazily on
/// one thread (round 1).
#[test]
fn the_motion_cache_is_the_definition_bit_for_bit() {
    let mut cfg = Config::embedded_default().unwrap();
    for round in 0..2 {
        if round == 1 {
            cfg.forward_model.turn_until_parallel = !cfg.forward_model.turn_until_parallel;
            cfg.forward_model.hold_acceleration = !cfg.forward_model.hold_acceleration;
        }
        let p = cfg.problem();
        assert!(p.motion_cache.get().is_none(), "built before use");
        if round == 0 {
            p.prepare_scoring();
        }
        let [or, lv, acc, om] = p.motion_vars();
        let mut k = 0;
        for i in 0..or.steps() as u16 {
            for j in 0..lv.steps() as u16 {
                for a in 0..acc.steps() as u16 {
                    for w in 0..om.steps() as u16 {
                        let th0 = or.value(i) / TENTHS_DEG_PER_RAD;
                        let want = motion_by_the_definition(
                            &p,
                            th0,
                            lv.value(j),
                            acc.value(a),
                            om.value(w),
                        );
                        let bits = |m: &Motion| {
                            [
                                m.lateral_end_m,
                                m.lateral_max_m,
                                m.lateral_min_m,
                                m.velocity_end_m_s,
                                m.theta_end_rad,
                            ]
                            .map(f64::to_bits)
                        };
                        assert_eq!(bits(&p.motions().motions[k]), bits(&want), "motion {k}");
                        k += 1;
                    }
                }
            }
        }
    }
}
