//! `.ply` point clouds: the `vertex` element's `x y z` (and `nx ny nz` when all three are
//! present), from ASCII, binary little-endian or binary big-endian files. Other elements (faces)
//! are skipped, so a mesh PLY reads as its vertex cloud.

use nsr_sdf::Vec3;

use super::{DataErrorKind, PointCloud};

#[derive(Clone, Copy, Debug, PartialEq)]
enum Encoding {
    Ascii,
    Little,
    Big,
}

/// A scalar property type and its size in bytes.
#[derive(Clone, Copy, Debug)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(s: &str) -> Option<Self> {
        Some(match s {
            "char" | "int8" => Self::I8,
            "uchar" | "uint8" => Self::U8,
            "short" | "int16" => Self::I16,
            "ushort" | "uint16" => Self::U16,
            "int" | "int32" => Self::I32,
            "uint" | "uint32" => Self::U32,
            "float" | "float32" => Self::F32,
            "double" | "float64" => Self::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Self::I8 | Self::U8 => 1,
            Self::I16 | Self::U16 => 2,
            Self::I32 | Self::U32 | Self::F32 => 4,
            Self::F64 => 8,
        }
    }

    fn decode(self, b: &[u8], big: bool) -> f64 {
        macro_rules! num {
            ($t:ty) => {{
                let a = b.try_into().unwrap();
                (if big { <$t>::from_be_bytes(a) } else { <$t>::from_le_bytes(a) }) as f64
            }};
        }
        match self {
            Self::I8 => b[0] as i8 as f64,
            Self::U8 => b[0] as f64,
            Self::I16 => num!(i16),
            Self::U16 => num!(u16),
            Self::I32 => num!(i32),
            Self::U32 => num!(u32),
            Self::F32 => num!(f32),
            Self::F64 => num!(f64),
        }
    }
}

#[derive(Debug)]
enum Property {
    Scalar(String, Scalar),
    List(Scalar, Scalar),
}

#[derive(Debug)]
struct Element {
    name: String,
    count: usize,
    props: Vec<Property>,
}

fn malformed(what: String) -> DataErrorKind {
    DataErrorKind::Malformed(format!("ply {what}"))
}

/// Parse PLY bytes into a checked cloud.
pub fn parse(bytes: &[u8]) -> Result<PointCloud, DataErrorKind> {
    let (encoding, elements, body) = header(bytes)?;
    let vertex =
        elements.iter().position(|e| e.name == "vertex").ok_or_else(|| malformed("has no vertex element".into()))?;
    let col = |name: &str| elements[vertex].props.iter().position(|p| matches!(p, Property::Scalar(n, _) if n == name));
    let [x, y, z] = ["x", "y", "z"].map(col);
    let (Some(x), Some(y), Some(z)) = (x, y, z) else {
        return Err(malformed("vertex element lacks x, y or z".into()));
    };
    let normal_cols = match ["nx", "ny", "nz"].map(col) {
        [Some(a), Some(b), Some(c)] => Some([a, b, c]),
        _ => None,
    };
    let mut reader = Reader { encoding, body, pos: 0, tokens: None };
    let (mut points, mut normals) = (Vec::new(), Vec::new());
    let mut row = Vec::new();
    for (ei, e) in elements.iter().enumerate().take(vertex + 1) {
        reader.check_room(e)?;
        if e.props.is_empty() {
            continue; // rows of nothing: a count of 2^40 of them costs nothing to skip
        }
        for i in 0..e.count {
            row.clear();
            for p in &e.props {
                match p {
                    Property::Scalar(_, t) => row.push(reader.value(*t, &e.name, i)?),
                    Property::List(ct, it) => {
                        let n = reader.value(*ct, &e.name, i)?;
                        if !(n >= 0.0 && n.fract() == 0.0) {
                            return Err(malformed(format!("{} {i}: list length {n}", e.name)));
                        }
                        for _ in 0..n as usize {
                            reader.value(*it, &e.name, i)?;
                        }
                        row.push(0.0);
                    }
                }
            }
            if ei == vertex {
                points.push(Vec3::new(row[x] as f32, row[y] as f32, row[z] as f32));
                if let Some([a, b, c]) = normal_cols {
                    normals.push(Vec3::new(row[a] as f32, row[b] as f32, row[c] as f32));
                }
            }
        }
    }
    PointCloud::new(points, normal_cols.map(|_| normals))
}

