//! Crash-safe output files: every file the shell writes appears whole or
//! not at all.
//!
//! A program killed while it writes `plan.png` with `File::create` leaves
//! half a picture under the real name, and `l4kde train` killed while it
//! rewrites `weights/dubins.l4w` would destroy the previous network. So
//! every writer of the shell goes through this module, which uses the
//! classic recipe:
//!
//! 1. write the new contents to a temporary file **in the same folder**
//!    (`.NAME.PID-N.tmp.EXT`: hidden, unique per process and call, and
//!    ending in the real extension so that encoders that pick the format
//!    by name, such as the PNG backend, still work);
//! 2. `fsync` it, so the data is on disk before the name is;
//! 3. `rename` it over the real name: on POSIX file systems a rename within
//!    one folder is atomic, so a reader (or the next run) sees either the
//!    old file or the new one, never a mixture;
//! 4. `fsync` the folder, so the rename itself survives a power cut.
//!
//! When the writing fails (an error, a panic) the temporary file is
//! removed and the old file is left as it was. When the process is killed
//! between 1 and 3, a hidden `.NAME.*.tmp.EXT` file may be left behind,
//! but the real name still holds the old, whole file.
//!
//! A name that already holds something other than a regular file – a
//! device such as `/dev/null` or `/dev/stdout`, a named pipe – is written
//! in place instead: renaming a file over it would replace the device
//! with a regular file (for a user allowed to write its folder, such as
//! root and `/dev`), and every later reader of `/dev/null` would read what
//! had been written to it.
//!
//! Appending is different: the benchmark's records file grows by one JSON
//! line per run, and rewriting it each time would be quadratic.
//! [`append_line`] writes each line with a single `write` call on a file
//! opened for appending and flushes it, so a crash can at worst leave the
//! *last* line incomplete – which is exactly what `l4kde bench --resume`
//! knows how to drop (see [`crate::results::read_records`]).
//!
//! ```
//! let dir = tempfile::tempdir().unwrap();
//! let path = dir.path().join("result.json");
//! l4kde::atomic::write(&path, b"{\"solved\": true}\n").unwrap();
//! assert_eq!(std::fs::read(&path).unwrap(), b"{\"solved\": true}\n");
//! // A failed write leaves the previous file whole.
//! let failed = l4kde::atomic::write_with(&path, |tmp| -> anyhow::Result<()> {
//!     std::fs::write(tmp, b"{\"sol")?;
//!     anyhow::bail!("the encoder gave up")
//! });
//! assert!(failed.is_err());
//! assert_eq!(std::fs::read(&path).unwrap(), b"{\"solved\": true}\n");
//! ```

use anyhow::Context as _;
use std::fs::{File, OpenOptions};
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Distinguishes the temporary files of one process.
static COUNTER: AtomicU64 = AtomicU64::new(0);

/// The temporary file a write of `path` goes to: same folder, hidden, with
/// the real extension last.
pub fn temp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map_or_else(|| "output".into(), |n| n.to_string_lossy().into_owned());
    let ext = path
        .extension()
        .map_or_else(String::new, |e| format!(".{}", e.to_string_lossy()));
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let tmp = format!(".{name}.{}-{n}.tmp{ext}", std::process::id());
    path.with_file_name(tmp)
}

/// The folder `path` is in (`.` for a bare file name).
fn folder(path: &Path) -> &Path {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    }
}

/// Whether `path` names something that exists and is neither a regular
/// file nor a folder (a device, a named pipe, a socket): such a name is
/// written in place, never renamed over (see the module docs).
fn is_special(path: &Path) -> bool {
    std::fs::metadata(path).is_ok_and(|m| !m.is_file() && !m.is_dir())
}

/// Opens the special file `path` for writing, in place.
fn open_in_place(path: &Path) -> io::Result<File> {
    OpenOptions::new().write(true).open(path)
}

/// Removes the temporary file unless it was renamed into place.
struct Guard {
    tmp: PathBuf,
    armed: bool,
}

