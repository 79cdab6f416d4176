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
//!
//! Big meshes are most of the time a user waits before the first pixel, so
//! the reader works on bytes, parses numbers without allocating, and splits
//! a large file at line boundaries over the worker threads; the pieces are
//! joined in file order, so the mesh and the first error are the same as a
//! single pass would give.

use super::desc::{Mesh, NO_NORMALS};
use crate::error::{Error, Location, Result};
use glam::Vec3;
use rayon::prelude::*;
use std::path::Path;

/// A file is split into pieces of at least this many bytes: below it the
/// threads cost more than they save.
const PIECE_BYTES: usize = 4 << 20;

pub fn read_obj_file(path: &Path) -> Result<Mesh> {
    let bytes = super::file::FileBytes::open(path)?;
    // Several pieces a thread, so that a thread held up by the rest of the
    // system leaves its share to the others; one thread reads it whole.
    let threads = rayon::current_num_threads();
    let pieces = if threads == 1 {
        1
    } else {
        (4 * threads).min(bytes.len() / PIECE_BYTES).max(1)
    };
    let parsed = parse_text(&bytes, path, pieces)?;
    // The text is no longer needed: free it before the pieces are joined,
    // so the peak is the file plus the mesh, not the file plus two meshes.
    drop(bytes);
    join(parsed, path)
}

pub fn parse_obj(text: &str, path: &Path) -> Result<Mesh> {
    parse_obj_in_pieces(text, path, 1)
}

/// The same mesh (or the same first error) as [`parse_obj`], read as up to
/// `pieces` pieces split at line boundaries and parsed in parallel.
pub fn parse_obj_in_pieces(text: &str, path: &Path, pieces: usize) -> Result<Mesh> {
    join(parse_text(text.as_bytes(), path, pieces)?, path)
}

/// The pieces parsed, once each is known to be text (else the error says
/// where the first byte that is not text is).
fn parse_text(bytes: &[u8], path: &Path, pieces: usize) -> Result<Vec<Piece>> {
    let parsed = parse_pieces(bytes, pieces);
    if parsed.iter().any(|p| !p.text) {
        super::lexer::text_of(bytes, path)?;
    }
    Ok(parsed)
}

fn parse_pieces(bytes: &[u8], pieces: usize) -> Vec<Piece> {
    let mut bounds = vec![0];
    for k in 1..pieces.max(1) {
        let from = (bytes.len() * k / pieces).max(*bounds.last().unwrap());
        let cut = bytes[from..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(bytes.len(), |i| from + i + 1);
        if cut < bytes.len() && cut > *bounds.last().unwrap() {
            bounds.push(cut);
        }
    }
    bounds.push(bytes.len());
    if bounds.len() == 2 {
        return vec![Piece::parse(bytes, true, true)];
    }
    bounds
        .par_windows(2)
        .enumerate()
        .map(|(k, w)| Piece::parse(&bytes[w[0]..w[1]], k == 0, true))
        .collect()
}

/// Statements that carry nothing a ray tracer uses.
const IGNORED: &[&[u8]] = &[
    b"vt",
    b"vp",
    b"o",
    b"g",
    b"s",
    b"mtllib",
    b"usemtl",
    b"l",
    b"p",
    b"cstype",
    b"deg",
    b"bmat",
    b"step",
    b"curv",
    b"curv2",
    b"surf",
    b"parm",
    b"trim",
    b"hole",
    b"scrv",
    b"sp",
    b"end",
    b"con",
    b"mg",
    b"bevel",
    b"c_interp",
    b"d_interp",
    b"lod",
    b"shadow_obj",
    b"trace_obj",
    b"ctech",
    b"stech",
    b"maplib",
    b"usemap",
];

/// In a piece after the first, a negative index is stored relative to the
/// vertices (or normals) before the piece, which are counted only once all
/// pieces are read: the top bit marks it, the rest is the offset plus
/// [`BIAS`]. Indices written as positive numbers stay below the top bit.
const RELATIVE: u32 = 1 << 31;
const BIAS: i64 = 1 << 30;
/// Positive indices from 1 to this are accepted.
const LARGEST_INDEX: i64 = (1 << 31) - 1;

#[derive(Clone, Copy, PartialEq, Eq)]
enum List {
    Vertex,
    Normal,
}

impl List {
    fn name(self) -> &'static str {
        match self {
            List::Vertex => "vertex",
            List::Normal => "normal",
        }
    }
}

/// A negative index that reaches before the start of its piece: whether it
/// lands inside the file is known only when the pieces are joined.
struct Reach {
    list: List,
    /// The index as written (negative).
    index: i64,
    /// Items of the list defined in the piece before it.
    local: u64,
    line: u32,
    column: u32,
}

/// The largest positive index of a list and where it was written (pieces
/// count lines from 1).
type Largest = Option<(u64, u32, u32)>;

