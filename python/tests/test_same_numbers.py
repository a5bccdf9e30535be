"""The package computes what the `am` command computes, bit for bit.

Catches: a binding that reorders q/v/u columns or axes, reads a
non-contiguous array in the wrong order, builds the estimator with other
settings than the flags' defaults (the accelerometer's noise, the force
rate), drops or shifts the rows an estimator leaves empty, or loses bits
converting arrays; a simulate() whose columns differ from `am sim`'s CSV;
vectorised terms that differ from the per-state call or from `am terms`.
"""

import json
import subprocess

import numpy as np
import pytest

import am
from conftest import arrays_of, run


def read_csv(path):
    return am.read_log(path)


@pytest.mark.parametrize("method", am.METHODS)
def test_estimate_equals_am_estimate_bit_for_bit(wall, am_binary, tmp_path, method):
    model, _, path = wall
    out_csv = tmp_path / "out.csv"
    run(am_binary, "estimate", "--model", "planar4", "--method", method, "--input", str(path), "--out", str(out_csv))
    expected = read_csv(out_csv)
    # The same CSV read by the package, then estimated from arrays.
    t, q, v, u, acc = arrays_of(model, read_csv(path))
    got = am.estimate(model, method, t, q, v, u, acc)
    axes = model.force_axes
    np.testing.assert_array_equal(got["t"], expected["t"])
    force = np.column_stack([expected[a] for a in axes])
    assert np.array_equal(got["force"], force, equal_nan=True), method
    assert np.array_equal(got["sigma_min"], expected["sigma_min"], equal_nan=True), method
    resolved = expected["resolved"]
    np.testing.assert_array_equal(got["estimated"], ~np.isnan(resolved))
    np.testing.assert_array_equal(got["resolved"], resolved == 1.0)


def test_settings_are_the_flags(wall, am_binary, tmp_path):
    model, _, path = wall
    out_csv = tmp_path / "out.csv"
    flags = ["--sigma-q", "0.002", "--force-rate", "0.2", "--estimate-thrust-scale", "--sigma-acc", "0.05"]
    run(am_binary, "estimate", "--model", "planar4", "--method", "kalman", "--input", str(path), "--out", str(out_csv), *flags)
    expected = read_csv(out_csv)
    t, q, v, u, acc = arrays_of(model, read_csv(path))
    got = am.estimate(
        model, "kalman", t, q, v, u, acc, sigma_q=0.002, force_rate=0.2, estimate_thrust_scale=True, sigma_acc=0.05
    )
    assert np.array_equal(got["force"][:, 0], expected["fx"], equal_nan=True)
    assert np.array_equal(got["thrust_scale"], expected["thrust_scale"], equal_nan=True)
    # And they matter: the defaults give another estimate.
    default = am.estimate(model, "kalman", t, q, v, u, acc)
    assert not np.array_equal(default["force"], got["force"], equal_nan=True)


def test_the_fixed_lag_smoother_takes_its_lag_as_the_flag_does(wall, am_binary, tmp_path):
    model, _, path = wall
    out_csv = tmp_path / "out.csv"
    run(am_binary, "estimate", "--model", "planar4", "--method", "fixed-lag", "--lag", "0.01", "--input", str(path), "--out", str(out_csv))
    expected = read_csv(out_csv)
    t, q, v, u, acc = arrays_of(model, read_csv(path))
    got = am.estimate(model, "fixed-lag", t, q, v, u, acc, lag=0.01)
    assert np.array_equal(got["force"][:, 0], expected["fx"], equal_nan=True)
    default = am.estimate(model, "fixed-lag", t, q, v, u, acc)
    assert not np.array_equal(default["force"], got["force"], equal_nan=True)
    with pytest.raises(am.InputError, match="lag"):
        am.estimate(model, "fixed-lag", t, q, v, u, acc, lag=-1.0)


def test_non_contiguous_and_non_float_input_is_read_as_given(wall):
    model, log, _ = wall
    t, q, v, u, acc = arrays_of(model, log)
    reference = am.estimate(model, "dynamic", t, q, v, u)
    # Fortran order, and q as a strided view of a wider array.
    wide = np.zeros((len(t), 2 * model.nq))
    wide[:, ::2] = q
    got = am.estimate(model, "dynamic", t, wide[:, ::2], np.asfortranarray(v), u.tolist())
    assert np.array_equal(got["force"], reference["force"], equal_nan=True)


