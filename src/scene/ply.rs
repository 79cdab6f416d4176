//! A PLY reader (the Stanford polygon format, as scanning repositories
//! publish meshes): ASCII and binary, little and big endian.
//!
//! ```text
//! ply
//! format binary_little_endian 1.0
//! element vertex 3          property float x  property float y  property float z
//!                           [property float nx  ny  nz]  (other properties skipped)
//! element face 1            property list uchar int vertex_indices
//! end_header
//! ```
//!
//! Elements other than `vertex` and `face`, and properties other than the
//! position, the normal and the index list, are read past. Polygons are
//! fan-triangulated; with normals on every vertex the mesh is shaded
//! smoothly. Errors give the line and column in the header and in an ASCII
//! body, the byte offset in a binary body.

use super::desc::Mesh;
use crate::error::{Error, Location, Result};
use glam::Vec3;
use std::path::Path;

pub fn read_ply_file(path: &Path) -> Result<Mesh> {
    parse_ply(&super::file::FileBytes::open(path)?, path)
}

#[derive(Clone, Copy, Debug, PartialEq)]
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
    fn named(name: &str) -> Option<Scalar> {
        Some(match name {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }
}

#[derive(Clone, Debug)]
struct Property {
    name: String,
    /// The count's type for a list.
    list: Option<Scalar>,
    value: Scalar,
}

#[derive(Clone, Debug)]
struct Element {
    name: String,
    count: u64,
    properties: Vec<Property>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Encoding {
    Ascii,
    Little,
    Big,
}

/// Reads numbers from the body, ASCII or binary, and says where it is.
enum Body<'a> {
    Ascii {
        words: std::iter::Peekable<Box<dyn Iterator<Item = (&'a str, usize, usize)> + 'a>>,
    },
    Binary {
        bytes: &'a [u8],
        at: usize,
        big: bool,
    },
}

/// Where in the body a number was read.
#[derive(Clone, Copy, Debug)]
enum Place {
    Text { line: usize, column: usize },
    Byte(usize),
    End,
}

impl Place {
    fn error(self, path: &Path, message: String) -> Error {
        match self {
            Place::Text { line, column } => Error::Parse {
                location: Location {
                    file: path.to_path_buf(),
                    line: line as u32,
                    column: column as u32,
                },
                message,
            },
            Place::Byte(at) => Error::file(path, format!("byte {at}: {message}")),
            Place::End => Error::file(path, message),
        }
    }
}

impl Body<'_> {
    fn number(&mut self, kind: Scalar, path: &Path) -> Result<f64> {
        match self {
            Body::Ascii { words } => {
                let Some((w, line, column)) = words.next() else {
                    return Err(Error::file(path, "the file ends before its last element"));
                };
                let v: f64 = w.parse().map_err(|_| Error::Parse {
                    location: Location {
                        file: path.to_path_buf(),
                        line: line as u32,
                        column: column as u32,
                    },
                    message: format!("expected a number, found `{w}`"),
                })?;
                Ok(v)
            }
            Body::Binary { bytes, at, big } => {
                let n = kind.size();
                let Some(raw) = bytes.get(*at..*at + n) else {
                    return Err(Error::file(
                        path,
                        format!("byte {}: the file ends before its last element", *at),
                    ));
                };
                *at += n;
                Ok(decode(kind, raw, *big))
            }
        }
    }

    /// Where the next number starts, for an error about its value.
    fn place(&mut self) -> Place {
        match self {
            Body::Ascii { words } => match words.peek() {
                Some(&(_, line, column)) => Place::Text { line, column },
                None => Place::End,
            },
            Body::Binary { at, .. } => Place::Byte(*at),
        }
    }
}

/// Splits the file into the header's lines and the body's first byte.
fn header_lines(bytes: &[u8], path: &Path) -> Result<(Vec<(String, usize)>, usize)> {
    let mut lines = Vec::new();
    let mut start = 0;
    let mut line_no = 0;
    while start < bytes.len() {
        let end = bytes[start..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(bytes.len(), |p| start + p);
        line_no += 1;
        let text = std::str::from_utf8(&bytes[start..end]).map_err(|_| Error::Parse {
            location: Location {
                file: path.to_path_buf(),
                line: line_no as u32,
                column: 1,
            },
            message: "the PLY header is not text".into(),
        })?;
        let text = text.trim_end_matches('\r').to_string();
        let done = text.trim() == "end_header";
        lines.push((text, line_no));
        start = end + 1;
        if done {
            return Ok((lines, start.min(bytes.len())));
        }
    }
    Err(Error::file(path, "the PLY header has no end_header line"))
}

pub fn parse_ply(bytes: &[u8], path: &Path) -> Result<Mesh> {
    let located = |line: usize, column: usize, message: String| Error::Parse {
        location: Location {
            file: path.to_path_buf(),
            line: line as u32,
            column: column as u32,
        },
        message,
    };
    if !bytes.starts_with(b"ply") {
        return Err(located(1, 1, "expected `ply` as the first line of a PLY file".into()));
    }
    let (lines, body_start) = header_lines(bytes, path)?;
    let mut encoding = None;
    let mut elements: Vec<Element> = Vec::new();
    for (text, line) in &lines[1..] {
        let words: Vec<(&str, usize)> = text
            .split_whitespace()
            .map(|w| (w, w.as_ptr() as usize - text.as_ptr() as usize + 1))
            .collect();
        let Some(&(keyword, _)) = words.first() else {
            continue;
        };
        let word = |k: usize, what: &str| {
            words
                .get(k)
                .copied()
                .ok_or_else(|| located(*line, text.len() + 1, format!("expected {what} after `{keyword}`")))
        };
        match keyword {
            "comment" | "obj_info" | "end_header" => {}
            "format" => {
                let (f, col) = word(1, "ascii, binary_little_endian or binary_big_endian")?;
                encoding = Some(match f {
                    "ascii" => Encoding::Ascii,
                    "binary_little_endian" => Encoding::Little,
                    "binary_big_endian" => Encoding::Big,
                    _ => {
                        return Err(located(
                            *line,
                            col,
                            format!("expected ascii, binary_little_endian or binary_big_endian, found `{f}`"),
                        ));
                    }
                });
            }
            "element" => {
                let (name, _) = word(1, "an element name")?;
                let (count, col) = word(2, "an element count")?;
                let count = count
                    .parse::<u64>()
                    .map_err(|_| located(*line, col, format!("expected an element count, found `{count}`")))?;
                elements.push(Element {
                    name: name.to_string(),
                    count,
                    properties: Vec::new(),
                });
            }
            "property" => {
                let Some(element) = elements.last_mut() else {
                    return Err(located(*line, 1, "a property before any element".into()));
                };
                let scalar = |(w, col): (&str, usize)| {
                    Scalar::named(w).ok_or_else(|| {
                        located(*line, col, format!("expected a PLY type (char, uchar, short, ushort, int, uint, float, double), found `{w}`"))
                    })
                };
                let (kind, _) = word(1, "a type or `list`")?;
                let property = if kind == "list" {
                    Property {
                        list: Some(scalar(word(2, "the list's count type")?)?),
                        value: scalar(word(3, "the list's item type")?)?,
                        name: word(4, "a property name")?.0.to_string(),
                    }
                } else {
                    Property {
                        list: None,
                        value: scalar(word(1, "a type")?)?,
                        name: word(2, "a property name")?.0.to_string(),
                    }
                };
                element.properties.push(property);
            }
            other => {
                return Err(located(
                    *line,
                    1,
                    format!(
                        "expected a PLY header line (format, element, property, comment, end_header), found `{other}`"
                    ),
                ));
            }
        }
    }
    let Some(encoding) = encoding else {
        return Err(located(2, 1, "the PLY header has no format line".into()));
    };
    let header_end_line = lines.last().map_or(1, |l| l.1);
    let mut body = match encoding {
        Encoding::Ascii => {
            let text = std::str::from_utf8(&bytes[body_start..])
                .map_err(|e| Error::file(path, format!("byte {}: not text", body_start + e.valid_up_to())))?;
            let words: Box<dyn Iterator<Item = (&str, usize, usize)>> =
                Box::new(text.lines().enumerate().flat_map(move |(k, l)| {
                    l.split_whitespace().map(move |w| {
                        (
                            w,
                            header_end_line + k + 1,
                            w.as_ptr() as usize - l.as_ptr() as usize + 1,
                        )
                    })
                }));
            Body::Ascii {
                words: words.peekable(),
            }
        }
        Encoding::Little | Encoding::Big => Body::Binary {
            bytes,
            at: body_start,
            big: encoding == Encoding::Big,
        },
    };

    let mut positions: Vec<Vec3> = Vec::new();
    let mut normals: Vec<Vec3> = Vec::new();
    let mut triangles: Vec<[u32; 3]> = Vec::new();
    let mut vertex_count = 0u64;
    let mut face = Vec::with_capacity(8);
    for element in &elements {
        let is_vertex = element.name == "vertex";
        let is_face = element.name == "face";
        let slot = |name: &str| element.properties.iter().position(|p| p.name == name);
        let (xyz, nxyz) = if is_vertex {
            let xyz = [slot("x"), slot("y"), slot("z")];
            if xyz.iter().any(Option::is_none) {
                return Err(Error::file(path, "the vertex element has no x, y and z properties"));
            }
            (xyz, [slot("nx"), slot("ny"), slot("nz")])
        } else {
            ([None; 3], [None; 3])
        };
        let has_normals = nxyz.iter().all(Option::is_some);
        if is_vertex {
            vertex_count = element.count;
            // The count comes from the file: reserve no more than its
            // bytes could hold, so a lying header cannot allocate much.
            let cap = element.count.min(bytes.len() as u64 / 3) as usize;
            positions.reserve(cap);
            if has_normals {
                normals.reserve(cap);
            }
        }
        let list_slot = element
            .properties
            .iter()
            .position(|p| p.list.is_some() && (p.name == "vertex_indices" || p.name == "vertex_index"));
        if is_face && list_slot.is_none() {
            return Err(Error::file(path, "the face element has no vertex_indices list"));
        }
        // Binary bodies first take a fast path for the common layouts; the
        // general reader goes on from the first record it does not take.
        let mut from = 0;
        if let Body::Binary { bytes, at, big } = &mut body {
            if is_vertex {
                let fields = std::array::from_fn(|w| xyz.iter().chain(&nxyz).nth(w).copied().flatten());
                if binary_vertices(bytes, at, *big, element, fields, (&mut positions, &mut normals), path)? {
                    continue;
                }
            } else if is_face && element.properties.len() == 1 {
                from = binary_triangles(bytes, at, *big, element, vertex_count, &mut triangles);
            }
        }
        for _ in from..element.count {
            let mut values = [0f64; 6];
            for (k, p) in element.properties.iter().enumerate() {
                if let Some(count_type) = p.list {
                    let place = body.place();
                    let n = body.number(count_type, path)?;
                    if !(0.0..=1e6).contains(&n) || n.fract() != 0.0 {
                        return Err(place.error(path, format!("expected a list length, found {n}")));
                    }
                    let take = Some(k) == list_slot;
                    face.clear();
                    for _ in 0..n as usize {
                        let place = body.place();
                        let i = body.number(p.value, path)?;
                        if take {
                            if i < 0.0 || i.fract() != 0.0 || i >= vertex_count as f64 {
                                return Err(place.error(
                                    path,
                                    format!("face index {i} is out of range: the file has {vertex_count} vertices"),
                                ));
                            }
                            face.push(i as u32);
                        }
                    }
                    if take {
                        if face.len() < 3 {
                            return Err(place.error(
                                path,
                                format!("expected a face of at least 3 vertices, found {}", face.len()),
                            ));
                        }
                        for j in 1..face.len() - 1 {
                            triangles.push([face[0], face[j], face[j + 1]]);
                        }
                    }
                } else {
                    let place = body.place();
                    let v = body.number(p.value, path)?;
                    let wanted = xyz.iter().chain(&nxyz).position(|s| *s == Some(k));
                    if let Some(w) = wanted {
                        if !v.is_finite() || v.abs() > f32::MAX as f64 {
                            return Err(place.error(path, format!("expected a finite coordinate, found {v}")));
                        }
                        values[w] = v;
                    }
                }
            }
            if is_vertex {
                positions.push(Vec3::new(values[0] as f32, values[1] as f32, values[2] as f32));
                if has_normals {
                    normals.push(Vec3::new(values[3] as f32, values[4] as f32, values[5] as f32));
                }
            }
        }
    }
    let corner_normals = if normals.is_empty() {
        Vec::new()
    } else {
        triangles.clone()
    };
    Ok(Mesh {
        path: path.to_path_buf(),
        positions,
        triangles,
        normals,
        corner_normals,
    })
}

/// A binary number of the given type at the start of `raw`.
#[inline]
fn decode(kind: Scalar, raw: &[u8], big: bool) -> f64 {
    let mut b = [0u8; 8];
    let n = kind.size();
    b[..n].copy_from_slice(&raw[..n]);
    if big {
        b[..n].reverse();
    }
    match kind {
        Scalar::I8 => b[0] as i8 as f64,
        Scalar::U8 => b[0] as f64,
        Scalar::I16 => i16::from_le_bytes([b[0], b[1]]) as f64,
        Scalar::U16 => u16::from_le_bytes([b[0], b[1]]) as f64,
        Scalar::I32 => i32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
        Scalar::U32 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
        Scalar::F32 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
        Scalar::F64 => f64::from_le_bytes(b),
    }
}

/// A binary vertex element whose records all have one size (no lists),
/// read record by record at fixed offsets: what the general reader does,
/// without asking each property its type. `fields` are the properties of
/// x, y, z, nx, ny, nz. False (nothing read) when the records vary in size
/// or the file is too short, which the general reader then reports.
fn binary_vertices(
    bytes: &[u8],
    at: &mut usize,
    big: bool,
    element: &Element,
    fields: [Option<usize>; 6],
    (positions, normals): (&mut Vec<Vec3>, &mut Vec<Vec3>),
    path: &Path,
) -> Result<bool> {
    if element.properties.iter().any(|p| p.list.is_some()) {
        return Ok(false);
    }
    let record: usize = element.properties.iter().map(|p| p.value.size()).sum();
    let offset = |k: usize| element.properties[..k].iter().map(|p| p.value.size()).sum::<usize>();
    let Some(length) = (element.count as usize).checked_mul(record) else {
        return Ok(false);
    };
    let Some(body) = bytes.get(*at..).and_then(|b| b.get(..length)) else {
        return Ok(false);
    };
    let fields: Vec<(usize, Scalar)> = fields
        .iter()
        .flatten()
        .map(|&k| (offset(k), element.properties[k].value))
        .collect();
    let has_normals = fields.len() == 6;
    for (r, raw) in body.chunks_exact(record.max(1)).enumerate() {
        let mut values = [0f32; 6];
        for (value, &(offset, kind)) in values.iter_mut().zip(&fields) {
            let v = decode(kind, &raw[offset..], big);
            if !v.is_finite() || v.abs() > f32::MAX as f64 {
                let place = Place::Byte(*at + r * record + offset);
                return Err(place.error(path, format!("expected a finite coordinate, found {v}")));
            }
            *value = v as f32;
        }
        positions.push(Vec3::new(values[0], values[1], values[2]));
        if has_normals {
            normals.push(Vec3::new(values[3], values[4], values[5]));
        }
    }
    *at += length;
    Ok(true)
}

/// The leading faces of a binary face element of one property, its vertex
/// index list, that are triangles in the common layout (a uchar count of
/// 3, 32-bit indices in range), decoded as integers without the general
/// reader's dispatch. Returns how many it read; the general reader takes
/// the rest, with its checks and messages.
fn binary_triangles(
    bytes: &[u8],
    at: &mut usize,
    big: bool,
    element: &Element,
    vertex_count: u64,
    triangles: &mut Vec<[u32; 3]>,
) -> u64 {
    let list = &element.properties[0];
    let count_type = list.list.unwrap_or(list.value);
    let mut done = 0;
    if count_type == Scalar::U8 && matches!(list.value, Scalar::I32 | Scalar::U32) {
        let signed = list.value == Scalar::I32;
        while done < element.count
            && let Some(raw) = bytes.get(*at..*at + 13)
            && raw[0] == 3
        {
            let t: [i64; 3] = std::array::from_fn(|k| {
                let word = [raw[1 + 4 * k], raw[2 + 4 * k], raw[3 + 4 * k], raw[4 + 4 * k]];
                let bits = if big {
                    u32::from_be_bytes(word)
                } else {
                    u32::from_le_bytes(word)
                };
                if signed { bits as i32 as i64 } else { bits as i64 }
            });
            if t.iter().any(|&i| i < 0 || i as u64 >= vertex_count) {
                break;
            }
            triangles.push(t.map(|i| i as u32));
            *at += 13;
            done += 1;
        }
    }
    done
}

/// Writes a mesh as PLY (used by the tests to make PLY twins of OBJ
/// meshes): positions, normals where the mesh has one per vertex, and
/// triangles, in the encoding asked for.
pub fn write_ply(mesh: &Mesh, binary: Option<bool>) -> Vec<u8> {
    // PLY keeps one normal per vertex: written only where the mesh's
    // corners take their vertex's own normal.
    let with_normals = mesh.normals.len() == mesh.positions.len() && mesh.corner_normals == mesh.triangles;
    let format = match binary {
        None => "ascii",
        Some(false) => "binary_little_endian",
        Some(true) => "binary_big_endian",
    };
    let mut out = format!(
        "ply\nformat {format} 1.0\ncomment written by gridtrace\nelement vertex {}\n\
         property float x\nproperty float y\nproperty float z\n",
        mesh.positions.len()
    );
    if with_normals {
        out += "property float nx\nproperty float ny\nproperty float nz\n";
    }
    out += &format!(
        "element face {}\nproperty list uchar int vertex_indices\nend_header\n",
        mesh.triangles.len()
    );
    let mut bytes = out.into_bytes();
    let vertex = |k: usize| {
        let mut v = mesh.positions[k].to_array().to_vec();
        if with_normals {
            v.extend(mesh.normals[k].to_array());
        }
        v
    };
    match binary {
        None => {
            let mut text = String::new();
            for k in 0..mesh.positions.len() {
                let v: Vec<String> = vertex(k).iter().map(|x| format!("{x:?}")).collect();
                text += &(v.join(" ") + "\n");
            }
            for t in &mesh.triangles {
                text += &format!("3 {} {} {}\n", t[0], t[1], t[2]);
            }
            bytes.extend(text.into_bytes());
        }
        Some(big) => {
            let put4 = |bytes: &mut Vec<u8>, le: [u8; 4]| {
                if big {
                    bytes.extend(le.iter().rev());
                } else {
                    bytes.extend(le);
                }
            };
            for k in 0..mesh.positions.len() {
                for x in vertex(k) {
                    put4(&mut bytes, x.to_le_bytes());
                }
            }
            for t in &mesh.triangles {
                bytes.push(3);
                for &i in t {
                    put4(&mut bytes, (i as i32).to_le_bytes());
                }
            }
        }
    }
    bytes
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quad() -> Mesh {
        Mesh {
            path: "q".into(),
            positions: vec![Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y],
            triangles: vec![[0, 1, 2], [0, 2, 3]],
            normals: vec![Vec3::Z; 4],
            corner_normals: vec![[0, 1, 2], [0, 2, 3]],
        }
    }

    #[test]
    fn every_encoding_reads_back_what_was_written() {
        let m = quad();
        for binary in [None, Some(false), Some(true)] {
            let back = parse_ply(&write_ply(&m, binary), Path::new("q.ply")).unwrap();
            assert_eq!(back.positions, m.positions, "{binary:?}");
            assert_eq!(back.triangles, m.triangles, "{binary:?}");
            assert_eq!(back.normals, m.normals, "{binary:?}");
        }
    }

    #[test]
    fn polygons_fan_and_other_elements_are_skipped() {
        let text = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n\
                    property float z\nproperty uchar red\nelement face 1\nproperty list uchar int vertex_index\n\
                    element edge 1\nproperty int vertex1\nproperty int vertex2\nend_header\n\
                    0 0 0 9\n1 0 0 9\n1 1 0 9\n0 1 0 9\n4 0 1 2 3\n0 1\n";
        let m = parse_ply(text.as_bytes(), Path::new("p.ply")).unwrap();
        assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        assert!(m.normals.is_empty() && m.corner_normals.is_empty());
    }

    #[test]
    fn errors_are_located() {
        let err = |text: &str| parse_ply(text.as_bytes(), Path::new("p.ply")).unwrap_err().to_string();
        assert_eq!(
            err("ply\nformat ascii 2\nelement vertex 1\nproperty flot x\nend_header\n"),
            "p.ply:4:10: expected a PLY type (char, uchar, short, ushort, int, uint, float, double), found `flot`"
        );
        assert_eq!(
            err("plx\n"),
            "p.ply:1:1: expected `ply` as the first line of a PLY file"
        );
        assert_eq!(
            err("ply\nformat ascii 1.0\n"),
            "p.ply: the PLY header has no end_header line"
        );
        let face = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n\
                    element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 x\n3 0 1 2\n";
        assert_eq!(err(face), "p.ply:12:5: expected a number, found `x`");
        let out_of_range = face.replace("0 1 x", "0 1 0").replace("3 0 1 2", "3 0 1 7");
        assert_eq!(
            err(&out_of_range),
            "p.ply:13:7: face index 7 is out of range: the file has 3 vertices"
        );
        let mut binary = write_ply(&quad(), Some(false));
        let n = binary.len();
        binary[n - 4..].copy_from_slice(&9i32.to_le_bytes());
        assert!(
            err_bytes(&binary).contains("face index 9 is out of range"),
            "{}",
            err_bytes(&binary)
        );
        binary.truncate(n - 2);
        assert!(err_bytes(&binary).contains("the file ends before its last element"));
    }

    fn err_bytes(b: &[u8]) -> String {
        parse_ply(b, Path::new("p.ply")).unwrap_err().to_string()
    }

    #[test]
    fn binary_faces_of_any_shape_mix() {
        for (big, index_type) in [(false, "int"), (true, "uint"), (false, "uint"), (true, "int")] {
            let format = if big {
                "binary_big_endian"
            } else {
                "binary_little_endian"
            };
            let mut file = format!(
                "ply\nformat {format} 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n\
                 element face 3\nproperty list uchar {index_type} vertex_indices\nend_header\n"
            )
            .into_bytes();
            let header = file.len();
            for v in [[0f32, 0., 0.], [1., 0., 0.], [1., 1., 0.], [0., 1., 0.]] {
                for c in v {
                    file.extend(if big { c.to_be_bytes() } else { c.to_le_bytes() });
                }
            }
            for face in [&[0u32, 1, 2][..], &[0, 1, 2, 3], &[3, 2, 1]] {
                file.push(face.len() as u8);
                for &i in face {
                    file.extend(if big { i.to_be_bytes() } else { i.to_le_bytes() });
                }
            }
            let m = parse_ply(&file, Path::new("p.ply")).unwrap();
            assert_eq!(m.triangles, vec![[0, 1, 2], [0, 1, 2], [0, 2, 3], [3, 2, 1]]);
            // An index out of range in the last triangle: located at its byte.
            let last = file.len() - 4;
            file[last..].copy_from_slice(&if big { 4u32.to_be_bytes() } else { 4u32.to_le_bytes() });
            assert_eq!(
                err_bytes(&file),
                format!("p.ply: byte {last}: face index 4 is out of range: the file has 4 vertices")
            );
            assert_eq!(last, header + 48 + 13 + 17 + 9);
        }
    }
}
