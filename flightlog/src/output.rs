//! Where an output goes, and how it is written so that nothing is lost.
//!
//! The rules, decided before anything is written ([`target`]):
//!
//! * `-` is standard output.
//! * A path that resolves (through any symlinks) to one of the inputs is
//!   refused: writing it would destroy the log being read.
//! * An absent path, or a regular file the user may write, is replaced
//!   whole or not at all: the output goes to a temporary file beside it
//!   and is renamed over it once complete (the old file's permissions are
//!   kept). A symlink is followed: the file it points to is replaced, the
//!   link stays.
//! * A FIFO, a character device (`/dev/null`, a serial port) or a socket
//!   is written in place: it cannot be renamed over, and must never be
//!   replaced by a regular file.
//! * A directory, a read-only file, a dangling symlink or a missing parent
//!   directory is refused with the reason.

use std::fs;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

/// Where an output goes.
#[derive(Debug, PartialEq)]
pub enum Target {
    /// Standard output (`-`).
    Stdout,
    /// A regular file (or none yet) replaced atomically.
    Replace {
        /// The file, symlinks resolved.
        path: PathBuf,
        /// The permissions of the file it replaces, kept.
        permissions: Option<fs::Permissions>,
    },
    /// A FIFO, a device or a socket, written in place.
    InPlace(PathBuf),
}

/// The same file: the same device and inode on Unix, the same canonical
/// path elsewhere.
fn same_file(a: &Path, b: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        if let (Ok(x), Ok(y)) = (fs::metadata(a), fs::metadata(b)) {
            return x.dev() == y.dev() && x.ino() == y.ino();
        }
    }
    matches!((fs::canonicalize(a), fs::canonicalize(b)), (Ok(x), Ok(y)) if x == y)
}

/// Decides where `path` goes by the module's rules; `inputs` are the
/// files this run reads (`-` among them is ignored).
pub fn target(path: &Path, inputs: &[&Path]) -> Result<Target, String> {
    if path.as_os_str() == "-" {
        return Ok(Target::Stdout);
    }
    for input in inputs.iter().filter(|i| i.as_os_str() != "-") {
        if same_file(path, input) {
            return Err(format!(
                "{} is the input {}: refusing to overwrite the log being read",
                path.display(),
                input.display()
            ));
        }
    }
    let link = fs::symlink_metadata(path);
    let meta = match (&link, fs::metadata(path)) {
        (Err(_), _) => None,
        (Ok(l), Err(_)) if l.file_type().is_symlink() => {
            return Err(format!("{} is a symlink to a file that does not exist", path.display()));
        }
        (Ok(_), Err(e)) => return Err(format!("{}: {e}", path.display())),
        (Ok(_), Ok(m)) => Some(m),
    };
    let resolved = if meta.is_some() {
        fs::canonicalize(path).map_err(|e| format!("{}: {e}", path.display()))?
    } else {
        path.to_path_buf()
    };
    let Some(meta) = meta else {
        let parent = resolved.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
        if !parent.is_dir() {
            return Err(format!("{}: the directory {} does not exist", path.display(), parent.display()));
        }
        return Ok(Target::Replace { path: resolved, permissions: None });
    };
    let kind = meta.file_type();
    if kind.is_dir() {
        return Err(format!("{} is a directory", path.display()));
    }
    if kind.is_file() {
        if meta.permissions().readonly() {
            return Err(format!("{} is read-only: refusing to replace it", path.display()));
        }
        return Ok(Target::Replace { path: resolved, permissions: Some(meta.permissions()) });
    }
    // FIFOs, character and block devices, sockets: in place, never replaced.
    Ok(Target::InPlace(resolved))
}

/// `.name.tmp-<pid>.ext` beside `path`: hidden, unique per process, and
/// with the destination's extension (image writers choose the format by it).
fn temporary(path: &Path) -> PathBuf {
    let stem = path.file_stem().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let ext = path.extension().map(|e| format!(".{}", e.to_string_lossy())).unwrap_or_default();
    path.with_file_name(format!(".{stem}.tmp-{}{ext}", std::process::id()))
}

