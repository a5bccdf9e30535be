//! A map checked against a model and a log ([`CompiledMap`]), and how
//! each of its feeds turns a message into a measurement: fields found by
//! name (their index cached), times in seconds, frames converted, motor
//! commands through their curve.

use std::collections::BTreeSet;
use std::rc::Rc;

use estimator::GeneratedModel;

use super::{frames, width, Channel, Curve, Feed, LogIndex, LogMap, Measurement};
use crate::message::Message;

/// How one compiled feed reads its message.
#[derive(Clone, Debug)]
struct Reader {
    channel: Channel,
    topic: Rc<str>,
    fields: Vec<String>,
    /// Field indices as found in the last message (checked before use).
    cached: Vec<Option<usize>>,
    frame: &'static str,
    scale: f64,
    time: Vec<String>,
    time_offset: Option<String>,
    /// Ticks of the time fields per second.
    time_unit: f64,
    curve: Curve,
    require: Vec<(String, f64)>,
    /// Whether a component may be missing from a message (a JointState
    /// that does not list every joint): it is then NaN.
    partial: bool,
}

/// A map checked against a model and a log: one reader per channel the
/// model needs, each on a topic the log has.
#[derive(Clone, Debug)]
pub struct CompiledMap {
    readers: Vec<Reader>,
    /// What compiling decided, for the run's messages (which alternative,
    /// which curve).
    pub notes: Vec<String>,
}

impl CompiledMap {
    /// Checks `map` against model G and the log's `index`: every channel
    /// the model needs is mapped to a topic the log has, with one field per
    /// component and a known frame. Every problem is listed.
    pub fn compile<
        G: GeneratedModel<NQ, NV, NU, NF>,
        const NQ: usize,
        const NV: usize,
        const NU: usize,
        const NF: usize,
    >(
        map: &LogMap,
        index: &LogIndex,
        origin: &str,
    ) -> Result<Self, Vec<String>> {
        let mut problems = Vec::new();
        if G::QUATERNION.is_none() || NF != 3 {
            return Err(vec![format!(
                "{origin}: {} is a planar model; a flight-stack log describes a spatial vehicle (read a planar \
                 log as a CSV with the model's column names)",
                G::NAME
            )]);
        }
        let mut readers = Vec::new();
        let mut notes = Vec::new();
        for channel in Channel::ALL {
            let n = width::<G, NQ, NV, NU, NF>(channel);
            let needed = n > 0 && channel != Channel::Accelerometer;
            let key = channel.name();
            let Some(alternatives) = map.channel(channel) else {
                if needed {
                    problems.push(format!("{origin}: [{key}] is not mapped, and {} needs it", G::NAME));
                }
                continue;
            };
            if n == 0 {
                notes.push(format!("[{key}] is mapped but {} has none; ignored", G::NAME));
                continue;
            }
            let options = alternatives.options();
            let Some((k, feed)) = options.iter().enumerate().find(|(_, f)| index.topics.contains_key(&f.topic)) else {
                let tried: Vec<&str> = options.iter().map(|f| f.topic.as_str()).collect();
                if needed {
                    problems.push(format!(
                        "{origin}: [{key}]: the log has no topic {} (it has: {})",
                        tried.join(" or "),
                        index.topics.keys().cloned().collect::<Vec<_>>().join(", ")
                    ));
                } else {
                    notes.push(format!(
                        "no {key} in the log (looked for {}); the filter runs without it",
                        tried.join(" or ")
                    ));
                }
                continue;
            };
            if options.len() > 1 {
                notes.push(format!("{key} from {}", feed.topic));
            }
            let at = if options.len() > 1 { format!("{key}[{k}]") } else { key.to_string() };
            match Self::reader(channel, n, feed, index, &at) {
                Ok((reader, note)) => {
                    notes.extend(note);
                    readers.push(reader);
                }
                Err(p) => problems.push(format!("{origin}: {p}")),
            }
        }
        if problems.is_empty() {
            Ok(Self { readers, notes })
        } else {
            Err(problems)
        }
    }

