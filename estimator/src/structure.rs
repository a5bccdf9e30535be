//! A model's structure as data: the chain of bodies, the joint axes, the
//! rotor layout, the tendon routing and the end effector, each quantity
//! given by the index of its runtime parameter (`None`: a structural zero).
//!
//! The code generator writes it from the geometry file; an independent
//! implementation of the model (the simulator's Newton-Euler oracle, a
//! user's own dynamics) builds from it and the parameter vector alone.
//! Frames follow `docs/geometry.md`: the base frame at the base centre of
//! mass (planar: x-y plane, y up; spatial: z along the thrust), link frames
//! at their joints with the link along the frame's down axis (-y planar,
//! -z spatial), joint axes applied in sequence, each in the frame the
//! previous rotations produced.

/// The kind of free-flying base.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BaseKind {
    /// In the vertical x-y plane: q = [x, y, theta, joints], v = q'.
    Planar,
    /// In space: q = [x, y, z, qw, qx, qy, qz, joints], v = [world velocity,
    /// body angular velocity, joint rates].
    Spatial,
}

/// Parameter indices of a rotational inertia about a centre of mass, in
/// the body's frame (a planar body has only `zz`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct InertiaParams {
    /// I_xx.
    pub xx: Option<usize>,
    /// I_yy.
    pub yy: Option<usize>,
    /// I_zz.
    pub zz: usize,
    /// I_xy.
    pub xy: Option<usize>,
    /// I_xz.
    pub xz: Option<usize>,
    /// I_yz.
    pub yz: Option<usize>,
}

/// How a joint's torque is known.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Actuation {
    /// From the model: the joint's spring and damping and the tendons that
    /// cross it. Its rows enter every estimate.
    Elastic,
    /// A position-controlled servo whose torque is unknown: its rows leave
    /// every estimate, its angle and rate are measured. Its stiffness,
    /// damping and rest angle are the servo's position loop (gains and
    /// command), which only the simulator uses.
    Position,
}

/// One revolute axis of a joint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointAxis {
    /// Unit axis in the frame produced by the joint's preceding rotations.
    pub axis: [f64; 3],
    /// Index of its angle in q.
    pub coordinate: usize,
    /// Index of its rate in v.
    pub velocity: usize,
    /// Parameter indices of the spring stiffness, damping and rest angle.
    pub stiffness: usize,
    /// See `stiffness`.
    pub damping: usize,
    /// See `stiffness`.
    pub rest: usize,
    /// How the joint's torque is known.
    pub actuation: Actuation,
}

/// One link: the body that follows a joint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkStructure {
    /// Parameter index of the mass.
    pub mass: usize,
    /// Parameter index of the length, joint to joint, along the down axis.
    pub length: usize,
    /// Centre of mass in the link frame.
    pub com: [Option<usize>; 3],
    /// Inertia about the centre of mass, link frame.
    pub inertia: InertiaParams,
    /// The joint's axes, in the order they rotate.
    pub axes: &'static [JointAxis],
}

/// One rotor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RotorStructure {
    /// Index of its thrust in u.
    pub input: usize,
    /// Position in the base frame.
    pub position: [Option<usize>; 3],
    /// Unit thrust direction, base frame.
    pub axis: [f64; 3],
    /// Reaction-torque coefficient c_tau [m]: torque spin c_tau u about the axis.
    pub reaction: Option<usize>,
    /// +1 or -1.
    pub spin: f64,
    /// Thrust produced per unit commanded.
    pub thrust_scale: usize,
}

/// One tendon, modelled with constant moment arms.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TendonStructure {
    /// Index of its tension in u.
    pub input: usize,
    /// Angle around the backbone from the link frame's +x [deg] (towards +y
    /// in space, towards +z in the plane).
    pub angle_degrees: f64,
    /// Parameter index of its distance from the backbone at each joint it
    /// crosses, in the order of `joints` (one index repeated when the
    /// geometry gives one offset for all).
    pub offsets: &'static [usize],
    /// The joints it crosses (0-based link indices).
    pub joints: &'static [usize],
}

/// A whole model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Structure {
    /// The base kind.
    pub base: BaseKind,
    /// Parameter index of the gravitational acceleration.
    pub gravity: usize,
    /// Parameter index of the base mass.
    pub base_mass: usize,
    /// Base inertia about its centre of mass.
    pub base_inertia: InertiaParams,
    /// Damping per base speed (3 planar, 6 spatial).
    pub base_damping: &'static [usize],
    /// Joint 1 in the base frame.
    pub arm_mount: [Option<usize>; 3],
    /// The links from the base outwards (none: a rigid tool).
    pub links: &'static [LinkStructure],
    /// The rotors.
    pub rotors: &'static [RotorStructure],
    /// The tendons.
    pub tendons: &'static [TendonStructure],
    /// The link carrying the end effector (0-based); `None`: a rigid tool
    /// fixed to the base.
    pub ee_link: Option<usize>,
    /// End effector from that link's far end in the link frame, or, for a
    /// rigid tool, from the base's centre of mass in the base frame.
    pub ee_offset: [Option<usize>; 3],
}

impl Structure {
    /// The value of an optional parameter: zero when structural.
    pub fn value(p: &[f64], index: Option<usize>) -> f64 {
        index.map_or(0.0, |i| p[i])
    }

    /// A vector of optional parameters.
    pub fn vector(p: &[f64], indices: &[Option<usize>; 3]) -> [f64; 3] {
        indices.map(|i| Self::value(p, i))
    }

    /// The 3 x 3 inertia matrix (row-major) of `inertia` for parameters `p`.
    pub fn inertia(p: &[f64], inertia: &InertiaParams) -> [[f64; 3]; 3] {
        let v = |i| Self::value(p, i);
        let (xy, xz, yz) = (v(inertia.xy), v(inertia.xz), v(inertia.yz));
        [[v(inertia.xx), xy, xz], [xy, v(inertia.yy), yz], [xz, yz, p[inertia.zz]]]
    }

    /// The down axis of every link frame: -y in the plane, -z in space.
    pub fn down(&self) -> [f64; 3] {
        match self.base {
            BaseKind::Planar => [0.0, -1.0, 0.0],
            BaseKind::Spatial => [0.0, 0.0, -1.0],
        }
    }

    /// Whether any joint is position-controlled.
    pub fn has_servos(&self) -> bool {
        self.links.iter().flat_map(|l| l.axes).any(|a| a.actuation == Actuation::Position)
    }

    /// Every inertia of the model (base first), for physical checks.
    pub fn inertias(&self) -> impl Iterator<Item = &InertiaParams> {
        core::iter::once(&self.base_inertia).chain(self.links.iter().map(|l| &l.inertia))
    }
}