/// Writes `path` by calling `write` on the path to write (a temporary file
/// beside it, renamed over it when `write` succeeds; the device itself for
/// a FIFO or device), by the module's rules. On any error the temporary
/// file is removed and `path` is untouched.
pub fn publish<E: From<io::Error>>(path: &Path, write: impl FnOnce(&Path) -> Result<(), E>) -> Result<(), E> {
    match target(path, &[]).map_err(|e| E::from(io::Error::other(e)))? {
        Target::Stdout => Err(E::from(io::Error::other("this output cannot go to standard output"))),
        Target::InPlace(device) => write(&device),
        Target::Replace { path, permissions } => {
            let tmp = temporary(&path);
            let result = write(&tmp).and_then(|()| {
                if let Some(p) = permissions {
                    fs::set_permissions(&tmp, p)?;
                }
                fs::rename(&tmp, &path).map_err(E::from)
            });
            if result.is_err() {
                let _ = fs::remove_file(&tmp);
            }
            result
        }
    }
}

/// Writes `bytes` to `path` by [`publish`].
pub fn write(path: &Path, bytes: &[u8]) -> io::Result<()> {
    publish(path, |tmp| fs::write(tmp, bytes))
}

/// An output written as it is produced (a streamed estimate), that appears
/// only on [`Stream::commit`]: dropped or discarded, a replaced file is
/// left as it was.
pub struct Stream {
    writer: io::BufWriter<Box<dyn Write>>,
    /// (temporary, destination, permissions) for a replaced file.
    replace: Option<(PathBuf, PathBuf, Option<fs::Permissions>)>,
}

impl Stream {
    /// Opens the output for `path` (`-`: stdout), refusing it when it is
    /// one of `inputs` or by the module's other rules.
    pub fn open(path: &Path, inputs: &[&Path]) -> Result<Stream, String> {
        let at = |e: io::Error| format!("{}: {e}", path.display());
        let (sink, replace): (Box<dyn Write>, _) = match target(path, inputs)? {
            Target::Stdout => (Box::new(io::stdout()), None),
            Target::InPlace(device) => (Box::new(fs::OpenOptions::new().write(true).open(device).map_err(at)?), None),
            Target::Replace { path: dest, permissions } => {
                let tmp = temporary(&dest);
                let file = fs::File::create(&tmp).map_err(at)?;
                (Box::new(file), Some((tmp, dest, permissions)))
            }
        };
        Ok(Stream { writer: io::BufWriter::with_capacity(1 << 16, sink), replace })
    }

    /// Where to write.
    pub fn writer(&mut self) -> &mut dyn Write {
        &mut self.writer
    }

    /// Makes the output appear: flushes it and renames a temporary file
    /// over its destination.
    pub fn commit(mut self) -> io::Result<()> {
        self.writer.flush()?;
        if let Some((tmp, dest, permissions)) = self.replace.take() {
            let renamed =
                permissions.map_or(Ok(()), |p| fs::set_permissions(&tmp, p)).and_then(|()| fs::rename(&tmp, &dest));
            if renamed.is_err() {
                let _ = fs::remove_file(&tmp);
            }
            renamed?;
        }
        Ok(())
    }
}

