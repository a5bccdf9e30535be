"""generate/check: all-or-nothing, write only what changed, never overwrite on check."""

import os
import shutil
import subprocess
import sys
import tempfile
import unittest
from pathlib import Path

CODEGEN = Path(__file__).resolve().parent.parent
MODELS = CODEGEN / "models"


def amgen(*args, env=None):
    return subprocess.run([sys.executable, "-m", "amgen", *args], cwd=CODEGEN, capture_output=True, text=True,
                          env={**os.environ, **(env or {})})


class Output(unittest.TestCase):
    def setUp(self):
        self.tmp = Path(tempfile.mkdtemp())
        self.models = self.tmp / "models"
        self.out = self.tmp / "generated"
        self.models.mkdir()
        shutil.copy(MODELS / "planar2.toml", self.models)

    def tearDown(self):
        shutil.rmtree(self.tmp)

    def run_ok(self, *args, **kw):
        r = amgen(*args, "--models", str(self.models), "--out", str(self.out), **kw)
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        return r

    def test_rerun_is_byte_identical_and_touches_nothing(self):
        self.run_ok("generate")
        files = sorted(self.out.rglob("*"))
        before = {f: (f.read_bytes(), f.stat().st_mtime_ns) for f in files if f.is_file()}
        r = self.run_ok("generate")
        self.assertIn("up to date", r.stdout)
        after = {f: (f.read_bytes(), f.stat().st_mtime_ns) for f in sorted(self.out.rglob("*")) if f.is_file()}
        self.assertEqual(before, after)

    def test_bad_geometry_touches_nothing(self):
        self.run_ok("generate")
        before = {f: f.read_bytes() for f in self.out.rglob("*") if f.is_file()}
        # A second, broken model: the run must fail before writing either.
        bad = (MODELS / "planar4.toml").read_text().replace("mass = 0.5 ", "mass = -1.0 ")
        (self.models / "planar4.toml").write_text(bad)
        (self.models / "planar2.toml").write_text((self.models / "planar2.toml").read_text().replace("mass = 0.8", "mass = 0.9"))
        r = amgen("generate", "--models", str(self.models), "--out", str(self.out))
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("planar4.toml: base.mass: must be positive", r.stderr)
        after = {f: f.read_bytes() for f in self.out.rglob("*") if f.is_file()}
        self.assertEqual(before, after)
        self.assertFalse((self.out / "planar4").exists())

    def test_check_reports_stale_files_and_does_not_overwrite(self):
        self.run_ok("generate")
        header = self.out / "planar2" / "planar2.h"
        header.write_text(header.read_text() + "/* edited */\n")
        edited = header.read_bytes()
        r = amgen("check", "--models", str(self.models), "--out", str(self.out))
        self.assertEqual(r.returncode, 1)
        self.assertIn("stale: ", r.stdout)
        self.assertIn("planar2/planar2.h", r.stdout)
        self.assertIn("make codegen", r.stdout)
        self.assertEqual(header.read_bytes(), edited)
        self.run_ok("check", env={"AM_OVERWRITE_GENERATED": "1"})
        self.assertNotEqual(header.read_bytes(), edited)
        self.run_ok("check")

    def test_rust_data_is_emitted_and_readable(self):
        self.run_ok("generate")
        self.assertFalse((self.out / "models.rs").exists(), "the build script writes the registry")
        data = (self.out / "planar2" / "planar2.rs").read_text()
        self.assertIn("pub const NV: usize = 5;", data)
        for f in self.out.rglob("*"):
            if f.is_file():
                self.assertEqual(f.stat().st_mode & 0o777, 0o644, f"{f} must be readable by everyone")

    def test_removed_model_is_reported_then_removed(self):
        self.run_ok("generate")
        shutil.copy(MODELS / "planar4.toml", self.models)
        self.run_ok("generate")
        (self.models / "planar4.toml").unlink()
        r = amgen("check", "--models", str(self.models), "--out", str(self.out))
        self.assertEqual(r.returncode, 1)
        self.assertIn("not produced by any geometry file", r.stdout)
        self.run_ok("generate")
        self.assertFalse((self.out / "planar4").exists())


if __name__ == "__main__":
    unittest.main()
