//! An independent implementation of every model: forward kinematics and
//! recursive Newton-Euler inverse dynamics (RNEA, Featherstone's
//! "Rigid Body Dynamics Algorithms", ch. 5, here with world-frame vectors
//! at each body's centre of mass), in plain Rust, from the model's
//! structure (`GeneratedModel::STRUCTURE`, written from the geometry file)
//! and its parameter vector. It shares nothing with the code generator:
//! rotations come from nalgebra (the base quaternion through
//! `UnitQuaternion`, joint rotations through `Rotation3::from_axis_angle`),
//! velocities and accelerations are propagated link by link, forces and
//! moments are pushed back from the tip, and generalised forces are the
//! projections a physicist writes down (joint axes, the base force in the
//! world frame and its moment in the base frame). `am verify` and the
//! property tests hold the generated terms to it.
//!
//! Conventions (docs/conventions.md, docs/geometry.md): a planar model lives in the
//! x-y plane with y up and every rotation about z; a spatial base's speeds
//! are its centre of mass's world velocity and its body-frame angular
//! velocity; link i's frame is at its joint, the link along the frame's
//! down axis; a joint's axes rotate in sequence, each in the frame the
//! previous ones produced.

use estimator::nalgebra::{DMatrix, DVector, Matrix3, Quaternion, Rotation3, SVector, Unit, UnitQuaternion, Vector3};
use estimator::structure::{BaseKind, Structure};
use estimator::{GeneratedModel, Parameters};

/// The motion of one rigid body, world frame.
#[derive(Clone, Copy, Debug)]
pub struct BodyMotion {
    /// Mass [kg].
    pub mass: f64,
    /// Body-to-world rotation.
    pub rotation: Matrix3<f64>,
    /// Inertia about the centre of mass in the body frame.
    pub inertia: Matrix3<f64>,
    /// Centre of mass [m].
    pub com: Vector3<f64>,
    /// Its velocity [m/s].
    pub com_velocity: Vector3<f64>,
    /// Its acceleration [m/s^2].
    pub com_acceleration: Vector3<f64>,
    /// Angular velocity, world frame [rad/s].
    pub omega: Vector3<f64>,
    /// Angular acceleration, world frame [rad/s^2].
    pub alpha: Vector3<f64>,
}

/// One revolute axis in the world frame at the current configuration.
#[derive(Clone, Copy, Debug)]
struct Axis {
    world: Vector3<f64>,
    velocity: usize,
}

/// Forward kinematics of a whole model at (q, v, v').
#[derive(Clone, Debug)]
pub struct Kinematics {
    /// Base first, then the links.
    pub bodies: Vec<BodyMotion>,
    /// Joint i's origin (the start of link i), its velocity and acceleration.
    origins: Vec<[Vector3<f64>; 3]>,
    /// The far end of every link.
    far_ends: Vec<[Vector3<f64>; 3]>,
    /// The axes of joint i.
    axes: Vec<Vec<Axis>>,
    /// End effector position, velocity, acceleration.
    pub ee: [Vector3<f64>; 3],
}

fn value(p: &[f64], index: Option<usize>) -> f64 {
    index.map_or(0.0, |i| p[i])
}

fn vector(p: &[f64], indices: &[Option<usize>; 3]) -> Vector3<f64> {
    Vector3::new(value(p, indices[0]), value(p, indices[1]), value(p, indices[2]))
}

fn inertia(p: &[f64], i: &estimator::structure::InertiaParams) -> Matrix3<f64> {
    let m = Structure::inertia(p, i);
    Matrix3::new(m[0][0], m[0][1], m[0][2], m[1][0], m[1][1], m[1][2], m[2][0], m[2][1], m[2][2])
}

/// Velocity and acceleration of a point fixed to a body, `r` from a point
/// of known motion (x, xd, xdd) on it.
fn carry(from: &[Vector3<f64>; 3], r: Vector3<f64>, omega: &Vector3<f64>, alpha: &Vector3<f64>) -> [Vector3<f64>; 3] {
    [from[0] + r, from[1] + omega.cross(&r), from[2] + alpha.cross(&r) + omega.cross(&omega.cross(&r))]
}

/// The up axis of the world (opposite to gravity) and the links' down axis.
fn up_and_down(s: &Structure) -> (Vector3<f64>, Vector3<f64>) {
    let d = s.down();
    (-Vector3::new(d[0], d[1], d[2]), Vector3::new(d[0], d[1], d[2]))
}

