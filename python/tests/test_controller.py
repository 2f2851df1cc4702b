"""The controller, its perception, the sonar and the maps, against the
command line and on bad input."""

import math
import pathlib
import subprocess

import pytest

import fuzzy_irl


def poses_in(m: fuzzy_irl.Map, n: int = 40):
    """Poses along the start's heading and turned, inside map `m`."""
    x0, y0, h0 = m.start
    for i in range(n):
        yield (x0 + 0.02 * i * math.cos(h0), y0 + 0.02 * i * math.sin(h0), h0 + 0.05 * (i - n / 2))


def test_a_rules_file_names_its_inputs_units_and_universes(example_rules):
    c = fuzzy_irl.Controller.from_file(example_rules)
    names = [v["name"] for v in c.inputs]
    assert names == ["RD", "DQ", "orientation", "LV"]
    assert [v["name"] for v in c.outputs] == ["linear_acceleration", "angular_velocity"]
    by_name = {v["name"]: v for v in c.inputs}
    assert by_name["orientation"]["unit"] == "tenths_deg"
    assert by_name["RD"]["lower"] == 0.0 and by_name["RD"]["upper"] > 0.0
    assert c.rule_count > 0
    assert c.control_period_s > 0.0
    assert "RD, DQ, orientation, LV" in repr(c)


def test_act_is_eval_of_the_perceived_inputs(example_rules, fuzzy_irl_bin, tmp_path):
    """act(readings) equals `fuzzy-irl eval` on the row perceive(readings)
    gives, bit for bit (eval prints each float's shortest round trip)."""
    c = fuzzy_irl.Controller.from_file(example_rules)
    rows, acts = [], []
    for name in ["a", "b", "c"]:
        m = fuzzy_irl.load_map(name)
        for v, pose in enumerate(poses_in(m)):
            readings = c.sonar.readings(m, pose, noise_seed=v)
            velocity = 0.01 * v
            p = c.perceive(readings, velocity)
            rows.append([p[i["name"]] for i in c.inputs])
            acts.append(c.act(readings, velocity))
    csv = tmp_path / "rows.csv"
    csv.write_text("\n".join(",".join(repr(x) for x in r) for r in rows) + "\n")
    out = subprocess.run(
        [fuzzy_irl_bin, "eval", "--rules", example_rules, "--input", csv],
        check=True, capture_output=True, text=True,
    ).stdout.splitlines()
    assert out[0] == "linear_acceleration,angular_velocity,fired"
    assert len(out) == len(rows) + 1
    fired = 0
    for line, act, row in zip(out[1:], acts, rows):
        a, w, f = line.split(",")
        assert (float(a), float(w)) == act, row
        assert c.evaluate(row) == {"linear_acceleration": float(a), "angular_velocity": float(w), "fired": f == "1"}
        fired += f == "1"
    assert fired > len(rows) // 2, "the rows should mostly fire rules"


def test_evaluate_takes_a_dict_or_a_sequence(example_rules):
    c = fuzzy_irl.Controller.from_file(example_rules)
    row = {"RD": 0.5, "DQ": 2.0, "orientation": 0.0, "LV": 0.3}
    assert c.evaluate(row) == c.evaluate([0.5, 2.0, 0.0, 0.3])
    with pytest.raises(ValueError, match="missing orientation"):
        c.evaluate({"RD": 0.5, "DQ": 2.0, "LV": 0.3})
    with pytest.raises(ValueError, match="expected 4 values"):
        c.evaluate([0.5, 2.0])
    with pytest.raises(ValueError, match="finite"):
        c.evaluate([0.5, float("nan"), 0.0, 0.3])


