//! ROS 2 messages: the `ros2msg` schema text an MCAP bag carries for each
//! channel, and CDR (little- or big-endian XCDR1, as rosbag2 records it)
//! decoded by that schema into a [`Message`]'s flat numeric fields. The
//! schema comes from the file itself, so a bag recorded with another
//! version of `px4_msgs` decodes by its own definitions.
//!
//! Flattening: nested fields join with `.`, array elements are `name[i]`,
//! a `builtin_interfaces/Time` also gives its value in seconds under its
//! own name (`header.stamp`), and a message with a top-level `name`
//! string sequence (a `sensor_msgs/JointState`) keys its other top-level
//! sequences by those names as well (`position/<joint>`). Strings are not
//! numbers and are left out (but for those names).

use std::collections::HashMap;
use std::rc::Rc;

/// A primitive type.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Primitive {
    Bool,
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    I64,
    U64,
    F32,
    F64,
    Str,
}

impl Primitive {
    fn from_name(name: &str) -> Option<Self> {
        Some(match name {
            "bool" => Self::Bool,
            "byte" | "uint8" | "char" => Self::U8,
            "int8" => Self::I8,
            "int16" => Self::I16,
            "uint16" => Self::U16,
            "int32" => Self::I32,
            "uint32" => Self::U32,
            "int64" => Self::I64,
            "uint64" => Self::U64,
            "float32" => Self::F32,
            "float64" => Self::F64,
            "string" | "wstring" => Self::Str,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Self::Bool | Self::I8 | Self::U8 => 1,
            Self::I16 | Self::U16 => 2,
            Self::I32 | Self::U32 | Self::F32 | Self::Str => 4,
            Self::I64 | Self::U64 | Self::F64 => 8,
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
enum Type {
    Primitive(Primitive),
    /// A nested message, by its full name.
    Nested(String),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Count {
    One,
    Fixed(usize),
    /// A sequence (bounded or not): a u32 count first.
    Sequence,
}

#[derive(Clone, Debug, PartialEq)]
struct FieldDef {
    name: String,
    ty: Type,
    count: Count,
}

/// A parsed schema: the message and every type it uses.
#[derive(Clone, Debug, PartialEq)]
pub struct Schema {
    root: String,
    types: HashMap<String, Vec<FieldDef>>,
}

/// `pkg/msg/Type` and `pkg/Type` name the same type.
fn canonical(name: &str, package: &str) -> String {
    let parts: Vec<&str> = name.split('/').collect();
    match parts.as_slice() {
        [ty] if *ty == "Header" => "std_msgs/Header".into(),
        [ty] => format!("{package}/{ty}"),
        [pkg, ty] => format!("{pkg}/{ty}"),
        [pkg, _, ty] => format!("{pkg}/{ty}"),
        _ => name.into(),
    }
}

impl Schema {
    /// Parses `ros2msg` text for the message type `name` (`pkg/msg/Type`).
    pub fn parse(name: &str, text: &str) -> Result<Self, String> {
        let root = canonical(name, "");
        let mut types = HashMap::new();
        let mut current = root.clone();
        let mut fields = Vec::new();
        for raw in text.lines() {
            let line = raw.split('#').next().unwrap_or("").trim();
            if line.starts_with("====") {
                continue;
            }
            if let Some(rest) = line.strip_prefix("MSG:") {
                types.insert(std::mem::replace(&mut current, canonical(rest.trim(), "")), std::mem::take(&mut fields));
                continue;
            }
            if line.is_empty() {
                continue;
            }
            let mut parts = line.split_whitespace();
            let (Some(ty), Some(field)) = (parts.next(), parts.next()) else {
                return Err(format!("schema {name}: cannot read the line {raw:?}"));
            };
            if field.contains('=') || parts.next().is_some_and(|p| p.starts_with('=')) {
                continue; // a constant
            }
            let (base, count) = match ty.find('[') {
                None => (ty, Count::One),
                Some(i) => {
                    let inside = ty[i + 1..].trim_end_matches(']');
                    let count = if inside.is_empty() || inside.starts_with("<=") {
                        Count::Sequence
                    } else {
                        Count::Fixed(inside.parse().map_err(|_| format!("schema {name}: bad array size in {ty}"))?)
                    };
                    (&ty[..i], count)
                }
            };
            let base = base.split("<=").next().unwrap_or(base); // string<=N
            let package = current.split('/').next().unwrap_or("");
            let ty = match Primitive::from_name(base) {
                Some(p) => Type::Primitive(p),
                None => Type::Nested(canonical(base, package)),
            };
            fields.push(FieldDef { name: field.to_string(), ty, count });
        }
        types.insert(current, fields);
        let schema = Self { root, types };
        schema.check(&schema.root, 0)?;
        Ok(schema)
    }

    fn check(&self, ty: &str, depth: usize) -> Result<(), String> {
        if depth > 16 {
            return Err(format!("schema {}: types nest deeper than 16", self.root));
        }
        let fields = self.types.get(ty).ok_or_else(|| format!("schema {}: no definition of {ty}", self.root))?;
        for f in fields {
            if let Type::Nested(n) = &f.ty {
                self.check(n, depth + 1)?;
            }
        }
        Ok(())
    }

    /// Decodes one CDR message into flat numeric fields.
    pub fn decode(&self, data: &[u8], out: &mut Vec<(Rc<str>, f64)>) -> Result<(), String> {
        if data.len() < 4 {
            return Err("a CDR message shorter than its 4-byte header".into());
        }
        let little = match data[1] {
            0x00 | 0x02 => false,
            0x01 | 0x03 => true,
            other => return Err(format!("unknown CDR encapsulation 0x{other:02x}")),
        };
        let mut c = Cursor { data: &data[4..], at: 0, little };
        let mut names: Option<Vec<String>> = None;
        let mut sequences: Vec<(String, Vec<f64>)> = Vec::new();
        self.read_struct(&self.root, "", &mut c, out, 0, &mut names, &mut sequences)?;
        if let Some(names) = names {
            for (field, values) in sequences {
                if values.len() == names.len() {
                    for (n, v) in names.iter().zip(values) {
                        out.push((format!("{field}/{n}").into(), v));
                    }
                }
            }
        }
        Ok(())
    }

    #[allow(clippy::too_many_arguments)]
    fn read_struct(
        &self,
        ty: &str,
        prefix: &str,
        c: &mut Cursor<'_>,
        out: &mut Vec<(Rc<str>, f64)>,
        depth: usize,
        names: &mut Option<Vec<String>>,
        sequences: &mut Vec<(String, Vec<f64>)>,
    ) -> Result<(), String> {
        let fields = &self.types[ty];
        let time = ty == "builtin_interfaces/Time";
        let start = out.len();
        for f in fields {
            let name = if prefix.is_empty() { f.name.clone() } else { format!("{prefix}.{}", f.name) };
            let n = match f.count {
                Count::One => None,
                Count::Fixed(n) => Some(n),
                Count::Sequence => Some(c.u32()? as usize),
            };
            if n.is_some_and(|n| n > c.data.len()) {
                return Err(format!(
                    "{name}: a sequence of {} elements in a message of {} bytes",
                    n.unwrap_or(0),
                    c.data.len()
                ));
            }
            match (&f.ty, n) {
                (Type::Primitive(Primitive::Str), None) => {
                    c.string()?;
                }
                (Type::Primitive(Primitive::Str), Some(n)) => {
                    let mut strings = Vec::with_capacity(n);
                    for _ in 0..n {
                        strings.push(c.string()?);
                    }
                    if depth == 0 && f.name == "name" && f.count == Count::Sequence {
                        *names = Some(strings);
                    }
                }
                (Type::Primitive(p), None) => out.push((name.into(), c.primitive(*p)?)),
                (Type::Primitive(p), Some(n)) => {
                    let mut values = Vec::with_capacity(n);
                    for i in 0..n {
                        let v = c.primitive(*p)?;
                        out.push((format!("{name}[{i}]").into(), v));
                        values.push(v);
                    }
                    if depth == 0 && f.count == Count::Sequence {
                        sequences.push((f.name.clone(), values));
                    }
                }
                (Type::Nested(t), None) => self.read_struct(t, &name, c, out, depth + 1, names, sequences)?,
                (Type::Nested(t), Some(n)) => {
                    for i in 0..n {
                        self.read_struct(t, &format!("{name}[{i}]"), c, out, depth + 1, names, sequences)?;
                    }
                }
            }
        }
        if time && out.len() == start + 2 {
            let seconds = out[start].1 + out[start + 1].1 / 1e9;
            out.push((prefix.into(), seconds));
        }
        Ok(())
    }
}

struct Cursor<'a> {
    data: &'a [u8],
    at: usize,
    little: bool,
}

impl Cursor<'_> {
    fn take(&mut self, n: usize, align: usize) -> Result<&[u8], String> {
        let pad = (align - self.at % align) % align;
        let end = self.at + pad + n;
        if end > self.data.len() {
            return Err(format!("the message ends at byte {} where {n} more were expected", self.data.len() + 4));
        }
        let s = &self.data[self.at + pad..end];
        self.at = end;
        Ok(s)
    }

    fn u32(&mut self) -> Result<u32, String> {
        let b: [u8; 4] = self.take(4, 4)?.try_into().map_err(|_| "short read")?;
        Ok(if self.little { u32::from_le_bytes(b) } else { u32::from_be_bytes(b) })
    }

    fn string(&mut self) -> Result<String, String> {
        let n = self.u32()? as usize;
        let bytes = self.take(n, 1)?;
        Ok(String::from_utf8_lossy(bytes.strip_suffix(&[0]).unwrap_or(bytes)).into_owned())
    }

    fn primitive(&mut self, p: Primitive) -> Result<f64, String> {
        let n = p.size();
        let little = self.little;
        let b = self.take(n, n)?;
        macro_rules! num {
            ($t:ty) => {{
                let a: [u8; core::mem::size_of::<$t>()] = b.try_into().map_err(|_| "short read")?;
                (if little { <$t>::from_le_bytes(a) } else { <$t>::from_be_bytes(a) }) as f64
            }};
        }
        Ok(match p {
            Primitive::Bool | Primitive::U8 => f64::from(b[0]),
            Primitive::I8 => f64::from(b[0] as i8),
            Primitive::I16 => num!(i16),
            Primitive::U16 => num!(u16),
            Primitive::I32 => num!(i32),
            Primitive::U32 => num!(u32),
            Primitive::I64 => num!(i64),
            Primitive::U64 => num!(u64),
            Primitive::F32 => num!(f32),
            Primitive::F64 => num!(f64),
            Primitive::Str => unreachable!("strings are read by string()"),
        })
    }
}

#[cfg(test)]
mod tests {
    //! Fails on: alignment counted from the buffer's start instead of after
    //! the encapsulation header, a sequence read without its count, a
    //! JointState not keyed by name. The bytes are a JointState laid out by
    //! hand from the CDR rules (OMG DDS-XTypes, XCDR1: each primitive
    //! aligned to its size from the body's start).
    use super::*;

    const JOINT_STATE: &str = "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n\
        ================================================================================\nMSG: std_msgs/Header\n\
        builtin_interfaces/Time stamp\nstring frame_id\n\
        ================================================================================\nMSG: builtin_interfaces/Time\n\
        int32 sec\nuint32 nanosec\n";

    #[test]
    fn a_joint_state_decodes_by_name() {
        let schema = Schema::parse("sensor_msgs/msg/JointState", JOINT_STATE).unwrap();
        let mut b = vec![0x00, 0x01, 0x00, 0x00];
        b.extend(12i32.to_le_bytes()); // sec
        b.extend(500_000_000u32.to_le_bytes()); // nanosec
        b.extend(1u32.to_le_bytes()); // frame_id "" (the null)
        b.push(0);
        b.extend([0, 0, 0]); // pad to 4
        b.extend(2u32.to_le_bytes()); // two names
        b.extend(3u32.to_le_bytes());
        b.extend(b"a1\0");
        b.push(0); // pad
        b.extend(3u32.to_le_bytes());
        b.extend(b"b1\0");
        b.push(0);
        b.extend(2u32.to_le_bytes()); // positions at body offset 36; the doubles at 40, aligned
        b.extend(0.25f64.to_le_bytes());
        b.extend((-0.5f64).to_le_bytes());
        b.extend(0u32.to_le_bytes()); // no velocities
        b.extend(0u32.to_le_bytes()); // no efforts
        let mut out = Vec::new();
        schema.decode(&b, &mut out).unwrap();
        let get = |n: &str| out.iter().find(|(k, _)| &**k == n).map(|(_, v)| *v);
        assert_eq!(get("header.stamp"), Some(12.5));
        assert_eq!(get("position/a1"), Some(0.25));
        assert_eq!(get("position/b1"), Some(-0.5));
        assert_eq!(get("position[1]"), Some(-0.5));
        assert_eq!(get("velocity/a1"), None);
        b.truncate(b.len() - 9);
        assert!(schema.decode(&b, &mut Vec::new()).is_err(), "a truncated message is an error");
    }
}