impl Kinematics {
    /// Forward kinematics of model `G` with parameters `p` at a
    /// configuration q (unit quaternion for a spatial base), speeds v and
    /// their rates vd.
    pub fn new<
        G: GeneratedModel<NQ, NV, NU, NF>,
        const NQ: usize,
        const NV: usize,
        const NU: usize,
        const NF: usize,
    >(
        p: &[f64],
        q: &SVector<f64, NQ>,
        v: &SVector<f64, NV>,
        vd: &SVector<f64, NV>,
    ) -> Self {
        let s = G::STRUCTURE;
        let (_, down) = up_and_down(s);
        // The base: pose, velocity and acceleration of its centre of mass.
        let (rotation, com, omega_body, alpha_body) = match s.base {
            BaseKind::Planar => (
                *Rotation3::from_axis_angle(&Vector3::z_axis(), q[2]).matrix(),
                [Vector3::new(q[0], q[1], 0.0), Vector3::new(v[0], v[1], 0.0), Vector3::new(vd[0], vd[1], 0.0)],
                Vector3::new(0.0, 0.0, v[2]),
                Vector3::new(0.0, 0.0, vd[2]),
            ),
            BaseKind::Spatial => {
                let quat = UnitQuaternion::from_quaternion(Quaternion::new(q[3], q[4], q[5], q[6]));
                (
                    *quat.to_rotation_matrix().matrix(),
                    [Vector3::new(q[0], q[1], q[2]), Vector3::new(v[0], v[1], v[2]), Vector3::new(vd[0], vd[1], vd[2])],
                    Vector3::new(v[3], v[4], v[5]),
                    Vector3::new(vd[3], vd[4], vd[5]),
                )
            }
        };
        // World-frame angular velocity and acceleration: d(R w_b)/dt = R w_b' (w_b x w_b = 0).
        let (mut omega, mut alpha) = (rotation * omega_body, rotation * alpha_body);
        let mut bodies = vec![BodyMotion {
            mass: p[s.base_mass],
            rotation,
            inertia: inertia(p, &s.base_inertia),
            com: com[0],
            com_velocity: com[1],
            com_acceleration: com[2],
            omega,
            alpha,
        }];
        let mut origin = carry(&com, rotation * vector(p, &s.arm_mount), &omega, &alpha);
        let mut frame = rotation;
        let (mut origins, mut far_ends, mut all_axes) = (Vec::new(), Vec::new(), Vec::new());
        for link in s.links {
            origins.push(origin);
            let mut axes = Vec::new();
            for a in link.axes {
                let local = Vector3::new(a.axis[0], a.axis[1], a.axis[2]);
                let world = frame * local;
                let (rate, acceleration) = (v[a.velocity], vd[a.velocity]);
                // The axis turns with the frame it is fixed in (omega so far).
                alpha += world * acceleration + omega.cross(&world) * rate;
                omega += world * rate;
                frame *= *Rotation3::from_axis_angle(&Unit::new_normalize(local), q[a.coordinate]).matrix();
                axes.push(Axis { world, velocity: a.velocity });
            }
            all_axes.push(axes);
            let c = carry(&origin, frame * vector(p, &link.com), &omega, &alpha);
            bodies.push(BodyMotion {
                mass: p[link.mass],
                rotation: frame,
                inertia: inertia(p, &link.inertia),
                com: c[0],
                com_velocity: c[1],
                com_acceleration: c[2],
                omega,
                alpha,
            });
            let far = carry(&origin, frame * down * p[link.length], &omega, &alpha);
            far_ends.push(far);
            origin = far;
        }
        // A rigid tool's tip is fixed in the base frame, from the base's centre of mass.
        let (ee_body, ee_origin) = match s.ee_link {
            Some(link) => (&bodies[link + 1], &far_ends[link]),
            None => (&bodies[0], &com),
        };
        let ee = carry(ee_origin, ee_body.rotation * vector(p, &s.ee_offset), &ee_body.omega, &ee_body.alpha);
        Self { bodies, origins, far_ends, axes: all_axes, ee }
    }

    /// Kinetic energy sum 1/2 (m |v_c|^2 + w_b^T I w_b) [J].
    pub fn kinetic_energy(&self) -> f64 {
        self.bodies
            .iter()
            .map(|b| {
                let w = b.rotation.transpose() * b.omega;
                0.5 * b.mass * b.com_velocity.norm_squared() + 0.5 * w.dot(&(b.inertia * w))
            })
            .sum()
    }
}