impl Drop for Guard {
    fn drop(&mut self) {
        if self.armed {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// Renames the (synced) temporary file over `path` and syncs the folder.
fn rename_into_place(tmp: &Path, path: &Path) -> io::Result<()> {
    std::fs::rename(tmp, path)?;
    // A folder cannot be opened for syncing on every platform; the rename
    // is done either way.
    if let Ok(dir) = File::open(folder(path)) {
        let _ = dir.sync_all();
    }
    Ok(())
}

/// Flushes the temporary file to disk, renames it over `path` and syncs
/// the folder.
fn commit(tmp: &Path, path: &Path) -> io::Result<()> {
    File::open(tmp)?.sync_all()?;
    rename_into_place(tmp, path)
}

/// Replaces `path` with `bytes`, atomically (see the module docs).
pub fn write(path: &Path, bytes: impl AsRef<[u8]>) -> io::Result<()> {
    if is_special(path) {
        return open_in_place(path)?.write_all(bytes.as_ref());
    }
    let tmp = temp_path(path);
    let mut guard = Guard {
        tmp: tmp.clone(),
        armed: true,
    };
    {
        let mut f = File::create(&tmp)?;
        f.write_all(bytes.as_ref())?;
        f.sync_all()?;
    }
    rename_into_place(&tmp, path)?;
    guard.armed = false;
    Ok(())
}

/// Replaces `path` with whatever `fill` writes to the temporary path it is
/// given (for encoders that want a path, such as plotters' backends). The
/// temporary file is renamed into place only when `fill` returns `Ok`; on
/// an error or a panic it is removed and `path` keeps its old contents.
pub fn write_with<T>(
    path: &Path,
    fill: impl FnOnce(&Path) -> anyhow::Result<T>,
) -> anyhow::Result<T> {
    let tmp = temp_path(path);
    let mut guard = Guard {
        tmp: tmp.clone(),
        armed: true,
    };
    let value = fill(&tmp)?;
    if is_special(path) {
        // Copied in place; the guard removes the temporary file.
        let copied = File::open(&tmp).and_then(|mut from| {
            open_in_place(path).and_then(|mut to| io::copy(&mut from, &mut to))
        });
        copied.with_context(|| format!("writing {}", path.display()))?;
        return Ok(value);
    }
    commit(&tmp, path).with_context(|| format!("writing {}", path.display()))?;
    guard.armed = false;
    Ok(value)
}

/// A file being written through a temporary file: use it as any
/// [`Write`], then [`AtomicFile::commit`] it. Dropped without a commit, it
/// removes the temporary file and leaves the real one untouched.
#[derive(Debug)]
pub struct AtomicFile {
    writer: Option<io::BufWriter<File>>,
    /// The temporary file, while there is one to rename or remove (`None`
    /// when `path` is written in place or the file was committed).
    tmp: Option<PathBuf>,
    path: PathBuf,
}

impl AtomicFile {
    /// Starts writing `path` (nothing changes there until the commit).
    pub fn create(path: &Path) -> io::Result<AtomicFile> {
        if is_special(path) {
            // Written in place: no temporary file, and the commit only
            // flushes.
            return Ok(AtomicFile {
                writer: Some(io::BufWriter::new(open_in_place(path)?)),
                tmp: None,
                path: path.to_path_buf(),
            });
        }
        let tmp = temp_path(path);
        let file = File::create(&tmp)?;
        Ok(AtomicFile {
            writer: Some(io::BufWriter::new(file)),
            tmp: Some(tmp),
            path: path.to_path_buf(),
        })
    }

    /// Flushes, syncs and renames the file into place.
    pub fn commit(mut self) -> io::Result<()> {
        let file = match self.writer.take() {
            Some(w) => Some(w.into_inner().map_err(io::IntoInnerError::into_error)?),
            None => None,
        };
        // Written in place (no temporary file): flushing is all there is.
        let Some(tmp) = self.tmp.as_deref() else {
            return Ok(());
        };
        if let Some(file) = file {
            file.sync_all()?;
        }
        rename_into_place(tmp, &self.path)?;
        // Renamed: nothing left for `drop` to remove.
        self.tmp = None;
        Ok(())
    }

    fn writer(&mut self) -> io::Result<&mut io::BufWriter<File>> {
        self.writer
            .as_mut()
            .ok_or_else(|| io::Error::other("the file was already committed"))
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.writer()?.write(buf)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.writer()?.flush()
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if let Some(tmp) = self.tmp.take() {
            self.writer = None;
            let _ = std::fs::remove_file(tmp);
        }
    }
}

/// Opens `path` for appending whole lines (created when missing).
pub fn open_append(path: &Path) -> io::Result<File> {
    OpenOptions::new().create(true).append(true).open(path)
}

/// Appends one line (a newline is added when `line` lacks one) with a
/// single `write` call, then flushes: the file never holds a line that is
/// partly written unless the process dies inside that one call.
pub fn append_line(file: &mut File, line: &str) -> io::Result<()> {
    let mut bytes = Vec::with_capacity(line.len() + 1);
    bytes.extend_from_slice(line.as_bytes());
    if !line.ends_with('\n') {
        bytes.push(b'\n');
    }
    file.write_all(&bytes)?;
    file.flush()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn leftovers(dir: &Path) -> Vec<String> {
        std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.contains(".tmp"))
            .collect()
    }

    /// What a [`pipe_reader`] thread read, or a failure after 20 s (a
    /// writer that replaced the pipe never reaches the reader).
    #[cfg(unix)]
    struct Read(std::sync::mpsc::Receiver<String>);

    #[cfg(unix)]
    impl Read {
        fn join(self) -> Result<String, std::sync::mpsc::RecvTimeoutError> {
            self.0.recv_timeout(std::time::Duration::from_secs(20))
        }
    }

    /// A named pipe at `dir/name` (made with `mkfifo`) and a thread that
    /// reads everything written to it.
    #[cfg(unix)]
    fn pipe_reader(dir: &Path, name: &str) -> (PathBuf, Read) {
        let path = dir.join(name);
        let made = std::process::Command::new("mkfifo")
            .arg(&path)
            .status()
            .unwrap();
        assert!(made.success(), "mkfifo failed");
        let p = path.clone();
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || tx.send(std::fs::read_to_string(p).unwrap()));
        (path, Read(rx))
    }

    #[cfg(unix)]
    #[test]
    fn a_device_or_a_pipe_is_written_in_place_not_replaced() {
        use std::os::unix::fs::FileTypeExt;
        let dir = tempfile::tempdir().unwrap();
        let is_pipe = |p: &Path| std::fs::metadata(p).unwrap().file_type().is_fifo();
        let (path, reader) = pipe_reader(dir.path(), "out.json");
        write(&path, b"{\"solved\": true}\n").unwrap();
        assert_eq!(reader.join().unwrap(), "{\"solved\": true}\n");
        assert!(is_pipe(&path));
        let (path, reader) = pipe_reader(dir.path(), "plot.svg");
        let n = write_with(&path, |tmp| -> anyhow::Result<u8> {
            std::fs::write(tmp, b"<svg/>")?;
            Ok(7)
        })
        .unwrap();
        assert_eq!((n, reader.join().unwrap().as_str()), (7, "<svg/>"));
        assert!(is_pipe(&path));
        let (path, reader) = pipe_reader(dir.path(), "runs.csv");
        let mut f = AtomicFile::create(&path).unwrap();
        f.write_all(b"a,b\n").unwrap();
        f.commit().unwrap();
        assert_eq!(reader.join().unwrap(), "a,b\n");
        assert!(is_pipe(&path));
        assert!(leftovers(dir.path()).is_empty());
    }

    #[test]
    fn a_write_replaces_the_file_and_leaves_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.csv");
        write(&path, "old\n").unwrap();
        write(&path, "new\n").unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "new\n");
        assert!(leftovers(dir.path()).is_empty());
    }

    #[test]
    fn a_failed_or_panicking_writer_keeps_the_old_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("w.l4w");
        write(&path, b"previous weights").unwrap();
        let r = write_with(&path, |tmp| -> anyhow::Result<()> {
            std::fs::write(tmp, b"half of the ne")?;
            anyhow::bail!("killed")
        });
        assert!(r.is_err());
        let panicked = std::panic::catch_unwind(|| {
            let _ = write_with(&path, |tmp| -> anyhow::Result<()> {
                std::fs::write(tmp, b"half")?;
                panic!("the encoder panicked")
            });
        });
        assert!(panicked.is_err());
        {
            let mut f = AtomicFile::create(&path).unwrap();
            f.write_all(b"never committed").unwrap();
        }
        assert_eq!(std::fs::read(&path).unwrap(), b"previous weights");
        assert!(
            leftovers(dir.path()).is_empty(),
            "{:?}",
            leftovers(dir.path())
        );
        let mut f = AtomicFile::create(&path).unwrap();
        f.write_all(b"new weights").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"previous weights");
        f.commit().unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"new weights");
        assert!(leftovers(dir.path()).is_empty());
    }

    #[test]
    fn temporary_names_keep_the_extension_and_differ() {
        let a = temp_path(Path::new("out/plan.png"));
        let b = temp_path(Path::new("out/plan.png"));
        assert_ne!(a, b);
        assert_eq!(a.parent(), Some(Path::new("out")));
        assert_eq!(a.extension().and_then(|e| e.to_str()), Some("png"));
        let name = a.file_name().unwrap().to_string_lossy().into_owned();
        assert!(name.starts_with(".plan.png."), "{name}");
    }

    #[test]
    fn lines_are_appended_whole() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("runs.jsonl");
        let mut f = open_append(&path).unwrap();
        append_line(&mut f, "{\"a\":1}").unwrap();
        append_line(&mut f, "{\"a\":2}\n").unwrap();
        assert_eq!(
            std::fs::read_to_string(&path).unwrap(),
            "{\"a\":1}\n{\"a\":2}\n"
        );
    }
}
