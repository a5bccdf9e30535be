"""Shared fixtures: the `am` binary (built by `make test-rust`) and the
simulated logs both sides replay."""

import csv
import os
import pathlib
import subprocess

import numpy as np
import pytest

import am

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def am_binary():
    path = pathlib.Path(os.environ.get("AM", ROOT / "target" / "release" / "am"))
    if not path.is_absolute():
        path = ROOT / path
    if not path.exists():
        pytest.fail(f"{path} is missing: `make test-rust` builds it (or set AM=)")
    return str(path)


def write_model_csv(path, model, log):
    """The simulator's measured state under the model's names, as
    `am estimate` reads a CSV; repr() writes each float exactly."""
    names = ["t"] + model.coordinates + model.velocities
    acc = [c for c in log if c.startswith("acc_")]
    columns = [log["t"]]
    columns += [log[c + "_measured"] for c in model.coordinates + model.velocities]
    columns += [log[c] for c in acc]
    columns += [log[c] for c in model.inputs]
    names += acc + model.inputs
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(names)
        for row in zip(*columns):
            w.writerow([repr(float(x)) for x in row])
    return path


def arrays_of(model, data):
    """t, q, v, u, acc from a dict of columns named as the model's."""
    acc = [c for c in data if c.startswith("acc_")]
    stack = lambda names: np.column_stack([data[c] for c in names])  # noqa: E731
    return (
        data["t"],
        stack(model.coordinates),
        stack(model.velocities),
        stack(model.inputs),
        stack(acc) if acc else None,
    )


@pytest.fixture(scope="session")
def wall(tmp_path_factory):
    """planar4 into a wall (accelerometer included): the model, the
    simulated log, and the CSV `am estimate` reads."""
    model = am.Model("planar4")
    log = am.simulate("wall")
    path = write_model_csv(tmp_path_factory.mktemp("wall") / "wall.csv", model, log)
    return model, log, path


def run(*args):
    done = subprocess.run(args, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    return done