/// Generalised force (dual to v) of a wrench applied to body `body`:
/// force `force` (world) through point `point`, plus a pure moment `moment`
/// (world), by the same projections RNEA uses (joint axes between the base
/// and that body; the base's force and its moment in the base frame).
fn generalized_wrench<const NV: usize>(
    s: &Structure,
    k: &Kinematics,
    body: usize,
    point: &Vector3<f64>,
    force: &Vector3<f64>,
    moment: &Vector3<f64>,
) -> SVector<f64, NV> {
    let mut tau = SVector::<f64, NV>::zeros();
    // Joints 1..=body each carry the wrench (moment taken about the joint).
    for link in 0..body {
        let o = k.origins[link][0];
        let n = moment + (point - o).cross(force);
        for a in &k.axes[link] {
            tau[a.velocity] += a.world.dot(&n);
        }
    }
    base_rows(s, k, &mut tau, force, &(moment + (point - k.bodies[0].com).cross(force)));
    tau
}

/// The base rows of a generalised force: total force and its moment about
/// the base centre of mass, both world frame.
fn base_rows<const NV: usize>(
    s: &Structure,
    k: &Kinematics,
    tau: &mut SVector<f64, NV>,
    force: &Vector3<f64>,
    moment: &Vector3<f64>,
) {
    match s.base {
        BaseKind::Planar => {
            tau[0] += force[0];
            tau[1] += force[1];
            tau[2] += moment[2];
        }
        BaseKind::Spatial => {
            let body = k.bodies[0].rotation.transpose() * moment;
            for i in 0..3 {
                tau[i] += force[i];
                tau[3 + i] += body[i];
            }
        }
    }
}

/// M(q) v' + C(q, v) v + G(q) by recursive Newton-Euler: the generalised
/// force that produces the motion (q, v, v') under gravity alone.
pub fn inverse_dynamics<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    p: &[f64],
    q: &SVector<f64, NQ>,
    v: &SVector<f64, NV>,
    vd: &SVector<f64, NV>,
) -> SVector<f64, NV> {
    let s = G::STRUCTURE;
    let k = Kinematics::new::<G, NQ, NV, NU, NF>(p, q, v, vd);
    let (up, _) = up_and_down(s);
    let gravity = -up * p[s.gravity];
    // Each body's required force at its centre of mass and moment about it.
    let wrenches: Vec<(Vector3<f64>, Vector3<f64>)> = k
        .bodies
        .iter()
        .map(|b| {
            let world_inertia = b.rotation * b.inertia * b.rotation.transpose();
            let force = (b.com_acceleration - gravity) * b.mass;
            let moment = world_inertia * b.alpha + b.omega.cross(&(world_inertia * b.omega));
            (force, moment)
        })
        .collect();
    // Backward pass: (f_i, n_i) is what link i's joint transmits, the
    // moment about the joint's origin.
    let mut tau = SVector::<f64, NV>::zeros();
    let (mut f, mut n) = (Vector3::zeros(), Vector3::zeros());
    for link in (0..s.links.len()).rev() {
        let (force, moment) = wrenches[link + 1];
        let o = k.origins[link][0];
        let next = k.far_ends[link][0];
        n = moment + (k.bodies[link + 1].com - o).cross(&force) + n + (next - o).cross(&f);
        f += force;
        for a in &k.axes[link] {
            tau[a.velocity] = a.world.dot(&n);
        }
    }
    let (force, moment) = wrenches[0];
    let base = k.bodies[0].com;
    let joint = k.origins.first().map_or(base, |o| o[0]);
    base_rows(s, &k, &mut tau, &(force + f), &(moment + n + (joint - base).cross(&f)));
    tau
}

/// What the oracle says about a model at one state: everything `am verify`
/// compares with the generated terms.
#[derive(Clone, Debug)]
pub struct Oracle<const NV: usize, const NF: usize> {
    /// End-effector position [m].
    pub ee_position: SVector<f64, NF>,
    /// d x_EE' / d v (dim NF x NV), column j the EE velocity for v = e_j.
    pub ee_jacobian: DMatrix<f64>,
    /// Kinetic energy [J].
    pub kinetic_energy: f64,
    /// M v' + C v + G.
    pub inverse_dynamics: SVector<f64, NV>,
    /// A (dim NV x NU): generalised force per unit input.
    pub input_matrix: DMatrix<f64>,
    /// K + D v: springs and dampers.
    pub passive: SVector<f64, NV>,
}

