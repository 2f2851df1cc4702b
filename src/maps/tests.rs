use super::*;

fn settings() -> GeneratorSettings {
    GeneratorSettings::default()
}

#[test]
fn the_same_seed_gives_the_same_bytes() {
    let s = settings();
    for style in [MapStyle::Rooms, MapStyle::Corridors, MapStyle::Mixed] {
        let a = generate_maps(7, 3, style, "m", &s).unwrap();
        let b = generate_maps(7, 3, style, "m", &s).unwrap();
        for (x, y) in a.iter().zip(&b) {
            assert_eq!(to_toml(x), to_toml(y));
        }
        // Map 2 does not depend on how many maps were asked for.
        let one = generate_map(7, 2, style, "m-02", &s).unwrap();
        assert_eq!(to_toml(&one), to_toml(&a[2]));
        let other = generate_maps(8, 3, style, "m", &s).unwrap();
        assert_ne!(to_toml(&other[0]), to_toml(&a[0]));
    }
}

#[test]
fn written_maps_read_back_as_the_same_environment() {
    let s = settings();
    for map in generate_maps(3, 6, MapStyle::Mixed, "m", &s).unwrap() {
        let text = to_toml(&map);
        let back = Environment::from_toml_str(&text, "m.toml", s.sim.body_radius_m()).unwrap();
        assert_eq!(back, map.env, "{text}");
        let again = check_solvable(&back, &s.sim, s.margin_m).unwrap();
        assert_eq!(again, map.check);
    }
}

#[test]
fn mixed_cycles_through_the_three_layouts() {
    let maps = generate_maps(5, 6, MapStyle::Mixed, "m", &settings()).unwrap();
    let kinds: Vec<&str> = maps
        .iter()
        .map(|m| {
            m.env
                .description
                .as_deref()
                .unwrap_or("")
                .split(':')
                .next()
                .unwrap_or("")
        })
        .collect();
    assert_eq!(
        kinds,
        [
            "rooms",
            "corridors",
            "rooms linked by a corridor",
            "rooms",
            "corridors",
            "rooms linked by a corridor"
        ]
    );
}

#[test]
fn collinear_and_repeated_points_are_dropped() {
    let ring = [
        [0.0, 0.0],
        [1.0, 0.0],
        [2.0, 0.0],
        [2.0, 0.0],
        [2.0, 2.0],
        [0.0, 2.0],
        [0.0, 0.0],
    ];
    assert_eq!(
        clean_ring(&ring),
        vec![[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]]
    );
}

#[test]
fn the_embedded_split_has_disjoint_seeds() {
    let s = Suites::embedded().unwrap();
    assert_ne!(s.training.seed, s.evaluation.seed);
    assert_ne!(s.training.prefix, s.evaluation.prefix);
    assert!(s.get("training").is_some() && s.get("evaluation").is_some() && s.get("x").is_none());
}

#[test]
fn a_count_after_a_suite_name_extends_its_stream_with_the_same_maps_first() {
    let radius = crate::sim::SimulatorConfig::default().body_radius_m();
    let twelve = load_suite("validation", radius).unwrap();
    let fourteen = load_suite("validation:14", radius).unwrap();
    assert_eq!(fourteen.len(), 14);
    assert_eq!(&fourteen[..12], &twelve[..]);
    assert_eq!(fourteen[13].name, "val-13");
    assert_eq!(load_suite("validation:3", radius).unwrap()[..], twelve[..3]);
    let s = Suites::embedded().unwrap();
    for bad in [
        "training:0",
        "training:x",
        "training:",
        "training:1001",
        "training:-1",
    ] {
        assert!(
            matches!(s.resolve(bad), Err(MapError::Count { .. })),
            "{bad}"
        );
    }
    // Not a suite's name: left to be read as a path.
    assert!(s.resolve("nosuch:3").unwrap().is_none());
    assert!(s.resolve("configs/suites").unwrap().is_none());
}

mod properties {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

        /// Any seed gives a valid map that passes the solvability check,
        /// with corners in range and a start beside a wall on the right.
        #[test]
        fn any_seed_gives_a_valid_solvable_map(seed in any::<u64>(), index in 0u32..1000, style in 0usize..3) {
            let s = settings();
            let style = [MapStyle::Rooms, MapStyle::Corridors, MapStyle::Mixed][style];
            let map = generate_map(seed, index, style, "p", &s).unwrap();
            let env = Environment::from_toml_str(&to_toml(&map), "p.toml", s.sim.body_radius_m()).unwrap();
            let c = check_solvable(&env, &s.sim, s.margin_m).unwrap();
            prop_assert!(c.min_corner_deg >= 59.5 && c.max_corner_deg <= 300.5, "{c:?}");
            prop_assert!(c.shortest_segment_m >= 0.05);
            prop_assert!(env.max_time_s >= c.path_length_m / 0.2);
            // The wall on the right is the nearest (a tie with the left
            // one mid-way across a narrow corridor), parallel to the heading.
            let h = env.start.heading_deg.to_radians();
            let (right, left) = (Vec2::new(h.sin(), -h.cos()), Vec2::new(-h.sin(), h.cos()));
            let p = env.start_position();
            let walls = env.segments();
            let to_right = cast(&walls, &p, &right, 50.0).unwrap();
            let to_left = cast(&walls, &p, &left, 50.0).unwrap_or(50.0);
            let nearest = walls.iter().map(|w| w.distance(&p)).fold(f64::INFINITY, f64::min);
            prop_assert!(to_right <= to_left + 2e-3, "right {to_right}, left {to_left}");
            prop_assert!(nearest >= to_right - 3e-3, "nearest {nearest}, right {to_right}");
            prop_assert!(to_right <= s.sim.body_radius_m() + s.start_distance_m + 2e-3);
        }
    }
}
