//! Safe file I/O shared by every reader and writer.
//!
//! Outputs are never written in place: [`atomic_write`] and [`atomic_create`]
//! write a uniquely named temporary in the target's directory, fsync it and
//! rename it over the target, so a reader (or a crash, or a full disk) sees
//! either the old file or the complete new one, never a partial file; two
//! writers racing to one target leave one of their complete outputs.
//!
//! Inputs are opened with [`open_regular`] / [`read_regular`]: anything that
//! is not a regular file after following symlinks (a directory, a FIFO, a
//! device such as `/dev/zero`, a socket) is refused before a byte is read,
//! so a FIFO cannot block and a device cannot be read without end; text
//! inputs loaded whole are capped at [`TEXT_LIMIT`].
//!
//! [`same_file`] compares by device and inode, so a hard link of an input is
//! recognised as well as a symlink.
//!
//! Errors are [`std::io::Error`]s that keep their kind and carry the cause
//! only (`is a FIFO`, `No space left on device`): the callers' error types
//! already name the file, and a write error is always reported against the
//! target, never the temporary's name.
use std::fs::{File, Metadata};
use std::io::{self, Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Largest text input (catalogue, calibration, model and passes JSON, road
/// profiles) read whole: 256 MiB, far above any real one, well below what
/// would exhaust memory.
pub const TEXT_LIMIT: u64 = 256 << 20;

/// What a non-regular file is, for the refusal message; `None` for a
/// regular file.
pub fn non_regular_kind(m: &Metadata) -> Option<&'static str> {
    let t = m.file_type();
    if t.is_file() {
        return None;
    }
    if t.is_dir() {
        return Some("is a directory");
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return Some("is a FIFO");
        }
        if t.is_char_device() {
            return Some("is a character device");
        }
        if t.is_block_device() {
            return Some("is a block device");
        }
        if t.is_socket() {
            return Some("is a socket");
        }
    }
    Some("is not a regular file")
}

fn refusal(kind: &str) -> io::Error {
    io::Error::new(
        io::ErrorKind::InvalidInput,
        format!("{kind}, not a regular file: refusing to read it"),
    )
}

/// Why `path` cannot be read as an input, when it exists and is not a
/// regular file (symlinks followed); `None` when it is a regular file or
/// does not exist (the caller's own open then says so).
pub fn refuse_non_regular(path: &Path) -> Option<io::Error> {
    let m = std::fs::metadata(path).ok()?;
    non_regular_kind(&m).map(refusal)
}

/// Open an input that must be a regular file.
///
/// The type is checked before opening, so a FIFO is never opened (opening
/// one blocks until a writer appears); on unix the open is also non-blocking
/// and the opened file is checked again, so a FIFO swapped in between the
/// check and the open cannot block either.
///
/// # Errors
/// The open's own error (kind kept: `NotFound` stays `NotFound`), or
/// `InvalidInput` saying what the file is.
pub fn open_regular(path: impl AsRef<Path>) -> io::Result<File> {
    let path = path.as_ref();
    if let Some(kind) = non_regular_kind(&std::fs::metadata(path)?) {
        return Err(refusal(kind));
    }
    let mut o = std::fs::OpenOptions::new();
    o.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        // no effect on a regular file's reads
        o.custom_flags(libc::O_NONBLOCK);
    }
    let f = o.open(path)?;
    if let Some(kind) = non_regular_kind(&f.metadata()?) {
        return Err(refusal(kind));
    }
    Ok(f)
}

/// Read a whole regular file of at most `max_bytes` (`u64::MAX`: no cap,
/// for captures, which are bounded by being regular files).
///
/// # Errors
/// As [`open_regular`], or `InvalidData` when the file is larger than the cap.
pub fn read_regular(path: impl AsRef<Path>, max_bytes: u64) -> io::Result<Vec<u8>> {
    let mut f = open_regular(path)?;
    let len = f.metadata()?.len();
    let too_big = || {
        io::Error::new(
            io::ErrorKind::InvalidData,
            format!(
                "larger than the {} accepted for this input",
                size_text(max_bytes)
            ),
        )
    };
    if len > max_bytes {
        return Err(too_big());
    }
    let mut out = Vec::with_capacity(usize::try_from(len).unwrap_or(0));
    // the file may grow while being read: the cap holds regardless
    (&mut f)
        .take(max_bytes.saturating_add(1))
        .read_to_end(&mut out)?;
    if out.len() as u64 > max_bytes {
        return Err(too_big());
    }
    Ok(out)
}

