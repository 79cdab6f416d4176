//! `gridtrace convert`: a mesh from OBJ or PLY to PLY, the format that
//! loads fastest (binary PLY is the mesh's own bytes, with nothing to
//! parse).

use crate::error::{Error, Result};
use crate::image::write_atomically;
use crate::scene::obj::read_obj_file;
use crate::scene::ply::{read_ply_file, write_ply};
use std::path::PathBuf;

pub fn run_convert(words: &[String]) -> Result<()> {
    let mut files = Vec::new();
    let mut encoding = Some(false);
    for w in words {
        match w.as_str() {
            "--ascii" | "-ascii" => encoding = None,
            "--big-endian" | "-big_endian" => encoding = Some(true),
            "--little-endian" | "-little_endian" => encoding = Some(false),
            flag if flag.starts_with('-') => {
                return Err(Error::Usage(format!(
                    "convert: unknown flag `{flag}` (--ascii, --big-endian or --little-endian)"
                )));
            }
            file => files.push(PathBuf::from(file)),
        }
    }
    let [input, output] = files.as_slice() else {
        return Err(Error::Usage(
            "convert needs a mesh to read and a .ply file to write: gridtrace convert in.obj out.ply".into(),
        ));
    };
    if output.extension().is_none_or(|e| e != "ply") {
        return Err(Error::Usage(format!(
            "convert writes PLY: {} must end in .ply",
            output.display()
        )));
    }
    crate::image::check_output_dir(output)?;
    let mesh = if input.extension().is_some_and(|e| e == "ply") {
        read_ply_file(input)?
    } else {
        read_obj_file(input)?
    };
    write_atomically(output, &write_ply(&mesh, encoding))
}
