//! Atomic file output: every file is written to a temporary sibling and renamed into place, so an
//! interrupted or failed run never leaves a partial file under its final name, and a finished
//! folder replaces the previous one in one step. Each file is flushed to the disk before its
//! rename, and an output folder's entries before and after its swap ([`replace_dir`]), so a
//! finished output folder also survives a crash of the machine.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

/// A file operation that failed: what was being done, to which path, and the operating system's
/// error as the source.
#[derive(Debug, thiserror::Error)]
pub enum FileError {
    /// An I/O call failed.
    #[error("{action} {}", path.display())]
    Io {
        /// What was being done ("creating", "writing", "reading", …).
        action: &'static str,
        /// The path it was done to.
        path: PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// A rename of a finished file or folder onto its final name failed.
    #[error("renaming {} to {}", from.display(), to.display())]
    Rename {
        /// The finished temporary.
        from: PathBuf,
        /// Its final name.
        to: PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// An output folder that is a file.
    #[error("--out {} is a file, not a folder", .0.display())]
    NotAFolder(PathBuf),
    /// An output folder that holds files of someone else's.
    #[error("--out {} is a folder that holds no qavoid manifest.json: refusing to replace it (name an empty or new folder)", .0.display())]
    Foreign(PathBuf),
    /// An output folder whose staging sibling cannot be created.
    #[error("cannot write the outputs to {}: creating {}", dir.display(), staging.display())]
    Unwritable {
        /// The output folder.
        dir: PathBuf,
        /// Its staging sibling.
        staging: PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
}

impl FileError {
    /// A closure that wraps an `io::Error` of `action` on `path`.
    pub fn io(action: &'static str, path: &Path) -> impl FnOnce(std::io::Error) -> FileError {
        let path = path.to_owned();
        move |source| FileError::Io { action, path, source }
    }
}

/// The temporary sibling used while `path` is being written (`name.ext` -> `.name.tmp-PID.ext`):
/// the process id keeps two processes that write the same file (two runs sharing a seed cache)
/// off each other's temporary. The extension is kept last because some writers (plotters'
/// bitmap backend) pick the format from it.
///
/// ```
/// use std::path::Path;
/// let tmp = qavoid::atomic::tmp_path(Path::new("results/fig7/summary.json"));
/// let pid = std::process::id();
/// assert_eq!(tmp, Path::new(&format!("results/fig7/.summary.tmp-{pid}.json")));
/// ```
pub fn tmp_path(path: &Path) -> PathBuf {
    let stem = path.file_stem().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let pid = std::process::id();
    match path.extension() {
        Some(ext) => path.with_file_name(format!(".{stem}.tmp-{pid}.{}", ext.to_string_lossy())),
        None => path.with_file_name(format!(".{stem}.tmp-{pid}")),
    }
}

/// Renames a finished temporary file onto its final name. The rename is atomic; it is durable
/// (it survives a crash of the machine, not only of the process) once the folder is flushed,
/// which [`replace_dir`] does for an output folder. A cache entry is left unflushed: losing one
/// costs its recomputation, and a folder flush per entry would cost seconds over a whole run.
pub fn commit(tmp: &Path, path: &Path) -> Result<(), FileError> {
    fs::rename(tmp, path).map_err(|source| FileError::Rename {
        from: tmp.to_owned(),
        to: path.to_owned(),
        source,
    })
}

/// The folder that holds `path` (`.` for a bare name).
fn parent(path: &Path) -> &Path {
    path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."))
}

/// `dir` and every folder inside it flushed ([`sync_dir`]): a finished output folder's entries.
fn sync_tree(dir: &Path) -> Result<(), FileError> {
    for entry in fs::read_dir(dir).map_err(FileError::io("reading", dir))? {
        let entry = entry.map_err(FileError::io("reading", dir))?;
        if entry.file_type().map_err(FileError::io("reading", &entry.path()))?.is_dir() {
            sync_tree(&entry.path())?;
        }
    }
    sync_dir(dir)
}

/// Flushes `dir`'s entries to the disk (an fsync of the folder: what makes a rename into it
/// durable). A filesystem that cannot sync a folder (it answers "invalid" or "unsupported") is
/// left as it is; any other failure is an error.
fn sync_dir(dir: &Path) -> Result<(), FileError> {
    #[cfg(unix)]
    if let Err(e) = fs::File::open(dir).and_then(|d| d.sync_all()) {
        use std::io::ErrorKind::{InvalidInput, Unsupported};
        if !matches!(e.kind(), InvalidInput | Unsupported) {
            return Err(FileError::io("syncing", dir)(e));
        }
    }
    Ok(())
}

/// Writes `bytes` to `path` atomically (temporary file, fsync, rename; see [`commit`] on the
/// folder's flush): afterwards `path` holds exactly `bytes` and no temporary is left beside it;
/// on error the temporary is removed and `path` is untouched.
///
/// ```
/// use std::fs;
/// let dir = std::env::temp_dir().join(format!("qavoid-doc-atomic-{}", std::process::id()));
/// fs::create_dir_all(&dir).unwrap();
/// let path = dir.join("out.csv");
/// qavoid::atomic::write(&path, b"a,b\n1,2\n").unwrap();
/// assert_eq!(fs::read(&path).unwrap(), b"a,b\n1,2\n");
/// let names: Vec<_> = fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name()).collect();
/// assert_eq!(names, ["out.csv"], "no temporary file is left");
/// fs::remove_dir_all(&dir).unwrap();
/// ```
pub fn write(path: &Path, bytes: &[u8]) -> Result<(), FileError> {
    let tmp = tmp_path(path);
    let result = (|| -> Result<(), FileError> {
        let mut f = fs::File::create(&tmp).map_err(FileError::io("creating", &tmp))?;
        f.write_all(bytes).map_err(FileError::io("writing", &tmp))?;
        f.sync_all().map_err(FileError::io("syncing", &tmp))?;
        Ok(())
    })();
    if let Err(e) = result {
        let _ = fs::remove_file(&tmp);
        return Err(e);
    }
    commit(&tmp, path)
}

/// Runs `render` against the temporary sibling of `path`, flushes what it wrote to the disk, then
/// renames it into place as [`write()`] does; on error the temporary file is removed and `path` is
/// untouched. `render`'s error type must hold a `FileError` (for the flush and the rename).
pub fn write_with<E: From<FileError>>(
    path: &Path,
    render: impl FnOnce(&Path) -> Result<(), E>,
) -> Result<(), E> {
    let tmp = tmp_path(path);
    let rendered = render(&tmp).and_then(|()| {
        let synced = fs::File::open(&tmp).and_then(|f| f.sync_all());
        Ok(synced.map_err(FileError::io("syncing", &tmp))?)
    });
    if let Err(e) = rendered {
        let _ = fs::remove_file(&tmp);
        return Err(e);
    }
    Ok(commit(&tmp, path)?)
}

/// A hidden sibling of `dir` used while it is being replaced (`.name.what`).
fn sibling(dir: &Path, what: &str) -> PathBuf {
    let name = dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into());
    dir.with_file_name(format!(".{name}.{what}"))
}

/// The folder this run's outputs are assembled in before [`replace_dir`] puts it in place of
/// `dir`: its hidden sibling `.name.staging-PID`, this process's own, so that no other run's
/// cleanup can remove it.
///
/// ```
/// use std::path::Path;
/// let staging = qavoid::atomic::staging_dir(Path::new("results/fig7"));
/// assert_eq!(staging, Path::new(&format!("results/.fig7.staging-{}", std::process::id())));
/// ```
pub fn staging_dir(dir: &Path) -> PathBuf {
    sibling(dir, &format!("staging-{}", std::process::id()))
}

/// Removes the staging siblings of `dir` that runs killed before they finished left behind
/// (`.name.staging-PID`). Only for the holder of `dir`'s lock ([`crate::lock`]): no other run is
/// then writing them. (A set-aside `.name.old-PID`, which only the fallback without an atomic
/// exchange makes, may hold the previous outputs, and is left for the user.)
pub fn remove_leftovers(dir: &Path) {
    let name = dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into());
    let prefixes = [format!(".{name}.staging-")];
    let parent = match dir.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let Ok(entries) = fs::read_dir(parent) else { return };
    for entry in entries.flatten() {
        let file_name = entry.file_name().to_string_lossy().into_owned();
        if prefixes.iter().any(|p| file_name.starts_with(p.as_str())) {
            let _ = fs::remove_dir_all(entry.path());
        }
    }
}

/// Checks, before any work, that a run's outputs can go to `dir`: it does not exist, or it is a
/// folder that is empty or holds a previous run's outputs (a `manifest.json`), which it will
/// replace; and its staging sibling can be created. Leaves nothing behind, and touches no
/// other run's files.
pub fn check_output_dir(dir: &Path) -> Result<(), FileError> {
    if dir.exists() {
        if !dir.is_dir() {
            return Err(FileError::NotAFolder(dir.to_owned()));
        }
        let empty = fs::read_dir(dir).map_err(FileError::io("reading", dir))?.next().is_none();
        if !empty && !dir.join("manifest.json").is_file() {
            return Err(FileError::Foreign(dir.to_owned()));
        }
    }
    let staging = staging_dir(dir);
    fs::create_dir_all(&staging).map_err(|source| FileError::Unwritable {
        dir: dir.to_owned(),
        staging: staging.clone(),
        source,
    })?;
    fs::remove_dir_all(&staging).map_err(FileError::io("removing", &staging))
}

/// Puts the finished folder `staging` in place of `dir`. On Linux the two are exchanged in one
/// step (renameat2 with RENAME_EXCHANGE), so that `dir` holds the previous complete outputs or
/// the new ones, never a mix; elsewhere (or on a filesystem without the exchange) the old folder
/// is renamed aside first. The old outputs are then removed.
pub fn replace_dir(staging: &Path, dir: &Path) -> Result<(), FileError> {
    // The files were flushed as they were written (`write`, `write_with`); their folders' entries
    // now, and after the swap the folder that holds `dir`, so the swap is durable.
    sync_tree(staging)?;
    if !dir.exists() {
        commit(staging, dir)?;
        return sync_dir(parent(dir));
    }
    if exchange(staging, dir).is_ok() {
        // `staging` now holds the previous outputs.
        sync_dir(parent(dir))?;
        return fs::remove_dir_all(staging).map_err(FileError::io("removing", staging));
    }
    let old = sibling(dir, &format!("old-{}", std::process::id()));
    let _ = fs::remove_dir_all(&old);
    commit(dir, &old)?;
    commit(staging, dir)?;
    sync_dir(parent(dir))?;
    fs::remove_dir_all(&old).map_err(FileError::io("removing", &old))
}

#[cfg(target_os = "linux")]
fn exchange(a: &Path, b: &Path) -> std::io::Result<()> {
    use std::ffi::CString;
    use std::os::unix::ffi::OsStrExt;
    let c = |p: &Path| {
        CString::new(p.as_os_str().as_bytes())
            .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidInput, e))
    };
    let (a, b) = (c(a)?, c(b)?);
    // SAFETY: both paths are valid NUL-terminated strings that outlive the call.
    let r = unsafe {
        libc::renameat2(libc::AT_FDCWD, a.as_ptr(), libc::AT_FDCWD, b.as_ptr(), libc::RENAME_EXCHANGE)
    };
    if r == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error())
    }
}

