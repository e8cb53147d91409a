//! One writer per folder: an advisory lock (`flock`) on a hidden sibling file of the folder,
//! `.name.lock`. A sibling, not a file inside, because an output folder is exchanged whole with
//! its staging folder when a run finishes; the lock stays with the name.
//!
//! A run holds its output folder (or its shard folder) exclusively from before its first unit
//! until its last file is in place, and its cache shared (runs of different experiments share a
//! cache; every unit file in it is written atomically, and two runs that compute the same unit
//! write the same bytes). Clearing or pruning the cache takes it exclusively. A lock that is held
//! is not waited for: the second run stops at once with one line naming the holder's pid, since
//! two runs into one folder are a mistake the user should hear about, not a queue; waiting
//! would hide that one run's outputs are about to be replaced by the other's. The one exception
//! is a run's shared lock of its cache ([`FolderLock::shared_after_cleanup`]): sharing a cache is
//! intended, and its only exclusive holder is a short cleanup (another run pruning as it ends,
//! or `qavoid cache`), so a run that starts meanwhile waits for it, for up to about ten seconds
//! ([`CLEANUP_WAIT`]), instead of failing for what the user did not do.
//!
//! The lock file is left in place when the lock is released (removing it would let a third run
//! lock a new file while a second still holds the old one); while held exclusively, it holds
//! the holder's pid. An exclusive holder writes its pid just after taking the lock and clears it
//! just before letting go, so a refused run that finds no pid waits a moment ([`PID_WAIT`]) for
//! one to appear, and tries the lock once more if none does: the holder may have just let go.

use std::fs::{File, OpenOptions, TryLockError};
use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// How a refused run waits for the exclusive holder's pid to appear in the lock file (a shared
/// holder writes none) before it tries the lock once more: this many looks, [`PID_POLL`] apart
/// (counted, not timed: the library reads no clock), about 200 ms in all.
pub const PID_WAIT: u32 = 100;

/// The pause between two looks for the holder's pid.
pub const PID_POLL: Duration = Duration::from_millis(2);

/// How a run waits for its cache while another process holds it exclusively (pruning or
/// clearing it) before it is refused: this many attempts, [`CLEANUP_POLL`] apart (counted, not
/// timed), about ten seconds in all.
pub const CLEANUP_WAIT: u32 = 1000;

/// The pause between two attempts on a cache being cleaned up.
pub const CLEANUP_POLL: Duration = Duration::from_millis(10);

/// Why a folder could not be locked.
#[derive(Debug, thiserror::Error)]
pub enum LockError {
    /// Another process holds the lock.
    #[error("{} is in use by another qavoid run{}: {hint}", dir.display(), holder.map(|p| format!(" (pid {p})")).unwrap_or_default())]
    Held {
        /// The folder.
        dir: PathBuf,
        /// The pid of the exclusive holder, when it is one (shared holders are not named).
        holder: Option<u32>,
        /// What the user can do, e.g. "wait for it to finish, or write to another --out".
        hint: &'static str,
    },
    /// The lock file could not be created, opened or locked.
    #[error("locking {}", path.display())]
    Io {
        /// The lock file.
        path: PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
}

/// A held lock on a folder; released when dropped (or when the process ends, however it ends).
#[derive(Debug)]
pub struct FolderLock {
    file: File,
    exclusive: bool,
}

impl Drop for FolderLock {
    /// An exclusive holder clears its pid while it still holds the lock, so that a later
    /// refusal never names a process that is gone (only a holder killed outright leaves its pid).
    fn drop(&mut self) {
        if self.exclusive {
            let _ = self.file.set_len(0);
        }
    }
}

/// The lock file of `dir`: its hidden sibling `.name.lock`.
///
/// ```
/// use std::path::Path;
/// assert_eq!(qavoid::lock::lock_path(Path::new("results/fig7")), Path::new("results/.fig7.lock"));
/// ```
pub fn lock_path(dir: &Path) -> PathBuf {
    let name = dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into());
    dir.with_file_name(format!(".{name}.lock"))
}

