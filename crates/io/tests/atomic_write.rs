//! Atomic writes: the target always holds the old or the new content, whole, and no temporary
//! file outlives a write.

use std::fs;
use std::io::{self, Write};
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use meniscus_io::{AtomicFile, FileOperation, IoErrorKind, write_atomic, write_atomic_with};

/// The names in `dir`, sorted.
fn entries(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

#[test]
fn write_replaces_the_content_and_leaves_no_temporary_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("metrics.csv");
    write_atomic(&path, b"step,volume\n0,1.0\n").unwrap();
    assert_eq!(fs::read(&path).unwrap(), b"step,volume\n0,1.0\n");
    write_atomic(&path, b"short").unwrap();
    assert_eq!(fs::read(&path).unwrap(), b"short");
    assert_eq!(entries(dir.path()), ["metrics.csv"]);
}

/// A write interrupted part-way (the writer fails after some bytes, or panics) must leave the
/// old content and no temporary file; with no old content, no file at all.
#[test]
fn interrupted_write_leaves_the_old_file_or_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("summary.json");
    let interrupted = |out: &mut dyn Write| -> io::Result<()> {
        out.write_all(&[b'x'; 100_000])?;
        Err(io::Error::other("simulated crash"))
    };

    let error = write_atomic_with(&path, interrupted).unwrap_err();
    assert_eq!(error.path(), path);
    assert!(matches!(
        error.kind(),
        IoErrorKind::Io {
            operation: FileOperation::Write,
            ..
        }
    ));
    assert!(entries(dir.path()).is_empty());

    write_atomic(&path, b"{\"steps\": 3}").unwrap();
    write_atomic_with(&path, interrupted).unwrap_err();
    assert_eq!(fs::read(&path).unwrap(), b"{\"steps\": 3}");
    assert_eq!(entries(dir.path()), ["summary.json"]);

    let panicked = std::panic::catch_unwind(|| {
        let _ = write_atomic_with(&path, |out| {
            out.write_all(b"partial")?;
            panic!("simulated panic mid-write");
        });
    });
    assert!(panicked.is_err());
    assert_eq!(fs::read(&path).unwrap(), b"{\"steps\": 3}");
    assert_eq!(entries(dir.path()), ["summary.json"]);
}

#[test]
fn uncommitted_atomic_file_is_discarded() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("volume.svg");
    fs::write(&path, "old").unwrap();
    let mut file = AtomicFile::create(&path).unwrap();
    file.write_all(b"new, never committed").unwrap();
    assert!(file.temp_path().exists());
    assert_eq!(file.temp_path().parent(), Some(dir.path()));
    assert_eq!(entries(dir.path()).len(), 2);
    drop(file);
    assert_eq!(fs::read(&path).unwrap(), b"old");
    assert_eq!(entries(dir.path()), ["volume.svg"]);

    let mut file = AtomicFile::create(&path).unwrap();
    file.write_all(b"new").unwrap();
    file.commit().unwrap();
    assert_eq!(fs::read(&path).unwrap(), b"new");
    assert_eq!(entries(dir.path()), ["volume.svg"]);
}

/// A reader polling the file while it is rewritten over and over sees one of the two contents,
/// whole, every time (a truncate-then-write would show it empty or cut).
#[test]
fn concurrent_reader_never_sees_a_partial_file() {
    const REWRITES: usize = 40;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("frame.png");
    let old = vec![b'o'; 300_000];
    let new = vec![b'n'; 200_000];
    write_atomic(&path, &old).unwrap();

    let done = Arc::new(AtomicBool::new(false));
    let reader = {
        let (path, old, new, done) = (path.clone(), old.clone(), new.clone(), done.clone());
        std::thread::spawn(move || {
            let mut reads = 0_usize;
            while !done.load(Ordering::Acquire) {
                let content = fs::read(&path).expect("the target always exists");
                assert!(
                    content == old || content == new,
                    "saw {} bytes",
                    content.len()
                );
                reads += 1;
            }
            reads
        })
    };
    for i in 0..REWRITES {
        write_atomic(&path, if i % 2 == 0 { &new } else { &old }).unwrap();
    }
    done.store(true, Ordering::Release);
    let reads = reader.join().unwrap();
    assert!(reads > 0);
    assert_eq!(entries(dir.path()), ["frame.png"]);
}

#[test]
fn unwritable_targets_are_typed_errors() {
    let dir = tempfile::tempdir().unwrap();
    let missing_dir = dir.path().join("no/such/dir/out.csv");
    let error = write_atomic(&missing_dir, b"x").unwrap_err();
    assert_eq!(error.path(), missing_dir);
    assert!(matches!(
        error.kind(),
        IoErrorKind::Io {
            operation: FileOperation::Create,
            ..
        }
    ));

    let error = write_atomic(Path::new("/"), b"x").unwrap_err();
    assert!(matches!(
        error.kind(),
        IoErrorKind::Io {
            operation: FileOperation::Create,
            ..
        }
    ));

    // A directory in the way: the rename fails, and the temporary file goes.
    let blocked = dir.path().join("blocked");
    fs::create_dir(&blocked).unwrap();
    fs::write(blocked.join("inside"), "keep").unwrap();
    let error = write_atomic(&blocked, b"x").unwrap_err();
    assert!(matches!(
        error.kind(),
        IoErrorKind::Io {
            operation: FileOperation::Rename,
            ..
        }
    ));
    assert_eq!(entries(dir.path()), ["blocked"]);
}
