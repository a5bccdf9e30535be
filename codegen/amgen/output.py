"""Put emitted files in place, or compare them with what is committed.

generated/ is written only after every model has been emitted, through a
staging directory beside it, one os.replace per file whose content changed:
a failed run touches nothing, an unchanged file keeps its mtime (no needless
rebuilds), and no file is ever half-written.
"""

from __future__ import annotations

import difflib
import os
import shutil
import tempfile
from pathlib import Path

Model = dict[str, bytes]


def _is_generated_dir(path: Path) -> bool:
    manifest = path / "manifest.json"
    return path.is_dir() and manifest.is_file() and b'"@generated"' in manifest.read_bytes()[:4096]


def compare(models: dict[str, Model], out: Path) -> tuple[list[str], list[str], list[str]]:
    """(missing, stale, extra) paths relative to out."""
    missing, stale, extra = [], [], []
    for name, files in models.items():
        for fname, content in files.items():
            target = out / name / fname
            if not target.is_file():
                missing.append(f"{name}/{fname}")
            elif target.read_bytes() != content:
                stale.append(f"{name}/{fname}")
        if (out / name).is_dir():
            for existing in sorted((out / name).iterdir()):
                if existing.name not in files:
                    extra.append(f"{name}/{existing.name}")
    if out.is_dir():
        for d in sorted(out.iterdir()):
            if d.is_dir() and d.name not in models and not d.name.startswith("."):
                extra.append(f"{d.name}/")
    return missing, stale, extra


def write(models: dict[str, Model], out: Path) -> list[str]:
    """Bring out/ in line with models; returns the changed paths."""
    out.mkdir(parents=True, exist_ok=True)
    missing, stale, extra = compare(models, out)
    changed = missing + stale
    staging = Path(tempfile.mkdtemp(prefix=".tmp-", dir=out))
    try:
        for rel in changed:
            name, fname = rel.split("/", 1)
            staged = staging / rel
            staged.parent.mkdir(parents=True, exist_ok=True)
            staged.write_bytes(models[name][fname])
        for rel in changed:
            target = out / rel
            target.parent.mkdir(parents=True, exist_ok=True)
            os.replace(staging / rel, target)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    for rel in extra:
        path = out / rel.rstrip("/")
        if path.is_dir():
            if not _is_generated_dir(path):
                raise SystemExit(f"error: {path} is not a generated model directory; remove it by hand")
            shutil.rmtree(path)
        else:
            path.unlink()
    return changed + extra


def diff(models: dict[str, Model], out: Path, rel: str, max_lines: int = 40) -> str:
    name, fname = rel.split("/", 1)
    old = (out / rel).read_text(errors="replace").splitlines(keepends=True)
    new = models[name][fname].decode(errors="replace").splitlines(keepends=True)
    lines = list(difflib.unified_diff(old, new, f"committed/{rel}", f"regenerated/{rel}"))
    if len(lines) > max_lines:
        lines = lines[:max_lines] + [f"... ({len(lines) - max_lines} more diff lines)\n"]
    return "".join(lines)
