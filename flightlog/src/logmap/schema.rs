//! A log map as written in its file (TOML, read with serde; unknown keys
//! are errors): one [`Feed`] or a list of alternatives per channel.

use std::collections::BTreeMap;

use serde::Deserialize;

use super::Channel;

/// One channel's source in a map file.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Feed {
    /// The topic (ULog message name, MCAP topic, `csv` for a CSV).
    pub topic: String,
    /// The fields, one per component (`x`, `q[0]`, `position/a1`).
    pub fields: Vec<String>,
    /// The frame the values are in (see [`Channel`]); default the project's.
    #[serde(default)]
    pub frame: Option<String>,
    /// A factor from the log's unit to the model's (default 1).
    #[serde(default)]
    pub scale: Option<f64>,
    /// The field holding the sample time (default `timestamp_sample`, else
    /// `timestamp`; a CSV's `t`).
    #[serde(default)]
    pub time: Option<String>,
    /// A field added to the time (`sensor_combined`'s
    /// `accelerometer_timestamp_relative`).
    #[serde(default)]
    pub time_offset: Option<String>,
    /// The time fields' unit: `us` (PX4, the default), `ns` or `s`.
    #[serde(default)]
    pub time_unit: Option<String>,
    /// Motors only: `linear` (the default) or `px4` (with `thr_mdl_fac`, or
    /// the log's `THR_MDL_FAC` parameter).
    #[serde(default)]
    pub curve: Option<String>,
    /// Motors only: the PX4 curve's quadratic share.
    #[serde(default)]
    pub thr_mdl_fac: Option<f64>,
    /// Fields that must hold these values for the message to mean what the
    /// map says (`vehicle_odometry`'s `pose_frame = 1`: NED); a message
    /// that does not is an error naming the field.
    #[serde(default)]
    pub require: BTreeMap<String, f64>,
}

/// One table or a list of alternatives.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum Alternatives {
    /// `[position]`.
    One(Feed),
    /// `[[position]]`: the first whose topic the log has.
    Many(Vec<Feed>),
}

impl Alternatives {
    pub(crate) fn options(&self) -> &[Feed] {
        match self {
            Self::One(f) => core::slice::from_ref(f),
            Self::Many(v) => v,
        }
    }
}

/// A log map as written in its file.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LogMap {
    #[allow(missing_docs)]
    pub position: Option<Alternatives>,
    #[allow(missing_docs)]
    pub velocity: Option<Alternatives>,
    #[allow(missing_docs)]
    pub attitude: Option<Alternatives>,
    #[allow(missing_docs)]
    pub body_rate: Option<Alternatives>,
    #[allow(missing_docs)]
    pub joints: Option<Alternatives>,
    #[allow(missing_docs)]
    pub joint_rates: Option<Alternatives>,
    #[allow(missing_docs)]
    pub accelerometer: Option<Alternatives>,
    #[allow(missing_docs)]
    pub motors: Option<Alternatives>,
    #[allow(missing_docs)]
    pub tendons: Option<Alternatives>,
}

impl LogMap {
    /// Reads a map file; the message names the file and the key.
    pub fn from_toml(text: &str, origin: &str) -> Result<Self, String> {
        toml::from_str(text).map_err(|e| format!("{origin}: {e}"))
    }

    pub(crate) fn channel(&self, c: Channel) -> Option<&Alternatives> {
        match c {
            Channel::Position => self.position.as_ref(),
            Channel::Velocity => self.velocity.as_ref(),
            Channel::Attitude => self.attitude.as_ref(),
            Channel::BodyRate => self.body_rate.as_ref(),
            Channel::Joints => self.joints.as_ref(),
            Channel::JointRates => self.joint_rates.as_ref(),
            Channel::Accelerometer => self.accelerometer.as_ref(),
            Channel::Motors => self.motors.as_ref(),
            Channel::Tendons => self.tendons.as_ref(),
        }
    }
}