/// One piece of the file, parsed; lines are counted from the piece's start.
#[derive(Default)]
struct Piece {
    positions: Vec<Vec3>,
    normals: Vec<Vec3>,
    triangles: Vec<[u32; 3]>,
    /// Empty while every triangle so far is flat; else one per triangle.
    corner_normals: Vec<[u32; 3]>,
    /// Line feeds in the piece.
    lines: u32,
    /// Whether any index is stored [`RELATIVE`].
    relative: bool,
    reaches: Vec<Reach>,
    largest_vertex: Largest,
    largest_normal: Largest,
    /// The first error: line, column, message. Parsing ends there.
    error: Option<(u32, u32, String)>,
    /// Whether the piece is text: UTF-8 without NUL bytes.
    text: bool,
}

impl Piece {
    /// The piece's lines read in order; with `plain_lines`, lines in the
    /// commonest forms take [`Piece::plain_line`] (the tests read files
    /// both ways and compare).
    fn parse(bytes: &[u8], first: bool, plain_lines: bool) -> Piece {
        let mut piece = Piece {
            text: std::str::from_utf8(bytes).is_ok() && !bytes.contains(&0),
            ..Piece::default()
        };
        if !piece.text {
            return piece;
        }
        let mut face = Vec::with_capacity(8);
        let mut face_normals = Vec::with_capacity(8);
        let mut words = Words {
            bytes,
            at: 0,
            line_start: 0,
        };
        let mut line_no = 1u32;
        loop {
            if plain_lines && let Some(next) = piece.plain_line(bytes, words.at, line_no) {
                words.at = next;
                words.line_start = next;
                line_no += 1;
                continue;
            }
            if let Err((column, message)) = piece.statement(&mut words, line_no, first, &mut face, &mut face_normals) {
                piece.error = Some((line_no, column as u32, message));
                break;
            }
            // Past what the statement left (a comment, words it ignores).
            match bytes[words.at..].iter().position(|&b| b == b'\n') {
                Some(i) => {
                    words.at += i + 1;
                    words.line_start = words.at;
                    line_no += 1;
                }
                None => break,
            }
        }
        piece.lines = line_no - 1;
        piece
    }

    /// The line at `at` when it is in one of the two forms nearly every line
    /// of a big mesh takes, read in one pass: `v x y z` of plain decimals,
    /// or `f a b c` (or a quad) of plain positive indices, ended by a line
    /// feed with nothing else on the line. Returns where the next line
    /// starts; `None` leaves the line, unread, to [`Piece::statement`].
    #[inline(always)]
    fn plain_line(&mut self, b: &[u8], at: usize, line_no: u32) -> Option<usize> {
        let ends_word = |i: usize| b.get(i).is_some_and(|&c| is_space(c) || c == b'\n');
        match b.get(at..at + 2)? {
            b"v " => {
                let mut i = at + 2;
                let mut xyz = [0f32; 3];
                for c in &mut xyz {
                    i = skip_spaces(b, i);
                    let (v, len) = fast_f32(&b[i..])?;
                    i += len;
                    if !ends_word(i) || !v.is_finite() {
                        return None;
                    }
                    *c = v;
                }
                i = skip_spaces(b, i);
                if b.get(i) != Some(&b'\n') {
                    return None;
                }
                self.positions.push(Vec3::from_array(xyz));
                Some(i + 1)
            }
            b"f " if self.corner_normals.is_empty() => {
                let mut i = at + 2;
                let mut corners = [(0u32, 0usize); 4];
                let mut n = 0;
                loop {
                    i = skip_spaces(b, i);
                    match b.get(i) {
                        Some(b'\n') => break,
                        None => return None,
                        Some(_) if n == corners.len() => return None,
                        Some(_) => {}
                    }
                    let column = i - at + 1;
                    let vertex = index_digits(b, &mut i).filter(|&v| v > 0)?;
                    if !ends_word(i) {
                        return None;
                    }
                    corners[n] = (vertex, column);
                    n += 1;
                }
                if n < 3 {
                    return None;
                }
                let mut face = [0u32; 4];
                for (f, &(vertex, column)) in face.iter_mut().zip(&corners[..n]) {
                    *f = self.positive_index(vertex as i64, List::Vertex, (line_no, column));
                }
                self.triangles.push([face[0], face[1], face[2]]);
                if n == 4 {
                    self.triangles.push([face[0], face[2], face[3]]);
                }
                Some(i + 1)
            }
            _ => None,
        }
    }