/// Encoding, elements and the body bytes after `end_header`.
fn header(bytes: &[u8]) -> Result<(Encoding, Vec<Element>, &[u8]), DataErrorKind> {
    const END: &[u8] = b"end_header";
    let end = bytes
        .windows(END.len())
        .position(|w| w == END)
        .ok_or_else(|| DataErrorKind::Truncated("ply header has no end_header".into()))?;
    let mut body_start = end + END.len();
    // The header's last line ends with \n (or \r\n).
    if bytes.get(body_start) == Some(&b'\r') {
        body_start += 1;
    }
    if bytes.get(body_start) == Some(&b'\n') {
        body_start += 1;
    }
    let text = std::str::from_utf8(&bytes[..end]).map_err(|_| malformed("header is not text".into()))?;
    let mut lines = text.lines().map(str::trim);
    if lines.next() != Some("ply") {
        return Err(malformed("file does not start with 'ply'".into()));
    }
    let mut encoding = None;
    let mut elements: Vec<Element> = Vec::new();
    for line in lines {
        let w: Vec<&str> = line.split_whitespace().collect();
        match w.as_slice() {
            [] | ["comment", ..] | ["obj_info", ..] => {}
            ["format", f, _] => {
                encoding = Some(match *f {
                    "ascii" => Encoding::Ascii,
                    "binary_little_endian" => Encoding::Little,
                    "binary_big_endian" => Encoding::Big,
                    other => return Err(malformed(format!("format '{other}'"))),
                })
            }
            ["element", name, count] => elements.push(Element {
                name: name.to_string(),
                count: count.parse().map_err(|_| malformed(format!("element count '{count}'")))?,
                props: Vec::new(),
            }),
            ["property", "list", ct, it, _] => {
                let (Some(c), Some(i)) = (Scalar::parse(ct), Scalar::parse(it)) else {
                    return Err(malformed(format!("property type in '{line}'")));
                };
                elements
                    .last_mut()
                    .ok_or_else(|| malformed("property before any element".into()))?
                    .props
                    .push(Property::List(c, i));
            }
            ["property", t, name] => {
                let t = Scalar::parse(t).ok_or_else(|| malformed(format!("property type in '{line}'")))?;
                elements
                    .last_mut()
                    .ok_or_else(|| malformed("property before any element".into()))?
                    .props
                    .push(Property::Scalar(name.to_string(), t));
            }
            _ => return Err(malformed(format!("header line '{line}'"))),
        }
    }
    let encoding = encoding.ok_or_else(|| malformed("header has no format line".into()))?;
    Ok((encoding, elements, &bytes[body_start..]))
}

/// Reads values one at a time from an ASCII token stream or binary bytes.
struct Reader<'a> {
    encoding: Encoding,
    body: &'a [u8],
    pos: usize,
    tokens: Option<std::str::SplitAsciiWhitespace<'a>>,
}

impl<'a> Reader<'a> {
    /// In a binary body, refuses an element whose rows of scalars cannot fit in the bytes left, before reading
    /// any, so a header claiming 2^40 vertices is reported at once (lists make rows longer, never shorter).
    fn check_room(&self, e: &Element) -> Result<(), DataErrorKind> {
        if self.encoding == Encoding::Ascii {
            return Ok(());
        }
        let row: usize = e
            .props
            .iter()
            .map(|p| match p {
                Property::Scalar(_, t) | Property::List(t, _) => t.size(),
            })
            .sum();
        let left = self.body.len() - self.pos;
        if (row as u128) * (e.count as u128) > left as u128 {
            return Err(DataErrorKind::Truncated(format!(
                "ply header claims {} {} rows of at least {row} bytes, the file has {left} bytes left",
                e.count, e.name
            )));
        }
        Ok(())
    }

    fn value(&mut self, t: Scalar, element: &str, i: usize) -> Result<f64, DataErrorKind> {
        let cut = || DataErrorKind::Truncated(format!("ply data ends inside {element} {i}"));
        match self.encoding {
            Encoding::Ascii => {
                if self.tokens.is_none() {
                    let text =
                        std::str::from_utf8(self.body).map_err(|_| malformed("ascii body is not text".into()))?;
                    self.tokens = Some(text.split_ascii_whitespace());
                }
                let tok = self.tokens.as_mut().unwrap().next().ok_or_else(cut)?;
                tok.parse::<f64>().map_err(|_| malformed(format!("{element} {i}: '{tok}' is not a number")))
            }
            Encoding::Little | Encoding::Big => {
                let b = self.body.get(self.pos..self.pos + t.size()).ok_or_else(cut)?;
                self.pos += t.size();
                Ok(t.decode(b, self.encoding == Encoding::Big))
            }
        }
    }
}