    fn reader(
        channel: Channel,
        n: usize,
        feed: &Feed,
        index: &LogIndex,
        at: &str,
    ) -> Result<(Reader, Option<String>), String> {
        if feed.fields.len() != n {
            return Err(format!(
                "[{at}].fields: {} given, the model has {n} {} components",
                feed.fields.len(),
                channel.name()
            ));
        }
        let frames = channel.frames();
        let frame = match &feed.frame {
            None => frames[0],
            Some(f) => frames.iter().copied().find(|k| k == f).ok_or_else(|| {
                format!("[{at}].frame: unknown frame {f:?} for {} (known: {})", channel.name(), frames.join(", "))
            })?,
        };
        let scale = feed.scale.unwrap_or(1.0);
        if !(scale.is_finite() && scale != 0.0) {
            return Err(format!("[{at}].scale: must be finite and non-zero, got {scale}"));
        }
        // Ticks per second: a division is exact where a product by 1e-6 is
        // not (7000 us is 0.007 s, not 0.006999999999999999).
        let time_unit = match feed.time_unit.as_deref().unwrap_or("us") {
            "us" => 1e6,
            "ns" => 1e9,
            "s" => 1.0,
            other => return Err(format!("[{at}].time_unit: unknown unit {other:?} (known: us, ns, s)")),
        };
        let time = match &feed.time {
            Some(t) => vec![t.clone()],
            None => vec!["timestamp_sample".into(), "timestamp".into()],
        };
        let mut note = None;
        let curve = if channel == Channel::Motors {
            match feed.curve.as_deref() {
                None | Some("linear") => Curve::Linear,
                Some("px4") => {
                    let a = match (feed.thr_mdl_fac, index.parameters.get("THR_MDL_FAC")) {
                        (Some(a), _) => a,
                        (None, Some(&a)) => {
                            note = Some(format!("motors: PX4's thrust curve with THR_MDL_FAC = {a} from the log"));
                            a
                        }
                        (None, None) => {
                            return Err(format!(
                                "[{at}].curve = \"px4\" needs thr_mdl_fac, and the log has no THR_MDL_FAC parameter"
                            ))
                        }
                    };
                    if !(0.0..=1.0).contains(&a) {
                        return Err(format!("[{at}].thr_mdl_fac: must be in [0, 1], got {a}"));
                    }
                    Curve::Px4 { a }
                }
                Some(other) => return Err(format!("[{at}].curve: unknown curve {other:?} (known: linear, px4)")),
            }
        } else if feed.curve.is_some() || feed.thr_mdl_fac.is_some() {
            return Err(format!("[{at}]: curve and thr_mdl_fac belong to [motors] only"));
        } else {
            Curve::Linear
        };
        let partial = feed.fields.iter().any(|f| f.contains('/'));
        Ok((
            Reader {
                channel,
                topic: feed.topic.as_str().into(),
                cached: vec![None; n],
                fields: feed.fields.clone(),
                frame,
                scale,
                time,
                time_offset: feed.time_offset.clone(),
                time_unit,
                curve,
                require: feed.require.iter().map(|(k, v)| (k.clone(), *v)).collect(),
                partial,
            },
            note,
        ))
    }

    /// The channels this map feeds.
    pub fn channels(&self) -> BTreeSet<Channel> {
        self.readers.iter().map(|r| r.channel).collect()
    }

    /// The topic feeding `channel`.
    pub fn topic(&self, channel: Channel) -> Option<&str> {
        self.readers.iter().find(|r| r.channel == channel).map(|r| &*r.topic)
    }

    /// The topics read (for a reader that can skip the others).
    pub fn topics(&self) -> BTreeSet<String> {
        self.readers.iter().map(|r| r.topic.to_string()).collect()
    }

    /// The measurements a message makes (none when no channel reads its
    /// topic). An error names the topic, the field and what is wrong.
    pub fn measure(&mut self, msg: &Message, out: &mut Vec<Measurement>) -> Result<(), String> {
        for r in self.readers.iter_mut().filter(|r| *r.topic == *msg.topic) {
            let t = r.time(msg)?;
            for (field, want) in &r.require {
                match msg.get(field) {
                    Some(v) if v == *want => {}
                    got => {
                        return Err(format!(
                            "{} message at {}: {field} is {}, the map reads this topic only when it is {want}",
                            msg.topic,
                            msg.position,
                            got.map_or("missing".to_string(), |v| v.to_string())
                        ))
                    }
                }
            }
            let mut values = Vec::with_capacity(r.fields.len());
            for (k, name) in r.fields.iter().enumerate() {
                let found = match r.cached[k] {
                    Some(i) if msg.fields.get(i).is_some_and(|(n, _)| **n == **name) => Some(i),
                    _ => msg.index_of(name),
                };
                r.cached[k] = found;
                match found {
                    Some(i) => values.push(msg.fields[i].1 * r.scale),
                    None if r.partial => values.push(f64::NAN),
                    None => {
                        let known: Vec<&str> = msg.fields.iter().map(|(n, _)| &**n).take(40).collect();
                        return Err(format!(
                            "{} message at {}: no field {name:?} for {} (fields: {})",
                            msg.topic,
                            msg.position,
                            r.channel.name(),
                            known.join(", ")
                        ));
                    }
                }
            }
            r.convert(&mut values);
            out.push(Measurement { t, channel: r.channel, values });
        }
        Ok(())
    }
}

impl Reader {
    fn time(&self, msg: &Message) -> Result<f64, String> {
        let base = self.time.iter().find_map(|f| msg.get(f)).ok_or_else(|| {
            format!("{} message at {}: no time field ({})", msg.topic, msg.position, self.time.join(" or "))
        })?;
        let offset = match &self.time_offset {
            Some(f) => msg
                .get(f)
                .ok_or_else(|| format!("{} message at {}: no time offset field {f:?}", msg.topic, msg.position))?,
            None => 0.0,
        };
        Ok((base + offset) / self.time_unit)
    }

    fn convert(&self, v: &mut [f64]) {
        match self.frame {
            "ned" => v.copy_from_slice(&frames::ned_to_enu([v[0], v[1], v[2]])),
            "frd" => v.copy_from_slice(&frames::frd_to_flu([v[0], v[1], v[2]])),
            "frd-ned" => v.copy_from_slice(&frames::frd_ned_to_flu_enu([v[0], v[1], v[2], v[3]])),
            _ => {}
        }
        if self.channel == Channel::Motors {
            for c in v.iter_mut() {
                // PX4 writes NaN for a stopped (disarmed) motor: no thrust.
                *c = if c.is_nan() { 0.0 } else { self.curve.apply(*c) };
            }
        }
    }
}