    /// The statement on the line `words` is at.
    fn statement(
        &mut self,
        words: &mut Words,
        line_no: u32,
        first: bool,
        face: &mut Vec<u32>,
        face_normals: &mut Vec<u32>,
    ) -> std::result::Result<(), (usize, String)> {
        let Some((keyword, kcol)) = words.next() else {
            return Ok(());
        };
        match keyword {
            b"v" => self.positions.push(three_numbers(words, "v")?),
            b"vn" => self.normals.push(three_numbers(words, "vn")?),
            b"f" | b"fo" => {
                face.clear();
                face_normals.clear();
                let mut every_corner_has_a_normal = true;
                loop {
                    if let Some((vertex, normal, col)) = words.fast_corner() {
                        face.push(self.positive_index(vertex as i64, List::Vertex, (line_no, col)));
                        match normal {
                            Some(n) => face_normals.push(self.positive_index(n as i64, List::Normal, (line_no, col))),
                            None => every_corner_has_a_normal = false,
                        }
                        continue;
                    }
                    let Some((word, col)) = words.next() else {
                        break;
                    };
                    let (vertex, normal) = corner(word);
                    let v = self.index(vertex, List::Vertex, first, (line_no, col))?;
                    face.push(v);
                    match normal {
                        Some(n) => face_normals.push(self.index(n, List::Normal, first, (line_no, col))?),
                        None => every_corner_has_a_normal = false,
                    }
                }
                if face.len() < 3 {
                    return Err((
                        kcol,
                        format!("expected a face of at least 3 vertices, found {}", face.len()),
                    ));
                }
                if every_corner_has_a_normal && self.corner_normals.len() < self.triangles.len() {
                    // The first face with normals: the faces before it have none.
                    self.corner_normals.resize(self.triangles.len(), NO_NORMALS);
                }
                for k in 1..face.len() - 1 {
                    self.triangles.push([face[0], face[k], face[k + 1]]);
                    if every_corner_has_a_normal {
                        self.corner_normals
                            .push([face_normals[0], face_normals[k], face_normals[k + 1]]);
                    } else if !self.corner_normals.is_empty() {
                        self.corner_normals.push(NO_NORMALS);
                    }
                }
            }
            other if IGNORED.contains(&other) => {}
            other => {
                return Err((
                    kcol,
                    format!(
                        "expected an OBJ statement (v, f, vn, vt, o, g, s, usemtl, mtllib, ...), found `{}`",
                        String::from_utf8_lossy(other)
                    ),
                ));
            }
        }
        Ok(())
    }

    /// A positive index (checked once the whole file is read, as exporters
    /// may write faces before the vertices they use) or a negative one,
    /// counted back from the items defined so far.
    fn index(
        &mut self,
        word: &[u8],
        list: List,
        first: bool,
        (line, column): (u32, usize),
    ) -> std::result::Result<u32, (usize, String)> {
        let what = list.name();
        let Some(index) = parse_integer(word) else {
            return Err((
                column,
                format!("expected a {what} index, found `{}`", String::from_utf8_lossy(word)),
            ));
        };
        let count = match list {
            List::Vertex => self.positions.len() as u64,
            List::Normal => self.normals.len() as u64,
        };
        if index > 0 {
            if index > LARGEST_INDEX {
                return Err((column, format!("{what} index {index} is too large")));
            }
            return Ok(self.positive_index(index, list, (line, column)));
        }
        if index == 0 {
            return Err((column, format!("{what} index 0 is invalid: OBJ indices start at 1")));
        }
        let back = index.unsigned_abs();
        if back <= count {
            let i = count - back;
            return Ok(if first {
                i as u32
            } else {
                self.relative_to_piece(i as i64)
            });
        }
        if first {
            return Err((
                column,
                format!("{what} index {index} reaches before the first {what} ({count} defined so far)"),
            ));
        }
        self.reaches.push(Reach {
            list,
            index,
            local: count,
            line,
            column: column as u32,
        });
        // Past the encoding's reach (2^30 items back) the index is taken
        // as out of range at the join: no file split into pieces holds
        // that many vertices before one piece.
        Ok(self.relative_to_piece((count as i64 - back as i64).max(-BIAS)))
    }

    /// An index from 1 to [`LARGEST_INDEX`], from 0 on, noting the largest.
    fn positive_index(&mut self, index: i64, list: List, (line, column): (u32, usize)) -> u32 {
        let largest = match list {
            List::Vertex => &mut self.largest_vertex,
            List::Normal => &mut self.largest_normal,
        };
        let i = index as u64 - 1;
        if largest.is_none_or(|(m, _, _)| i > m) {
            *largest = Some((i, line, column as u32));
        }
        i as u32
    }

    fn relative_to_piece(&mut self, offset: i64) -> u32 {
        self.relative = true;
        RELATIVE | (offset + BIAS) as u32
    }
}

