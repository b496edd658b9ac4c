//! Reading and writing data: bounded reads (only regular files, since a FIFO or a device
//! could stream forever; never more than a stated number of bytes; errors that name the
//! file), scene files ([`scene_file`]) and COCO ([`coco`]).

pub mod coco;
pub mod scene_file;

use std::fs::File;
use std::io::Read;
use std::path::Path;

use crate::error::{Error, Result};

/// The most bytes one scene's text may have: a scene file, or one line of a scene set or a
/// stream (a scene of [`crate::scene::MAX_OBJECTS`] objects is about 1 MB of JSON).
pub const MAX_SCENE_BYTES: u64 = 16 << 20;

/// Opens `path` for reading when it is a regular file; `limit` (bytes), when given, is
/// checked against its size.
pub fn open_regular(path: &Path, limit: Option<u64>) -> Result<File> {
    let cannot = |e: std::io::Error| Error::Input(format!("cannot read {}: {e}", path.display()));
    let meta = std::fs::metadata(path).map_err(cannot)?;
    if meta.is_dir() {
        return Err(Error::Input(format!(
            "{} is a folder, not a file",
            path.display()
        )));
    }
    if !meta.is_file() {
        return Err(Error::Input(format!(
            "{} is not a regular file",
            path.display()
        )));
    }
    if let Some(limit) = limit.filter(|&l| meta.len() > l) {
        return Err(Error::Input(format!(
            "{} has {} bytes; at most {limit} are read",
            path.display(),
            meta.len()
        )));
    }
    File::open(path).map_err(cannot)
}

/// The bytes of the regular file `path`, at most `limit` of them (a file that grows while it
/// is read is cut off and refused too).
pub fn read_bounded(path: &Path, limit: u64) -> Result<Vec<u8>> {
    let f = open_regular(path, Some(limit))?;
    let mut bytes = Vec::new();
    f.take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| Error::Input(format!("cannot read {}: {e}", path.display())))?;
    if bytes.len() as u64 > limit {
        return Err(Error::Input(format!(
            "{} has more than {limit} bytes; at most {limit} are read",
            path.display()
        )));
    }
    Ok(bytes)
}

/// The text of the regular file `path` (UTF-8, at most `limit` bytes).
pub fn read_text(path: &Path, limit: u64) -> Result<String> {
    String::from_utf8(read_bounded(path, limit)?).map_err(|e| {
        Error::Input(format!(
            "{} is not UTF-8 text (invalid byte at offset {})",
            path.display(),
            e.utf8_error().valid_up_to()
        ))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_and_kinds_are_checked() {
        let dir = std::env::temp_dir().join(format!("refexp-io-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("a.txt");
        std::fs::write(&f, "hello").unwrap();
        assert_eq!(read_text(&f, 5).unwrap(), "hello");
        assert!(matches!(read_text(&f, 4), Err(Error::Input(m)) if m.contains("at most 4")));
        assert!(matches!(read_text(&dir, 10), Err(Error::Input(m)) if m.contains("folder")));
        std::fs::write(&f, [0x66, 0xff, 0x67]).unwrap();
        assert!(matches!(read_text(&f, 10), Err(Error::Input(m)) if m.contains("offset 1")));
        assert!(read_text(&dir.join("missing"), 10).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
