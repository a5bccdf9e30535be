//! A run written as a flight stack would log it: each sensor at its own
//! rate (the scenario's `[rates]`), in PX4's frames (NED world, FRD body),
//! conventions (Hamilton quaternion, scalar first, FRD body to NED world;
//! times in microseconds) and field names, as a ULog ([`ulog`]) or a
//! rosbag2 MCAP ([`mcap`]). The readers are tested against these files and
//! against the CSV beside them, which holds the truth.
//!
//! What is logged, from the measured state (the noise the estimators see):
//! * `vehicle_local_position` (ULog) / `vehicle_odometry` (MCAP): position
//!   and world velocity, at `rates.position`;
//! * `vehicle_attitude`: the quaternion, at `rates.attitude`;
//! * `vehicle_angular_velocity` and `sensor_combined` (gyro, and the
//!   accelerometer when the scenario has one), at `rates.imu`;
//! * `actuator_motors`: each rotor's command normalised by its full thrust
//!   (the upper thrust limit), so that thrust = `<rotor>_thrust_scale` ×
//!   control with the scale set to the full thrust (the parameters file
//!   written beside the log);
//! * the arm: joint angles and rates at `rates.encoders`, tendon tensions
//!   at `rates.motors` (ULog: `arm_joint_state`, `arm_tendon_tension`;
//!   MCAP: `sensor_msgs/JointState` on `/joint_states` and
//!   `/tendon_tensions`, by name).
//!
//! A sensor samples the first simulated step at or after each of its ticks.
//! Each topic is published a little after it was sampled (`timestamp` =
//! `timestamp_sample` + [`Topic::lag_us`], as a flight stack's estimator
//! output lags its input), and the log is written in publication order, so
//! a reader meets samples slightly out of time order, as in a real log.

use estimator::{GeneratedModel, InputKind, Model, Parameters};

use flightlog::logmap::frames::{enu_to_ned, flu_enu_to_frd_ned, flu_to_frd};

use crate::scenario::Rates;
use crate::simulate::Run;

pub mod mcap;
pub mod ulog;

/// A field's type on the wire.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// uint64 (times).
    U64,
    /// uint8 (frame codes).
    U8,
    /// int32.
    I32,
    /// float32.
    F32,
}

/// One field of a topic: name, type, array length (1: a scalar).
#[derive(Clone, Debug, PartialEq)]
pub struct Field {
    /// Name (PX4's).
    pub name: String,
    /// Type.
    pub kind: Kind,
    /// Array length; 1 for a scalar.
    pub len: usize,
}

fn field(name: &str, kind: Kind, len: usize) -> Field {
    Field { name: name.into(), kind, len }
}

/// A topic as logged.
#[derive(Clone, Debug, PartialEq)]
pub struct Topic {
    /// Its PX4 name.
    pub name: &'static str,
    /// Its fields, `timestamp` first.
    pub fields: Vec<Field>,
    /// Publication lag after sampling [us].
    pub lag_us: u64,
}

/// One message: its topic's index and its values, flattened in field order.
#[derive(Clone, Debug, PartialEq)]
pub struct Record {
    /// Index into the log's topics.
    pub topic: usize,
    /// Publication time [us] (the `timestamp` field).
    pub timestamp: u64,
    /// When it was sampled [us] (`timestamp_sample`).
    pub sampled: u64,
    /// The values, field by field (timestamps included).
    pub values: Vec<f64>,
}

/// A whole flight-stack log: topics, messages in publication order, and
/// PX4 parameters.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Px4Log {
    /// The topics.
    pub topics: Vec<Topic>,
    /// The messages.
    pub records: Vec<Record>,
    /// Parameters (`CA_ROTOR*`, `THR_MDL_FAC`), as floats, or ints when integral names say so.
    pub parameters: Vec<(String, f64)>,
    /// Each rotor's full thrust [N], the `thrust_scale` a replay needs.
    pub thrust_scales: Vec<(String, f64)>,
    /// The joint coordinates' names (a `JointState`'s `name`).
    pub joint_names: Vec<String>,
    /// The tendon inputs' names.
    pub tendon_names: Vec<String>,
}

/// Which base topic carries position and velocity.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Odometry {
    /// `vehicle_local_position` (x, y, z, vx, vy, vz).
    LocalPosition,
    /// `vehicle_odometry` (position, q, velocity, angular_velocity, frames).
    Odometry,
}

/// Whether a sensor at `rate` samples step k of a run at `control_rate`:
/// whether a tick j / rate falls in ((k - 1) / control_rate, k / control_rate].
fn due(k: usize, rate: f64, control_rate: f64) -> bool {
    let ticks = |k: f64| (k * rate / control_rate + 1e-9).floor();
    k == 0 || ticks(k as f64) > ticks(k as f64 - 1.0)
}

