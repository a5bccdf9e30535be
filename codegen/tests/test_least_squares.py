"""The closed forms behind the estimates must agree with numpy: the extreme
singular values of J^T (also at rank deficiency, where a wrong branch would
divide by zero), the least-squares force pinv(J^T) tau, and the unrolled
Cholesky solve of the forward dynamics (also its NaN for a matrix that is
not positive definite, which the Rust side reports)."""

import unittest

import casadi as ca
import numpy as np

from amgen.dynamics import _adjugate_and_determinant, gram_eigenvalues, least_squares_force


def closed_form(n):
    """sqrt of the closed-form eigenvalues: [sigma_min, sigma_max] of J^T."""
    gram = ca.SX.sym("g", n, n)
    sym = 0.5 * (gram + gram.T)
    _, det = _adjugate_and_determinant(sym)
    return ca.Function("s", [gram], [ca.sqrt(gram_eigenvalues(sym, det))])


class SingularValues(unittest.TestCase):
    def check(self, J):
        f = closed_form(J.shape[0])
        got = np.array(f(J @ J.T)).ravel()
        s = np.linalg.svd(J.T, compute_uv=False)
        np.testing.assert_allclose(got[1], s.max(), rtol=1e-12, atol=1e-12)
        # sigma_min from eigenvalues of J J^T: absolute error ~ sqrt(eps) * sigma_max
        np.testing.assert_allclose(got[0], s.min(), rtol=1e-9, atol=3e-8 * s.max())

    def test_random_full_rank(self):
        rng = np.random.default_rng(1)
        for n in (1, 2, 3):
            for _ in range(200):
                self.check(rng.standard_normal((n, 7)) * rng.uniform(0.01, 10))

    def test_rank_deficient(self):
        rng = np.random.default_rng(2)
        for n in (2, 3):
            for _ in range(50):
                J = rng.standard_normal((n, 7))
                J[-1] = J[0] * rng.uniform(-2, 2)  # last row dependent
                self.check(J)

    def test_force_matches_numpy_pinv(self):
        rng = np.random.default_rng(3)
        for n in (1, 2, 3):
            J, tau = ca.SX.sym("J", n, 7), ca.SX.sym("tau", 7)
            f = ca.Function("f", [J, tau], [least_squares_force(J, tau)[0]])
            for _ in range(100):
                Jv, tv = rng.standard_normal((n, 7)), rng.standard_normal(7)
                np.testing.assert_allclose(np.array(f(Jv, tv)).ravel(), np.linalg.pinv(Jv.T) @ tv, rtol=1e-10, atol=1e-12)

    def test_multiple_of_identity(self):
        # 3x3 with all eigenvalues equal: the cubic's discriminant vanishes.
        f = closed_form(3)
        got = np.array(f(4.0 * np.eye(3))).ravel()
        np.testing.assert_allclose(got, [2.0, 2.0], rtol=1e-14)

    def test_zero(self):
        for n in (2, 3):
            got = np.array(closed_form(n)(np.zeros((n, n)))).ravel()
            np.testing.assert_array_equal(got, [0.0, 0.0])


class CholeskySolve(unittest.TestCase):
    def test_matches_numpy(self):
        from amgen.dynamics import cholesky_solve

        rng = np.random.default_rng(4)
        for n in (1, 2, 5, 7):
            A, b = ca.SX.sym("A", n, n), ca.SX.sym("b", n)
            f = ca.Function("x", [A, b], [cholesky_solve(A, b)])
            for _ in range(50):
                R = rng.standard_normal((n, n))
                spd = R @ R.T + n * np.eye(n)
                v = rng.standard_normal(n)
                np.testing.assert_allclose(np.array(f(spd, v)).ravel(), np.linalg.solve(spd, v), rtol=1e-10, atol=1e-12)

    def test_not_positive_definite_gives_nan(self):
        from amgen.dynamics import cholesky_solve

        A, b = ca.SX.sym("A", 2, 2), ca.SX.sym("b", 2)
        f = ca.Function("x", [A, b], [cholesky_solve(A, b)])
        self.assertTrue(np.isnan(np.array(f(np.array([[1.0, 0.0], [0.0, -1.0]]), np.ones(2)))).any())


if __name__ == "__main__":
    unittest.main()