/// The pieces as one mesh, or the error a single pass would have met first.
fn join(pieces: Vec<Piece>, path: &Path) -> Result<Mesh> {
    let located = |line: u32, column: u32, message: String| Error::Parse {
        location: Location {
            file: path.to_path_buf(),
            line,
            column,
        },
        message,
    };
    let (mut line_base, mut vertex_base, mut normal_base) = (0u32, 0u64, 0u64);
    let mut largest_vertex: Largest = None;
    let mut largest_normal: Largest = None;
    for piece in &pieces {
        let reach = piece.reaches.iter().find(|r| {
            let base = if r.list == List::Vertex {
                vertex_base
            } else {
                normal_base
            };
            let back = r.index.unsigned_abs();
            back > base + r.local || back > BIAS as u64 + r.local
        });
        let reach = reach.map(|r| {
            let what = r.list.name();
            let base = if r.list == List::Vertex {
                vertex_base
            } else {
                normal_base
            };
            let count = base + r.local;
            let message = format!(
                "{what} index {} reaches before the first {what} ({count} defined so far)",
                r.index
            );
            (r.line, r.column, message)
        });
        // Parsing a piece ends at its error, so every reach it recorded was
        // read before the error; one that fails is where a single pass
        // would have stopped.
        let first_error = reach.or_else(|| piece.error.clone());
        if let Some((line, column, message)) = first_error {
            return Err(located(line_base + line, column, message));
        }
        for (into, from) in [
            (&mut largest_vertex, piece.largest_vertex),
            (&mut largest_normal, piece.largest_normal),
        ] {
            if let Some((i, line, column)) = from
                && into.is_none_or(|(m, _, _)| i > m)
            {
                *into = Some((i, line_base + line, column));
            }
        }
        line_base += piece.lines;
        vertex_base += piece.positions.len() as u64;
        normal_base += piece.normals.len() as u64;
    }
    for (largest, count, what, plural) in [
        (largest_vertex, vertex_base, "vertex", "vertices"),
        (largest_normal, normal_base, "normal", "normals"),
    ] {
        if let Some((i, line, column)) = largest
            && i >= count
        {
            return Err(located(
                line,
                column,
                format!("{what} index {} is out of range: the file has {count} {plural}", i + 1),
            ));
        }
    }
    if vertex_base > LARGEST_INDEX as u64 || normal_base > LARGEST_INDEX as u64 {
        return Err(located(
            line_base,
            1,
            format!("expected at most {LARGEST_INDEX} vertices and normals"),
        ));
    }
    Ok(concatenate(pieces, path))
}

fn concatenate(mut pieces: Vec<Piece>, path: &Path) -> Mesh {
    if pieces.len() == 1 {
        let p = pieces.pop().unwrap();
        return Mesh {
            path: path.to_path_buf(),
            positions: p.positions,
            triangles: p.triangles,
            normals: p.normals,
            corner_normals: p.corner_normals,
        };
    }
    let total = |f: fn(&Piece) -> usize| pieces.iter().map(f).sum::<usize>();
    let smooth = pieces.iter().any(|p| !p.corner_normals.is_empty());
    let (positions, triangles, normals) = (
        total(|p| p.positions.len()),
        total(|p| p.triangles.len()),
        total(|p| p.normals.len()),
    );
    // The first piece's lists grow in place into the mesh's (a large block
    // grows by remapping its pages); only the later pieces are copied.
    let mut rest = pieces.split_off(1);
    let first = pieces.pop().unwrap();
    let mut mesh = Mesh {
        path: path.to_path_buf(),
        positions: first.positions,
        triangles: first.triangles,
        normals: first.normals,
        corner_normals: first.corner_normals,
    };
    mesh.positions.reserve_exact(positions - mesh.positions.len());
    mesh.triangles.reserve_exact(triangles - mesh.triangles.len());
    mesh.normals.reserve_exact(normals - mesh.normals.len());
    if smooth {
        mesh.corner_normals.reserve_exact(triangles - mesh.corner_normals.len());
        mesh.corner_normals.resize(mesh.triangles.len(), NO_NORMALS);
    }
    for p in rest.drain(..) {
        let vertex_base = mesh.positions.len() as i64;
        let normal_base = mesh.normals.len() as i64;
        let resolve = |i: u32, base: i64| {
            if i & RELATIVE != 0 && i != u32::MAX {
                (base + (i & !RELATIVE) as i64 - BIAS) as u32
            } else {
                i
            }
        };
        if p.relative {
            mesh.triangles
                .extend(p.triangles.iter().map(|t| t.map(|i| resolve(i, vertex_base))));
        } else {
            mesh.triangles.extend_from_slice(&p.triangles);
        }
        if smooth {
            if p.corner_normals.is_empty() {
                mesh.corner_normals.resize(mesh.triangles.len(), NO_NORMALS);
            } else if p.relative {
                let normals = p.corner_normals.iter().map(|t| t.map(|i| resolve(i, normal_base)));
                mesh.corner_normals.extend(normals);
            } else {
                mesh.corner_normals.extend_from_slice(&p.corner_normals);
            }
        }
        mesh.positions.extend_from_slice(&p.positions);
        mesh.normals.extend_from_slice(&p.normals);
    }
    mesh
}

