//! Reading the files a scenario names (the scenario itself, CSV particle files, STL meshes, checkpoints):
//! only regular files, and no larger than the memory that reading them whole can take. A FIFO named as
//! a mesh blocked `sable check` for ever at its `open`; `/dev/zero` read until memory ran out.

use std::io::Read;
use std::path::Path;

/// Share of the available memory ([`crate::validate::available_memory`]) one input file may take: a
/// file is read whole, then parsed into values several times its size.
const MEMORY_SHARE: u64 = 4;

/// The bytes of the file at `path`: refused, without opening it, unless it is a regular file (after
/// symbolic links) no larger than a quarter of the available memory; the message says why and names
/// the file.
pub fn read_bytes(path: &Path) -> Result<Vec<u8>, String> {
    read(path, true)
}

/// [`read_text`] of a file that may also be a pipe (a scenario given as `/dev/stdin` or `<(...)`): read
/// up to the same limit, a directory refused.
pub fn read_text_or_pipe(path: &Path) -> Result<String, String> {
    text(path, read(path, false)?)
}

fn read(path: &Path, regular: bool) -> Result<Vec<u8>, String> {
    let meta = std::fs::metadata(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    if meta.is_dir() || (regular && !meta.is_file()) {
        let kind = if meta.is_dir() { "a directory" } else { "not a regular file (a pipe, device or socket)" };
        return Err(format!("cannot read {}: it is {kind}", path.display()));
    }
    let limit = crate::validate::available_memory().map(|m| m / MEMORY_SHARE);
    if let Some(limit) = limit
        && meta.is_file()
        && meta.len() > limit
    {
        return Err(format!(
            "cannot read {}: {} bytes is more than a quarter of the memory available ({} bytes)",
            path.display(),
            meta.len(),
            limit * MEMORY_SHARE
        ));
    }
    let file = std::fs::File::open(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    // A file that grows while it is read stops at the limit too.
    let mut bytes = Vec::with_capacity(if meta.is_file() { meta.len() as usize } else { 0 });
    file.take(limit.unwrap_or(u64::MAX).saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    if limit.is_some_and(|l| bytes.len() as u64 > l) {
        return Err(format!(
            "cannot read {}: it is larger than a quarter of the memory available ({} bytes), or grew past it while \
             being read",
            path.display(),
            limit.unwrap_or(0) * MEMORY_SHARE
        ));
    }
    Ok(bytes)
}

/// The text of the file at `path`, as [`read_bytes`], which must be UTF-8.
pub fn read_text(path: &Path) -> Result<String, String> {
    text(path, read_bytes(path)?)
}

fn text(path: &Path, bytes: Vec<u8>) -> Result<String, String> {
    String::from_utf8(bytes)
        .map_err(|e| format!("cannot read {}: not UTF-8 text (byte {})", path.display(), e.utf8_error().valid_up_to()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A FIFO and a device are refused at once (a FIFO's `open` would wait for a writer for ever; a
    /// device never ends), a directory too; a regular file is read.
    #[test]
    fn only_regular_files_are_read() {
        let dir = std::env::temp_dir().join(format!("sable-input-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let fifo = dir.join("fifo.stl");
        let _ = std::fs::remove_file(&fifo);
        let made = std::process::Command::new("mkfifo").arg(&fifo).status().map(|s| s.success());
        if made.unwrap_or(false) {
            let e = read_bytes(&fifo).unwrap_err();
            assert!(e.contains("not a regular file"), "{e}");
        }
        let e = read_bytes(Path::new("/dev/zero")).unwrap_err();
        assert!(e.contains("not a regular file"), "{e}");
        assert!(read_bytes(&dir).unwrap_err().contains("a directory"));
        let f = dir.join("ok.csv");
        std::fs::write(&f, "x,y\n").unwrap();
        assert_eq!(read_text(&f).unwrap(), "x,y\n");
        std::fs::write(&f, [0xff, 0xfe]).unwrap();
        assert!(read_text(&f).unwrap_err().contains("not UTF-8"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
