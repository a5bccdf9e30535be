//! One decoded message of a flight log, whatever its format: a topic and
//! its numeric fields by name. ULog and CDR arrays are flattened as
//! `name[i]`, nested fields joined by `.` (`header.stamp`); a ROS
//! `sensor_msgs/JointState` is keyed by joint name (`position/<joint>`,
//! `velocity/<joint>`, `effort/<joint>`), so that a log map matches joints
//! by name. Strings and other non-numeric fields are left out.

use std::rc::Rc;

/// A decoded message.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Message {
    /// The topic (ULog: the message name, with `/<multi_id>` when the
    /// instance is not 0; MCAP: the channel's topic; CSV: `csv`).
    pub topic: Rc<str>,
    /// The numeric fields, in the message's own order.
    pub fields: Vec<(Rc<str>, f64)>,
    /// Where the message is in the file (byte offset or line), for messages.
    pub position: u64,
}

impl Message {
    /// A field's value by name.
    pub fn get(&self, name: &str) -> Option<f64> {
        self.fields.iter().find(|(n, _)| &**n == name).map(|(_, v)| *v)
    }

    /// The index of a field by name (its position is the same in every
    /// message of a ULog topic, so a reader may look it up once).
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.fields.iter().position(|(n, _)| &**n == name)
    }
}

/// Which of the three formats a file holds, from its first bytes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// A CSV (anything that is neither of the others).
    Csv,
    /// PX4 ULog: the magic `ULog` 0x01 0x12 0x35.
    ULog,
    /// MCAP (a rosbag2 with MCAP storage): the magic 0x89 `MCAP0` `\r\n`.
    Mcap,
}

impl Format {
    /// The ULog magic bytes.
    pub const ULOG_MAGIC: [u8; 7] = [b'U', b'L', b'o', b'g', 0x01, 0x12, 0x35];
    /// The MCAP magic bytes.
    pub const MCAP_MAGIC: [u8; 8] = [0x89, b'M', b'C', b'A', b'P', b'0', b'\r', b'\n'];

    /// The format of a file that starts with `head` (at least 8 bytes of it
    /// when the file has them).
    pub fn detect(head: &[u8]) -> Self {
        if head.starts_with(&Self::ULOG_MAGIC) {
            Self::ULog
        } else if head.starts_with(&Self::MCAP_MAGIC) {
            Self::Mcap
        } else {
            Self::Csv
        }
    }

    /// The format of the file at `path`.
    pub fn of_file(path: &std::path::Path) -> std::io::Result<Self> {
        use std::io::Read;
        let mut head = [0u8; 8];
        let mut file = std::fs::File::open(path)?;
        let mut n = 0;
        while n < head.len() {
            match file.read(&mut head[n..])? {
                0 => break,
                k => n += k,
            }
        }
        Ok(Self::detect(&head[..n]))
    }

    /// The format's name in messages.
    pub fn name(self) -> &'static str {
        match self {
            Self::Csv => "CSV",
            Self::ULog => "ULog",
            Self::Mcap => "MCAP",
        }
    }
}

#[cfg(test)]
mod tests {
    //! Fails on: detection by extension instead of content, a CSV whose
    //! first cell happens to start with `U` taken for a ULog.
    use super::*;

    #[test]
    fn the_format_comes_from_the_magic_bytes() {
        assert_eq!(Format::detect(b"ULog\x01\x12\x35\x01rest"), Format::ULog);
        assert_eq!(Format::detect(b"\x89MCAP0\r\n\x01"), Format::Mcap);
        assert_eq!(Format::detect(b"ULog,x,y\n"), Format::Csv);
        assert_eq!(Format::detect(b"t,x"), Format::Csv);
        assert_eq!(Format::detect(b""), Format::Csv);
    }
}