const fn is_space(b: u8) -> bool {
    matches!(b, b' ' | b'\t' | b'\r' | 0x0b | 0x0c)
}

/// Where the run of spaces (not line feeds) from `i` ends.
fn skip_spaces(b: &[u8], mut i: usize) -> usize {
    while i < b.len() && is_space(b[i]) {
        i += 1;
    }
    i
}

/// A face corner's vertex index and its normal index, if it names one:
/// `v`, `v/t`, `v//n`, `v/t/n`.
fn corner(word: &[u8]) -> (&[u8], Option<&[u8]>) {
    let Some(slash) = word.iter().position(|&b| b == b'/') else {
        return (word, None);
    };
    let after_texture = &word[slash + 1..];
    let normal = after_texture.iter().position(|&b| b == b'/').map(|s| {
        let n = &after_texture[s + 1..];
        &n[..n.iter().position(|&b| b == b'/').unwrap_or(n.len())]
    });
    (&word[..slash], normal.filter(|n| !n.is_empty()))
}

/// Bytes that end a word: whitespace, a line feed, and `#`, which starts a
/// comment running to the end of the line.
const ENDS_WORD: [bool; 256] = {
    let mut ends = [false; 256];
    let mut i = 0;
    while i < 256 {
        ends[i] = is_space(i as u8) || i as u8 == b'\n' || i as u8 == b'#';
        i += 1;
    }
    ends
};

/// The words of one line of a piece, read in place, with their 1-based
/// byte columns.
struct Words<'a> {
    bytes: &'a [u8],
    at: usize,
    line_start: usize,
}

impl<'a> Words<'a> {
    fn next(&mut self) -> Option<(&'a [u8], usize)> {
        let b = self.bytes;
        let mut i = skip_spaces(b, self.at);
        if i == b.len() || ENDS_WORD[b[i] as usize] {
            self.at = i;
            return None;
        }
        let start = i;
        while i < b.len() && !ENDS_WORD[b[i] as usize] {
            i += 1;
        }
        self.at = i;
        Some((&b[start..i], start - self.line_start + 1))
    }

    /// The next word if it is a plain decimal that [`fast_f32`] reads and
    /// it finds finite, read without finding the word's end first.
    fn fast_number(&mut self) -> Option<f32> {
        let b = self.bytes;
        let i = skip_spaces(b, self.at);
        let (v, end) = fast_f32(&b[i..])?;
        let end = i + end;
        if end < b.len() && !ENDS_WORD[b[end] as usize] {
            return None;
        }
        self.at = end;
        v.is_finite().then_some(v)
    }

    /// The next word if it is a face corner of plain positive indices
    /// (`v`, `v/t`, `v//n`, `v/t/n`): the vertex and normal indices as
    /// written, and the word's column.
    fn fast_corner(&mut self) -> Option<(u32, Option<u32>, usize)> {
        let b = self.bytes;
        let mut i = skip_spaces(b, self.at);
        let start = i;
        let vertex = index_digits(b, &mut i).filter(|&v| v > 0)?;
        let mut normal = None;
        if b.get(i) == Some(&b'/') {
            i += 1;
            index_digits(b, &mut i);
            if b.get(i) == Some(&b'/') {
                i += 1;
                normal = Some(index_digits(b, &mut i).filter(|&n| n > 0)?);
            }
        }
        if i < b.len() && !ENDS_WORD[b[i] as usize] {
            return None;
        }
        self.at = i;
        Some((vertex, normal, start - self.line_start + 1))
    }

    /// The column just after the line's last word (before any comment).
    fn end_column(&self) -> usize {
        let line = &self.bytes[self.line_start..];
        let line = &line[..line.iter().position(|&b| b == b'\n' || b == b'#').unwrap_or(line.len())];
        line.iter().rposition(|&b| !is_space(b)).map_or(0, |i| i + 1) + 1
    }
}

/// Three finite numbers after a keyword.
fn three_numbers(words: &mut Words, keyword: &str) -> std::result::Result<Vec3, (usize, String)> {
    let mut xyz = [0f32; 3];
    for (i, c) in xyz.iter_mut().enumerate() {
        if let Some(v) = words.fast_number() {
            *c = v;
            continue;
        }
        let Some((w, col)) = words.next() else {
            return Err((
                words.end_column(),
                format!("expected 3 coordinates after `{keyword}`, found {i}"),
            ));
        };
        *c = match parse_f32(w) {
            Some(v) if v.is_finite() => v,
            _ => {
                return Err((
                    col,
                    format!("expected a finite number, found `{}`", String::from_utf8_lossy(w)),
                ));
            }
        };
    }
    Ok(Vec3::from_array(xyz))
}

