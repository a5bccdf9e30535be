//! A [`Px4Log`] as a rosbag2 MCAP: profile `ros2`, `ros2msg` schemas, CDR
//! messages (little-endian XCDR1). The PX4 topics go under `/fmu/out/` as
//! `px4_msgs/msg/<Type>` with PX4's field names (the subset the log
//! carries); the arm's joints go to `/joint_states` and its tendon
//! tensions to `/tendon_tensions`, both `sensor_msgs/msg/JointState`
//! keyed by name (the tensions in `effort`). A message's log time is its
//! publication time. Its readers in the tests are the project's own and
//! the `mcap` / `mcap-ros2-support` Python packages.

use std::collections::BTreeMap;
use std::io::{self, Seek, Write};

use super::{Kind, Px4Log, Topic};

const JOINT_STATE: &str =
    "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n\
================================================================================\nMSG: std_msgs/Header\n\
builtin_interfaces/Time stamp\nstring frame_id\n\
================================================================================\nMSG: builtin_interfaces/Time\n\
int32 sec\nuint32 nanosec\n";

/// `vehicle_local_position` -> `VehicleLocalPosition`.
fn camel(name: &str) -> String {
    name.split('_').map(|w| w[..1].to_uppercase() + &w[1..]).collect()
}

fn ros_type(kind: Kind) -> &'static str {
    match kind {
        Kind::U64 => "uint64",
        Kind::U8 => "uint8",
        Kind::I32 => "int32",
        Kind::F32 => "float32",
    }
}

fn schema_text(topic: &Topic) -> String {
    let mut s = String::new();
    for f in &topic.fields {
        if f.len == 1 {
            s.push_str(&format!("{} {}\n", ros_type(f.kind), f.name));
        } else {
            s.push_str(&format!("{}[{}] {}\n", ros_type(f.kind), f.len, f.name));
        }
    }
    s
}

/// A CDR body being written: primitives aligned to their size from the
/// body's start (after the 4-byte encapsulation header).
struct Cdr(Vec<u8>);

impl Cdr {
    fn new() -> Self {
        Self(vec![0x00, 0x01, 0x00, 0x00])
    }
    fn align(&mut self, n: usize) {
        while (self.0.len() - 4) % n != 0 {
            self.0.push(0);
        }
    }
    fn put(&mut self, bytes: &[u8]) {
        self.align(bytes.len());
        self.0.extend_from_slice(bytes);
    }
    fn string(&mut self, s: &str) {
        self.put(&((s.len() + 1) as u32).to_le_bytes());
        self.0.extend_from_slice(s.as_bytes());
        self.0.push(0);
    }
    fn doubles(&mut self, v: &[f64]) {
        self.put(&(v.len() as u32).to_le_bytes());
        for x in v {
            self.put(&x.to_le_bytes());
        }
    }
}

fn joint_state(stamp_us: u64, names: &[String], position: &[f64], velocity: &[f64], effort: &[f64]) -> Vec<u8> {
    let mut c = Cdr::new();
    c.put(&((stamp_us / 1_000_000) as i32).to_le_bytes());
    c.put(&(((stamp_us % 1_000_000) * 1000) as u32).to_le_bytes());
    c.string("");
    c.put(&(names.len() as u32).to_le_bytes());
    for n in names {
        c.string(n);
    }
    c.doubles(position);
    c.doubles(velocity);
    c.doubles(effort);
    c.0
}

/// Writes `log` as a rosbag2 MCAP.
pub fn write(log: &Px4Log, out: impl Write + Seek) -> io::Result<()> {
    let mut w = mcap::WriteOptions::new()
        .profile("ros2")
        .compression(None)
        .create(io::BufWriter::new(out))
        .map_err(io::Error::other)?;
    let joint_schema =
        w.add_schema("sensor_msgs/msg/JointState", "ros2msg", JOINT_STATE.as_bytes()).map_err(io::Error::other)?;
    let mut channels = BTreeMap::new();
    for (i, topic) in log.topics.iter().enumerate() {
        let (schema, name) = match topic.name {
            "arm_joint_state" => (joint_schema, "/joint_states".to_string()),
            "arm_tendon_tension" => (joint_schema, "/tendon_tensions".to_string()),
            other => {
                let ty = format!("px4_msgs/msg/{}", camel(other));
                let id = w.add_schema(&ty, "ros2msg", schema_text(topic).as_bytes()).map_err(io::Error::other)?;
                (id, format!("/fmu/out/{other}"))
            }
        };
        let channel = w.add_channel(schema, &name, "cdr", &BTreeMap::new()).map_err(io::Error::other)?;
        channels.insert(i, channel);
    }
    let joints = log.joint_names.len();
    for (sequence, r) in log.records.iter().enumerate() {
        let topic = &log.topics[r.topic];
        let data = match topic.name {
            "arm_joint_state" => {
                joint_state(r.sampled, &log.joint_names, &r.values[2..2 + joints], &r.values[2 + joints..], &[])
            }
            "arm_tendon_tension" => joint_state(r.sampled, &log.tendon_names, &[], &[], &r.values[2..]),
            _ => {
                let mut c = Cdr::new();
                let mut values = r.values.iter();
                for f in &topic.fields {
                    for _ in 0..f.len {
                        let v = *values.next().ok_or_else(|| io::Error::other("a record shorter than its topic"))?;
                        match f.kind {
                            Kind::U64 => c.put(&(v as u64).to_le_bytes()),
                            Kind::U8 => c.put(&[v as u8]),
                            Kind::I32 => c.put(&(v as i32).to_le_bytes()),
                            Kind::F32 => c.put(&(v as f32).to_le_bytes()),
                        }
                    }
                }
                c.0
            }
        };
        let header = mcap::records::MessageHeader {
            channel_id: channels[&r.topic],
            sequence: sequence as u32,
            log_time: r.timestamp * 1000,
            publish_time: r.timestamp * 1000,
        };
        w.write_to_known_channel(&header, &data).map_err(io::Error::other)?;
    }
    w.finish().map_err(io::Error::other)?;
    Ok(())
}
