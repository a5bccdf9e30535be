"""Command line: `python -m amgen generate` and `python -m amgen check`.

Run through the Makefile (`make codegen`, `make check-generated`), which sets
up the pinned virtual environment first.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from . import emit, geometry, output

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


def _emit_all(models_dir: Path) -> dict[str, output.Model]:
    files = sorted(models_dir.glob("*.toml"))
    if not files:
        raise SystemExit(f"error: no geometry files (*.toml) in {models_dir}")
    models = {}
    for path in files:
        try:
            models[path.stem] = emit.emit_model(path)
        except geometry.GeometryError as e:
            raise SystemExit(f"error: {e}\nnothing was written") from None
    return models


def _summary(models: dict[str, output.Model]) -> None:
    import json

    for name, files in models.items():
        manifest = json.loads(files["manifest.json"])
        counts = {f["name"]: f["n_instructions"] for f in manifest["functions"]}
        print(f"  {name}: nq={manifest['dimensions']['nq']} nu={manifest['dimensions']['nu']} "
              f"np={manifest['dimensions']['np']}; instructions: static_estimate {counts['static_estimate']}, "
              f"dynamic_estimate {counts['dynamic_estimate']}, C {counts['C']}")


def generate(models_dir: Path, out: Path) -> int:
    models = _emit_all(models_dir)
    changed = output.write(models, out)
    _summary(models)
    if changed:
        print(f"updated {len(changed)} file(s) in {out}: " + ", ".join(changed))
    else:
        print(f"{out} is up to date")
    return 0


def check(models_dir: Path, out: Path) -> int:
    models = _emit_all(models_dir)
    missing, stale, extra = output.compare(models, out)
    if not (missing or stale or extra):
        print(f"{out} is fresh: it matches what {models_dir} regenerates to")
        return 0
    if os.environ.get(OVERWRITE_ENV) == "1":
        changed = output.write(models, out)
        print(f"{OVERWRITE_ENV}=1: rewrote {', '.join(changed)}")
        return 0
    for rel in stale:
        sys.stdout.write(output.diff(models, out, rel))
    for label, paths in (("missing", missing), ("stale", stale), ("not produced by any geometry file", extra)):
        for rel in paths:
            print(f"{label}: {out / rel}")
    print(f"generated code is out of date. Fix: make codegen (or {OVERWRITE_ENV}=1 make check-generated), then commit generated/")
    return 1


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="amgen", description=__doc__)
    parser.add_argument("command", choices=["generate", "check"])
    parser.add_argument("--models", type=Path, default=emit.CODEGEN_DIR / "models")
    parser.add_argument("--out", type=Path, default=emit.REPO_ROOT / "generated")
    args = parser.parse_args(argv)
    _check_casadi()
    return {"generate": generate, "check": check}[args.command](args.models, args.out)


if __name__ == "__main__":
    sys.exit(main())
