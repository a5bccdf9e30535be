"""read_log reads the flight-stack formats as am estimate does, and a
long sample-by-sample run does not leak.

Catches: a ULog read through the px4 preset without its NED-to-ENU
conversion or with its axes swapped (checked against pyulog, a reader
written by PX4's own developers); a missing channel; times out of order;
a per-update allocation that is never freed (1 M updates would grow the
process by tens of MB).
"""

import pathlib

import numpy as np
import pytest

import am

ROOT = pathlib.Path(__file__).resolve().parents[2]
ULOG = ROOT / "examples" / "wall3d_px4.ulg"


def test_read_log_of_a_ulog_matches_pyulog():
    pyulog = pytest.importorskip("pyulog")
    data = am.read_log(ULOG, model="spatial4")
    for channel in ("position", "velocity", "attitude", "body_rate", "motors"):
        assert channel in data and channel + "_t" in data, sorted(data)
        assert np.all(np.diff(data[channel + "_t"]) > 0), channel
    log = pyulog.ULog(str(ULOG))
    local = next(d for d in log.data_list if d.name == "vehicle_local_position")
    ned = np.column_stack([local.data[c] for c in ("x", "y", "z")])
    stamp = local.data.get("timestamp_sample", local.data["timestamp"]) * 1e-6
    # ENU from NED: x east = y, y north = x, z up = -z.
    enu = np.column_stack([ned[:, 1], ned[:, 0], -ned[:, 2]])
    k = np.searchsorted(data["position_t"], stamp[len(stamp) // 2])
    assert data["position_t"][k] == pytest.approx(stamp[len(stamp) // 2], abs=1e-6)
    np.testing.assert_allclose(data["position"][k], enu[len(stamp) // 2], atol=1e-6)


def test_read_log_needs_a_model_for_a_ulog():
    with pytest.raises(am.InputError, match="give model="):
        am.read_log(ULOG)


def rss_bytes():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096


def test_a_million_updates_do_not_leak(wall):
    model, log, _ = wall
    q = np.column_stack([log[c + "_measured"] for c in model.coordinates])
    v = np.column_stack([log[c + "_measured"] for c in model.velocities])
    u = np.column_stack([log[c] for c in model.inputs])
    e = am.Estimator(model, "static")
    n = len(q)
    for k in range(100_000):
        e.update(k * 1e-3, q[k % n], v[k % n], u[k % n])
    before = rss_bytes()
    for k in range(100_000, 1_000_000):
        e.update(k * 1e-3, q[k % n], v[k % n], u[k % n])
    grown = rss_bytes() - before
    assert grown < 4 << 20, f"RSS grew by {grown / 1e6:.1f} MB over 900k updates"


def test_the_example_runs_and_plots(tmp_path):
    import subprocess
    import sys

    pytest.importorskip("matplotlib")
    figure = tmp_path / "replay.png"
    done = subprocess.run(
        [sys.executable, str(ROOT / "python" / "examples" / "replay.py"), "--plot", str(figure)],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    assert "kalman: 10001 samples" in done.stdout
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_as_frame_gives_dataframes(wall):
    pd = pytest.importorskip("pandas")
    _, _, path = wall
    frame = am.read_log(path, as_frame=True)
    assert isinstance(frame, pd.DataFrame) and list(frame.columns[:2]) == ["t", "x"]
    frames = am.read_log(ULOG, model="spatial4", as_frame=True)
    assert list(frames["position"].columns) == ["t", "position_0", "position_1", "position_2"]
    np.testing.assert_array_equal(frames["position"]["t"], am.read_log(ULOG, model="spatial4")["position_t"])


def test_a_truncated_ulog_warns_and_keeps_what_came_before(tmp_path):
    whole = am.read_log(ULOG, model="spatial4")
    cut = tmp_path / "cut.ulg"
    data = ULOG.read_bytes()
    cut.write_bytes(data[: len(data) // 2 + 3])  # inside a message
    with pytest.warns(UserWarning, match="cut.ulg"):
        part = am.read_log(cut, model="spatial4")
    n = len(part["position_t"])
    assert 0 < n < len(whole["position_t"])
    np.testing.assert_array_equal(part["position"], whole["position"][:n])
