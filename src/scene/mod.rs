//! Reading scenes: the 6.837 scene format, OBJ meshes, and flattening the
//! parsed tree into world-space primitives.

pub mod desc;
pub mod file;
pub mod flatten;
pub mod lexer;
pub mod obj;
pub mod parser;
pub mod ply;

pub use desc::*;
pub use flatten::flatten;
pub use parser::{parse_scene, parse_scene_file, parse_scene_with_meshes};