/// An integer as `str::parse::<i64>` reads it.
fn parse_integer(word: &[u8]) -> Option<i64> {
    let (negative, digits) = match word.first() {
        Some(b'-') => (true, &word[1..]),
        Some(b'+') => (false, &word[1..]),
        _ => (false, word),
    };
    if digits.is_empty() || digits.len() > 18 {
        // Empty, or long enough to overflow: let the standard parser decide.
        return std::str::from_utf8(word).ok()?.parse().ok();
    }
    let mut value = 0i64;
    for &d in digits {
        if !d.is_ascii_digit() {
            return None;
        }
        value = value * 10 + (d - b'0') as i64;
    }
    Some(if negative { -value } else { value })
}

/// Exact powers of ten in `f64`.
const POWERS_OF_TEN: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20,
    1e21, 1e22,
];

/// A number as `str::parse::<f32>` reads it, bit for bit. Plain decimals
/// (`-12.345`, `1e-3`) of at most 15 digits take a fast path: the digits
/// and the power of ten are exact in `f64`, so one division or product
/// rounds correctly to `f64`, and rounding that to `f32` is then the
/// correct rounding of the decimal unless it lies exactly halfway between
/// two `f32`s; that case, subnormals, and everything else (`inf`, long
/// mantissas, junk) go to the standard parser.
fn parse_f32(word: &[u8]) -> Option<f32> {
    match fast_f32(word) {
        Some((v, end)) if end == word.len() => Some(v),
        _ => std::str::from_utf8(word).ok()?.parse().ok(),
    }
}

/// Up to nine digits at `text[*i..]`, an index from 0 to 999,999,999,
/// moving `i` past them; `None` if there are none.
#[inline(always)]
fn index_digits(text: &[u8], i: &mut usize) -> Option<u32> {
    let (mut value, n) = digit_run(text, *i);
    *i += n;
    if n == 8 {
        let (more, m) = digit_run(text, *i);
        if m > 1 {
            return None;
        }
        value = value * POWERS_OF_TEN_U64[m] + more;
        *i += m;
    }
    (n > 0).then_some(value as u32)
}

/// `10^n` for the lengths a [`digit_run`] can have.
const POWERS_OF_TEN_U64: [u64; 9] = [1, 10, 100, 1_000, 10_000, 100_000, 1_000_000, 10_000_000, 100_000_000];

/// The value and the count of the decimal digits (at most eight) that
/// start `text[i..]`. Where eight bytes remain they are classified and
/// converted as one word (as simdjson does), which costs what one digit
/// of a byte loop costs.
#[inline(always)]
fn digit_run(text: &[u8], i: usize) -> (u64, usize) {
    const HIGH: u64 = 0x8080_8080_8080_8080;
    if let Some(chunk) = text.get(i..i + 8) {
        let word = u64::from_le_bytes(chunk.try_into().unwrap());
        if word & HIGH == 0 {
            // Bytes below 0x80 do not carry into their neighbours: a byte's
            // top bit is set by adding 0x50 from `0` on, by adding 0x46 from
            // `:` on.
            let from_zero = word.wrapping_add(0x5050_5050_5050_5050);
            let past_nine = word.wrapping_add(0x4646_4646_4646_4646);
            let not_digit = (!from_zero | past_nine) & HIGH;
            let n = (not_digit.trailing_zeros() / 8) as usize;
            if n == 0 {
                return (0, 0);
            }
            // The digits moved to the top, zeros (leading zeros of the
            // number) below them; the first digit is the lowest byte.
            let digits = (word & 0x0F0F_0F0F_0F0F_0F0F) << (8 * (8 - n));
            return (eight_digits(digits), n);
        }
    }
    let mut value = 0;
    let mut n = 0;
    while n < 8
        && let Some(&c @ b'0'..=b'9') = text.get(i + n)
    {
        value = value * 10 + (c - b'0') as u64;
        n += 1;
    }
    (value, n)
}

/// Eight digit values, the most significant in the lowest byte, as one
/// number: pairs, then fours, then all eight, by shifted multiply-adds.
#[inline(always)]
fn eight_digits(word: u64) -> u64 {
    let pairs = (word.wrapping_mul(10) + (word >> 8)) & 0x00FF_00FF_00FF_00FF;
    let fours = (pairs.wrapping_mul(100) + (pairs >> 16)) & 0x0000_FFFF_0000_FFFF;
    (fours.wrapping_mul(10_000) + (fours >> 32)) & 0xFFFF_FFFF
}

