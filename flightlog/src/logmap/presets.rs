//! The built-in maps.
//!
//! * `px4`, for a ULog: position and velocity from `vehicle_odometry`,
//!   else `vehicle_visual_odometry` (motion capture), else
//!   `vehicle_local_position`; attitude from `vehicle_attitude`; body rates
//!   from `vehicle_angular_velocity`; the accelerometer from
//!   `sensor_combined`; rotor i from `actuator_motors.control[i]` (linear
//!   in thrust); the arm from `arm_joint_state` (`position[i]`,
//!   `velocity[i]` in the model's joint order) and the tendons from
//!   `arm_tendon_tension.tension[i]`, the topics this project's simulator
//!   logs (an arm has no standard PX4 topic: give a map for yours).
//! * `px4-ros2`, for a rosbag2 MCAP: the same `px4_msgs` messages under
//!   `/fmu/out/`, the arm from `/joint_states` (`sensor_msgs/JointState`,
//!   matched by joint name: the model's coordinate names) and the tendons
//!   from `/tendon_tensions` (a `JointState` whose names are the model's
//!   tendon input names and whose `effort` is the tension [N]).
//!
//! Neither reads `battery_status`: `actuator_motors` is PX4's thrust
//! demand after its own battery compensation (`MC_BAT_SCALE_EN`), so that
//! its relation to thrust does not drift with the voltage; a lab that
//! flies without it calibrates `thrust_scale` (or lets the filter estimate
//! it with `--estimate-thrust-scale`).

use estimator::{GeneratedModel, InputKind};

use super::{Alternatives, Feed, LogMap};

/// The presets' names.
pub const NAMES: [&str; 2] = ["px4", "px4-ros2"];

fn feed(topic: &str, fields: Vec<String>, frame: Option<&str>) -> Feed {
    Feed {
        topic: topic.into(),
        fields,
        frame: frame.map(str::to_string),
        scale: None,
        time: None,
        time_offset: None,
        time_unit: None,
        curve: None,
        thr_mdl_fac: None,
        require: Default::default(),
    }
}

fn indexed(name: &str, n: usize) -> Vec<String> {
    (0..n).map(|i| format!("{name}[{i}]")).collect()
}

fn odometry(prefix: &str, name: &str, field: &str) -> Feed {
    let mut f = feed(&format!("{prefix}{name}"), indexed(field, 3), Some("ned"));
    let key = if field == "position" { "pose_frame" } else { "velocity_frame" };
    f.require.insert(key.into(), 1.0);
    f
}

/// The map `name` names for model G: a preset, or else a TOML map file
/// read and parsed (the message names both when it is neither).
pub fn load<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    name: &str,
) -> Result<LogMap, String> {
    if let Some(map) = preset::<G, NQ, NV, NU, NF>(name) {
        return Ok(map);
    }
    let text = std::fs::read_to_string(name)
        .map_err(|e| format!("--map {name}: neither a preset ({}) nor a readable file: {e}", NAMES.join(", ")))?;
    LogMap::from_toml(&text, name)
}

/// The preset `name` for model G, or None for an unknown name.
pub fn preset<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    name: &str,
) -> Option<LogMap> {
    let prefix = match name {
        "px4" => "",
        "px4-ros2" => "/fmu/out/",
        _ => return None,
    };
    let ros = !prefix.is_empty();
    let joints: Vec<&str> = G::COORDINATES[G::BASE_COORDINATES..].to_vec();
    let rotors = G::INPUTS.iter().filter(|i| i.kind == InputKind::Thrust).count();
    let tendons: Vec<&str> = G::INPUTS.iter().filter(|i| i.kind == InputKind::Tension).map(|i| i.name).collect();
    let base = |field: &str, local: [&str; 3]| {
        Alternatives::Many(vec![
            odometry(prefix, "vehicle_odometry", field),
            odometry(prefix, "vehicle_visual_odometry", field),
            feed(&format!("{prefix}vehicle_local_position"), local.map(str::to_string).to_vec(), Some("ned")),
        ])
    };
    let mut accelerometer = feed(&format!("{prefix}sensor_combined"), indexed("accelerometer_m_s2", 3), Some("frd"));
    accelerometer.time = Some("timestamp".into());
    accelerometer.time_offset = Some("accelerometer_timestamp_relative".into());
    let (joint_feed, rate_feed, tendon_feed) = if ros {
        let by_name = |topic: &str, kind: &str, names: &[&str]| {
            let mut f = feed(topic, names.iter().map(|n| format!("{kind}/{n}")).collect(), None);
            f.time = Some("header.stamp".into());
            f.time_unit = Some("s".into());
            f
        };
        (
            by_name("/joint_states", "position", &joints),
            by_name("/joint_states", "velocity", &joints),
            by_name("/tendon_tensions", "effort", &tendons),
        )
    } else {
        (
            feed("arm_joint_state", indexed("position", joints.len()), None),
            feed("arm_joint_state", indexed("velocity", joints.len()), None),
            feed("arm_tendon_tension", indexed("tension", tendons.len()), None),
        )
    };
    let some_if = |n: usize, f: Feed| (n > 0).then_some(Alternatives::One(f));
    Some(LogMap {
        position: Some(base("position", ["x", "y", "z"])),
        velocity: Some(base("velocity", ["vx", "vy", "vz"])),
        attitude: Some(Alternatives::One(feed(&format!("{prefix}vehicle_attitude"), indexed("q", 4), Some("frd-ned")))),
        body_rate: Some(Alternatives::One(feed(
            &format!("{prefix}vehicle_angular_velocity"),
            indexed("xyz", 3),
            Some("frd"),
        ))),
        joints: some_if(joints.len(), joint_feed),
        joint_rates: some_if(joints.len(), rate_feed),
        accelerometer: Some(Alternatives::One(accelerometer)),
        motors: Some(Alternatives::One(feed(&format!("{prefix}actuator_motors"), indexed("control", rotors), None))),
        tendons: some_if(tendons.len(), tendon_feed),
    })
}
