"""A bad geometry file gets one message naming file, key and problem."""

import tempfile
import unittest
from pathlib import Path

from amgen import geometry

MODELS = Path(__file__).resolve().parent.parent / "models"
GOOD = (MODELS / "planar4.toml").read_text()


def load_variant(text: str, name: str = "planar4") -> geometry.Geometry:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"{name}.toml"
        path.write_text(text)
        return geometry.load(path)


class BadGeometry(unittest.TestCase):
    def assertProblem(self, text, key, fragment, name="planar4"):
        with self.assertRaises(geometry.GeometryError) as ctx:
            load_variant(text, name)
        err = ctx.exception
        self.assertEqual(err.key, key, str(err))
        self.assertIn(fragment, err.problem)
        self.assertIn(f"{name}.toml", str(err))
        self.assertIn(key, str(err))

    def test_shipped_models_load(self):
        for path in MODELS.glob("*.toml"):
            g = geometry.load(path)
            self.assertEqual(g.name, path.stem)

    def test_negative_mass(self):
        self.assertProblem(GOOD.replace("mass = 0.5 ", "mass = -0.5 "), "base.mass", "must be positive")

    def test_negative_link_mass_names_the_link(self):
        text = GOOD.replace("mass = 0.01", "mass = 0.02", 2).replace("mass = 0.01", "mass = -0.01", 1)
        self.assertProblem(text, "links[2].mass", "must be positive, got -0.01")

    def test_missing_key(self):
        self.assertProblem(GOOD.replace("arm = 0.1 ", "# arm removed\n"), "rotors.arm", "missing")

    def test_wrong_type(self):
        self.assertProblem(GOOD.replace("gravity = 9.81", 'gravity = "9.81"'), "gravity", "expected a number, got a string")
        self.assertProblem(GOOD.replace("damping = [0.01, 0.01, 0.001]", "damping = 0.01"), "base.damping", "expected a list")

    def test_unknown_joint_kind(self):
        self.assertProblem(GOOD.replace('joint = "revolute"', 'joint = "prismatic"', 1), "links[0].joint", "unknown joint kind 'prismatic'")

    def test_zero_links(self):
        head = GOOD.split("[[links]]")[0].replace("[base]", "links = []\n\n[base]")
        tail = "[end_effector]\nlink = 1\n"
        self.assertProblem(head + tail, "links", "at least one link")

    def test_typo_is_an_unknown_key(self):
        self.assertProblem(GOOD.replace("stiffness = 0.5", "stifness = 0.5\nstiffness = 0.5", 1), "links[0].stifness", "unknown key")

    def test_end_effector_on_a_missing_link(self):
        self.assertProblem(GOOD.replace("link = 4 ", "link = 5 "), "end_effector.link", "in 1..4")

    def test_tendon_over_a_missing_joint(self):
        self.assertProblem(GOOD.replace("side = -1", "side = -1\njoints = [1, 9]"), "tendons.tendon[1].joints[1]", "in 1..4")

    def test_name_must_match_file(self):
        self.assertProblem(GOOD, "name", "must equal the file name", name="other")

    def test_not_toml(self):
        with self.assertRaises(geometry.GeometryError) as ctx:
            load_variant("name = [unclosed")
        self.assertIn("invalid TOML", str(ctx.exception))

    def test_non_unit_rotor_direction(self):
        self.assertProblem(GOOD.replace("direction = [1.0, 0.0]", "direction = [2.0, 0.0]"), "rotors.rotor[0].direction", "unit vector")


if __name__ == "__main__":
    unittest.main()