impl FolderLock {
    /// Locks `dir` for this process alone (creating its parent folders if needed, as writing the
    /// folder would), and records this process's pid in the lock file.
    pub fn exclusive(dir: &Path, hint: &'static str) -> Result<FolderLock, LockError> {
        let (path, mut file) = open(dir)?;
        take(dir, &path, &mut file, hint, File::try_lock)?;
        let io = |source| LockError::Io { path: path.clone(), source };
        file.set_len(0).map_err(io)?;
        file.write_all(std::process::id().to_string().as_bytes()).map_err(io)?;
        Ok(FolderLock { file, exclusive: true })
    }

    /// Locks `dir` shared: other shared holders may use it too, an exclusive one may not.
    pub fn shared(dir: &Path, hint: &'static str) -> Result<FolderLock, LockError> {
        let (path, mut file) = open(dir)?;
        take(dir, &path, &mut file, hint, File::try_lock_shared)?;
        Ok(FolderLock { file, exclusive: false })
    }

    /// [`FolderLock::shared`], tried `attempts` more times, [`CLEANUP_POLL`] apart, while an
    /// exclusive holder keeps it: how a run takes its cache, whose exclusive holders are short
    /// cleanups ([`CLEANUP_WAIT`] attempts). Refused as `shared` is when the holder outlasts
    /// them; any other error at once.
    pub fn shared_after_cleanup(
        dir: &Path,
        hint: &'static str,
        attempts: u32,
    ) -> Result<FolderLock, LockError> {
        let mut left = attempts;
        loop {
            match FolderLock::shared(dir, hint) {
                Err(LockError::Held { .. }) if left > 0 => {
                    left -= 1;
                    std::thread::sleep(CLEANUP_POLL);
                }
                taken => return taken,
            }
        }
    }
}

/// Takes the lock of `dir` (its file `file` at `path`) by `attempt`, not waiting for a holder to
/// finish: refused, with the holder's pid when the file records one ([`holder`]); tried once
/// more when none appears, since the holder may have just let go.
fn take(
    dir: &Path,
    path: &Path,
    file: &mut File,
    hint: &'static str,
    attempt: fn(&File) -> Result<(), TryLockError>,
) -> Result<(), LockError> {
    let held = |holder| LockError::Held { dir: dir.to_owned(), holder, hint };
    let mut taken = attempt(file);
    if matches!(taken, Err(TryLockError::WouldBlock)) {
        if let Some(pid) = holder(file) {
            return Err(held(Some(pid)));
        }
        taken = attempt(file);
    }
    match taken {
        Ok(()) => Ok(()),
        Err(TryLockError::WouldBlock) => Err(held(None)),
        Err(TryLockError::Error(source)) => Err(LockError::Io { path: path.to_owned(), source }),
    }
}

fn open(dir: &Path) -> Result<(PathBuf, File), LockError> {
    let path = lock_path(dir);
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(|source| LockError::Io { path: path.clone(), source })?;
    }
    let file = OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(&path)
        .map_err(|source| LockError::Io { path: path.clone(), source })?;
    Ok((path, file))
}

