//! A [`Px4Log`] as a ULog file (PX4's log format, version 1): the header,
//! the flag bits, one format and one subscription per topic, the
//! parameters, then the data messages in publication order. Its readers
//! in the tests are the project's own (through the `yule_log` crate) and
//! pyulog, PX4's reference parser.

use std::io::{self, Write};

use super::{Kind, Px4Log};

const MAGIC: [u8; 7] = [b'U', b'L', b'o', b'g', 0x01, 0x12, 0x35];

fn type_name(kind: Kind) -> &'static str {
    match kind {
        Kind::U64 => "uint64_t",
        Kind::U8 => "uint8_t",
        Kind::I32 => "int32_t",
        Kind::F32 => "float",
    }
}

fn message(out: &mut impl Write, kind: u8, body: &[u8]) -> io::Result<()> {
    let size = u16::try_from(body.len()).map_err(|_| io::Error::other("a ULog message over 64 KiB"))?;
    out.write_all(&size.to_le_bytes())?;
    out.write_all(&[kind])?;
    out.write_all(body)
}

/// Writes `log` as ULog.
pub fn write(log: &Px4Log, out: impl Write) -> io::Result<()> {
    let mut out = io::BufWriter::with_capacity(1 << 16, out);
    out.write_all(&MAGIC)?;
    out.write_all(&[1])?; // version
    let start = log.records.first().map_or(0, |r| r.timestamp);
    out.write_all(&start.to_le_bytes())?;
    // Flag bits: no compatibility flags, no appended data.
    message(&mut out, b'B', &[0u8; 40])?;
    let mut info = Vec::new();
    let value = b"am sim";
    let key = format!("char[{}] sys_name", value.len());
    info.push(key.len() as u8);
    info.extend_from_slice(key.as_bytes());
    info.extend_from_slice(value);
    message(&mut out, b'I', &info)?;
    for topic in &log.topics {
        let mut f = format!("{}:", topic.name);
        for field in &topic.fields {
            if field.len == 1 {
                f.push_str(&format!("{} {};", type_name(field.kind), field.name));
            } else {
                f.push_str(&format!("{}[{}] {};", type_name(field.kind), field.len, field.name));
            }
        }
        message(&mut out, b'F', f.as_bytes())?;
    }
    for (name, value) in &log.parameters {
        let integral = name.ends_with("_COUNT");
        let key = format!("{} {name}", if integral { "int32_t" } else { "float" });
        let mut body = vec![key.len() as u8];
        body.extend_from_slice(key.as_bytes());
        if integral {
            body.extend_from_slice(&(*value as i32).to_le_bytes());
        } else {
            body.extend_from_slice(&(*value as f32).to_le_bytes());
        }
        message(&mut out, b'P', &body)?;
    }
    for (id, topic) in log.topics.iter().enumerate() {
        let mut body = vec![0u8]; // multi_id
        body.extend_from_slice(&(id as u16).to_le_bytes());
        body.extend_from_slice(topic.name.as_bytes());
        message(&mut out, b'A', &body)?;
    }
    let mut body = Vec::new();
    for r in &log.records {
        body.clear();
        body.extend_from_slice(&(r.topic as u16).to_le_bytes());
        let mut values = r.values.iter();
        for field in &log.topics[r.topic].fields {
            for _ in 0..field.len {
                let v = *values.next().ok_or_else(|| io::Error::other("a record shorter than its topic"))?;
                match field.kind {
                    Kind::U64 => body.extend_from_slice(&(v as u64).to_le_bytes()),
                    Kind::U8 => body.push(v as u8),
                    Kind::I32 => body.extend_from_slice(&(v as i32).to_le_bytes()),
                    Kind::F32 => body.extend_from_slice(&(v as f32).to_le_bytes()),
                }
            }
        }
        message(&mut out, b'D', &body)?;
    }
    out.flush()
}