def test_simulate_is_am_sim(am_binary, tmp_path):
    run(am_binary, "sim", "wall", "--out", str(tmp_path))
    expected = read_csv(tmp_path / "wall.csv")
    got = am.simulate("wall")
    assert list(got) == list(expected)
    for name in expected:
        assert np.array_equal(got[name], expected[name], equal_nan=True), name


@pytest.mark.parametrize("name", ["planar4", "spatial4", "servo3"])
def test_vectorised_terms_equal_per_state_and_am_terms(am_binary, name):
    model = am.Model(name)
    rng = np.random.default_rng(7)
    q = rng.normal(0.0, 0.3, (5, model.nq))
    if "qw" in model.coordinates:
        i = model.coordinates.index("qw")
        q[:, i : i + 4] /= np.linalg.norm(q[:, i : i + 4], axis=1, keepdims=True)
    v = rng.normal(0.0, 0.5, (5, model.nv))
    many = model.terms(q, v)
    lines = "".join(json.dumps({"q": list(map(float, q[k])), "v": list(map(float, v[k]))}) + "\n" for k in range(5))
    answered = subprocess.run([am_binary, "terms", "--model", name], input=lines, capture_output=True, text=True)
    assert answered.returncode == 0, answered.stderr
    for k, line in enumerate(answered.stdout.splitlines()):
        one = model.terms(q[k], v[k])
        cli = json.loads(line)
        assert set(one) == set(cli)
        for key in one:
            np.testing.assert_array_equal(many[key][k], one[key], err_msg=key)
            np.testing.assert_array_equal(np.asarray(one[key]), np.asarray(cli[key]), err_msg=key)


@pytest.fixture(scope="session")
def wall3d_px4(tmp_path_factory):
    """spatial4 into a wall with realistic noise and an accelerometer."""
    from conftest import write_model_csv

    model = am.Model("spatial4")
    log = am.simulate("wall3d_px4")
    return model, write_model_csv(tmp_path_factory.mktemp("wall3d") / "wall3d_px4.csv", model, log)


@pytest.mark.parametrize("method", ["static", "momentum", "kalman"])
def test_spatial_estimate_with_the_accelerometer_equals_am_estimate(wall3d_px4, am_binary, tmp_path, method):
    model, path = wall3d_px4
    out_csv = tmp_path / "out.csv"
    run(am_binary, "estimate", "--model", "spatial4", "--method", method, "--input", str(path), "--out", str(out_csv))
    expected = read_csv(out_csv)
    t, q, v, u, acc = arrays_of(model, read_csv(path))
    assert acc is not None and acc.shape == (len(t), 3)
    got = am.estimate(model, method, t, q, v, u, acc)
    force = np.column_stack([expected[a] for a in model.force_axes])
    assert np.array_equal(got["force"], force, equal_nan=True), method
    if method == "kalman":
        # The accelerometer matters: without it the filter estimates otherwise.
        assert not np.array_equal(am.estimate(model, method, t, q, v, u)["force"], force, equal_nan=True)


def test_estimator_matches_estimate_and_takes_any_array_like(wall):
    model, log, _ = wall
    measured = {c: log[c + "_measured"] for c in model.coordinates + model.velocities}
    t, q, v, u, _ = arrays_of(model, {**log, **measured})
    whole = am.estimate(model, "momentum", t[:300], q[:300], v[:300], u[:300])
    arrays, lists = am.Estimator(model, "momentum"), am.Estimator("planar4", "momentum")
    wide = np.zeros((300, 2 * model.nq))
    wide[:, ::2] = q[:300]
    for k in range(300):
        a = arrays.update(t[k], q[k], v[k], u[k])
        b = lists.update(float(t[k]), wide[k, ::2], v[k].tolist(), tuple(u[k]))
        if a is None:
            assert b is None and not whole["estimated"][k]
        else:
            np.testing.assert_array_equal(a, whole["force"][k])
            np.testing.assert_array_equal(b, a)
