"""End-effector contact-force estimation for aerial manipulators.

A thin binding over the project's Rust crates: every number comes from the
same code as the ``am`` command's, so the two agree bit for bit.

    import am
    model = am.Model("planar4")
    log = am.simulate("wall")
    q = np.column_stack([log[c + "_measured"] for c in model.coordinates])
    ...
    out = am.estimate(model, "kalman", t, q, v, u)

Arrays in are float64; C-contiguous float64 arrays are read in place, any
other array-like is converted once here.
"""

import numpy as _np

from . import _am
from ._am import (  # noqa: F401  (re-exported)
    METHODS,
    AmError,
    Estimator,
    FilterDiverged,
    InputError,
    Model,
    ModelError,
    models,
)

__all__ = [
    "METHODS",
    "AmError",
    "Estimator",
    "FilterDiverged",
    "InputError",
    "Model",
    "ModelError",
    "estimate",
    "models",
    "read_log",
    "simulate",
]


def _f64(name, x):
    """x as a C-contiguous float64 array: no copy when it already is one."""
    if x is None:
        return None
    try:
        return _np.ascontiguousarray(x, dtype=_np.float64)
    except (TypeError, ValueError) as e:
        raise InputError(f"{name}: not an array of numbers ({e})") from None


def _model(model):
    return model if isinstance(model, Model) else Model(model)


def estimate(model, method, t, q, v, u, acc=None, **settings):
    """Replays a whole log through ``method`` exactly as ``am estimate``
    replays a CSV with these columns.

    ``model`` is an ``am.Model`` or a model name; ``t`` has shape (N,),
    ``q`` (N, nq), ``v`` (N, nv), ``u`` (N, nu), ``acc`` (N, nf) or None.
    The settings are ``am estimate``'s flags in snake_case: ``bandwidth``,
    ``weights``, ``generalized_force_noise``, ``force_noise``, ``sigma_q``,
    ``sigma_v``, ``sigma_acc``, ``estimate_thrust_scale``, ``force_rate``,
    ``lag`` (the fixed-lag smoother's, in seconds).

    Returns a dict: ``t``, ``force`` (N, nf), ``sigma_min``, ``resolved``,
    ``estimated`` (whether the row has an estimate), ``thrust_scale`` (with
    ``estimate_thrust_scale``) and ``warnings``. Bad input raises
    ``InputError`` naming the sample and the field.
    """
    return _am.estimate(
        _model(model),
        method,
        _f64("t", t),
        _f64("q", q),
        _f64("v", v),
        _f64("u", u),
        _f64("acc", acc),
        **settings,
    )


def read_log(path, map=None, model=None, as_frame=False):
    """Reads a log as ``am estimate`` does (the format from its first bytes).

    A CSV without a map: a dict of its columns by name. A ULog, an MCAP
    bag, or a CSV with a map file: read through ``map`` (``px4`` for a
    ULog, ``px4-ros2`` for a bag by default) into ``model``'s channels, in
    the model's frames and units: ``<channel>`` (N, k) and ``<channel>_t``.
    With ``as_frame=True`` (pandas needed): a DataFrame for a CSV, a dict
    of DataFrames (``t`` and the channel's components) for a mapped log.
    """
    data = _am.read_log(str(path), map, model)
    if not as_frame:
        return data
    import pandas as pd

    if not any(k.endswith("_t") and k[:-2] in data for k in data):
        return pd.DataFrame(data)
    frames = {}
    for key, values in data.items():
        if key.endswith("_t") and key[:-2] in data:
            continue
        frame = pd.DataFrame(
            values, columns=[f"{key}_{i}" for i in range(values.shape[1])]
        )
        frame.insert(0, "t", data[key + "_t"])
        frames[key] = frame
    return frames


def simulate(scenario, params=None):
    """Simulates a scenario (a built-in name such as ``"wall"``, or a .toml
    file) with every estimator, as ``am sim`` does; returns its log as a
    dict of arrays with the CSV's column names."""
    return _am.simulate(str(scenario), params)
