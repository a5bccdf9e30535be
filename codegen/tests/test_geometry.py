"""A bad geometry file gets one message naming file, key and problem; a
good one loads as the physics it describes."""

import math
import tempfile
import unittest
from pathlib import Path

from amgen import geometry, kinematics

MODELS = Path(__file__).resolve().parent.parent / "models"
PLANAR = (MODELS / "planar4.toml").read_text()
SPATIAL = (MODELS / "spatial4.toml").read_text()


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

    def assertSpatialProblem(self, text, key, fragment):
        self.assertProblem(text, key, fragment, name="spatial4")

    def test_shipped_models_load(self):
        for path in MODELS.glob("*.toml"):
            g = geometry.load(path)
            self.assertEqual(g.name, path.stem)

    def test_negative_mass(self):
        self.assertProblem(PLANAR.replace("mass = 0.5 ", "mass = -0.5 "), "base.mass", "must be positive")

    def test_negative_link_mass_names_the_link(self):
        text = PLANAR.replace("mass = 0.01", "mass = 0.02", 2).replace("mass = 0.01", "mass = -0.01", 1)
        self.assertProblem(text, "links[2].mass", "must be positive (at least 1e-12), got -0.01")

    def test_an_absurd_magnitude_is_a_unit_mistake(self):
        # The estimator refuses parameters beyond 1e6 in magnitude; the file is refused first.
        self.assertProblem(PLANAR.replace("mass = 0.5 ", "mass = 5e7 "), "base.mass", "at most 1e+06 in magnitude")

    def test_missing_key(self):
        self.assertProblem(PLANAR.replace("position = [0.1, 0.0]", "# position removed"), "rotors[0].position", "missing")

    def test_wrong_type(self):
        self.assertProblem(PLANAR.replace("gravity = 9.81", 'gravity = "9.81"'), "gravity", "expected a number, got a string")
        self.assertProblem(PLANAR.replace("damping = [0.01, 0.01, 0.001]", "damping = 0.01"), "base.damping", "expected a list")

    def test_a_planar_joint_turns_about_z_only(self):
        self.assertProblem(PLANAR.replace('axes = ["z"]', 'axes = ["x"]', 1), "links[0].axes", "rotate about z")

    def test_an_axis_must_be_a_unit_3_vector(self):
        self.assertSpatialProblem(SPATIAL.replace('axes = ["x", "y"]', 'axes = ["x", [0.0, 2.0, 0.0]]', 1),
                                  "links[0].axes[1]", "must be a unit 3-vector, has norm 2.0")
        self.assertSpatialProblem(SPATIAL.replace('axes = ["x", "y"]', 'axes = ["x", [0.0, 1.0]]', 1),
                                  "links[0].axes[1]", "expected 3 numbers")
        self.assertSpatialProblem(SPATIAL.replace('axes = ["x", "y"]', 'axes = ["x", "w"]', 1),
                                  "links[0].axes[1]", "unknown axis 'w'")
        self.assertSpatialProblem(SPATIAL.replace('axes = ["x", "y"]', 'axes = ["x", "-x"]', 1),
                                  "links[0].axes[1]", "parallel to the previous axis")

    def test_a_rotor_axis_must_be_unit(self):
        self.assertSpatialProblem(SPATIAL.replace("axis = [0.0, 0.0, 1.0]", "axis = [0.0, 0.1, 1.0]", 1),
                                  "rotors[0].axis", "must be a unit 3-vector")

    def test_inertia_must_be_a_rigid_bodys(self):
        not_pd = SPATIAL.replace("inertia = [0.0008333333333333335, 0.0008333333333333335, 0.001666666666666667]",
                                 "inertia = [[1e-3, 2e-3, 0.0], [2e-3, 1e-3, 0.0], [0.0, 0.0, 1e-3]]")
        self.assertSpatialProblem(not_pd, "base.inertia", "must be positive definite")
        triangle = SPATIAL.replace("inertia = [0.0008333333333333335, 0.0008333333333333335, 0.001666666666666667]",
                                   "inertia = [1e-4, 1e-4, 1e-3]")
        self.assertSpatialProblem(triangle, "base.inertia", "not a rigid body's inertia")
        asymmetric = SPATIAL.replace("inertia = [0.0008333333333333335, 0.0008333333333333335, 0.001666666666666667]",
                                     "inertia = [[1e-3, 1e-5, 0.0], [0.0, 1e-3, 0.0], [0.0, 0.0, 1e-3]]")
        self.assertSpatialProblem(asymmetric, "base.inertia", "must be symmetric")

    def test_no_links_is_a_rigid_tool_and_keeps_nothing_of_an_arm(self):
        head = PLANAR.split("[[links]]")[0].replace("[base]", "links = []\n\n[base]")
        tail = "[end_effector]\nlink = 1\n"
        self.assertProblem(head + tail, "base.arm_mount", "rigid tool")

    def test_a_tapered_tendon_gives_one_offset_per_joint(self):
        tapered = PLANAR.replace("offset = 0.05\n", "offset = [0.05, 0.04, 0.03]\n", 1)
        self.assertProblem(tapered, "tendons[1].offset", "expected 4 numbers")
        g = load_variant(PLANAR.replace("offset = 0.05\n", "offset = [0.05, 0.04, 0.03, 0.02]\n", 1))
        self.assertEqual(g.tendons[1].offsets, (0.05, 0.04, 0.03, 0.02))
        self.assertFalse(g.tendons[1].uniform)
        self.assertProblem(PLANAR.replace("offset = 0.05\n", "offset = [0.05, -0.04, 0.03, 0.02]\n", 1),
                           "tendons[1].offset[1]", "positive")

    def test_an_actuation_is_elastic_or_position(self):
        self.assertProblem(PLANAR.replace("stiffness = 0.5", 'actuation = "torque"\nstiffness = 0.5', 1),
                           "links[0].actuation", "unknown actuation")
        servo = (MODELS / "servo3.toml").read_text().replace("joints = [2, 3]", "joints = [1, 2, 3]", 1)
        self.assertProblem(servo, "tendons[0].joints[0]", "is a servo", name="servo3")

    def test_a_rigid_tool_has_its_tip_in_the_base_frame_only(self):
        tool = (MODELS / "tool.toml").read_text()
        self.assertProblem(tool.replace("[end_effector]", "[end_effector]\nlink = 1"), "end_effector.link",
                           "rigid tool", name="tool")
        self.assertProblem(tool.replace("[end_effector]", '[[tendons]]\nname = "t"\nangle = 0.0\noffset = 0.01\n\n[end_effector]'),
                           "tendons", "rigid tool", name="tool")
        self.assertProblem(tool.replace("damping = [0.02", "arm_mount = [0.0, 0.0, 0.0]\ndamping = [0.02"),
                           "base.arm_mount", "rigid tool", name="tool")
        self.assertProblem(tool.replace("offset = [0.3, 0.0, -0.05]", ""), "end_effector.offset", "", name="tool")

    def test_typo_is_an_unknown_key(self):
        self.assertProblem(PLANAR.replace("stiffness = 0.5", "stifness = 0.5\nstiffness = 0.5", 1), "links[0].stifness", "unknown key")

    def test_end_effector_on_a_missing_link(self):
        self.assertProblem(PLANAR.replace("link = 4 ", "link = 5 "), "end_effector.link", "in 1..4")

    def test_tendon_over_a_missing_joint(self):
        self.assertProblem(PLANAR.replace("angle = 180.0", "angle = 180.0\njoints = [1, 9]"), "tendons[1].joints[1]", "in 1..4")
        self.assertProblem(PLANAR.replace("angle = 180.0", "angle = 180.0\njoints = [2, 2]"), "tendons[1].joints[1]", "listed twice")

    def test_name_must_match_file(self):
        self.assertProblem(PLANAR, "name", "must equal the file name", name="other")

    def test_model_names_that_would_break_the_build(self):
        self.assertProblem(PLANAR.replace('name = "planar4"', 'name = "planar_4"'), "name", "no underscore", name="planar_4")
        self.assertProblem(PLANAR.replace('name = "planar4"', 'name = "spec"'), "name", "reserved", name="spec")
        self.assertProblem(PLANAR.replace('name = "planar4"', 'name = "Planar4"'), "name", "must match", name="Planar4")

    def test_log_columns_must_be_unique(self):
        with self.assertRaises(geometry.GeometryError) as ctx:
            load_variant(PLANAR.replace('name = "u2"', 'name = "u1"'))
        self.assertIn("'u1' is already used", str(ctx.exception))
        with self.assertRaises(geometry.GeometryError) as ctx:
            load_variant(PLANAR.replace('name = "tau_t1"', 'name = "theta"'))
        self.assertIn("'theta' is already used as a coordinate", str(ctx.exception))

    def test_a_planar_rotor_has_no_reaction_torque(self):
        self.assertProblem(PLANAR.replace("axis = [0.0, 1.0]\n", "axis = [0.0, 1.0]\nreaction = 0.01\n", 1),
                           "rotors[1].reaction", "no yaw")

    def test_not_toml(self):
        with self.assertRaises(geometry.GeometryError) as ctx:
            load_variant("name = [unclosed")
        self.assertIn("invalid TOML", str(ctx.exception))


