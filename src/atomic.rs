//! Atomic file output: every file is written to a temporary sibling and renamed into place, so an
//! interrupted or failed run never leaves a partial file under its final name, and a finished
//! folder replaces the previous one in one step.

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
pub fn tmp_path(path: &Path) -> PathBuf {
    let stem = path.file_stem().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let pid = std::process::id();
    match path.extension() {
        Some(ext) => path.with_file_name(format!(".{stem}.tmp-{pid}.{}", ext.to_string_lossy())),
        None => path.with_file_name(format!(".{stem}.tmp-{pid}")),
    }
}

/// Renames a finished temporary file onto its final name.
pub fn commit(tmp: &Path, path: &Path) -> Result<(), FileError> {
    fs::rename(tmp, path).map_err(|source| FileError::Rename {
        from: tmp.to_owned(),
        to: path.to_owned(),
        source,
    })
}

/// Writes `bytes` to `path` atomically (temporary file, fsync, rename).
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

/// Runs `render` against the temporary sibling of `path`, then renames it into place; on error the
/// temporary file is removed and `path` is untouched. `render`'s error type must hold a
/// `FileError` (for the rename).
pub fn write_with<E: From<FileError>>(
    path: &Path,
    render: impl FnOnce(&Path) -> Result<(), E>,
) -> Result<(), E> {
    let tmp = tmp_path(path);
    if let Err(e) = render(&tmp) {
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

/// The folder a run's outputs are assembled in before `replace_dir` puts it in place of `dir`.
pub fn staging_dir(dir: &Path) -> PathBuf {
    sibling(dir, "staging")
}

/// Checks, before any work, that a run's outputs can go to `dir`: it does not exist, or it is a
/// folder that is empty or holds a previous run's outputs (a `manifest.json`), which it will
/// replace; and its staging sibling can be created. Leaves nothing behind.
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
    let _ = fs::remove_dir_all(&staging);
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
    if !dir.exists() {
        return commit(staging, dir);
    }
    if exchange(staging, dir).is_ok() {
        // `staging` now holds the previous outputs.
        return fs::remove_dir_all(staging).map_err(FileError::io("removing", staging));
    }
    let old = sibling(dir, "old");
    let _ = fs::remove_dir_all(&old);
    commit(dir, &old)?;
    commit(staging, dir)?;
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