fn size_text(bytes: u64) -> String {
    if bytes >= 1 << 20 {
        format!("{} MiB", bytes >> 20)
    } else {
        format!("{bytes} bytes")
    }
}

/// [`read_regular`] with [`TEXT_LIMIT`], as UTF-8 text.
///
/// # Errors
/// As [`read_regular`], or `InvalidData` for text that is not UTF-8.
pub fn read_text(path: impl AsRef<Path>) -> io::Result<String> {
    String::from_utf8(read_regular(path, TEXT_LIMIT)?).map_err(|_| {
        io::Error::new(
            io::ErrorKind::InvalidData,
            "stream did not contain valid UTF-8",
        )
    })
}

/// Whether `a` and `b` are the same file: same device and inode (symlinks
/// followed), so hard links are the same file too. False when either does
/// not exist.
#[cfg(unix)]
pub fn same_file(a: impl AsRef<Path>, b: impl AsRef<Path>) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (std::fs::metadata(a), std::fs::metadata(b)) {
        (Ok(x), Ok(y)) => x.dev() == y.dev() && x.ino() == y.ino(),
        _ => false,
    }
}

/// Whether `a` and `b` are the same file (by canonical path: hard links are
/// not recognised on this platform). False when either does not exist.
#[cfg(not(unix))]
pub fn same_file(a: impl AsRef<Path>, b: impl AsRef<Path>) -> bool {
    match (a.as_ref().canonicalize(), b.as_ref().canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => false,
    }
}

/// Write `bytes` to `path` atomically (see [`atomic_create`]).
///
/// # Errors
/// Any error creating, writing, syncing or renaming; the target is then
/// untouched and no temporary is left.
pub fn atomic_write(path: impl AsRef<Path>, bytes: &[u8]) -> io::Result<()> {
    let mut f = atomic_create(path)?;
    f.write_all(bytes)?;
    f.commit()
}

/// An output being written: a temporary beside the target, renamed over it
/// by [`AtomicFile::commit`]; dropped without commit, the temporary is
/// removed and the target is untouched.
#[derive(Debug)]
pub struct AtomicFile {
    file: Option<File>,
    tmp: PathBuf,
    target: PathBuf,
    error: Option<(io::ErrorKind, String)>,
}

static COUNTER: AtomicU64 = AtomicU64::new(0);

/// Where a write to `path` lands: through a symlink to the file it points
/// at (as an in-place write would), else `path` itself.
fn write_target(path: &Path) -> PathBuf {
    match std::fs::symlink_metadata(path) {
        Ok(m) if m.file_type().is_symlink() => {
            path.canonicalize().unwrap_or_else(|_| path.to_path_buf())
        }
        _ => path.to_path_buf(),
    }
}

/// Start writing `path`: create a temporary in its directory (a rename is
/// only atomic within one file system), named from the target, the process
/// id, a counter and the clock, and created exclusively so that concurrent
/// writers never share one. An existing target's permissions are kept.
///
/// # Errors
/// When the temporary cannot be created (missing or read-only directory).
pub fn atomic_create(path: impl AsRef<Path>) -> io::Result<AtomicFile> {
    let target = write_target(path.as_ref());
    let name = target
        .file_name()
        .ok_or_else(|| io::Error::new(io::ErrorKind::InvalidInput, "not a file name"))?;
    let dir = match target.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let perms = std::fs::metadata(&target)
        .ok()
        .filter(|m| m.is_file())
        .map(|m| m.permissions());
    let mut attempts = 0;
    loop {
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.subsec_nanos());
        let tmp = dir.join(format!(
            ".{}.{}.{}.{nanos:08x}.tmp",
            name.to_string_lossy(),
            std::process::id(),
            COUNTER.fetch_add(1, Ordering::Relaxed)
        ));
        match std::fs::OpenOptions::new()
            .write(true)
            .read(true)
            .create_new(true)
            .open(&tmp)
        {
            Ok(file) => {
                let f = AtomicFile {
                    file: Some(file),
                    tmp,
                    target,
                    error: None,
                };
                if let (Some(p), Some(file)) = (perms, &f.file) {
                    file.set_permissions(p)?;
                }
                return Ok(f);
            }
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists && attempts < 100 => attempts += 1,
            Err(e) => return Err(e),
        }
    }
}

