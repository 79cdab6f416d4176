//! A mesh file's bytes, mapped rather than read.
//!
//! Why: reading a 158 MB OBJ into a fresh buffer makes the kernel zero
//! 158 MB of new pages and then copy the file into them, which took a
//! third of the time to read the 4M-triangle terrain. A mapping shares
//! the page cache's pages, so nothing is zeroed or copied.

use crate::error::{Error, Result};
use std::ops::Deref;
use std::path::Path;

/// The bytes of a file: a read-only mapping of a regular file, or (for
/// anything that cannot be mapped, such as a pipe or an empty file) a copy.
pub enum FileBytes {
    Mapped(memmap2::Mmap),
    Read(Vec<u8>),
}

impl FileBytes {
    pub fn open(path: &Path) -> Result<FileBytes> {
        let file = std::fs::File::open(path).map_err(|e| Error::file(path, e))?;
        let regular = file.metadata().is_ok_and(|m| m.is_file() && m.len() > 0);
        if regular {
            // SAFETY: the mapping is read-only and private to this process;
            // a file another program truncates while it is read is the one
            // case this does not cover (the read then faults), as with every
            // tool that maps its input.
            if let Ok(map) = unsafe { memmap2::MmapOptions::new().map(&file) } {
                let _ = map.advise(memmap2::Advice::Sequential);
                return Ok(FileBytes::Mapped(map));
            }
        }
        let mut bytes = Vec::new();
        std::io::Read::read_to_end(&mut &file, &mut bytes).map_err(|e| Error::file(path, e))?;
        Ok(FileBytes::Read(bytes))
    }
}

impl Deref for FileBytes {
    type Target = [u8];
    fn deref(&self) -> &[u8] {
        match self {
            FileBytes::Mapped(map) => map,
            FileBytes::Read(bytes) => bytes,
        }
    }
}
