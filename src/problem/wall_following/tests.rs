use super::rows::*;
use super::*;
use crate::config::Config;

fn problem() -> WallFollowing {
    Config::embedded_default().unwrap().problem()
}

/// The paper's setting with FD (0–3 m by 0.3) inserted at input `at`,
/// the wall ahead checked over the first `front_horizon_s`.
fn with_fd(at: usize, front_horizon_s: Option<f64>) -> Config {
    let mut c = Config::embedded_default().unwrap();
    let mut fd = c.variables[0].clone();
    fd.name = "FD".into();
    fd.precision = 0.3;
    c.variables.insert(at, fd);
    c.forward_model.front_horizon_s = front_horizon_s;
    c.validate("five").unwrap();
    c
}

/// A column of SF by rows (vectorised, AVX2 where there is AVX2) has
/// the bits of SF example by example, and the portable row the bits of
/// the dispatched one, on the paper's grid for a spread of actions.
#[test]
fn sf_by_rows_has_the_bits_of_sf_one_by_one() {
    sf_by_rows_is_sf_one_by_one(&problem());
}

/// The same on five-input grids: FD last (each situation's row through
/// the scratch row) and FD before orientation and LV (one run).
#[test]
fn sf_by_rows_has_the_bits_of_sf_one_by_one_with_a_wall_ahead() {
    for at in [4, 2] {
        sf_by_rows_is_sf_one_by_one(&with_fd(at, Some(1.5)).problem());
    }
}

fn sf_by_rows_is_sf_one_by_one(p: &WallFollowing) {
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
        let ahead = p.axes.fd.is_some();
        let rows = MotionRows::of_action(p.motions(), p.motion_steps, ia, iw, ahead);
        let consts = RowConstants {
            zero_on_collision: true,
            ..p.row_constants()
        };
        let n = rows.lateral_end_m.len();
        for situation in &p.situations {
            let (mut wide, mut portable) = (vec![0.0; n], vec![0.0; n]);
            sf_row(situation, &rows, &consts, &mut wide);
            if ahead {
                sf_row_portable::<true>(situation, &rows, &consts, &mut portable);
            } else {
                sf_row_portable::<false>(situation, &rows, &consts, &mut portable);
            }
            assert!(
                wide.iter()
                    .zip(&portable)
                    .all(|(x, y)| x.to_bits() == y.to_bits())
            );
        }
    }
}

/// Without a wall ahead (FD at its upper end) a five-input cell scores
/// what its four-input cell does, bit for bit; with one near, driving on
/// at full speed reaches it (SF 0) and braking hard does not.
#[test]
fn a_wall_ahead_is_a_concave_corner_at_fd() {
    let four = problem();
    let five = with_fd(4, Some(1.5)).problem();
    let fd = five.inputs()[4].clone();
    assert_eq!(five.examples().len(), four.examples().len() * fd.steps());
    let actions = crate::problem::ActionGrid::new(four.outputs());
    let mut action = vec![0u16; 2];
    for l in (0..four.examples().len()).step_by(41) {
        let mut cell = four.examples().example(l).to_vec();
        cell.push(fd.steps() as u16 - 1);
        for a in (0..actions.len()).step_by(13) {
            actions.decode(a, &mut action);
            let (s4, s5) = (
                four.score_grid(four.examples().example(l), &action),
                five.score_grid(&cell, &action),
            );
            assert_eq!(s4.to_bits(), s5.to_bits(), "example {l}, action {a}");
        }
    }
    // At the reference, parallel, at full speed, 0.6 m from a wall ahead.
    let near = [0.51, 2.7, 0.0, 0.61, 0.6];
    assert_eq!(five.score(&near, &[0.0, 0.0]), 0.0);
    assert!(five.score(&near, &[-1.0, 0.0]) > 0.0);
    // Full speed covers 0.915 m in the front horizon of 1.5 s: a wall
    // 0.9 m off is reached, one 1.2 m off is not (and SF is then 1).
    assert_eq!(five.score(&[0.51, 2.7, 0.0, 0.61, 0.9], &[0.0, 0.0]), 0.0);
    let far = five.score(&[0.51, 2.7, 0.0, 0.61, 1.2], &[0.0, 0.0]);
    assert!((far - 1.0).abs() < 1e-12, "{far}");
    // Checked over the whole look-ahead (4.25 s), a wall 2.7 m off is
    // reached at full speed only past it.
    let whole = with_fd(4, None).problem();
    assert!(whole.score(&[0.51, 2.7, 0.0, 0.61, 2.7], &[0.0, 0.0]) > 0.9);
    assert_eq!(whole.score(&[0.51, 2.7, 0.0, 0.61, 2.4], &[0.0, 0.0]), 0.0);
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
    // With FD: the farthest reach along the wall over the midpoints that
    // start within the front horizon.
    let (mut forward, mut forward_m) = (0.0f64, 0.0f64);
    if p.axes.fd.is_some() {
        let front = p.model.front_horizon_s.unwrap_or(total);
        for i in (0..n).take_while(|&i| (i as f64) * dt < front - 1e-9 * dt) {
            let tm = (i as f64 + 0.5) * dt;
            forward += velocity(tm) * heading(tm).cos() * dt;
            forward_m = forward_m.max(forward);
        }
    }
    Motion {
        lateral_end_m: lateral,
        lateral_max_m: max,
        lateral_min_m: min,
        velocity_end_m_s: velocity(total),
        theta_end_rad: heading(total),
        forward_m,
    }
}

/// The motion cache (sines shared per (θ₀, ω)) holds, bit for bit, the
/// motions of the definition, on the default model and on one that
/// turns until parallel; built on every core (round 0) or lazily on
/// one thread (round 1).
#[test]
fn the_motion_cache_is_the_definition_bit_for_bit() {
    let mut cfg = Config::embedded_default().unwrap();
    for round in 0..3 {
        if round == 2 {
            // A wall ahead: the reach along the wall too.
            cfg = with_fd(2, Some(1.3));
        }
        if round == 1 {
            cfg.forward_model.turn_until_parallel = !cfg.forward_model.turn_until_parallel;
            cfg.forward_model.hold_acceleration = !cfg.forward_model.hold_acceleration;
        }
        let p = cfg.problem();
        assert!(p.motion_cache.get().is_none(), "built before use");
        if round == 0 {
            p.prepare_scoring();
        }
        let [or, lv, acc, om] = p.motion_steps_vars().map(|(v, _)| v.unwrap());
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
                                m.forward_m,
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

/// The forward model's section reads back what was written, in text and
/// in bincode, with and without `front_horizon_s`; unset, the text has no
/// such key (a four-input `rules.json` keeps its bytes).
#[test]
fn the_forward_model_section_round_trips_and_omits_an_unset_front_horizon() {
    let mut fm = Config::embedded_default().unwrap().forward_model;
    let json = serde_json::to_string(&fm).unwrap();
    assert!(!json.contains("front_horizon_s"), "{json}");
    for front in [None, Some(1.5)] {
        fm.front_horizon_s = front;
        // Every field away from its default, so a field the writer forgot
        // would read back as the default and differ.
        fm.turn_until_parallel = true;
        let json = serde_json::to_string(&fm).unwrap();
        assert_eq!(
            serde_json::from_str::<ForwardModelConfig>(&json).unwrap(),
            fm
        );
        let cfg = bincode::config::standard();
        let bytes = bincode::serde::encode_to_vec(&fm, cfg).unwrap();
        let (back, _): (ForwardModelConfig, usize) =
            bincode::serde::decode_from_slice(&bytes, cfg).unwrap();
        assert_eq!(back, fm);
    }
}