impl AtomicFile {
    /// The file the output replaces on commit.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// The first I/O error met while writing, again: serializers that wrap
    /// the writer (MCAP's) report its errors as their own, without the
    /// cause.
    pub fn first_error(&self) -> Option<io::Error> {
        self.error
            .as_ref()
            .map(|(k, m)| io::Error::new(*k, m.clone()))
    }

    fn file(&mut self) -> io::Result<&mut File> {
        self.file
            .as_mut()
            .ok_or_else(|| io::Error::other("output already committed"))
    }

    fn note<T>(&mut self, r: io::Result<T>) -> io::Result<T> {
        if let (Err(e), None) = (&r, &self.error) {
            self.error = Some((e.kind(), e.to_string()));
        }
        r
    }

    /// Flush, fsync and rename the temporary over the target, then fsync the
    /// directory so the rename itself survives a crash.
    ///
    /// # Errors
    /// Any earlier write error (a writer that ignored one must not publish a
    /// short file), or the sync's or the rename's; the temporary is then
    /// removed and the target is untouched.
    pub fn commit(mut self) -> io::Result<()> {
        if let Some(e) = self.first_error() {
            return Err(e);
        }
        let file = self.file()?;
        file.flush()?;
        file.sync_all()?;
        self.file = None;
        std::fs::rename(&self.tmp, &self.target)?;
        #[cfg(unix)]
        if let Some(dir) = self.target.parent() {
            let dir = if dir.as_os_str().is_empty() {
                Path::new(".")
            } else {
                dir
            };
            // the data is safe already; a directory that cannot be synced
            // (some file systems refuse) does not undo the rename
            let _ = File::open(dir).and_then(|d| d.sync_all());
        }
        self.tmp = PathBuf::new();
        Ok(())
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let r = self.file().and_then(|f| f.write(buf));
        self.note(r)
    }

    fn flush(&mut self) -> io::Result<()> {
        let r = self.file().and_then(|f| f.flush());
        self.note(r)
    }
}

impl Read for AtomicFile {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let r = self.file().and_then(|f| f.read(buf));
        self.note(r)
    }
}

impl Seek for AtomicFile {
    fn seek(&mut self, pos: SeekFrom) -> io::Result<u64> {
        let r = self.file().and_then(|f| f.seek(pos));
        self.note(r)
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if !self.tmp.as_os_str().is_empty() {
            self.file = None;
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn entries(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn atomic_write_replaces_and_leaves_no_temporary() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("out.txt");
        atomic_write(&p, b"first").unwrap();
        atomic_write(&p, b"second").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"second");
        assert_eq!(entries(d.path()), ["out.txt"]);
    }

    #[test]
    fn dropped_without_commit_leaves_the_target_intact() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("out.txt");
        std::fs::write(&p, b"old").unwrap();
        {
            let mut f = atomic_create(&p).unwrap();
            f.write_all(b"half of the new").unwrap();
            // a serializer failing here drops the file
        }
        assert_eq!(std::fs::read(&p).unwrap(), b"old");
        assert_eq!(entries(d.path()), ["out.txt"]);
    }

