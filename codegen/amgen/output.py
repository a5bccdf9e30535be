"""Put emitted files in place, or compare them with what is committed.

The emitted set is a mapping from paths (relative to the repository, or to
--out for generated/) to contents. Everything is written only after every
model has been emitted, each changed file through a staging file beside it
and one os.replace: a failed run touches nothing, an unchanged file keeps
its mtime (no needless rebuilds), and no file is ever half-written. Model
directories in generated/ that no geometry file produces any more are
reported (check) or removed (generate).
"""

from __future__ import annotations

import difflib
import os
import shutil
import tempfile
from pathlib import Path

Files = dict[Path, bytes]


def _is_generated_dir(path: Path) -> bool:
    manifest = path / "manifest.json"
    return path.is_dir() and manifest.is_file() and b'"@generated"' in manifest.read_bytes()[:4096]


def compare(files: Files, out: Path, models: list[str]) -> tuple[list[Path], list[Path], list[Path]]:
    """(missing, stale, extra) paths."""
    missing, stale, extra = [], [], []
    for target, content in files.items():
        if not target.is_file():
            missing.append(target)
        elif target.read_bytes() != content:
            stale.append(target)
    for name in models:
        if (out / name).is_dir():
            for existing in sorted((out / name).iterdir()):
                if existing not in files:
                    extra.append(existing)
    if out.is_dir():
        for d in sorted(out.iterdir()):
            if d.name.startswith("."):
                continue
            if (d.is_dir() and d.name not in models) or (d.is_file() and d not in files):
                extra.append(d)
    return missing, stale, extra


def write(files: Files, out: Path, models: list[str]) -> list[Path]:
    """Bring the tree in line with `files`; returns the changed paths."""
    out.mkdir(parents=True, exist_ok=True)
    missing, stale, extra = compare(files, out, models)
    changed = missing + stale
    staged = []
    try:
        for target in changed:
            target.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.tmp-", dir=target.parent)
            with os.fdopen(fd, "wb") as f:
                f.write(files[target])
            os.chmod(tmp, 0o644)
            staged.append((Path(tmp), target))
        for tmp, target in staged:
            os.replace(tmp, target)
        staged = []
    finally:
        for tmp, _ in staged:
            tmp.unlink(missing_ok=True)
    for path in extra:
        if path.is_dir():
            if not _is_generated_dir(path):
                raise SystemExit(f"error: {path} is not a generated model directory; remove it by hand")
            shutil.rmtree(path)
        else:
            path.unlink()
    return changed + extra


def diff(files: Files, target: Path, label: str, max_lines: int = 40) -> str:
    old = target.read_text(errors="replace").splitlines(keepends=True)
    new = files[target].decode(errors="replace").splitlines(keepends=True)
    lines = list(difflib.unified_diff(old, new, f"committed/{label}", f"regenerated/{label}"))
    if len(lines) > max_lines:
        lines = lines[:max_lines] + [f"... ({len(lines) - max_lines} more diff lines)\n"]
    return "".join(lines)