impl Drop for Stream {
    /// Not committed: a temporary file is removed, its destination untouched.
    fn drop(&mut self) {
        if let Some((tmp, _, _)) = self.replace.take() {
            let _ = fs::remove_file(tmp);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("am-output-{name}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn a_failed_write_leaves_the_old_file_and_no_temporary() {
        let dir = scratch("atomic");
        let path = dir.join("out.csv");
        fs::write(&path, "old").unwrap();
        let err: io::Result<()> = publish(&path, |tmp| {
            fs::write(tmp, "half")?;
            Err(io::Error::other("disk full"))
        });
        assert!(err.is_err());
        assert_eq!(fs::read_to_string(&path).unwrap(), "old");
        assert_eq!(fs::read_dir(&dir).unwrap().count(), 1, "no temporary file left behind");
        write(&path, b"new").unwrap();
        assert_eq!(fs::read_to_string(&path).unwrap(), "new");
        fs::remove_dir_all(&dir).unwrap();
    }

    /// Fails on: --out equal to --input (or a link to it) destroying the
    /// log; a symlink, a FIFO or a read-only file replaced by a regular
    /// file; `-` creating a file named `-`; a stream left half-written.
    #[cfg(unix)]
    #[test]
    fn nothing_is_lost_whatever_the_output_path_is() {
        use std::os::unix::fs::{symlink, PermissionsExt};
        let dir = scratch("rules");
        let log = dir.join("log.csv");
        fs::write(&log, "the log").unwrap();
        assert!(target(&log, &[&log]).unwrap_err().contains("refusing to overwrite the log"));
        let link = dir.join("link.csv");
        symlink(&log, &link).unwrap();
        assert!(target(&link, &[&log]).unwrap_err().contains("refusing to overwrite the log"));
        // A symlink to another file: the file is replaced, the link stays.
        let other = dir.join("other.csv");
        fs::write(&other, "old").unwrap();
        fs::set_permissions(&other, fs::Permissions::from_mode(0o640)).unwrap();
        let to_other = dir.join("to_other.csv");
        symlink(&other, &to_other).unwrap();
        write(&to_other, b"new").unwrap();
        assert!(fs::symlink_metadata(&to_other).unwrap().file_type().is_symlink());
        assert_eq!(fs::read_to_string(&other).unwrap(), "new");
        assert_eq!(fs::metadata(&other).unwrap().permissions().mode() & 0o777, 0o640, "permissions kept");
        // Refused: a directory, a read-only file, a dangling link, a missing directory.
        assert!(target(&dir, &[]).unwrap_err().contains("is a directory"));
        let ro = dir.join("ro.csv");
        fs::write(&ro, "keep").unwrap();
        fs::set_permissions(&ro, fs::Permissions::from_mode(0o444)).unwrap();
        assert!(target(&ro, &[]).unwrap_err().contains("read-only"));
        let dangling = dir.join("dangling.csv");
        symlink(dir.join("nowhere.csv"), &dangling).unwrap();
        assert!(target(&dangling, &[]).unwrap_err().contains("does not exist"));
        assert!(target(&dir.join("no/such/dir.csv"), &[]).unwrap_err().contains("does not exist"));
        // In place: /dev/null stays a device; a FIFO stays a FIFO.
        assert_eq!(target(Path::new("/dev/null"), &[]).unwrap(), Target::InPlace(PathBuf::from("/dev/null")));
        let fifo = dir.join("fifo");
        assert!(std::process::Command::new("mkfifo").arg(&fifo).status().unwrap().success());
        assert!(matches!(target(&fifo, &[]).unwrap(), Target::InPlace(_)));
        assert_eq!(target(Path::new("-"), &[]).unwrap(), Target::Stdout);
        // A stream appears only when committed.
        let out = dir.join("stream.csv");
        fs::write(&out, "old").unwrap();
        let mut s = Stream::open(&out, &[&log]).unwrap();
        s.writer().write_all(b"half").unwrap();
        drop(s);
        assert_eq!(fs::read_to_string(&out).unwrap(), "old");
        let mut s = Stream::open(&out, &[&log]).unwrap();
        s.writer().write_all(b"whole").unwrap();
        s.commit().unwrap();
        assert_eq!(fs::read_to_string(&out).unwrap(), "whole");
        let names: Vec<String> =
            fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        assert!(names.iter().all(|n| !n.contains(".tmp-")), "{names:?}");
        assert!(!names.iter().any(|n| n == "-"));
        fs::remove_dir_all(&dir).unwrap();
    }
}
