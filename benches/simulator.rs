//! Control steps per second of the simulator on environment (b): sonar ring
//! (16 sensors × 5 rays), perception and controller, one thread.
//!
//! Then the sonar's ray casting alone, along the fuzzy controller's path in
//! (b): every beam's 5 rays cast one by one against every wall
//! (`geometry::cast`, the simulator's way before the fan cast) against
//! `WallArrays::cast_fan` and against the sonar's way, per step the cone
//! masks of the near walls (`within_cones`) and each fan over its masked
//! walls (the same bits, tested in `sim::geometry` and asserted here),
//! and their ratios from the medians of 7 alternating timings in this run.
//!
//! Also the fuzzy controller with its firing index against the same
//! controller trying every rule (`FuzzyController::unindexed`): the same
//! run, asserted, and their ratio of steps per second from 7 alternating
//! timings.
//!
//! `cargo bench --bench simulator`; criterion's throughput is in control
//! steps (elements) per second, and in beams for the casts.

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use fuzzy_irl::Config;
use fuzzy_irl::controller::FuzzyController;
use fuzzy_irl::sim::episode::run_episode;
use fuzzy_irl::sim::geometry::{ConeBound, Vec2, WallArrays, cast, ray_offsets_rad, unit};
use fuzzy_irl::sim::{Controller, Environment};

fn learned(config: &Config) -> FuzzyController {
    let problem = std::sync::Arc::new(config.problem());
    let rules = fuzzy_irl::survey::learn_rule_base(problem, config).expect("learning");
    FuzzyController::new(rules).expect("wall-following rules")
}

