//! Files and tables: CSV trajectories, atomic writes, the readable table.

use std::cell::RefCell;
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use serde_json::Value;

use sable::exercise::Trajectory;

use crate::CliError;

thread_local! {
    /// Where [`print_json`] puts a document instead of stdout, while [`capture_json`] runs a command.
    static CAPTURED: RefCell<Option<String>> = const { RefCell::new(None) };
}

/// Prints a command's JSON document on stdout (pretty, as `--json` promises), or keeps it for
/// `capture_json`'s caller when one is running the command.
pub fn print_json(doc: &Value) -> Result<(), CliError> {
    let text = serde_json::to_string_pretty(doc).map_err(|e| CliError::Output(e.to_string()))?;
    CAPTURED.with(|c| match c.borrow_mut().as_mut() {
        Some(kept) => kept.push_str(&text),
        None => println!("{text}"),
    });
    Ok(())
}

/// Runs `command` (on this thread) with [`print_json`] keeping the document instead of printing it, and
/// returns the command's result with the document (empty if it printed none).
pub(crate) fn capture_json(command: impl FnOnce() -> Result<(), CliError>) -> (Result<(), CliError>, String) {
    CAPTURED.with(|c| *c.borrow_mut() = Some(String::new()));
    let result = command();
    let text = CAPTURED.with(|c| c.borrow_mut().take()).unwrap_or_default();
    (result, text)
}

/// Creates `dir` (and its parents) if needed; refuses a path that exists and is not a directory.
pub fn ensure_dir(dir: &Path) -> Result<(), CliError> {
    if let Ok(m) = fs::metadata(dir)
        && !m.is_dir()
    {
        return Err(CliError::Output(format!(
            "cannot use {} as the output directory: it is not a directory",
            dir.display()
        )));
    }
    fs::create_dir_all(dir)
        .map_err(|e| CliError::Output(format!("cannot create output directory {}: {e}", dir.display())))
}

/// What kind of thing a path that is not a regular file is, for messages.
fn kind_of(t: fs::FileType) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    if t.is_dir() {
        "a directory"
    } else if t.is_symlink() {
        "a symbolic link"
    } else if t.is_block_device() || t.is_char_device() {
        "a device"
    } else if t.is_fifo() {
        "a named pipe"
    } else if t.is_socket() {
        "a socket"
    } else {
        "not a regular file"
    }
}

/// Refuses to write over `path` unless it is missing or a regular file: an output never replaces a
/// device, a directory, a pipe or a symbolic link (`--plot /dev/full` run as root must not replace the
/// device node).
pub fn check_replaceable(path: &Path) -> Result<(), CliError> {
    match fs::symlink_metadata(path) {
        Ok(m) if !m.file_type().is_file() => Err(CliError::Output(format!(
            "cannot write {}: it exists and is {}, not a regular file; outputs only replace regular files",
            path.display(),
            kind_of(m.file_type())
        ))),
        _ => Ok(()),
    }
}

/// A temporary path beside `path`, renamed onto it once complete. Its name ends in `.tmp`, never in the
/// final extension, so that a half-written file cannot pass for a complete one.
pub fn temp_path(path: &Path) -> PathBuf {
    let mut name = path.file_name().map(|n| n.to_os_string()).unwrap_or_default();
    name.push(".tmp");
    path.with_file_name(name)
}

/// Renames a completed temporary file onto its final path (a regular file or nothing); the temporary file
/// is removed if that fails.
pub fn commit(tmp: &Path, path: &Path) -> Result<(), CliError> {
    let done = check_replaceable(path).and_then(|_| {
        fs::rename(tmp, path).map_err(|e| CliError::Output(format!("cannot write {}: {e}", path.display())))
    });
    if done.is_err() {
        let _ = fs::remove_file(tmp);
    }
    done
}

/// Writes `bytes` to `path` atomically: a temporary file, synced, then renamed. On failure nothing is left
/// behind and `path` is unchanged.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), CliError> {
    check_replaceable(path)?;
    let tmp = temp_path(path);
    check_replaceable(&tmp)?;
    let err = |e: std::io::Error| CliError::Output(format!("cannot write {}: {e}", path.display()));
    let mut f = fs::File::create(&tmp).map_err(err)?;
    f.write_all(bytes).and_then(|_| f.sync_all()).map_err(|e| {
        let _ = fs::remove_file(&tmp);
        err(e)
    })?;
    commit(&tmp, path)
}

/// Encodes an RGB image (`width × height`, 3 bytes per pixel, rows from the top) as PNG and writes it with
/// [`write_atomic`].
pub fn write_png(path: &Path, pixels: Vec<u8>, width: u32, height: u32) -> Result<(), CliError> {
    let img = image::RgbImage::from_raw(width, height, pixels)
        .ok_or_else(|| CliError::Output(format!("cannot encode {}: wrong image size", path.display())))?;
    let mut buf = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut buf), image::ImageOutputFormat::Png)
        .map_err(|e| CliError::Output(format!("cannot encode {}: {e}", path.display())))?;
    write_atomic(path, &buf)
}

/// Writes a trajectory as CSV with a header row.
pub fn write_csv(path: &Path, traj: &Trajectory) -> Result<(), CliError> {
    let mut w = csv::Writer::from_writer(Vec::with_capacity(traj.data.len() * 12));
    let io = |e: csv::Error| CliError::Output(format!("cannot format {}: {e}", path.display()));
    w.write_record(traj.columns).map_err(io)?;
    for row in traj.rows() {
        w.write_record(row.iter().map(|x| format!("{x:e}"))).map_err(io)?;
    }
    let bytes = w.into_inner().map_err(|e| CliError::Output(e.to_string()))?;
    write_atomic(path, &bytes)
}

fn cell(v: &Value) -> String {
    match v {
        Value::Number(n) => match n.as_f64() {
            Some(x) if n.is_f64() => format!("{x:.6e}"),
            _ => n.to_string(),
        },
        Value::String(s) => s.clone(),
        Value::Null => "-".into(),
        other => other.to_string(),
    }
}

/// Prints an array of JSON objects as an aligned table, one row per object, columns from the first.
pub fn print_table(rows: &[Value]) {
    let Some(Value::Object(first)) = rows.first() else { return };
    let keys: Vec<&String> = first.keys().collect();
    let cells: Vec<Vec<String>> =
        rows.iter().map(|r| keys.iter().map(|k| r.get(k.as_str()).map_or("-".into(), cell)).collect()).collect();
    let widths: Vec<usize> = keys
        .iter()
        .enumerate()
        .map(|(i, k)| cells.iter().map(|c| c[i].len()).chain([k.len()]).max().unwrap_or(0))
        .collect();
    let line =
        |items: Vec<&str>| items.iter().zip(&widths).map(|(s, w)| format!("{s:>w$}")).collect::<Vec<_>>().join("  ");
    println!("{}", line(keys.iter().map(|k| k.as_str()).collect()));
    for c in &cells {
        println!("{}", line(c.iter().map(String::as_str).collect()));
    }
}
