//! A Wavefront OBJ reader for real-world meshes, not only the course's
//! `v`/`f` subset.
//!
//! ```text
//! # comment            mtllib x.mtl   usemtl m   o name   g group   s 1
//! v 1.0 2.0 3.0        vn 0 0 1       vt 0.5 0.5
//! f 1 2 3              f 1/1/1 2/2/2 3/3/3 4/4/4   f -3 -2 -1   f 1//1 2//2 3//3
//! ```
//!
//! Only positions and faces matter to the ray tracer (flat shading), so
//! normals, texture coordinates, groups and material libraries are read past.
//! Polygons are fan-triangulated; negative indices count back from the last
//! vertex defined so far. Anything else is an error with file, line and
//! column.

use super::desc::Mesh;
use crate::error::{Error, Location, Result};
use glam::Vec3;
use std::path::Path;

pub fn read_obj_file(path: &Path) -> Result<Mesh> {
    let bytes = std::fs::read(path).map_err(|e| Error::file(path, e))?;
    parse_obj(super::lexer::text_of(&bytes, path)?, path)
}

/// Statements that carry nothing a flat-shaded ray tracer uses.
const IGNORED: &[&str] = &[
    "vn",
    "vt",
    "vp",
    "o",
    "g",
    "s",
    "mtllib",
    "usemtl",
    "l",
    "p",
    "cstype",
    "deg",
    "bmat",
    "step",
    "curv",
    "curv2",
    "surf",
    "parm",
    "trim",
    "hole",
    "scrv",
    "sp",
    "end",
    "con",
    "mg",
    "bevel",
    "c_interp",
    "d_interp",
    "lod",
    "shadow_obj",
    "trace_obj",
    "ctech",
    "stech",
    "maplib",
    "usemap",
];

pub fn parse_obj(text: &str, path: &Path) -> Result<Mesh> {
    let mut positions: Vec<Vec3> = Vec::new();
    let mut triangles: Vec<[u32; 3]> = Vec::new();
    // Positive indices are checked once all vertices are known (some
    // exporters write faces before the vertices they use); remember where.
    let mut max_index: Option<(u64, u32, u32)> = None;
    let err = |line: usize, column: usize, message: String| Error::Parse {
        location: Location {
            file: path.to_path_buf(),
            line: line as u32,
            column: column as u32,
        },
        message,
    };
    let mut face: Vec<u32> = Vec::with_capacity(8);
    for (line_no, raw) in text.lines().enumerate() {
        let line_no = line_no + 1;
        let line = raw.split('#').next().unwrap_or("");
        let mut words = words_with_columns(line);
        let Some((keyword, kcol)) = words.next() else {
            continue;
        };
        match keyword {
            "v" => {
                let mut xyz = [0f32; 3];
                for (i, c) in xyz.iter_mut().enumerate() {
                    let Some((w, col)) = words.next() else {
                        return Err(err(
                            line_no,
                            line.trim_end().len() + 1,
                            format!("expected 3 coordinates after `v`, found {i}"),
                        ));
                    };
                    *c = match w.parse::<f32>() {
                        Ok(v) if v.is_finite() => v,
                        _ => {
                            return Err(err(line_no, col, format!("expected a finite number, found `{w}`")));
                        }
                    };
                }
                positions.push(Vec3::from_array(xyz));
            }
            "f" | "fo" => {
                face.clear();
                for (w, col) in words {
                    let first = w.split('/').next().unwrap_or("");
                    let index: i64 = first
                        .parse()
                        .map_err(|_| err(line_no, col, format!("expected a vertex index, found `{w}`")))?;
                    let resolved = if index > 0 {
                        let i = index as u64 - 1;
                        if max_index.is_none_or(|(m, _, _)| i > m) {
                            max_index = Some((i, line_no as u32, col as u32));
                        }
                        i
                    } else if index < 0 {
                        let back = index.unsigned_abs();
                        if back > positions.len() as u64 {
                            return Err(err(
                                line_no,
                                col,
                                format!(
                                    "vertex index {index} reaches before the first vertex ({} defined so far)",
                                    positions.len()
                                ),
                            ));
                        }
                        positions.len() as u64 - back
                    } else {
                        return Err(err(
                            line_no,
                            col,
                            "vertex index 0 is invalid: OBJ indices start at 1".into(),
                        ));
                    };
                    if resolved > u32::MAX as u64 - 1 {
                        return Err(err(line_no, col, format!("vertex index {index} is too large")));
                    }
                    face.push(resolved as u32);
                }
                if face.len() < 3 {
                    return Err(err(
                        line_no,
                        kcol,
                        format!("expected a face of at least 3 vertices, found {}", face.len()),
                    ));
                }
                for k in 1..face.len() - 1 {
                    triangles.push([face[0], face[k], face[k + 1]]);
                }
            }
            other if IGNORED.contains(&other) => {}
            other => {
                return Err(err(
                    line_no,
                    kcol,
                    format!("expected an OBJ statement (v, f, vn, vt, o, g, s, usemtl, mtllib, ...), found `{other}`"),
                ));
            }
        }
    }
    if let Some((i, line, column)) = max_index
        && i >= positions.len() as u64
    {
        return Err(Error::Parse {
            location: Location {
                file: path.to_path_buf(),
                line,
                column,
            },
            message: format!(
                "vertex index {} is out of range: the file has {} vertices",
                i + 1,
                positions.len()
            ),
        });
    }
    Ok(Mesh {
        path: path.to_path_buf(),
        positions,
        triangles,
    })
}

/// Whitespace-separated words with their 1-based byte columns.
fn words_with_columns(line: &str) -> impl Iterator<Item = (&str, usize)> {
    let mut rest = line;
    let mut offset = 0;
    std::iter::from_fn(move || {
        let start = rest.find(|c: char| !c.is_whitespace())?;
        let tail = &rest[start..];
        let len = tail.find(char::is_whitespace).unwrap_or(tail.len());
        let word = &tail[..len];
        let column = offset + start + 1;
        offset += start + len;
        rest = &tail[len..];
        Some((word, column))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Mesh> {
        parse_obj(text, Path::new("t.obj"))
    }

    #[test]
    fn reads_real_world_statements() {
        let m = parse(
            "# a comment with v and f\nmtllib a.mtl\no thing\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n\
             vn 0 0 1\nvt 0 0\nusemtl red\ns off\nf 1/1/1 2/1/1 3/1/1 4/1/1\nf -4//1 -3//1 -2//1\n",
        )
        .unwrap();
        assert_eq!(m.positions.len(), 4);
        assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3], [0, 1, 2]]);
    }

    #[test]
    fn errors_point_at_the_word() {
        let e = parse("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n").unwrap_err().to_string();
        assert_eq!(e, "t.obj:4:7: vertex index 9 is out of range: the file has 3 vertices");
        let e = parse("v 0 0 x\n").unwrap_err().to_string();
        assert_eq!(e, "t.obj:1:7: expected a finite number, found `x`");
        let e = parse("v 0 0 0\nf 1 -2 1\n").unwrap_err().to_string();
        assert!(e.starts_with("t.obj:2:5: vertex index -2 reaches before"), "{e}");
        let e = parse("v 0 0 0\nf 1 1\n").unwrap_err().to_string();
        assert_eq!(e, "t.obj:2:1: expected a face of at least 3 vertices, found 2");
        let e = parse("bogus 1 2\n").unwrap_err().to_string();
        assert!(e.starts_with("t.obj:1:1: expected an OBJ statement"), "{e}");
    }
}
