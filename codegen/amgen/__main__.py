"""Command line: `python -m amgen generate` and `python -m amgen check`.

Run through the Makefile (`make codegen`, `make check-generated`), which sets
up the pinned virtual environment first.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from . import emit, geometry, output, rust

OVERWRITE_ENV = "AM_OVERWRITE_GENERATED"


def _pinned_casadi() -> str:
    for line in (emit.CODEGEN_DIR / "requirements.txt").read_text().splitlines():
        if line.startswith("casadi=="):
            return line.split("==", 1)[1].strip()
    raise SystemExit("error: codegen/requirements.txt does not pin casadi")


def _check_casadi() -> None:
    import casadi

    pinned = _pinned_casadi()
    if casadi.__version__ != pinned:
        raise SystemExit(
            f"error: CasADi {casadi.__version__} is installed but {pinned} is pinned in codegen/requirements.txt; "
            "CasADi's output differs between versions. Fix: rm -rf codegen/.venv && make codegen"
        )


def _emit_all(models_dir: Path, out: Path) -> tuple[output.Files, list[emit.Emitted]]:
    files = sorted(models_dir.glob("*.toml"))
    if not files:
        raise SystemExit(f"error: no geometry files (*.toml) in {models_dir}")
    models = []
    for path in files:
        started = time.perf_counter()
        try:
            models.append(emit.emit_model(path))
        except geometry.GeometryError as e:
            raise SystemExit(f"error: {e}\nnothing was written") from None
        print(f"  derived {path.stem} in {time.perf_counter() - started:.1f} s", file=sys.stderr)
    emitted: output.Files = {}
    # The estimator's cargo features, one per model, when generating into
    # the repository's generated/ (not into a scratch directory).
    cargo_toml = out.parent / "estimator" / "Cargo.toml"
    if cargo_toml.is_file():
        try:
            emitted[cargo_toml] = rust.cargo_features(cargo_toml.read_text(), [m.name for m in models]).encode()
        except ValueError as e:
            raise SystemExit(f"error: {cargo_toml}: {e}") from None
    for m in models:
        for name, content in m.files.items():
            emitted[out / m.name / name] = content
    return emitted, models


def _summary(models: list[emit.Emitted]) -> None:
    for m in models:
        manifest = m.manifest
        d = manifest["dimensions"]
        counts = {f["name"]: f["n_instructions"] for f in manifest["functions"]}
        size = len(m.files[f"{m.name}.c"])
        print(f"  {m.name}: nq={d['nq']} nv={d['nv']} nu={d['nu']} np={d['np']}; C {size / 1e6:.2f} MB; instructions: "
              f"static_estimate {counts['static_estimate']}, dynamic_estimate {counts['dynamic_estimate']}, "
              f"momentum_observer {counts['momentum_observer']}, forward_dynamics {counts['forward_dynamics']}")


def _label(path: Path) -> str:
    try:
        return path.resolve().relative_to(emit.REPO_ROOT).as_posix()
    except ValueError:
        return str(path)


def generate(models_dir: Path, out: Path) -> int:
    files, models = _emit_all(models_dir, out)
    changed = output.write(files, out, [m.name for m in models])
    _summary(models)
    if changed:
        print(f"updated {len(changed)} file(s): " + ", ".join(_label(p) for p in changed))
    else:
        print(f"{_label(out)} is up to date")
    return 0


def check(models_dir: Path, out: Path) -> int:
    files, models = _emit_all(models_dir, out)
    names = [m.name for m in models]
    missing, stale, extra = output.compare(files, out, names)
    if not (missing or stale or extra):
        print(f"{_label(out)} is fresh: it matches what {_label(models_dir)} regenerates to")
        return 0
    if os.environ.get(OVERWRITE_ENV) == "1":
        changed = output.write(files, out, names)
        print(f"{OVERWRITE_ENV}=1: rewrote {', '.join(_label(p) for p in changed)}")
        return 0
    for path in stale:
        sys.stdout.write(output.diff(files, path, _label(path)))
    for label, paths in (("missing", missing), ("stale", stale), ("not produced by any geometry file", extra)):
        for path in paths:
            print(f"{label}: {_label(path)}")
    print(f"generated code is out of date. Fix: make codegen (or {OVERWRITE_ENV}=1 make check-generated), then commit generated/")
    return 1


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="amgen", description=__doc__)
    parser.add_argument("command", choices=["generate", "check"])
    parser.add_argument("--models", type=Path, default=emit.CODEGEN_DIR / "models")
    parser.add_argument("--out", type=Path, default=emit.REPO_ROOT / "generated")
    args = parser.parse_args(argv)
    _check_casadi()
    return {"generate": generate, "check": check}[args.command](args.models, args.out.resolve())


if __name__ == "__main__":
    sys.exit(main())