#[cfg(not(target_os = "linux"))]
fn exchange(_: &Path, _: &Path) -> std::io::Result<()> {
    Err(std::io::Error::from(std::io::ErrorKind::Unsupported))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replacing_a_folder_swaps_it_whole() {
        let root = std::env::temp_dir().join(format!("qavoid-atomic-{}", std::process::id()));
        let _ = fs::remove_dir_all(&root);
        let dir = root.join("out");
        fs::create_dir_all(&dir).unwrap();
        fs::write(dir.join("manifest.json"), "old").unwrap();
        fs::write(dir.join("stale.csv"), "old").unwrap();
        check_output_dir(&dir).unwrap();
        let staging = staging_dir(&dir);
        fs::create_dir_all(&staging).unwrap();
        fs::write(staging.join("manifest.json"), "new").unwrap();
        replace_dir(&staging, &dir).unwrap();
        assert_eq!(fs::read_to_string(dir.join("manifest.json")).unwrap(), "new");
        assert!(!dir.join("stale.csv").exists(), "the previous outputs are gone whole");
        assert!(!staging.exists());
        let names: Vec<_> = fs::read_dir(&root).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(names, vec![std::ffi::OsString::from("out")], "nothing left beside it");
        // A folder of someone else's files is refused before any work.
        fs::write(root.join("out/notes.txt"), "mine").unwrap();
        fs::remove_file(root.join("out/manifest.json")).unwrap();
        let e = check_output_dir(&dir).unwrap_err().to_string();
        assert!(e.contains("refusing to replace"), "{e}");
        fs::remove_dir_all(&root).unwrap();
    }
}