/// The pid the lock file records, looked for [`PID_WAIT`] times (an exclusive holder writes it
/// just after taking the lock); `None` when none appears (a shared holder, or a holder that has
/// just let go).
fn holder(file: &mut File) -> Option<u32> {
    for look in 0..PID_WAIT {
        if look > 0 {
            std::thread::sleep(PID_POLL);
        }
        let mut text = String::new();
        let read = file.rewind().and_then(|()| file.read_to_string(&mut text));
        if let Some(pid) = read.ok().and_then(|_| text.trim().parse().ok()) {
            return Some(pid);
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fresh scratch folder of this process, and the output folder `out` in it.
    fn scratch(name: &str) -> (PathBuf, PathBuf) {
        let root = std::env::temp_dir().join(format!("qavoid-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let dir = root.join("out");
        (root, dir)
    }

    #[test]
    fn a_second_exclusive_lock_is_refused_naming_the_holder_and_granted_after_release() {
        let (root, dir) = scratch("lock");
        let first = FolderLock::exclusive(&dir, "wait").expect("free");
        // flock locks belong to the open file description: a second open in this process
        // conflicts just as another process's would.
        let err = FolderLock::exclusive(&dir, "wait for it").expect_err("held");
        let pid = std::process::id();
        assert_eq!(
            err.to_string(),
            format!("{} is in use by another qavoid run (pid {pid}): wait for it", dir.display())
        );
        assert!(
            matches!(FolderLock::shared(&dir, "x"), Err(LockError::Held { holder: Some(p), .. }) if p == pid)
        );
        drop(first);
        let a = FolderLock::shared(&dir, "x").expect("free again");
        let b = FolderLock::shared(&dir, "x").expect("shared with another reader");
        assert!(matches!(FolderLock::exclusive(&dir, "x"), Err(LockError::Held { .. })));
        drop((a, b));
        FolderLock::exclusive(&dir, "x").expect("free at last");
        assert!(!dir.exists(), "locking creates no folder, only the sibling lock file");
        assert!(lock_path(&dir).is_file());
        std::fs::remove_dir_all(&root).unwrap();
    }

    /// A refused run finds the lock file empty while the holder is between taking the lock and
    /// writing its pid, or between clearing it and letting go: it waits for the pid, and takes a
    /// lock let go meanwhile. (Without the wait the first refusal names no one, and the second
    /// run is refused a free folder.)
    #[test]
    fn a_refusal_waits_for_the_holders_pid_and_takes_a_lock_let_go_meanwhile() {
        use std::time::Duration;
        let (root, dir) = scratch("lock-wait");
        let first = FolderLock::exclusive(&dir, "x").expect("free");
        first.file.set_len(0).unwrap();
        let path = lock_path(&dir);
        let writer = std::thread::spawn(move || {
            std::thread::sleep(Duration::from_millis(40));
            std::fs::write(path, "4242").unwrap();
        });
        let err = FolderLock::exclusive(&dir, "x").expect_err("held");
        assert!(matches!(err, LockError::Held { holder: Some(4242), .. }), "{err}");
        writer.join().unwrap();
        first.file.set_len(0).unwrap();
        let letting_go = std::thread::spawn(move || {
            std::thread::sleep(Duration::from_millis(40));
            drop(first);
        });
        let second = FolderLock::exclusive(&dir, "x").expect("let go while the second waited");
        letting_go.join().unwrap();
        drop(second);
        std::fs::remove_dir_all(&root).unwrap();
    }

    /// A run's cache lock waits out a cleanup (an exclusive holder that lets go within the
    /// attempts), and is refused, naming the holder, by one that outlasts them; with no attempts
    /// it is `shared`, refused at once. (Without the wait, a run that starts while another prunes
    /// the shared cache fails: the race `tests/plans.rs` met with runs sharing one cache.)
    #[test]
    fn a_cache_lock_waits_out_a_cleanup_and_is_refused_by_a_longer_one() {
        use std::time::Duration;
        let (root, dir) = scratch("lock-cleanup");
        let pid = std::process::id();
        let cleanup = FolderLock::exclusive(&dir, "x").expect("free");
        let refused = |attempts| FolderLock::shared_after_cleanup(&dir, "x", attempts);
        assert!(matches!(refused(0), Err(LockError::Held { holder: Some(p), .. }) if p == pid));
        // 5 attempts, 10 ms apart: a cleanup that lasts them out is still refused.
        assert!(matches!(refused(5), Err(LockError::Held { holder: Some(p), .. }) if p == pid));
        let done = std::thread::spawn(move || {
            std::thread::sleep(Duration::from_millis(60));
            drop(cleanup);
        });
        let run = FolderLock::shared_after_cleanup(&dir, "x", CLEANUP_WAIT).expect("waited out the cleanup");
        done.join().unwrap();
        let other = FolderLock::shared_after_cleanup(&dir, "x", 0).expect("shared with another run");
        drop((run, other));
        std::fs::remove_dir_all(&root).unwrap();
    }
}
