//! A Wavefront OBJ reader for real-world meshes, not only the course's
//! `v`/`f` subset.
//!
//! ```text
//! # comment            mtllib x.mtl   usemtl m   o name   g group   s 1
//! v 1.0 2.0 3.0        vn 0 0 1       vt 0.5 0.5
//! f 1 2 3              f 1/1/1 2/2/2 3/3/3 4/4/4   f -3 -2 -1   f 1//1 2//2 3//3
//! ```
//!
//! Positions, vertex normals and faces matter to the ray tracer: a face
//! whose every corner names a normal (`f a//n`, `f a/t/n`) is shaded
//! smoothly; texture coordinates, groups and material libraries are read
//! past.
//! Polygons are fan-triangulated; negative indices count back from the last
//! vertex defined so far. Anything else is an error with file, line and
//! column.

use super::desc::{Mesh, NO_NORMALS};
use crate::error::{Error, Location, Result};
use glam::Vec3;
use std::path::Path;

pub fn read_obj_file(path: &Path) -> Result<Mesh> {
    let bytes = std::fs::read(path).map_err(|e| Error::file(path, e))?;
    parse_obj(super::lexer::text_of(&bytes, path)?, path)
}

/// Statements that carry nothing a flat-shaded ray tracer uses.
const IGNORED: &[&str] = &[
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

/// A positive index (checked once the whole file is read, as exporters may
/// write faces before the vertices they use) or a negative one, resolved
/// against the `count` items defined so far. `what` names the list.
fn resolve_index(
    word: &str,
    count: usize,
    what: &str,
    largest: &mut Option<(u64, u32, u32)>,
    (line, column): (usize, usize),
) -> std::result::Result<u32, String> {
    let index: i64 = word
        .parse()
        .map_err(|_| format!("expected a {what} index, found `{word}`"))?;
    let resolved = if index > 0 {
        let i = index as u64 - 1;
        if largest.is_none_or(|(m, _, _)| i > m) {
            *largest = Some((i, line as u32, column as u32));
        }
        i
    } else if index < 0 {
        let back = index.unsigned_abs();
        if back > count as u64 {
            return Err(format!(
                "{what} index {index} reaches before the first {what} ({count} defined so far)"
            ));
        }
        count as u64 - back
    } else {
        return Err(format!("{what} index 0 is invalid: OBJ indices start at 1"));
    };
    if resolved > u32::MAX as u64 - 1 {
        return Err(format!("{what} index {index} is too large"));
    }
    Ok(resolved as u32)
}

/// Three finite numbers after a keyword.
fn three_numbers<'a>(
    words: &mut impl Iterator<Item = (&'a str, usize)>,
    keyword: &str,
    end_column: usize,
) -> std::result::Result<Vec3, (usize, String)> {
    let mut xyz = [0f32; 3];
    for (i, c) in xyz.iter_mut().enumerate() {
        let Some((w, col)) = words.next() else {
            return Err((
                end_column,
                format!("expected 3 coordinates after `{keyword}`, found {i}"),
            ));
        };
        *c = match w.parse::<f32>() {
            Ok(v) if v.is_finite() => v,
            _ => return Err((col, format!("expected a finite number, found `{w}`"))),
        };
    }
    Ok(Vec3::from_array(xyz))
}

pub fn parse_obj(text: &str, path: &Path) -> Result<Mesh> {
    let mut positions: Vec<Vec3> = Vec::new();
    let mut normals: Vec<Vec3> = Vec::new();
    let mut triangles: Vec<[u32; 3]> = Vec::new();
    let mut corner_normals: Vec<[u32; 3]> = Vec::new();
    // The largest positive index of each list and where it was written.
    let mut largest_vertex: Option<(u64, u32, u32)> = None;
    let mut largest_normal: Option<(u64, u32, u32)> = None;
    let err = |line: usize, column: usize, message: String| Error::Parse {
        location: Location {
            file: path.to_path_buf(),
            line: line as u32,
            column: column as u32,
        },
        message,
    };
    let mut face: Vec<u32> = Vec::with_capacity(8);
    let mut face_normals: Vec<u32> = Vec::with_capacity(8);
    for (line_no, raw) in text.lines().enumerate() {
        let line_no = line_no + 1;
        let line = raw.split('#').next().unwrap_or("");
        let mut words = words_with_columns(line);
        let Some((keyword, kcol)) = words.next() else {
            continue;
        };
        let end = line.trim_end().len() + 1;
        match keyword {
            "v" => {
                let p = three_numbers(&mut words, "v", end).map_err(|(col, m)| err(line_no, col, m))?;
                positions.push(p);
            }
            "vn" => {
                let n = three_numbers(&mut words, "vn", end).map_err(|(col, m)| err(line_no, col, m))?;
                normals.push(n);
            }
            "f" | "fo" => {
                face.clear();
                face_normals.clear();
                let mut every_corner_has_a_normal = true;
                for (w, col) in words {
                    let mut parts = w.split('/');
                    let vertex = parts.next().unwrap_or("");
                    let at = (line_no, col);
                    let v = resolve_index(vertex, positions.len(), "vertex", &mut largest_vertex, at)
                        .map_err(|m| err(line_no, col, m))?;
                    face.push(v);
                    match parts.nth(1).filter(|n| !n.is_empty()) {
                        Some(n) => {
                            let n = resolve_index(n, normals.len(), "normal", &mut largest_normal, at)
                                .map_err(|m| err(line_no, col, m))?;
                            face_normals.push(n);
                        }
                        None => every_corner_has_a_normal = false,
                    }
                }
                if face.len() < 3 {
                    return Err(err(
                        line_no,
                        kcol,
                        format!("expected a face of at least 3 vertices, found {}", face.len()),
                    ));
                }
                if every_corner_has_a_normal && corner_normals.len() < triangles.len() {
                    // The first face with normals: the faces before it have none.
                    corner_normals.resize(triangles.len(), NO_NORMALS);
                }
                for k in 1..face.len() - 1 {
                    triangles.push([face[0], face[k], face[k + 1]]);
                    if every_corner_has_a_normal {
                        corner_normals.push([face_normals[0], face_normals[k], face_normals[k + 1]]);
                    } else if !corner_normals.is_empty() {
                        corner_normals.push(NO_NORMALS);
                    }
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
    for (largest, count, what, plural) in [
        (largest_vertex, positions.len(), "vertex", "vertices"),
        (largest_normal, normals.len(), "normal", "normals"),
    ] {
        if let Some((i, line, column)) = largest
            && i >= count as u64
        {
            return Err(Error::Parse {
                location: Location {
                    file: path.to_path_buf(),
                    line,
                    column,
                },
                message: format!("{what} index {} is out of range: the file has {count} {plural}", i + 1),
            });
        }
    }
    Ok(Mesh {
        path: path.to_path_buf(),
        positions,
        triangles,
        normals,
        corner_normals,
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
        assert_eq!(m.normals, vec![Vec3::Z]);
        assert_eq!(m.corner_normals, vec![[0; 3]; 3]);
    }

    #[test]
    fn faces_without_normals_among_faces_with_them_stay_flat() {
        let m = parse("v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nvn 0 1 0\nf 1 2 3\nf 1//2 2//1 3//-1\nf 1/1 2/1 3/1\n")
            .unwrap();
        assert_eq!(m.corner_normals, vec![NO_NORMALS, [1, 0, 1], NO_NORMALS]);
        let flat = parse("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
        assert!(flat.corner_normals.is_empty());
        let e = parse("v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//4\n")
            .unwrap_err()
            .to_string();
        assert_eq!(e, "t.obj:5:13: normal index 4 is out of range: the file has 1 normals");
        let e = parse("vn 0 0\n").unwrap_err().to_string();
        assert_eq!(e, "t.obj:1:7: expected 3 coordinates after `vn`, found 2");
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
