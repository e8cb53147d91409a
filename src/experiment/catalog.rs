//! The catalog of studies: the files of an experiments folder, by id, and the groups that name
//! several at once (`all`, `ablations`).

use std::path::{Path, PathBuf};

/// Why a study id could not be found.
#[derive(Debug, thiserror::Error)]
pub enum CatalogError {
    /// The experiments folder cannot be read.
    #[error("reading {}", dir.display())]
    Read {
        /// The folder.
        dir: PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// No file for this id.
    #[error("no experiment {id:?}: {} does not exist (known: {known}, and the groups all, ablations)", path.display())]
    Unknown {
        /// The id asked for.
        id: String,
        /// The file it would be.
        path: PathBuf,
        /// The ids the folder holds, comma-separated (or "none").
        known: String,
    },
    /// A group that names no file.
    #[error("no experiments in {}", .0.display())]
    Empty(PathBuf),
}

/// A folder of study files (`<id>.toml`).
#[derive(Clone, Debug)]
pub struct Catalog {
    dir: PathBuf,
}

impl Catalog {
    /// The catalog of `dir` (read when asked).
    pub fn new(dir: &Path) -> Catalog {
        Catalog { dir: dir.to_owned() }
    }

    /// Every id in the folder, sorted.
    pub fn ids(&self) -> Result<Vec<String>, CatalogError> {
        let entries = std::fs::read_dir(&self.dir)
            .map_err(|source| CatalogError::Read { dir: self.dir.clone(), source })?;
        let mut ids: Vec<String> = entries
            .filter_map(|e| e.ok())
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|x| x == "toml"))
            .filter_map(|p| p.file_stem().map(|s| s.to_string_lossy().into_owned()))
            .collect();
        ids.sort();
        Ok(ids)
    }

    /// The file of study `id`, which must exist.
    pub fn path(&self, id: &str) -> Result<PathBuf, CatalogError> {
        let path = self.file(id);
        if !path.is_file() {
            let known = self.ids().unwrap_or_default();
            return Err(CatalogError::Unknown {
                id: id.to_owned(),
                path,
                known: if known.is_empty() { "none".into() } else { known.join(", ") },
            });
        }
        Ok(path)
    }

    /// Where the file of study `id` would be.
    pub fn file(&self, id: &str) -> PathBuf {
        self.dir.join(format!("{id}.toml"))
    }

    /// The ids a group names (`all`: every study; `ablations`: those whose id starts with
    /// `ablation_`), or `None` if `name` is not a group.
    pub fn group(&self, name: &str) -> Result<Option<Vec<String>>, CatalogError> {
        let ids = match name {
            "all" => self.ids()?,
            "ablations" => self.ids()?.into_iter().filter(|i| i.starts_with("ablation_")).collect(),
            _ => return Ok(None),
        };
        if ids.is_empty() {
            return Err(CatalogError::Empty(self.dir.clone()));
        }
        Ok(Some(ids))
    }
}
