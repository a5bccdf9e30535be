//! Log maps: which topic and field of a flight log feeds which of the
//! model's quantities, in which unit and frame (docs/logs.md). A map is a
//! TOML file, or one of the built-in presets ([`presets`]): `px4` for a
//! ULog, `px4-ros2` for a rosbag2 MCAP.
//!
//! A map names up to nine channels: `position`, `velocity`, `attitude`,
//! `body_rate`, `joints`, `joint_rates`, `accelerometer`, `motors` and
//! `tendons`. Each is one table (`[position]`) or a list of alternatives
//! (`[[position]]`, the first whose topic the log has is used). Compiled
//! against a model ([`CompiledMap`]), a map turns each decoded
//! [`Message`] into [`Measurement`]s in the model's units and frames.

use std::collections::BTreeMap;

use estimator::{GeneratedModel, InputKind};

mod compile;
pub mod frames;
pub mod presets;
pub mod rotors;
mod schema;

pub use compile::CompiledMap;
pub use schema::{Alternatives, Feed, LogMap};

/// The channels a map can feed, in the order of the output's age columns.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Channel {
    /// Base position, world [m].
    Position,
    /// Base velocity, world [m/s].
    Velocity,
    /// Base attitude, the quaternion body to world (w, x, y, z).
    Attitude,
    /// Base angular velocity, body [rad/s].
    BodyRate,
    /// Joint angles [rad], the model's order.
    Joints,
    /// Joint rates [rad/s].
    JointRates,
    /// The accelerometer's specific force, body [m/s^2].
    Accelerometer,
    /// Rotor commands, the geometry file's rotor order.
    Motors,
    /// Tendon tensions [N].
    Tendons,
}

impl Channel {
    /// Every channel.
    pub const ALL: [Channel; 9] = [
        Self::Position,
        Self::Velocity,
        Self::Attitude,
        Self::BodyRate,
        Self::Joints,
        Self::JointRates,
        Self::Accelerometer,
        Self::Motors,
        Self::Tendons,
    ];

    /// Its key in a map file and its name in messages and columns.
    pub fn name(self) -> &'static str {
        match self {
            Self::Position => "position",
            Self::Velocity => "velocity",
            Self::Attitude => "attitude",
            Self::BodyRate => "body_rate",
            Self::Joints => "joints",
            Self::JointRates => "joint_rates",
            Self::Accelerometer => "accelerometer",
            Self::Motors => "motors",
            Self::Tendons => "tendons",
        }
    }

    /// Whether a NaN component is a value and not a fault: a `JointState`
    /// that lists only some joints (or tendons) leaves the others NaN, and
    /// PX4 writes NaN for a stopped motor.
    pub fn allows_nan(self) -> bool {
        matches!(self, Self::Joints | Self::JointRates | Self::Tendons | Self::Motors)
    }

    /// Whether it measures the state (q or v), as opposed to an input or the IMU.
    pub fn is_state(self) -> bool {
        !matches!(self, Self::Accelerometer | Self::Motors | Self::Tendons)
    }

    /// The frames its values may come in (the first is the project's own).
    fn frames(self) -> &'static [&'static str] {
        match self {
            Self::Position | Self::Velocity => &["enu", "ned"],
            Self::Attitude => &["flu-enu", "frd-ned"],
            Self::BodyRate | Self::Accelerometer => &["flu", "frd"],
            _ => &["none"],
        }
    }
}

/// One measurement, in the model's units and frames.
#[derive(Clone, Debug, PartialEq)]
pub struct Measurement {
    /// When it was sampled, on the log's clock [s].
    pub t: f64,
    /// What it measures.
    pub channel: Channel,
    /// Its values (NaN: this message did not carry that component, e.g. a
    /// joint missing from a `JointState`).
    pub values: Vec<f64>,
}

/// A thrust curve: how a motor command becomes the model's input.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Curve {
    /// u = c: PX4's `actuator_motors`, a normalised thrust demand linear in
    /// thrust (thrust = the rotor's `thrust_scale` u).
    Linear,
    /// u = a c^2 + (1 - a) c: PX4's thrust model over a raw ESC output
    /// already normalised to [0, 1], a = `THR_MDL_FAC`.
    Px4 {
        /// The curve's quadratic share.
        a: f64,
    },
}

impl Curve {
    /// The input for command c.
    pub fn apply(self, c: f64) -> f64 {
        match self {
            Self::Linear => c,
            Self::Px4 { a } => a * c * c + (1.0 - a) * c,
        }
    }
}

/// What a log holds before it is read: its topics (with message counts)
/// and its parameters, from a first pass (ULog) or the summary (MCAP).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LogIndex {
    /// Messages per topic.
    pub topics: BTreeMap<String, u64>,
    /// Parameters by name (ULog: the last value given).
    pub parameters: BTreeMap<String, f64>,
    /// The first and last message time [s] on the log's clock.
    pub span: Option<(f64, f64)>,
}

impl LogIndex {
    /// Notes a message time [s].
    pub fn saw_time(&mut self, t: f64) {
        if t.is_finite() {
            self.span = Some(match self.span {
                None => (t, t),
                Some((a, b)) => (a.min(t), b.max(t)),
            });
        }
    }

    /// A topic's mean rate [Hz], when the log spans some time.
    pub fn rate(&self, topic: &str) -> Option<f64> {
        let (a, b) = self.span?;
        let n = *self.topics.get(topic)?;
        (b > a && n > 1).then(|| (n - 1) as f64 / (b - a))
    }
}

/// The number of components a channel has for model G.
pub fn width<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    c: Channel,
) -> usize {
    match c {
        Channel::Position | Channel::Velocity | Channel::BodyRate | Channel::Accelerometer => 3,
        Channel::Attitude => 4,
        Channel::Joints => NQ - G::BASE_COORDINATES,
        Channel::JointRates => NV - G::BASE_VELOCITIES,
        Channel::Motors => G::INPUTS.iter().filter(|i| i.kind == InputKind::Thrust).count(),
        Channel::Tendons => G::INPUTS.iter().filter(|i| i.kind == InputKind::Tension).count(),
    }
}
