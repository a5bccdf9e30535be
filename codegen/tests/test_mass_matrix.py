"""The composite-rigid-body form of M must be the Kane form's M, for every
model, at random configurations and perturbed parameters, near the
origin and 1 km from it: a sign slip in the spatial inertia's coupling
blocks, the twist taken at the centre of mass instead of the reference
point, a speed's twist taken from a body it does not move rigidly, or a
reference point fixed in the world (about the origin, 1 km away, M's
joint entries keep only a few digits) would each show here. The form the
generator emits must be the cheaper one (fewer instructions)."""

import unittest
from pathlib import Path

import casadi as ca
import numpy as np

from amgen import dynamics, geometry, kinematics, parameters

MODELS = sorted((Path(__file__).resolve().parent.parent / "models").glob("*.toml"))


class CompositeMassMatrix(unittest.TestCase):
    def test_every_model(self):
        rng = np.random.default_rng(3)
        self.assertGreater(len(MODELS), 4)
        for path in MODELS:
            with self.subTest(model=path.stem):
                geom = geometry.load(path)
                p, layout = parameters.build(geom)
                mech = kinematics.build(geom, p, layout)
                kane, _ = dynamics._projected_newton_euler(mech, ca.SX.sym("vd", mech.v.numel()))
                composite = dynamics._composite_mass_matrix(mech)
                f = ca.Function("m", [mech.q, p.sym], [kane, composite])
                defaults = np.array([e.default for e in p.entries])
                for k in range(20):
                    q = rng.standard_normal(mech.q.numel())
                    # Half the draws 1 km from the origin, where a fixed
                    # reference point would cancel m |c|^2 against itself.
                    q[:mech.dim] += 1000.0 * (k % 2)
                    if mech.quaternion is not None:
                        quat = q[mech.quaternion:mech.quaternion + 4]
                        q[mech.quaternion:mech.quaternion + 4] = quat / np.linalg.norm(quat)
                    # Every parameter moved by up to 20 %: a term that only
                    # cancels at the defaults would show.
                    params = defaults * rng.uniform(0.8, 1.2, defaults.size)
                    a, b = (np.array(m) for m in f(q, params))
                    np.testing.assert_allclose(b, a, rtol=1e-12, atol=1e-14 * np.abs(a).max())
                terms = dynamics.derive(mech, p["gravity"])
                count = dynamics.instructions
                self.assertEqual(count(terms.M_kane), min(count(kane), count(composite)))


if __name__ == "__main__":
    unittest.main()