/// All the digits that start `text[*i..]` appended to `value` (exact while
/// the total stays at 19 digits or fewer), moving `i` past them; with how
/// many there were.
#[inline(always)]
fn digit_string(text: &[u8], i: &mut usize, mut value: u64) -> (u64, usize) {
    let mut count = 0;
    loop {
        let (run, n) = digit_run(text, *i);
        value = value.wrapping_mul(POWERS_OF_TEN_U64[n]).wrapping_add(run);
        count += n;
        *i += n;
        if n < 8 {
            return (value, count);
        }
    }
}

/// The number at the start of `text` and the length it takes, when it is a
/// plain decimal (see [`parse_f32`]).
#[inline(always)]
fn fast_f32(text: &[u8]) -> Option<(f32, usize)> {
    let negative = text.first() == Some(&b'-');
    let mut i = (negative || text.first() == Some(&b'+')) as usize;
    let (mut mantissa, mut digits) = digit_string(text, &mut i, 0);
    let mut exponent = 0;
    if text.get(i) == Some(&b'.') {
        i += 1;
        let (m, fraction) = digit_string(text, &mut i, mantissa);
        mantissa = m;
        digits += fraction;
        exponent = -(fraction as i32);
    }
    if digits == 0 || digits > 15 {
        return None;
    }
    if let Some(b'e' | b'E') = text.get(i) {
        i += 1;
        let sign = match text.get(i) {
            Some(b'-') => -1,
            Some(b'+') => 1,
            _ => 0,
        };
        i += (sign != 0) as usize;
        let from = i;
        let mut e = 0i32;
        while let Some(&c @ b'0'..=b'9') = text.get(i)
            && i - from < 3
        {
            e = e * 10 + (c - b'0') as i32;
            i += 1;
        }
        if i == from || text.get(i).is_some_and(u8::is_ascii_digit) {
            return None;
        }
        exponent += if sign < 0 { -e } else { e };
    }
    if exponent.unsigned_abs() as usize >= POWERS_OF_TEN.len() {
        return None;
    }
    let power = POWERS_OF_TEN[exponent.unsigned_abs() as usize];
    // At most 15 digits: below 2^50, so the signed conversion (one
    // instruction, where the unsigned one takes several) is exact.
    let mantissa = mantissa as i64 as f64;
    let x = if exponent < 0 {
        mantissa / power
    } else {
        mantissa * power
    };
    // f32 keeps 24 of f64's 53 significant bits: exactly halfway between two
    // f32s, the 29 bits below them read 1000...0.
    let halfway = x.to_bits() & ((1 << 29) - 1) == 1 << 28;
    if halfway || (x != 0.0 && !(f32::MIN_POSITIVE as f64..=f32::MAX as f64).contains(&x)) {
        return None;
    }
    let v = x as f32;
    Some((if negative { -v } else { v }, i))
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

    use proptest::prelude::*;

    /// Decimals in the forms exporters write and the forms they rarely do.
    fn decimal() -> impl Strategy<Value = String> {
        prop_oneof![
            any::<f32>().prop_map(|v| format!("{v}")),
            any::<f32>().prop_map(|v| format!("{v:.6}")),
            any::<f32>().prop_map(|v| format!("{v:e}")),
            (any::<f32>(), 0usize..12).prop_map(|(v, p)| format!("{v:.p$}")),
            "[+-]?[0-9]{0,18}(\\.[0-9]{0,18})?([eE][+-]?[0-9]{1,4})?",
            "[+-]?[0-9.eE+-]{1,8}",
        ]
    }

    /// A line of an OBJ file, valid or not, using negative indices often.
    fn obj_line() -> impl Strategy<Value = String> {
        prop_oneof![
            4 => (-2.0f32..2.0, -2.0f32..2.0, -2.0f32..2.0).prop_map(|(x, y, z)| format!("v {x} {y} {z}")),
            2 => (-1.0f32..1.0, -1.0f32..1.0).prop_map(|(x, y)| format!("vn {x} {y} 1")),
            4 => prop::collection::vec((-6i32..8, prop::option::of(-3i32..4)), 1..6).prop_map(|corners| {
                let words: Vec<String> = corners
                    .iter()
                    .map(|(v, n)| match n {
                        Some(n) => format!("{v}//{n}"),
                        None => format!("{v}"),
                    })
                    .collect();
                format!("f {}", words.join(" "))
            }),
            1 => Just("# a comment".to_string()),
            1 => Just("vt 0 1".to_string()),
            1 => Just(String::new()),
            1 => Just("v 1 2 oops".to_string()),
        ]
    }

    /// Lines in or near the forms [`Piece::plain_line`] reads: odd spacing,
    /// comments, carriage returns, too few or too many words, numbers and
    /// indices it must leave to the general path.
    fn near_plain_line() -> impl Strategy<Value = String> {
        let odd = |words: &'static [&'static str]| prop::sample::select(words).prop_map(str::to_string);
        let number = prop_oneof![
            4 => (-2.0f32..2.0).prop_map(|v| format!("{v:.6}")),
            2 => odd(&["1e5", "1.0.0", "inf", "1.0-2", "-", "123456789012345678"]),
        ];
        let index = prop_oneof![
            2 => (1u32..9).prop_map(|i| i.to_string()),
            1 => odd(&["0", "-1", "999999999", "1000000000", "12345678901", "2/1", "2//1", "3x"]),
        ];
        let gap = prop_oneof![4 => Just(" "), 1 => Just("  "), 1 => Just("\t"), 1 => Just(" \x0b")];
        let end = prop_oneof![6 => Just(""), 1 => Just("\r"), 1 => Just(" "), 1 => Just(" # c"), 1 => Just("#c")];
        let words = prop_oneof![
            (Just("v"), prop::collection::vec(number, 2..5)),
            (Just("f"), prop::collection::vec(index, 1..7)),
        ];
        (words, prop::collection::vec(gap, 7), end).prop_map(|((keyword, words), gaps, end)| {
            let mut line = keyword.to_string();
            for (word, gap) in words.iter().zip(&gaps) {
                line += gap;
                line += word;
            }
            line + end
        })
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 4000, ..ProptestConfig::default() })]

        #[test]
        fn plain_lines_read_as_the_general_path_reads_them(
            lines in prop::collection::vec(prop_oneof![near_plain_line(), obj_line()], 0..40),
            feed in any::<bool>(),
        ) {
            let text = lines.join("\n") + if feed { "\n" } else { "" };
            let path = Path::new("t.obj");
            let general = join(vec![Piece::parse(text.as_bytes(), true, false)], path).map_err(|e| e.to_string());
            prop_assert_eq!(parse(&text).map_err(|e| e.to_string()), general);
        }

        #[test]
        fn numbers_read_as_the_standard_parser_reads_them(word in decimal()) {
            let ours = parse_f32(word.as_bytes()).map(f32::to_bits);
            let std = word.parse::<f32>().ok().map(f32::to_bits);
            prop_assert_eq!(ours, std, "{}", word);
        }

        #[test]
        fn pieces_join_into_what_one_pass_reads(lines in prop::collection::vec(obj_line(), 0..60), pieces in 2usize..7) {
            let text = lines.join("\n");
            let whole = parse(&text).map_err(|e| e.to_string());
            let joined = parse_obj_in_pieces(&text, Path::new("t.obj"), pieces).map_err(|e| e.to_string());
            prop_assert_eq!(whole, joined);
        }
    }

    #[test]
    fn halfway_numbers_round_to_even() {
        // 16777217 lies halfway between the f32s 16777216 and 16777218.
        for word in ["16777217", "16777217.0", "1.6777217e7", "-16777219"] {
            assert_eq!(parse_f32(word.as_bytes()), word.parse::<f32>().ok(), "{word}");
        }
    }

    /// `text` fails with `expected` read whole and read in 2 to 4 pieces.
    fn same_error_whole_and_split(text: &str, expected: &str) {
        assert_eq!(parse(text).unwrap_err().to_string(), expected);
        for pieces in 2..5 {
            let split = parse_obj_in_pieces(text, Path::new("t.obj"), pieces)
                .unwrap_err()
                .to_string();
            assert_eq!(split, expected, "{pieces} pieces");
        }
    }

    #[test]
    fn a_failing_reach_comes_before_a_later_error_on_its_line() {
        // Found by the mesh fuzz target: the face is too short, but its
        // first corner already reached before the first vertex.
        same_error_whole_and_split(
            "f 6 7 1\nf -1 -1\nv6",
            "t.obj:2:3: vertex index -1 reaches before the first vertex (0 defined so far)",
        );
    }

    #[test]
    fn a_reach_of_any_length_counts_the_vertices_of_earlier_pieces() {
        // Found by the mesh fuzz target: an index further back than the
        // relative encoding holds was reported with the piece's own count.
        same_error_whole_and_split(
            "v 0 0 0\nf 1 1 1\nf 3 6 -11111111111111111\n",
            "t.obj:3:7: vertex index -11111111111111111 reaches before the first vertex (1 defined so far)",
        );
    }

    #[test]
    fn a_split_file_locates_its_errors_in_the_whole() {
        let mut text = String::new();
        for i in 0..200 {
            text += &format!("v {i} 0 0\nv {i} 1 0\nv {i} 0 1\nf -3 -2 -1\n");
        }
        text += "f -1 -2 -900\n";
        let e = parse_obj_in_pieces(&text, Path::new("t.obj"), 5)
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "t.obj:801:9: vertex index -900 reaches before the first vertex (600 defined so far)"
        );
        let m = parse_obj_in_pieces(&text[..text.len() - 13], Path::new("t.obj"), 5).unwrap();
        assert_eq!(m.triangles[199], [597, 598, 599]);
    }
}