/// The oracle at (q, v, v') with parameters `p`.
pub fn evaluate<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    params: &G::Params,
    q: &SVector<f64, NQ>,
    v: &SVector<f64, NV>,
    vd: &SVector<f64, NV>,
) -> Oracle<NV, NF> {
    let p = params.as_slice();
    let s = G::STRUCTURE;
    let k = Kinematics::new::<G, NQ, NV, NU, NF>(p, q, v, vd);
    let ee_position = SVector::<f64, NF>::from_fn(|i, _| k.ee[0][i]);
    let unit = |j: usize| SVector::<f64, NV>::from_fn(|i, _| f64::from(u8::from(i == j)));
    let zero = SVector::<f64, NV>::zeros();
    let ee_jacobian =
        DMatrix::from_fn(NF, NV, |r, c| Kinematics::new::<G, NQ, NV, NU, NF>(p, q, &unit(c), &zero).ee[1][r]);

    let base = &k.bodies[0];
    let mut input_matrix = DMatrix::<f64>::zeros(NV, NU);
    for rotor in s.rotors {
        let scale = p[rotor.thrust_scale];
        let axis = base.rotation * Vector3::new(rotor.axis[0], rotor.axis[1], rotor.axis[2]);
        let point = base.com + base.rotation * vector(p, &rotor.position);
        let reaction = axis * (rotor.spin * value(p, rotor.reaction));
        let column = generalized_wrench::<NV>(s, &k, 0, &point, &(axis * scale), &(reaction * scale));
        input_matrix.set_column(rotor.input, &DVector::from_column_slice(column.as_slice()));
    }
    // A tendon at offset r and angle a around the backbone exits each joint
    // at rho = r (cos a e1 + sin a e2) in the link frame; turning the child by
    // a small angle about the joint axis e lengthens it by angle (e x rho) . down,
    // so its tension delivers -tension (e x rho) . down on that axis (constant
    // moment arms, docs/conventions.md).
    let (_, down) = up_and_down(s);
    let (e1, e2) = match s.base {
        BaseKind::Planar => (Vector3::x(), Vector3::z()),
        BaseKind::Spatial => (Vector3::x(), Vector3::y()),
    };
    for tendon in s.tendons {
        let angle = tendon.angle_degrees.to_radians();
        let direction = e1 * angle.cos() + e2 * angle.sin();
        for (&j, &offset) in tendon.joints.iter().zip(tendon.offsets) {
            let rho = direction * p[offset];
            for a in s.links[j].axes {
                let e = Vector3::new(a.axis[0], a.axis[1], a.axis[2]);
                input_matrix[(a.velocity, tendon.input)] -= e.cross(&rho).dot(&down);
            }
        }
    }
    let mut passive = SVector::<f64, NV>::zeros();
    for (j, &d) in s.base_damping.iter().enumerate() {
        passive[j] += p[d] * v[j];
    }
    for link in s.links {
        for a in link.axes {
            passive[a.velocity] += p[a.stiffness] * (q[a.coordinate] - p[a.rest]) + p[a.damping] * v[a.velocity];
        }
    }
    Oracle {
        ee_position,
        ee_jacobian,
        kinetic_energy: k.kinetic_energy(),
        inverse_dynamics: inverse_dynamics::<G, NQ, NV, NU, NF>(p, q, v, vd),
        input_matrix,
        passive,
    }
}

/// The generalised force of an end-effector force f (world frame) by the
/// oracle's own kinematics: J_EE^T f.
pub fn ee_force<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    params: &G::Params,
    q: &SVector<f64, NQ>,
    f: &SVector<f64, NF>,
) -> SVector<f64, NV> {
    let p = params.as_slice();
    let s = G::STRUCTURE;
    let zero = SVector::<f64, NV>::zeros();
    let k = Kinematics::new::<G, NQ, NV, NU, NF>(p, q, &zero, &zero);
    let force = Vector3::from_fn(|i, _| if i < NF { f[i] } else { 0.0 });
    generalized_wrench::<NV>(s, &k, s.ee_link.map_or(0, |link| link + 1), &k.ee[0], &force, &Vector3::zeros())
}
