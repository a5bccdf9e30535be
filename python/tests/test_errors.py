"""Bad input raises the documented exception, names the sample and the
field, and leaves an Estimator usable.

Catches: a shape error that crashes or reads out of bounds instead of
raising; an exception type that does not match the documented one; a
refused sample that changes the estimator's state (its next estimates
would differ from a twin's that never saw it); a diverged filter that
stays wedged; unknown settings silently ignored.
"""

import numpy as np
import pytest

import am
from conftest import arrays_of


def test_wrong_shapes_raise_input_error_naming_the_array(wall):
    model, log, _ = wall
    t, q, v, u, _ = arrays_of(model, {**log, **{c: log[c + "_measured"] for c in model.coordinates + model.velocities}})
    with pytest.raises(am.InputError, match=r"q has shape \(10001, 6\)"):
        am.estimate(model, "static", t, q[:, :6], v, u)
    with pytest.raises(am.InputError, match="u has 10 rows"):
        am.estimate(model, "static", t, q, v, u[:10])
    with pytest.raises(am.InputError, match="not an array of numbers"):
        am.estimate(model, "static", t, q, v, [["a"] * model.nu] * len(t))
    with pytest.raises(TypeError, match='unknown setting "sigma"'):
        am.estimate(model, "kalman", t, q, v, u, sigma=1.0)
    with pytest.raises(am.InputError, match="unknown method"):
        am.estimate(model, "kalmann", t, q, v, u)


def test_a_bad_sample_is_named_by_index_and_field(wall):
    model, log, _ = wall
    measured = {c: log[c + "_measured"] for c in model.coordinates + model.velocities}
    t, q, v, u, _ = arrays_of(model, {**log, **measured})
    u = u.copy()
    u[7, 2] = -3.0  # a tendon pushing
    with pytest.raises(am.InputError, match=r"sample 7, column tau_t1: negative tendon tension -3"):
        am.estimate(model, "static", t, q, v, u)


def test_estimator_refuses_a_sample_and_stays_as_it_was(wall):
    model, log, _ = wall
    measured = {c: log[c + "_measured"] for c in model.coordinates + model.velocities}
    t, q, v, u, _ = arrays_of(model, {**log, **measured})
    fed = am.Estimator(model, "kalman")
    twin = am.Estimator(model, "kalman")
    for k in range(50):
        a, b = fed.update(t[k], q[k], v[k], u[k]), twin.update(t[k], q[k], v[k], u[k])
        np.testing.assert_array_equal(np.asarray(a, float), np.asarray(b, float))
    bad_q = q[50].copy()
    bad_q[0] = np.nan
    with pytest.raises(am.InputError, match="not finite|NaN"):
        fed.update(t[50], bad_q, v[50], u[50])
    with pytest.raises(am.InputError, match="expected 7"):
        fed.update(t[50], q[50][:3], v[50], u[50])
    with pytest.raises(am.InputError):
        fed.update(t[10], q[50], v[50], u[50])  # time going back
    for k in range(50, 200):
        a, b = fed.update(t[k], q[k], v[k], u[k]), twin.update(t[k], q[k], v[k], u[k])
        np.testing.assert_array_equal(a, b)


def test_offline_method_and_bad_model_errors():
    for method in ("smoother", "fixed-lag"):
        with pytest.raises(am.InputError, match="samples after it"):
            am.Estimator("planar4", method)
    with pytest.raises(am.ModelError, match="unknown model"):
        am.Model("planar5")
    with pytest.raises(am.ModelError, match="base_mass"):
        am.Model("planar4", params={"base_mass": -1.0})
    with pytest.raises(am.ModelError, match="not available"):
        am.Estimator("tool", "arm-only")
    assert issubclass(am.InputError, am.AmError) and issubclass(am.FilterDiverged, am.AmError)


def test_set_parameters_keeps_state_and_refuses_bad_values(wall):
    model, log, _ = wall
    measured = {c: log[c + "_measured"] for c in model.coordinates + model.velocities}
    t, q, v, u, _ = arrays_of(model, {**log, **measured})
    e = am.Estimator(model, "momentum")
    for k in range(100):
        e.update(t[k], q[k], v[k], u[k])
    with pytest.raises(am.ModelError):
        e.set_parameters({"link1_mass": -0.1})
    with pytest.raises(am.ModelError, match="unknown parameter"):
        e.set_parameters({"link1_mas": 0.1})
    e.set_parameters({"base_mass": model.parameters["base_mass"] * 1.1})
    # Kept its state: the observer's next estimate follows on at once.
    assert e.update(t[100], q[100], v[100], u[100]) is not None


def test_a_diverged_filter_raises_and_restarts_at_the_next_sample(wall):
    model, log, _ = wall
    t, q, v, u, _ = arrays_of(model, log)
    e = am.Estimator(model, "kalman")
    for k in range(100):
        e.update(t[k], q[k], v[k], u[k])
    # The base teleports 5 m back and forth: innovations far outside the
    # covariance, sample after sample, until the filter gives up.
    with pytest.raises(am.FilterDiverged, match="diverged"):
        for k in range(100, 1000):
            jumped = q[k].copy()
            jumped[0] += (-1) ** k * 5.0
            e.update(t[k], jumped, v[k], u[k])
    assert e.update(t[k + 1], q[k + 1], v[k + 1], u[k + 1]) is None  # restarting
    assert np.all(np.isfinite(e.update(t[k + 2], q[k + 2], v[k + 2], u[k + 2])))


def test_a_bad_csv_cell_is_named_by_its_line_after_blank_lines(tmp_path):
    path = tmp_path / "log.csv"
    path.write_text('t,x\n0.0,1.0\n\n"1.0",2.0\n2.0,abc\n')
    with pytest.raises(am.InputError, match=r"line 5, column x: \"abc\" is not a number"):
        am.read_log(path)
