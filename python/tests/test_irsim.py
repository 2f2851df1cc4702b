"""The IR-SIM example (examples/irsim/) goes round its room with the
shipped example rule base: a lap, no collision, and a picture."""

import importlib.util
import sys


def test_the_irsim_example_completes_a_lap(root, example_rules, tmp_path, capsys):
    spec = importlib.util.spec_from_file_location("irsim_drive", root / "examples" / "irsim" / "drive.py")
    drive = importlib.util.module_from_spec(spec)
    sys.modules["irsim_drive"] = drive
    spec.loader.exec_module(drive)
    picture = tmp_path / "irsim.png"
    code = drive.main(["--rules", str(example_rules), "--picture", str(picture)])
    out = capsys.readouterr().out
    assert code == 0, out
    assert "1 lap(s), 0 collision(s)" in out, out
    assert picture.stat().st_size > 1000


def test_the_scan_becomes_the_ring_the_project_reads(root):
    """A lidar scan of one wall straight ahead, turned into the ring,
    reads what the project's sonar reads of it (within the lidar's beam
    spacing)."""
    import math

    import numpy as np

    import fuzzy_irl

    spec = importlib.util.spec_from_file_location("irsim_drive2", root / "examples" / "irsim" / "drive.py")
    drive = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(drive)
    sonar = fuzzy_irl.Sonar()
    angles = np.linspace(-3.14, 3.14, 1257)
    # A wall across x = 1.5 m: each beam's range from the centre.
    ranges = np.where(np.cos(angles) > 1e-9, 1.5 / np.maximum(np.cos(angles), 1e-9), 7.0)
    ranges = np.minimum(ranges, 7.0)
    ring = drive.sonar_from_scan(sonar, ranges, angles, 7.0)
    want = sonar.readings([((1.5, -20.0), (1.5, 20.0))], (0.0, 0.0, 0.0))
    for k in (0, 1, 15, 2, 14):
        assert ring[k] is not None and want[k] is not None
        assert abs(ring[k] - want[k]) < 0.01, (k, ring[k], want[k])
    assert ring[8] is None and want[8] is None
    assert math.isclose(ring[0], 1.5 - sonar.mount_radius_m, abs_tol=1e-6)
