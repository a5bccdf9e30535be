//! The contact of docs/conventions.md: a unilateral spring-damper at the end effector
//! against planes, with optional regularised Coulomb friction. Simulation
//! only; the estimators never see it.

use estimator::nalgebra::SVector;

/// A plane {x : <n, x> = offset} with unit normal n pointing into free
/// space, and its contact constants.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Wall<const NF: usize> {
    /// Unit normal pointing into free space.
    pub normal: SVector<f64, NF>,
    /// Plane offset p in <n, x> = p [m].
    pub offset: f64,
    /// Contact stiffness k [N/m].
    pub stiffness: f64,
    /// Contact damping d [N s/m].
    pub damping: f64,
    /// Coulomb friction coefficient mu (0: frictionless).
    pub friction: f64,
}

/// Regularisation speed of the friction law [m/s] (epsilon in docs/conventions.md):
/// below it the friction force grows linearly with the sliding speed.
pub const FRICTION_SPEED: f64 = 0.01;

impl<const NF: usize> Wall<NF> {
    /// Penetration depth delta = offset - <n, x> [m]; positive inside the wall.
    pub fn penetration(&self, x: &SVector<f64, NF>) -> f64 {
        self.offset - self.normal.dot(x)
    }

    /// Force on the end effector while in contact: f_n n + f_t with
    /// f_n = max(0, k delta - d <n, xd>) (the wall pushes, never pulls, even
    /// while the damper would) and f_t = -mu f_n v_t / sqrt(|v_t|^2 + eps^2),
    /// v_t the sliding velocity in the plane.
    pub fn force_in_contact(&self, x: &SVector<f64, NF>, xd: &SVector<f64, NF>) -> SVector<f64, NF> {
        let normal_speed = self.normal.dot(xd);
        let magnitude = (self.stiffness * self.penetration(x) - self.damping * normal_speed).max(0.0);
        let mut force = self.normal * magnitude;
        if self.friction > 0.0 {
            let sliding = xd - self.normal * normal_speed;
            let scale = self.friction * magnitude / (sliding.norm_squared() + FRICTION_SPEED * FRICTION_SPEED).sqrt();
            force -= sliding * scale;
        }
        force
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
        Wall { normal: Vector2::new(-1.0, 0.0), offset: -3.0, stiffness: 100.0, damping: 50.0, friction: 0.0 }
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
    fn friction_opposes_sliding_and_saturates_at_mu_times_the_normal_force() {
        use estimator::nalgebra::Vector3;
        let w =
            Wall { normal: Vector3::new(-1.0, 0.0, 0.0), offset: -3.0, stiffness: 100.0, damping: 50.0, friction: 0.3 };
        let x = Vector3::new(3.01, 0.0, 0.0); // 1 N normal force at rest in the normal direction
        let fast = w.force_in_contact(&x, &Vector3::new(0.0, 2.0, 0.0));
        assert!((fast[0] + 1.0).abs() < 1e-12);
        // |v_t| = 2 m/s >> eps: Coulomb's mu f_n, against the sliding.
        assert!((fast[1] + 0.3 * 2.0 / (4.0f64 + 1e-4).sqrt()).abs() < 1e-12, "{fast}");
        // At eps the regularised law gives mu f_n / sqrt(2).
        let slow = w.force_in_contact(&x, &Vector3::new(0.0, 0.0, FRICTION_SPEED));
        assert!((slow[2] + 0.3 / 2f64.sqrt()).abs() < 1e-12, "{slow}");
        assert_eq!(w.force_in_contact(&x, &Vector3::zeros())[1], 0.0);
    }

    #[test]
    fn contact_starts_on_the_plane_only_when_moving_in() {
        let w = paper_wall();
        let on = Vector2::new(3.0, 0.0);
        assert!(w.in_contact(&on, &Vector2::new(0.1, 0.0)));
        assert!(!w.in_contact(&on, &Vector2::new(-0.1, 0.0)));
    }
}