def test_the_sonar_is_the_configuration_ring(example_rules):
    s = fuzzy_irl.Controller.from_file(example_rules).sonar
    assert s.count == 16
    angles = s.angles_rad
    assert angles[0] == 0.0 and math.isclose(angles[4], math.pi / 2)
    assert math.isclose(s.mount_radius_m, 0.265)
    assert s.min_range_m < s.max_range_m
    m = fuzzy_irl.load_map("a")
    quiet = s.readings(m, m.start)
    assert quiet == s.readings(m.walls, m.start), "a Map and its segments read the same"
    assert len(quiet) == 16
    assert all(r is None or s.min_range_m <= r <= s.max_range_m for r in quiet)
    noisy = s.readings(m, m.start, noise_seed=7)
    assert noisy == s.readings(m, m.start, noise_seed=7), "the same seed, the same noise"
    assert noisy != quiet


def test_a_wall_straight_ahead_reads_its_distance_from_the_transducer():
    s = fuzzy_irl.Sonar()
    # A wall across the way 2 m ahead of the centre, long.
    wall = [((2.0, -10.0), (2.0, 10.0))]
    r = s.readings(wall, (0.0, 0.0, 0.0))
    assert math.isclose(r[0], 2.0 - s.mount_radius_m, abs_tol=1e-9)
    assert r[8] is None, "nothing behind"


def test_maps_by_name_suite_place_or_file(root):
    assert fuzzy_irl.load_map("b").name == "b"
    e3 = fuzzy_irl.load_map("evaluation:3")
    assert e3.name == "eval-03" and e3.max_time_s > 0 and len(e3.walls) > 4
    f = fuzzy_irl.load_map(str(root / "configs" / "environments" / "c.toml"))
    assert f.name == "c"
    with pytest.raises(ValueError, match="has 12 maps"):
        fuzzy_irl.load_map("evaluation:99")
    with pytest.raises(FileNotFoundError, match="nosuch"):
        fuzzy_irl.load_map("nosuch")


def test_bad_rules_files_raise_naming_the_file(example_rules, tmp_path):
    with pytest.raises(FileNotFoundError, match="absent.json"):
        fuzzy_irl.Controller.from_file(tmp_path / "absent.json")
    text = example_rules.read_text()
    truncated = tmp_path / "truncated.json"
    truncated.write_text(text[: len(text) // 2])
    with pytest.raises(ValueError, match="truncated.json"):
        fuzzy_irl.Controller.from_file(truncated)
    foreign = tmp_path / "foreign.json"
    foreign.write_text('{"hello": 1}')
    with pytest.raises(ValueError, match="foreign.json"):
        fuzzy_irl.Controller.from_file(foreign)
    binary = tmp_path / "binary.json"
    binary.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(ValueError, match="binary.json"):
        fuzzy_irl.Controller.from_file(binary)


def test_bad_readings_raise_saying_what_was_expected(example_rules):
    c = fuzzy_irl.Controller.from_file(example_rules)
    good = [1.0] * 16
    for bad, message in [
        ([1.0] * 15, "expected 16 ranges"),
        (good[:3] + [-0.5] + good[4:], r"readings\[3\]: expected a range >= 0"),
        (good[:5] + [float("nan")] + good[6:], r"readings\[5\]"),
        (good[:1] + [float("inf")] + good[2:], r"readings\[1\]"),
        ("sixteen", "expected a sequence of 16 ranges"),
        (None, "expected a sequence"),
    ]:
        for call in (c.act, c.perceive):
            with pytest.raises(ValueError, match=message):
                call(bad, 0.0)
    with pytest.raises(ValueError, match="velocity"):
        c.act(good, float("nan"))
    with pytest.raises(ValueError, match="walls"):
        c.sonar.readings([((0.0, 0.0), (1.0, float("nan")))], (0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="walls: expected a Map"):
        c.sonar.readings("not walls", (0.0, 0.0, 0.0))


def test_no_echo_reads_as_the_far_end(example_rules):
    c = fuzzy_irl.Controller.from_file(example_rules)
    p = c.perceive([None] * 16, 0.2)
    by_name = {v["name"]: v for v in c.inputs}
    assert p["RD"] == by_name["RD"]["upper"]
    assert p["LV"] == 0.2