fn bench(c: &mut Criterion) {
    let config = Config::embedded_default().expect("config");
    let envs = Environment::shipped(config.simulator.body_radius_m()).expect("environments");
    let env = &envs[1];
    let route = fuzzy_irl::maps::route_of(env, &config.simulator).expect("(b) has a route");
    let setup = config.batch_setup().run_setup(env, Some(&route));
    let fuzzy = learned(&config);
    let baseline = config.baseline();
    let mut group = c.benchmark_group("simulator_env_b");
    let mut run = |name: &str, make: &dyn Fn() -> Box<dyn Controller>| {
        let steps = run_episode(setup, make().as_mut(), 0, 1).metrics.steps;
        group.throughput(Throughput::Elements(steps as u64));
        group.bench_function(format!("{name}_{steps}_steps"), |b| {
            b.iter(|| run_episode(setup, make().as_mut(), 0, 1).metrics.steps)
        });
    };
    run("fuzzy", &|| Box::new(fuzzy.clone()));
    run("fuzzy_unindexed", &|| Box::new(fuzzy.clone().unindexed()));
    run("baseline", &|| Box::new(baseline.clone()));
    group.finish();
    // The firing index against every rule tried, in one run: the same
    // episode (asserted), medians of 7 alternating timings.
    let indexed = || run_episode(setup, &mut fuzzy.clone(), 0, 1);
    let unindexed = || run_episode(setup, &mut fuzzy.clone().unindexed(), 0, 1);
    assert_eq!(indexed().metrics, unindexed().metrics, "the same run");
    assert_eq!(indexed().path, unindexed().path, "the same path");
    let steps = indexed().metrics.steps as f64;
    let (slow, fast) = alternating_medians(&unindexed, &indexed);
    println!(
        "(b), the default learned rule base ({} rules): every rule tried {:.0} steps/s, the firing index {:.0} steps/s: {:.2}x",
        fuzzy.rule_base().rules.len(),
        steps / slow,
        steps / fast,
        slow / fast
    );

    casts(c, &config, &fuzzy, env, "b");
    let training = fuzzy_irl::maps::load_suite("training", config.simulator.body_radius_m())
        .expect("the training suite");
    if let Some(busiest) = training.iter().max_by_key(|e| e.segments().len()) {
        casts(c, &config, &fuzzy, busiest, &busiest.name);
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);

/// The sonar's casts along the fuzzy controller's path in `env`: per ray
/// against every wall, and by fans; their ratio.
fn casts(
    c: &mut Criterion,
    config: &Config,
    fuzzy: &FuzzyController,
    env: &Environment,
    name: &str,
) {
    // The fans of every control step along the fuzzy controller's path.
    let setup = config.batch_setup().run_setup(env, None);
    let path = run_episode(setup, &mut fuzzy.clone(), 0, 1).path;
    let sonar = &config.simulator.sonar;
    let radius = config.simulator.body_radius_m();
    let half = sonar.beam_width_deg.to_radians() / 2.0;
    let n = sonar.rays_per_beam;
    let mut fans: Vec<(Vec2, Vec<Vec2>)> = Vec::new();
    // Per step, the body's centre and its sensors' axes.
    let mut steps: Vec<(Vec2, Vec<Vec2>)> = Vec::new();
    for w in path.windows(2) {
        let heading = (w[1].y - w[0].y).atan2(w[1].x - w[0].x);
        let axes: Vec<Vec2> = (0..sonar.count)
            .map(|k| unit(heading + sonar.sensor_angle_rad(k)))
            .collect();
        for (k, axis) in axes.iter().enumerate() {
            let angle = heading + sonar.sensor_angle_rad(k);
            let rays = ray_offsets_rad(n, half).map(|o| unit(angle + o)).collect();
            fans.push((w[0] + axis * radius, rays));
        }
        steps.push((w[0], axes));
    }
    let walls = env.segments();
    let arrays = WallArrays::new(&walls);
    let range = sonar.max_range_m;
    let per_ray = || {
        fans.iter()
            .filter_map(|(o, rays)| {
                rays.iter()
                    .filter_map(|d| cast(&walls, o, d, range))
                    .min_by(f64::total_cmp)
            })
            .sum::<f64>()
    };
    let fan = || {
        fans.iter()
            .filter_map(|(o, rays)| arrays.cast_fan(o, rays, range))
            .sum::<f64>()
    };
    // The sonar's way: per step the near walls and their cone masks, then
    // each fan over its masked walls.
    let bound = ConeBound::new(half);
    let masked = || {
        let (mut near, mut masks) = (Vec::new(), Vec::new());
        let mut readings = Vec::with_capacity(fans.len());
        for (step, (centre, axes)) in fans.chunks(sonar.count).zip(&steps) {
            arrays.within_cones(centre, radius, range, axes, bound, &mut near, &mut masks);
            readings.extend(step.iter().enumerate().filter_map(|(k, (o, rays))| {
                arrays.cast_fan_masked(&near, &masks, 1 << k, o, rays, range)
            }));
        }
        readings.iter().sum::<f64>()
    };
    assert_eq!(per_ray().to_bits(), fan().to_bits(), "the same readings");
    assert_eq!(per_ray().to_bits(), masked().to_bits(), "the same readings");
    let mut group = c.benchmark_group(format!("sonar_casts_{name}"));
    group.throughput(Throughput::Elements(fans.len() as u64));
    group.bench_function("per_ray_every_wall", |b| b.iter(|| black_box(per_ray())));
    group.bench_function("fan_cast", |b| b.iter(|| black_box(fan())));
    group.bench_function("masked_fan_cast", |b| b.iter(|| black_box(masked())));
    group.finish();
    let (slow, fast) = alternating_medians(&per_ray, &fan);
    let (_, fastest) = alternating_medians(&per_ray, &masked);
    println!(
        "sonar casts on {name}, {} beams of {n} rays against {} walls: per ray {:.2} ms, fan {:.2} ms, masked fans {:.2} ms: the fan cast is {:.2}x faster, the masked fans {:.2}x",
        fans.len(),
        walls.len(),
        slow * 1e3,
        fast * 1e3,
        fastest * 1e3,
        slow / fast,
        slow / fastest
    );
}

/// The median wall times (s) of 7 alternating runs of `slow` and `fast`,
/// in one run of the bench (a slow minute slows both).
fn alternating_medians<T>(slow: &dyn Fn() -> T, fast: &dyn Fn() -> T) -> (f64, f64) {
    let time = |f: &dyn Fn() -> T| {
        let t = std::time::Instant::now();
        black_box(f());
        t.elapsed().as_secs_f64()
    };
    let (mut a, mut b): (Vec<f64>, Vec<f64>) = (0..7).map(|_| (time(slow), time(fast))).unzip();
    a.sort_by(f64::total_cmp);
    b.sort_by(f64::total_cmp);
    (a[3], b[3])
}