/// The run as PX4 would log it; see the module documentation. Spatial
/// models only (a flight stack flies in three dimensions).
pub fn px4_log<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    run: &Run<NQ, NV, NU, NF>,
    model: &Model<G, NQ, NV, NU, NF>,
    control_rate: f64,
    rates: &Rates,
    odometry: Odometry,
) -> Result<Px4Log, String> {
    let Some(qi) = G::QUATERNION else {
        return Err(format!("{} is planar: a flight-stack log describes a spatial vehicle", G::NAME));
    };
    let (bq, bv) = (G::BASE_COORDINATES, G::BASE_VELOCITIES);
    let joints = NQ - bq;
    let thrusts: Vec<usize> = (0..NU).filter(|&i| G::INPUTS[i].kind == InputKind::Thrust).collect();
    let tensions: Vec<usize> = (0..NU).filter(|&i| G::INPUTS[i].kind == InputKind::Tension).collect();
    let has_acc = run.samples.first().is_some_and(|s| s.acc.is_some());
    let stamp = |name| [field("timestamp", Kind::U64, 1), field(name, Kind::U64, 1)];
    let mut topics = Vec::new();
    let odometry_topic = match odometry {
        Odometry::LocalPosition => Topic {
            name: "vehicle_local_position",
            fields: [
                &stamp("timestamp_sample")[..],
                &["x", "y", "z", "vx", "vy", "vz"].map(|n| field(n, Kind::F32, 1))[..],
            ]
            .concat(),
            lag_us: 2000,
        },
        Odometry::Odometry => Topic {
            name: "vehicle_odometry",
            fields: [
                &stamp("timestamp_sample")[..],
                &[
                    field("pose_frame", Kind::U8, 1),
                    field("position", Kind::F32, 3),
                    field("q", Kind::F32, 4),
                    field("velocity_frame", Kind::U8, 1),
                    field("velocity", Kind::F32, 3),
                    field("angular_velocity", Kind::F32, 3),
                ][..],
            ]
            .concat(),
            lag_us: 2000,
        },
    };
    topics.push(odometry_topic);
    topics.push(Topic {
        name: "vehicle_attitude",
        fields: [&stamp("timestamp_sample")[..], &[field("q", Kind::F32, 4)][..]].concat(),
        lag_us: 1000,
    });
    topics.push(Topic {
        name: "vehicle_angular_velocity",
        fields: [&stamp("timestamp_sample")[..], &[field("xyz", Kind::F32, 3)][..]].concat(),
        lag_us: 300,
    });
    // Without an accelerometer in the scenario there is no sensor_combined
    // (the gyro is in vehicle_angular_velocity).
    if has_acc {
        topics.push(Topic {
            name: "sensor_combined",
            fields: vec![
                field("timestamp", Kind::U64, 1),
                field("gyro_rad", Kind::F32, 3),
                field("accelerometer_timestamp_relative", Kind::I32, 1),
                field("accelerometer_m_s2", Kind::F32, 3),
            ],
            lag_us: 0,
        });
    }
    topics.push(Topic {
        name: "actuator_motors",
        fields: [&stamp("timestamp_sample")[..], &[field("control", Kind::F32, thrusts.len())][..]].concat(),
        lag_us: 0,
    });
    if joints > 0 {
        topics.push(Topic {
            name: "arm_joint_state",
            fields: [
                &stamp("timestamp_sample")[..],
                &[field("position", Kind::F32, joints), field("velocity", Kind::F32, joints)][..],
            ]
            .concat(),
            lag_us: 500,
        });
    }
    if !tensions.is_empty() {
        topics.push(Topic {
            name: "arm_tendon_tension",
            fields: [&stamp("timestamp_sample")[..], &[field("tension", Kind::F32, tensions.len())][..]].concat(),
            lag_us: 0,
        });
    }
    let index_of = |name: &str| topics.iter().position(|t| t.name == name);
    let imu = index_of("sensor_combined");
    let motors = index_of("actuator_motors").unwrap_or(0);

    let params = model.params().as_slice();
    let structure = G::STRUCTURE;
    // control = u s / k: the command PX4 would have sent for the thrust this
    // run's model produced, with k the rotor's full thrust.
    let full: Vec<f64> = thrusts.iter().map(|&i| G::INPUTS[i].max).collect();
    let scale: Vec<f64> = structure.rotors.iter().map(|r| params[r.thrust_scale]).collect();
    let mut records = Vec::new();
    for (k, s) in run.samples.iter().enumerate() {
        let sampled = (s.t * 1e6).round() as u64;
        let mut push = |topic: usize, mut values: Vec<f64>| {
            let t = &topics[topic];
            let timestamp = sampled + t.lag_us;
            values[0] = timestamp as f64;
            records.push(Record { topic, timestamp, sampled, values });
        };
        let q = &s.q_measured;
        let v = &s.v_measured;
        let p_ned = enu_to_ned([q[0], q[1], q[2]]);
        let v_ned = enu_to_ned([v[0], v[1], v[2]]);
        let att = flu_enu_to_frd_ned([q[qi], q[qi + 1], q[qi + 2], q[qi + 3]]);
        let rate_frd = flu_to_frd([v[3], v[4], v[5]]);
        let t_us = sampled as f64;
        if due(k, rates.position, control_rate) {
            let values = match odometry {
                Odometry::LocalPosition => [&[0.0, t_us][..], &p_ned[..], &v_ned[..]].concat(),
                Odometry::Odometry => {
                    [&[0.0, t_us, 1.0][..], &p_ned[..], &att[..], &[1.0][..], &v_ned[..], &rate_frd[..]].concat()
                }
            };
            push(0, values);
        }
        if due(k, rates.attitude, control_rate) {
            push(1, [&[0.0, t_us][..], &att[..]].concat());
        }
        if due(k, rates.imu, control_rate) {
            push(2, [&[0.0, t_us][..], &rate_frd[..]].concat());
            if let (Some(topic), Some(a)) = (imu, &s.acc) {
                push(topic, [&[0.0][..], &rate_frd[..], &[0.0][..], &flu_to_frd([a[0], a[1], a[2]])[..]].concat());
            }
        }
        if due(k, rates.motors, control_rate) {
            let control: Vec<f64> =
                thrusts.iter().enumerate().map(|(j, &i)| s.u_commanded[i] * scale[j] / full[j]).collect();
            push(motors, [&[0.0, t_us][..], &control[..]].concat());
            if let Some(topic) = index_of("arm_tendon_tension") {
                let tension: Vec<f64> = tensions.iter().map(|&i| s.u_commanded[i]).collect();
                push(topic, [&[0.0, t_us][..], &tension[..]].concat());
            }
        }
        if let (Some(topic), true) = (index_of("arm_joint_state"), due(k, rates.encoders, control_rate)) {
            let values = [&[0.0, t_us][..], q.as_slice()[bq..].as_ref(), v.as_slice()[bv..].as_ref()].concat();
            push(topic, values);
        }
    }
    // Publication order (stable: a topic's own messages stay in order).
    records.sort_by_key(|r| r.timestamp);

    let mut parameters = vec![("CA_ROTOR_COUNT".to_string(), structure.rotors.len() as f64)];
    for (i, r) in structure.rotors.iter().enumerate() {
        let p = estimator::structure::Structure::vector(params, &r.position);
        let p_frd = flu_to_frd(p);
        let a_frd = flu_to_frd(r.axis);
        let reaction = r.reaction.map_or(0.0, |i| params[i]);
        for (key, value) in [
            ("PX", p_frd[0]),
            ("PY", p_frd[1]),
            ("PZ", p_frd[2]),
            ("AX", a_frd[0]),
            ("AY", a_frd[1]),
            ("AZ", a_frd[2]),
            ("KM", -r.spin * reaction),
            // PX4's allocation: thrust = CT x the normalised command.
            ("CT", G::INPUTS[r.input].max),
        ] {
            parameters.push((format!("CA_ROTOR{i}_{key}"), value));
        }
    }
    parameters.push(("THR_MDL_FAC".into(), 0.0));
    let thrust_scales =
        thrusts.iter().enumerate().map(|(j, &i)| (format!("{}_thrust_scale", G::INPUTS[i].name), full[j])).collect();
    let joint_names = G::COORDINATES[bq..].iter().map(|n| n.to_string()).collect();
    let tendon_names = tensions.iter().map(|&i| G::INPUTS[i].name.to_string()).collect();
    Ok(Px4Log { topics, records, parameters, thrust_scales, joint_names, tendon_names })
}

#[cfg(test)]
mod tests {
    //! Fails on: a sensor that samples at the wrong rate or drifts against
    //! its ticks.
    use super::due;

    #[test]
    fn a_sensor_samples_at_its_rate() {
        for (rate, expected) in [(1000.0, 1000), (250.0, 250), (100.0, 100), (24.0, 24), (146.0, 146)] {
            let n = (0..1000).filter(|&k| due(k, rate, 1000.0)).count();
            assert_eq!(n, expected, "{rate} Hz");
        }
        assert!(due(0, 24.0, 1000.0) && !due(1, 24.0, 1000.0) && due(42, 24.0, 1000.0));
    }
}
