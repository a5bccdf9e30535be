//! MODEL.md's contact: a unilateral spring-damper at the end effector
//! against planes. Simulation only; the estimators never see it.

use estimator::nalgebra::SVector;

/// A plane {x : <n, x> = offset} with unit normal n pointing into free
/// space, and its contact constants.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Wall<const NF: usize> {
    pub normal: SVector<f64, NF>,
    pub offset: f64,
    /// Contact stiffness k [N/m].
    pub stiffness: f64,
    /// Contact damping d [N s/m].
    pub damping: f64,
}

impl<const NF: usize> Wall<NF> {
    /// Penetration depth delta = offset - <n, x> [m]; positive inside the wall.
    pub fn penetration(&self, x: &SVector<f64, NF>) -> f64 {
        self.offset - self.normal.dot(x)
    }

    /// Force on the end effector while in contact: max(0, k delta - d <n, xd>) n.
    /// The wall pushes, never pulls, even while the damper would.
    pub fn force_in_contact(&self, x: &SVector<f64, NF>, xd: &SVector<f64, NF>) -> SVector<f64, NF> {
        let magnitude = self.stiffness * self.penetration(x) - self.damping * self.normal.dot(xd);
        self.normal * magnitude.max(0.0)
    }

    /// Force with the contact state decided from the penetration alone.
    pub fn force(&self, x: &SVector<f64, NF>, xd: &SVector<f64, NF>) -> SVector<f64, NF> {
        if self.penetration(x) > 0.0 {
            self.force_in_contact(x, xd)
        } else {
            SVector::zeros()
        }
    }

    /// Whether the end effector is in contact just after this instant:
    /// inside, or exactly on the plane and moving in.
    pub fn in_contact(&self, x: &SVector<f64, NF>, xd: &SVector<f64, NF>) -> bool {
        const ON_PLANE: f64 = 1e-12;
        let depth = self.penetration(x);
        depth > ON_PLANE || (depth > -ON_PLANE && self.normal.dot(xd) < 0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use estimator::nalgebra::Vector2;

    fn paper_wall() -> Wall<2> {
        Wall { normal: Vector2::new(-1.0, 0.0), offset: -3.0, stiffness: 100.0, damping: 50.0 }
    }

    #[test]
    fn paper_wall_pushes_back_along_minus_x() {
        let w = paper_wall();
        assert!((w.penetration(&Vector2::new(2.9, 0.0)) + 0.1).abs() < 1e-15);
        let x = Vector2::new(3.01, 0.5);
        assert!((w.penetration(&x) - 0.01).abs() < 1e-15);
        let f = w.force(&x, &Vector2::zeros());
        assert!((f - Vector2::new(-1.0, 0.0)).norm() < 1e-12, "{f}");
        // moving in adds damping force
        let f = w.force(&x, &Vector2::new(0.01, 0.0));
        assert!((f - Vector2::new(-1.5, 0.0)).norm() < 1e-12, "{f}");
    }

    #[test]
    fn the_wall_never_pulls() {
        let w = paper_wall();
        // inside but leaving fast: the damper would pull, the force clamps at zero
        let f = w.force(&Vector2::new(3.001, 0.0), &Vector2::new(-1.0, 0.0));
        assert_eq!(f, Vector2::zeros());
        assert_eq!(w.force(&Vector2::new(2.5, 0.0), &Vector2::new(5.0, 0.0)), Vector2::zeros());
    }

    #[test]
    fn contact_starts_on_the_plane_only_when_moving_in() {
        let w = paper_wall();
        let on = Vector2::new(3.0, 0.0);
        assert!(w.in_contact(&on, &Vector2::new(0.1, 0.0)));
        assert!(!w.in_contact(&on, &Vector2::new(-0.1, 0.0)));
    }
}