class Meaning(unittest.TestCase):
    def test_spatial4_is_model_md(self):
        g = geometry.load(MODELS / "spatial4.toml")
        self.assertEqual(g.base, "spatial")
        self.assertEqual([link.joint.names for link in g.links], [(f"a{i}", f"b{i}") for i in range(1, 5)])
        angles = [math.degrees(math.atan2(r.position[1], r.position[0])) % 360 for r in g.rotors]
        self.assertEqual([round(a) for a in angles], [45, 135, 225, 315])
        self.assertEqual([r.spin for r in g.rotors], [1, -1, 1, -1])

    def test_tendon_moment_arms_are_model_md(self):
        # L_j = L_0 + r_t sum_i (b_i cos a_j - a_i sin a_j): per metre of offset,
        # dL/da = -sin(alpha), dL/db = +cos(alpha).
        g = geometry.load(MODELS / "spatial4.toml")
        for t in g.tendons:
            coefficients = {(j, k): c for j, k, c in kinematics.tendon_coefficients(g, t)}
            for j in range(4):
                self.assertAlmostEqual(coefficients.get((j, 0), 0.0), -math.sin(t.angle), places=15)
                self.assertAlmostEqual(coefficients.get((j, 1), 0.0), math.cos(t.angle), places=15)
        p = geometry.load(MODELS / "planar4.toml")
        one, two = ([c for _, _, c in kinematics.tendon_coefficients(p, t)] for t in p.tendons)
        self.assertEqual(one, [-1.0] * 4, "tendon 1 shortens as every joint bends positively")
        self.assertEqual(two, [1.0] * 4)

    def test_a_servo_row_leaves_the_estimate(self):
        g = geometry.load(MODELS / "servo3.toml")
        self.assertEqual([link.joint.actuation for link in g.links], ["position", "elastic", "elastic"])
        tool = geometry.load(MODELS / "tool.toml")
        self.assertTrue(tool.rigid_tool)
        self.assertIsNone(tool.ee_link)
        self.assertEqual(tool.ee_offset, (0.3, 0.0, -0.05))


if __name__ == "__main__":
    unittest.main()