    /// A writer whose sink fails after some bytes, like a disk filling up.
    struct FailAfter<'a> {
        inner: &'a mut AtomicFile,
        left: usize,
    }

    impl Write for FailAfter<'_> {
        fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
            if self.left == 0 {
                let e = io::Error::new(io::ErrorKind::StorageFull, "No space left on device");
                // route the failure through the file, as the OS would
                return self.inner.note(Err(e));
            }
            let n = buf.len().min(self.left);
            self.left -= n;
            self.inner.write(&buf[..n])
        }
        fn flush(&mut self) -> io::Result<()> {
            self.inner.flush()
        }
    }

    #[test]
    fn a_failed_write_is_remembered_and_commit_refuses() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("out.bin");
        std::fs::write(&p, b"previous report").unwrap();
        let mut f = atomic_create(&p).unwrap();
        let err = FailAfter {
            inner: &mut f,
            left: 4,
        }
        .write_all(&[7u8; 64])
        .unwrap_err();
        assert_eq!(err.kind(), io::ErrorKind::StorageFull);
        // a caller that swallowed the error still cannot publish the stub
        assert_eq!(
            f.first_error().map(|e| e.kind()),
            Some(io::ErrorKind::StorageFull)
        );
        assert_eq!(f.commit().unwrap_err().kind(), io::ErrorKind::StorageFull);
        assert_eq!(std::fs::read(&p).unwrap(), b"previous report");
        assert_eq!(entries(d.path()), ["out.bin"]);
    }

    #[test]
    fn missing_directory_fails_without_creating_anything() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("no/such/dir/out.txt");
        assert_eq!(
            atomic_write(&p, b"x").unwrap_err().kind(),
            io::ErrorKind::NotFound
        );
        assert!(entries(d.path()).is_empty());
    }

    #[cfg(unix)]
    #[test]
    fn writes_through_a_symlink_and_keeps_permissions() {
        use std::os::unix::fs::PermissionsExt;
        let d = tempfile::tempdir().unwrap();
        let real = d.path().join("real.txt");
        std::fs::write(&real, b"old").unwrap();
        std::fs::set_permissions(&real, std::fs::Permissions::from_mode(0o640)).unwrap();
        let link = d.path().join("link.txt");
        std::os::unix::fs::symlink(&real, &link).unwrap();
        atomic_write(&link, b"new").unwrap();
        assert!(std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink());
        assert_eq!(std::fs::read(&real).unwrap(), b"new");
        let mode = std::fs::metadata(&real).unwrap().permissions().mode();
        assert_eq!(mode & 0o777, 0o640);
    }

    #[test]
    fn concurrent_writers_each_publish_a_whole_file() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("out.bin");
        let payloads: Vec<Vec<u8>> = (0..4u8).map(|i| vec![i; 200_000]).collect();
        std::thread::scope(|s| {
            for b in &payloads {
                let p = &p;
                s.spawn(move || atomic_write(p, b).unwrap());
            }
        });
        let got = std::fs::read(&p).unwrap();
        assert!(payloads.contains(&got), "a mix of writers' bytes");
        assert_eq!(entries(d.path()), ["out.bin"]);
    }

    #[test]
    fn same_file_sees_hard_links_and_symlinks() {
        let d = tempfile::tempdir().unwrap();
        let a = d.path().join("a");
        std::fs::write(&a, b"x").unwrap();
        let hard = d.path().join("hard");
        std::fs::hard_link(&a, &hard).unwrap();
        let other = d.path().join("other");
        std::fs::write(&other, b"x").unwrap();
        assert!(same_file(&a, &a));
        #[cfg(unix)]
        {
            assert!(same_file(&a, &hard));
            let soft = d.path().join("soft");
            std::os::unix::fs::symlink(&a, &soft).unwrap();
            assert!(same_file(&soft, &hard));
        }
        assert!(!same_file(&a, &other));
        assert!(!same_file(&a, d.path().join("missing")));
    }

    #[test]
    fn non_regular_inputs_are_refused_by_kind() {
        let d = tempfile::tempdir().unwrap();
        let e = open_regular(d.path()).unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::InvalidInput);
        assert!(e.to_string().contains("is a directory"), "{e}");
        assert_eq!(
            open_regular(d.path().join("missing")).unwrap_err().kind(),
            io::ErrorKind::NotFound
        );
        #[cfg(unix)]
        {
            let z = d.path().join("zero");
            std::os::unix::fs::symlink("/dev/zero", &z).unwrap();
            let e = read_regular(&z, u64::MAX).unwrap_err();
            assert!(e.to_string().contains("is a character device"), "{e}");
            let sock = d.path().join("sock");
            let _l = std::os::unix::net::UnixListener::bind(&sock).unwrap();
            let e = open_regular(&sock).unwrap_err();
            assert!(e.to_string().contains("is a socket"), "{e}");
        }
    }

    #[test]
    fn reads_are_capped() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("t.json");
        std::fs::write(&p, [b'x'; 100]).unwrap();
        assert_eq!(read_regular(&p, 100).unwrap().len(), 100);
        let e = read_regular(&p, 99).unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::InvalidData);
        assert_eq!(read_text(&p).unwrap().len(), 100);
    }
}
