//! Atomic file writes: a reader, or a run interrupted at any point, sees the old file or the
//! complete new one, never a truncated file.
//!
//! The content goes to a temporary file created beside the target (same directory, so the same
//! file system and the rename cannot degrade into a copy), named `.<target name>.<pid>.<n>.tmp`.
//! [`AtomicFile::commit`] flushes it, syncs it to disk, renames it over the target and, on Unix,
//! syncs the directory so that the rename itself is durable. A temporary file that is dropped
//! without being committed (an error, a panic) is removed. A process killed outright can leave
//! a `*.tmp` file behind, never a damaged target. The new file gets the default permissions of a
//! new file, not those of the file it replaces.

use std::fs::{self, File, OpenOptions};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::{FileOperation, IoError};

/// How many temporary names are tried before giving up (names collide only with leftovers of
/// an earlier process that had the same id).
const TEMP_NAME_ATTEMPTS: u32 = 64;

/// Distinguishes the temporary files of one process.
static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// Writes `bytes` to `path` atomically (see the module documentation).
pub fn write_atomic(path: impl AsRef<Path>, bytes: &[u8]) -> Result<(), IoError> {
    write_atomic_with(path, |out| out.write_all(bytes))
}

/// Writes to `path` atomically whatever `write` writes to the stream it is given (buffered).
///
/// If `write` fails, the target is left as it was, the temporary file is removed and the error
/// is returned as a [`FileOperation::Write`] error.
pub fn write_atomic_with<F>(path: impl AsRef<Path>, write: F) -> Result<(), IoError>
where
    F: FnOnce(&mut dyn Write) -> io::Result<()>,
{
    let mut file = AtomicFile::create(path)?;
    match write(&mut file) {
        Ok(()) => file.commit(),
        Err(error) => Err(IoError::io(file.target(), FileOperation::Write, error)),
    }
}

/// A file being written atomically: write to it, then [`commit`](AtomicFile::commit).
///
/// Dropping it without committing removes the temporary file and leaves the target untouched.
#[derive(Debug)]
pub struct AtomicFile {
    target: PathBuf,
    temp: PathBuf,
    out: Option<BufWriter<File>>,
}

impl AtomicFile {
    /// Creates the temporary file for an atomic write of `path`.
    ///
    /// Fails if `path` has no file name or its directory does not accept a new file.
    pub fn create(path: impl AsRef<Path>) -> Result<Self, IoError> {
        let target = path.as_ref().to_path_buf();
        let Some(name) = target.file_name() else {
            return Err(IoError::io(
                &target,
                FileOperation::Create,
                io::Error::new(io::ErrorKind::InvalidInput, "the path names no file"),
            ));
        };
        let directory = parent_directory(&target);
        let pid = std::process::id();
        let mut last_error = None;
        for _ in 0..TEMP_NAME_ATTEMPTS {
            let n = TEMP_COUNTER.fetch_add(1, Ordering::Relaxed);
            let mut temp_name = std::ffi::OsString::from(".");
            temp_name.push(name);
            temp_name.push(format!(".{pid}.{n}.tmp"));
            let temp = directory.join(temp_name);
            match OpenOptions::new().write(true).create_new(true).open(&temp) {
                Ok(file) => {
                    return Ok(Self {
                        target,
                        temp,
                        out: Some(BufWriter::new(file)),
                    });
                }
                Err(error) if error.kind() == io::ErrorKind::AlreadyExists => {
                    last_error = Some(error);
                }
                Err(error) => return Err(IoError::io(&target, FileOperation::Create, error)),
            }
        }
        let error = last_error.unwrap_or_else(|| io::Error::other("no temporary name is free"));
        Err(IoError::io(&target, FileOperation::Create, error))
    }

    /// The file this write will replace.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// The temporary file being written.
    pub fn temp_path(&self) -> &Path {
        &self.temp
    }

    /// Flushes and syncs the temporary file, renames it over the target, and syncs the
    /// directory (Unix). On failure the target is untouched and the temporary file removed.
    pub fn commit(mut self) -> Result<(), IoError> {
        let Some(out) = self.out.take() else {
            // `out` is only taken here, and `commit` consumes `self`.
            return Ok(());
        };
        let file = out
            .into_inner()
            .map_err(|error| IoError::io(&self.target, FileOperation::Write, error.into_error()))?;
        file.sync_all()
            .map_err(|error| IoError::io(&self.target, FileOperation::Sync, error))?;
        drop(file);
        fs::rename(&self.temp, &self.target)
            .map_err(|error| IoError::io(&self.target, FileOperation::Rename, error))?;
        // Renamed: nothing left for `Drop` to clean up.
        self.temp = PathBuf::new();
        sync_directory(&parent_directory(&self.target))
            .map_err(|error| IoError::io(&self.target, FileOperation::Sync, error))
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.stream()?.write(buf)
    }

    fn write_all(&mut self, buf: &[u8]) -> io::Result<()> {
        self.stream()?.write_all(buf)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.stream()?.flush()
    }
}

impl AtomicFile {
    fn stream(&mut self) -> io::Result<&mut BufWriter<File>> {
        self.out
            .as_mut()
            .ok_or_else(|| io::Error::other("the atomic file is already committed"))
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        drop(self.out.take());
        if !self.temp.as_os_str().is_empty() {
            // Best effort: the write has already failed, and that error is what the caller sees.
            let _ = fs::remove_file(&self.temp);
        }
    }
}

/// The directory holding `path` (`.` for a bare file name).
fn parent_directory(path: &Path) -> PathBuf {
    match path.parent() {
        Some(parent) if !parent.as_os_str().is_empty() => parent.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

#[cfg(unix)]
fn sync_directory(directory: &Path) -> io::Result<()> {
    File::open(directory)?.sync_all()
}

#[cfg(not(unix))]
fn sync_directory(_directory: &Path) -> io::Result<()> {
    // Directories cannot be opened as files here; the rename is as durable as the OS makes it.
    Ok(())
}
