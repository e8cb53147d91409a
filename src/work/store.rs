//! Unit stores: a folder of finished work units ([`super::Work`]), one file each, written
//! atomically. The resume cache is one; a shard's output folder is another, read back by `merge`.
//!
//! A unit file is `QAVOIDU1`, then little-endian: the build fingerprint (u64), the unit's
//! fingerprint (u64) and seed (u32), the payload's length (u64), the payload (postcard), and
//! FNV-1a 64 of everything before it. A unit is reused only when all of these match: the same
//! configuration, the same seed and the same build of qavoid.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use rayon::prelude::*;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use super::{fnv1a64, units_fingerprint, Shard, UnitKey, Work};
use crate::atomic::{self, FileError};

const MAGIC: &[u8; 8] = b"QAVOIDU1";

/// Why storing, gathering or merging units failed. Each names the folder or unit.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    /// A file operation failed.
    #[error(transparent)]
    File(#[from] FileError),
    /// A unit could not be encoded (a value that its format cannot hold).
    #[error("encoding a work unit")]
    Encode(#[source] postcard::Error),
    /// A shard manifest could not be written or parsed.
    #[error("{what} {}", path.display())]
    Manifest {
        /// "writing" or "parsing".
        what: &'static str,
        /// The manifest's path.
        path: PathBuf,
        /// The JSON error.
        #[source]
        source: serde_json::Error,
    },
    /// A folder passed to `merge` that is not a shard folder.
    #[error("{} is not a shard folder: cannot read {}", dir.display(), path.display())]
    NotAShard {
        /// The folder.
        dir: PathBuf,
        /// Its missing or unreadable `shard.json`.
        path: PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// The shard folders do not make up this study's units (named in the message).
    #[error("{0}")]
    Mismatch(String),
}

/// The fingerprint of a build: FNV-1a of its executable's bytes (the caller passes its own
/// executable), so that a unit computed by other code (another revision, a modified tree) is
/// never taken for this one's.
pub fn build_fingerprint(exe: &Path) -> Result<u64, StoreError> {
    let bytes = std::fs::read(exe).map_err(FileError::io("reading", exe))?;
    Ok(fnv1a64(&bytes))
}

/// Encodes one unit file.
pub fn encode<T: Serialize>(build: u64, key: &UnitKey, unit: &T) -> Result<Vec<u8>, StoreError> {
    let payload = postcard::to_allocvec(unit).map_err(StoreError::Encode)?;
    let mut b = Vec::with_capacity(payload.len() + 44);
    b.extend_from_slice(MAGIC);
    b.extend_from_slice(&build.to_le_bytes());
    b.extend_from_slice(&key.fingerprint.to_le_bytes());
    b.extend_from_slice(&key.seed.to_le_bytes());
    b.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    b.extend_from_slice(&payload);
    let sum = fnv1a64(&b);
    b.extend_from_slice(&sum.to_le_bytes());
    Ok(b)
}

/// Why a unit file cannot be used.
#[derive(Debug, PartialEq)]
pub enum Unusable {
    /// Not a unit file, truncated, or its checksum does not match.
    Corrupt(String),
    /// Computed by another build of qavoid.
    OtherBuild,
    /// Another unit's file (another configuration or seed).
    OtherUnit,
}

/// Decodes one unit file, checking that it is intact and is `key`'s, computed by `build`.
pub fn decode<T: DeserializeOwned>(bytes: &[u8], build: u64, key: &UnitKey) -> Result<T, Unusable> {
    let corrupt = |m: &str| Unusable::Corrupt(m.to_owned());
    if bytes.len() < 44 || &bytes[..8] != MAGIC {
        return Err(corrupt("not a qavoid unit file"));
    }
    let (body, sum) = bytes.split_at(bytes.len() - 8);
    if fnv1a64(body) != u64::from_le_bytes(sum.try_into().expect("8 bytes")) {
        return Err(corrupt("checksum mismatch"));
    }
    let u64_at = |i: usize| u64::from_le_bytes(body[i..i + 8].try_into().expect("8 bytes"));
    let seed = u32::from_le_bytes(body[24..28].try_into().expect("4 bytes"));
    if u64_at(16) != key.fingerprint || seed != key.seed {
        return Err(Unusable::OtherUnit);
    }
    if u64_at(8) != build {
        return Err(Unusable::OtherBuild);
    }
    let len = u64_at(28) as usize;
    if body.len() != 36 + len {
        return Err(corrupt("length mismatch"));
    }
    postcard::from_bytes(&body[36..]).map_err(|e| Unusable::Corrupt(format!("payload: {e}")))
}

/// A folder of unit files.
#[derive(Clone, Debug)]
pub struct Store {
    /// The folder.
    pub dir: PathBuf,
    /// The fingerprint of the build whose units this store reads and writes (the caller's: FNV-1a
    /// of the executable, so that units of other code are never taken for this one's).
    pub build: u64,
    /// The units saved through this store (or a clone of it) since it was opened: those that
    /// this run computed, which a fresh [`gather`] reads back rather than computing again.
    saved: Arc<Mutex<BTreeSet<UnitKey>>>,
}

impl Store {
    /// A store in `dir`, created if missing.
    pub fn open(dir: &Path, build: u64) -> Result<Store, StoreError> {
        std::fs::create_dir_all(dir).map_err(FileError::io("creating", dir))?;
        Ok(Store { dir: dir.to_owned(), build, saved: Arc::default() })
    }

    /// The path of unit `key`'s file.
    pub fn path(&self, key: &UnitKey) -> PathBuf {
        self.dir.join(key.file_name())
    }

    /// The unit `key` if the store holds a usable copy; `Ok(None)` if it holds none; an
    /// `Unusable` reason if it holds a file that cannot be used.
    pub fn load<T: DeserializeOwned>(&self, key: &UnitKey) -> Result<Option<T>, Unusable> {
        match std::fs::read(self.path(key)) {
            Ok(bytes) => decode(&bytes, self.build, key).map(Some),
            Err(_) => Ok(None),
        }
    }

    /// Saves a finished unit (atomically).
    pub fn save<T: Serialize>(&self, key: &UnitKey, unit: &T) -> Result<(), StoreError> {
        atomic::write(&self.path(key), &encode(self.build, key, unit)?)?;
        self.saved.lock().expect("no thread panicked saving a unit").insert(*key);
        Ok(())
    }

    /// Whether unit `key` was saved through this store since it was opened: computed in this run.
    pub fn saved_here(&self, key: &UnitKey) -> bool {
        self.saved.lock().expect("no thread panicked saving a unit").contains(key)
    }

    /// What the folder holds: unit files of this build, of other builds (which this build never
    /// reads: it computes their units again), and other files (temporaries of killed runs,
    /// damaged units).
    pub fn usage(&self) -> Result<Usage, StoreError> {
        let mut usage = Usage::default();
        for (path, size) in self.files()? {
            let part = match self.kind_of(&path) {
                FileKind::ThisBuild => &mut usage.this_build,
                FileKind::OtherBuild => &mut usage.other_builds,
                FileKind::Other => &mut usage.other,
            };
            part.files += 1;
            part.bytes += size;
        }
        Ok(usage)
    }

    /// Removes every file this build can never read: unit files of other builds, temporaries
    /// of killed runs and damaged files. Never a unit file of this build. Only for the holder of
    /// the folder's exclusive lock ([`crate::lock`] is the binary's to take): no run is then
    /// writing in it. Returns what was removed.
    pub fn prune(&self) -> Result<Part, StoreError> {
        self.remove(|kind| kind != FileKind::ThisBuild)
    }

    /// Removes every file of the folder (under its exclusive lock, as [`Store::prune`]).
    pub fn clear(&self) -> Result<Part, StoreError> {
        self.remove(|_| true)
    }

    fn remove(&self, what: impl Fn(FileKind) -> bool) -> Result<Part, StoreError> {
        let mut removed = Part::default();
        for (path, size) in self.files()? {
            if what(self.kind_of(&path)) {
                std::fs::remove_file(&path).map_err(FileError::io("removing", &path))?;
                removed.files += 1;
                removed.bytes += size;
            }
        }
        Ok(removed)
    }

    /// Every file of the folder and its size, sorted by name.
    fn files(&self) -> Result<Vec<(PathBuf, u64)>, StoreError> {
        let mut files = Vec::new();
        for entry in std::fs::read_dir(&self.dir).map_err(FileError::io("reading", &self.dir))? {
            let entry = entry.map_err(FileError::io("reading", &self.dir))?;
            let meta = entry.metadata().map_err(FileError::io("reading", &entry.path()))?;
            if meta.is_file() {
                files.push((entry.path(), meta.len()));
            }
        }
        files.sort();
        Ok(files)
    }

    /// A unit file is named `<key>.unit` and starts with the magic and its build's fingerprint.
    fn kind_of(&self, path: &Path) -> FileKind {
        let named = path.file_name().is_some_and(|n| {
            let n = n.to_string_lossy();
            n.ends_with(".unit") && !n.starts_with('.')
        });
        let mut head = [0u8; 16];
        let read = named
            && std::fs::File::open(path)
                .and_then(|mut f| std::io::Read::read_exact(&mut f, &mut head))
                .is_ok();
        if !read || &head[..8] != MAGIC {
            return FileKind::Other;
        }
        if u64::from_le_bytes(head[8..16].try_into().expect("8 bytes")) == self.build {
            FileKind::ThisBuild
        } else {
            FileKind::OtherBuild
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum FileKind {
    ThisBuild,
    OtherBuild,
    Other,
}

/// A count of files and their bytes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Part {
    /// How many files.
    pub files: usize,
    /// Their total size (bytes).
    pub bytes: u64,
}

impl std::fmt::Display for Part {
    /// "3 files, 2.5 MB".
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} files, {:.1} MB", self.files, self.bytes as f64 / 1e6)
    }
}

impl Usage {
    /// What the cache at `dir` holds, as lines for the terminal.
    pub fn lines(&self, dir: &Path) -> Vec<String> {
        vec![
            format!("{}:", dir.display()),
            format!("  units of this build (reused by its runs): {}", self.this_build),
            format!("  units of other builds (never read by this one): {}", self.other_builds),
            format!("  other files (temporaries of killed runs, damaged files): {}", self.other),
        ]
    }
}

/// What a store's folder holds ([`Store::usage`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Usage {
    /// Unit files of the caller's build: reused by its runs.
    pub this_build: Part,
    /// Unit files of other builds: never read by this one.
    pub other_builds: Part,
    /// Anything else: temporaries of killed runs, damaged or foreign files.
    pub other: Part,
}

impl Reuse {
    /// What a store held, as lines for the terminal; `what` names a unit, singular ("seed").
    pub fn lines(&self, what: &str, dir: &Path) -> Vec<String> {
        let plural = |n: usize| {
            if n == 1 {
                format!("{n} cached {what} was")
            } else {
                format!("{n} cached {what}s were")
            }
        };
        let mut lines = Vec::new();
        if self.reused > 0 {
            lines.push(format!(
                "reused {} of {} finished {what}s from {}",
                self.reused,
                self.wanted,
                dir.display()
            ));
        }
        if self.this_run > 0 {
            lines.push(format!(
                "reused {} of {} {what}s that this run computed already, for an earlier study",
                self.this_run, self.wanted
            ));
        }
        if self.other_build > 0 {
            lines.push(format!(
                "  {} computed by another build of qavoid: computing again",
                plural(self.other_build)
            ));
        }
        if self.damaged > 0 {
            lines.push(format!("  {} damaged: computing again", plural(self.damaged)));
        }
        lines
    }
}

/// What a store held of the units asked for, before the missing ones are computed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Reuse {
    /// Units asked for.
    pub wanted: usize,
    /// Units read back that an earlier run computed.
    pub reused: usize,
    /// Units read back that this run computed already, for an earlier study (read back even when
    /// fresh: a unit is a function of its configuration, its seed and the build).
    pub this_run: usize,
    /// Unit files left aside because another build of qavoid computed them.
    pub other_build: usize,
    /// Unit files left aside because they are damaged.
    pub damaged: usize,
    /// Training episodes still to run.
    pub episodes: u64,
}

/// The units at `positions` of `work`: those `store` already holds are read back (when
/// `fresh`, only those this run saved through `store`, for an earlier study), the others
/// computed in parallel in the calls `batches` cuts, each unit saved to the store as soon as its
/// call is done (the seeds of one call of lanes finish together), so that an interrupted run
/// keeps every unit it finished. `start` is told what was reused once, before computing;
/// `progress` is called once per training episode. Returns the units in `positions` order.
pub fn gather<W: Work>(
    work: &W,
    positions: &[usize],
    store: &Store,
    fresh: bool,
    start: &dyn Fn(&Reuse),
    progress: &(dyn Fn() + Sync),
) -> Result<Vec<W::Unit>, StoreError> {
    let keys = work.units();
    let mut reuse = Reuse { wanted: positions.len(), ..Reuse::default() };
    let mut units: Vec<Option<W::Unit>> = Vec::with_capacity(positions.len());
    for &p in positions {
        let this_run = store.saved_here(&keys[p]);
        let loaded = if fresh && !this_run { Ok(None) } else { store.load(&keys[p]) };
        match &loaded {
            Ok(Some(_)) if this_run => reuse.this_run += 1,
            Ok(Some(_)) => reuse.reused += 1,
            Ok(None) | Err(Unusable::OtherUnit) => {}
            Err(Unusable::OtherBuild) => reuse.other_build += 1,
            Err(Unusable::Corrupt(_)) => reuse.damaged += 1,
        }
        units.push(loaded.ok().flatten());
    }
    let missing: Vec<usize> = (0..positions.len()).filter(|&i| units[i].is_none()).collect();
    reuse.episodes = missing.iter().map(|&i| work.episodes(positions[i])).sum();
    start(&reuse);
    // Computed in the calls `batches` cuts (seeds of one plan in lanes), the longest first, each
    // unit saved as soon as its call is done.
    let wanted: Vec<usize> = missing.iter().map(|&i| positions[i]).collect();
    let cut = super::batches(work, &wanted);
    let computed = super::longest_first(
        &cut,
        |b| super::episodes(work, b),
        |b| -> Vec<Result<W::Unit, StoreError>> {
            let done = work.compute_together(b, progress);
            b.iter().zip(done).map(|(&p, unit)| store.save(&keys[p], &unit).map(|()| unit)).collect()
        },
    );
    for (i, unit) in missing.into_iter().zip(computed.into_iter().flatten()) {
        units[i] = Some(unit?);
    }
    Ok(units.into_iter().map(|u| u.expect("every unit is loaded or computed")).collect())
}

/// What a shard's folder says about itself (`shard.json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ShardManifest {
    /// The study's id.
    pub experiment: String,
    /// This shard's index.
    pub shard: u32,
    /// The number of shards.
    pub shards: u32,
    /// `units_fingerprint` of the experiment's whole unit list.
    pub plan: String,
    /// The build fingerprint of the qavoid that computed the units.
    pub build: String,
    /// The unit files this shard holds.
    pub units: Vec<String>,
}

/// The file name of a shard folder's manifest.
pub const SHARD_MANIFEST: &str = "shard.json";

/// Computes shard `shard` of `work` into the store's folder (its units and `shard.json`),
/// reusing units the folder already holds unless `fresh`.
pub fn run_shard<W: Work>(
    work: &W,
    experiment: &str,
    shard: Shard,
    store: &Store,
    fresh: bool,
    start: &dyn Fn(&Reuse),
    progress: &(dyn Fn() + Sync),
) -> Result<ShardManifest, StoreError> {
    let keys = work.units();
    let positions = shard.positions(keys.len());
    let (dir, build) = (&store.dir, store.build);
    gather(work, &positions, store, fresh, start, progress)?;
    let manifest = ShardManifest {
        experiment: experiment.to_owned(),
        shard: shard.index,
        shards: shard.count,
        plan: format!("{:016x}", units_fingerprint(&keys)),
        build: format!("{build:016x}"),
        units: positions.iter().map(|&p| keys[p].file_name()).collect(),
    };
    let path = dir.join(SHARD_MANIFEST);
    let mut json = serde_json::to_vec_pretty(&manifest).map_err(|source| StoreError::Manifest {
        what: "writing",
        path: path.clone(),
        source,
    })?;
    json.push(b'\n');
    atomic::write(&path, &json)?;
    Ok(manifest)
}

/// Reads back every unit of `work` from the shard folders `dirs`, after checking that they are
/// shards of this very plan and build, that each shard appears once and that none is missing.
/// Errors name the folder and what is wrong; nothing is written.
pub fn merge_shards<W: Work>(
    work: &W,
    experiment: &str,
    dirs: &[PathBuf],
    build: u64,
) -> Result<Vec<W::Unit>, StoreError> {
    let keys = work.units();
    let plan = format!("{:016x}", units_fingerprint(&keys));
    let mut shards: Vec<(ShardManifest, &PathBuf)> = Vec::new();
    for dir in dirs {
        let path = dir.join(SHARD_MANIFEST);
        let text = std::fs::read_to_string(&path).map_err(|source| StoreError::NotAShard {
            dir: dir.clone(),
            path: path.clone(),
            source,
        })?;
        let m: ShardManifest = serde_json::from_str(&text).map_err(|source| StoreError::Manifest {
            what: "parsing",
            path: path.clone(),
            source,
        })?;
        if m.experiment != experiment {
            return Err(StoreError::Mismatch(format!(
                "{} is a shard of experiment {:?}, not {experiment:?}",
                dir.display(),
                m.experiment
            )));
        }
        if m.plan != plan {
            return Err(StoreError::Mismatch(format!(
                "{} is a shard of another configuration of {experiment} (plan {}, this one is {plan}): \
                 merge with the same experiment file and the same --quick/--seeds",
                dir.display(),
                m.plan
            )));
        }
        if m.build != format!("{build:016x}") {
            return Err(StoreError::Mismatch(format!(
                "{} was computed by another build of qavoid (build {}, this one is {build:016x})",
                dir.display(),
                m.build
            )));
        }
        if let Some((_, other)) = shards.iter().find(|(o, _)| o.shard == m.shard) {
            return Err(StoreError::Mismatch(format!(
                "shard {}/{} appears twice: {} and {}",
                m.shard,
                m.shards,
                other.display(),
                dir.display()
            )));
        }
        if let Some((o, other)) = shards.first() {
            if o.shards != m.shards {
                return Err(StoreError::Mismatch(format!(
                    "{} is shard {}/{} but {} is shard {}/{}",
                    dir.display(),
                    m.shard,
                    m.shards,
                    other.display(),
                    o.shard,
                    o.shards
                )));
            }
        }
        shards.push((m, dir));
    }
    let Some(count) = shards.first().map(|(m, _)| m.shards) else {
        return Err(StoreError::Mismatch("merge needs at least one shard folder".into()));
    };
    let present: BTreeSet<u32> = shards.iter().map(|(m, _)| m.shard).collect();
    let missing: Vec<String> =
        (0..count).filter(|k| !present.contains(k)).map(|k| format!("{k}/{count}")).collect();
    if !missing.is_empty() {
        return Err(StoreError::Mismatch(format!(
            "missing shard{} {} of {experiment}",
            if missing.len() > 1 { "s" } else { "" },
            missing.join(", ")
        )));
    }
    let dir_of =
        |k: u32| shards.iter().find(|(m, _)| m.shard == k).map(|(_, d)| (*d).clone()).expect("present");
    keys.par_iter()
        .enumerate()
        .map(|(p, key)| {
            let dir = dir_of(Shard::owner(p, count));
            let store = Store { dir: dir.clone(), build, saved: Arc::default() };
            match store.load(key) {
                Ok(Some(u)) => Ok(u),
                Ok(None) => Err(StoreError::Mismatch(format!(
                    "{} lacks unit {} (an unfinished shard?)",
                    dir.display(),
                    key.file_name()
                ))),
                Err(e) => Err(StoreError::Mismatch(format!(
                    "{}: unit {} is unusable: {e:?}",
                    dir.display(),
                    key.file_name()
                ))),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_round_trip_exactly_and_refuse_others() {
        let key = UnitKey { fingerprint: 0x1234, seed: 7 };
        let value: Vec<f64> = vec![0.1, f64::INFINITY, f64::NAN, -0.0, 1e-310];
        let bytes = encode(9, &key, &value).unwrap();
        let back: Vec<f64> = decode(&bytes, 9, &key).unwrap();
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&back), bits(&value));
        assert_eq!(decode::<Vec<f64>>(&bytes, 8, &key), Err(Unusable::OtherBuild));
        assert_eq!(decode::<Vec<f64>>(&bytes, 9, &UnitKey { seed: 6, ..key }), Err(Unusable::OtherUnit));
        let mut flipped = bytes.clone();
        flipped[40] ^= 1;
        assert!(matches!(decode::<Vec<f64>>(&flipped, 9, &key), Err(Unusable::Corrupt(_))));
        assert!(matches!(decode::<Vec<f64>>(&bytes[..bytes.len() - 3], 9, &key), Err(Unusable::Corrupt(_))));
    }

    /// Units `seeds` of configuration `fingerprint`, each its seed times ten; `computed`
    /// counts the units computed.
    struct Toy {
        keys: Vec<UnitKey>,
        computed: std::sync::atomic::AtomicUsize,
    }

    impl Toy {
        fn new(keys: impl IntoIterator<Item = (u64, u32)>) -> Toy {
            let keys = keys.into_iter().map(|(fingerprint, seed)| UnitKey { fingerprint, seed }).collect();
            Toy { keys, computed: Default::default() }
        }
        fn computed(&self) -> usize {
            self.computed.load(std::sync::atomic::Ordering::Relaxed)
        }
    }

    impl Work for Toy {
        type Unit = u64;
        fn units(&self) -> Vec<UnitKey> {
            self.keys.clone()
        }
        fn episodes(&self, _: usize) -> u64 {
            1
        }
        fn compute(&self, u: usize, _: &(dyn Fn() + Sync)) -> u64 {
            self.computed.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            u64::from(self.keys[u].seed) * 10
        }
    }

    /// What `gather` of every unit of `work` reused, and the units.
    fn gather_all(work: &Toy, store: &Store, fresh: bool) -> (Reuse, Vec<u64>) {
        let reuse = Mutex::new(Reuse::default());
        let all: Vec<usize> = (0..work.keys.len()).collect();
        let units = gather(work, &all, store, fresh, &|r| *reuse.lock().unwrap() = *r, &|| {}).unwrap();
        (reuse.into_inner().unwrap(), units)
    }

    #[test]
    fn a_fresh_run_reuses_only_the_units_it_computed_itself() {
        let dir = std::env::temp_dir().join(format!("qavoid-this-run-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        // Two studies of one run sharing two units (configuration 1, seeds 2 and 3).
        let first = Toy::new([(1, 0), (1, 1), (1, 2), (1, 3)]);
        let second = || Toy::new([(1, 2), (1, 3), (2, 0), (1, 4)]);
        let run = Store::open(&dir, 9).unwrap();
        let (reuse, units) = gather_all(&first, &run, true);
        assert_eq!((reuse.reused, reuse.this_run, first.computed()), (0, 0, 4));
        assert_eq!(units, [0, 10, 20, 30]);
        let study = second();
        let (reuse, units) = gather_all(&study, &run, true);
        assert_eq!((reuse.reused, reuse.this_run, study.computed()), (0, 2, 2));
        assert_eq!(units, [20, 30, 0, 40]);
        assert_eq!(
            reuse.lines("seed", &dir),
            ["reused 2 of 4 seeds that this run computed already, for an earlier study"]
        );
        // Another run, fresh, on the same folder: it reads back nothing an earlier run computed.
        let (study, later) = (second(), Store::open(&dir, 9).unwrap());
        let (reuse, units) = gather_all(&study, &later, true);
        assert_eq!((reuse.reused, reuse.this_run, study.computed()), (0, 0, 4));
        assert_eq!(units, [20, 30, 0, 40]);
        // And not fresh: everything, from the earlier runs.
        let (study, later) = (second(), Store::open(&dir, 9).unwrap());
        let (reuse, _) = gather_all(&study, &later, false);
        assert_eq!((reuse.reused, reuse.this_run, study.computed()), (4, 0, 0));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn pruning_removes_only_what_this_build_can_never_read() {
        let dir = std::env::temp_dir().join(format!("qavoid-prune-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let (ours, theirs) = (Store::open(&dir, 9).unwrap(), Store::open(&dir, 8).unwrap());
        let unit = vec![1.5_f64; 100];
        ours.save(&UnitKey { fingerprint: 1, seed: 0 }, &unit).unwrap();
        ours.save(&UnitKey { fingerprint: 1, seed: 1 }, &unit).unwrap();
        theirs.save(&UnitKey { fingerprint: 2, seed: 0 }, &unit).unwrap();
        // A killed run's temporary, and a stray file.
        std::fs::write(dir.join(".0000000000000001-00002.tmp-77.unit"), b"half").unwrap();
        std::fs::write(dir.join("notes.txt"), b"x").unwrap();
        let size = std::fs::metadata(ours.path(&UnitKey { fingerprint: 1, seed: 0 })).unwrap().len();
        let usage = ours.usage().unwrap();
        assert_eq!(usage.this_build, Part { files: 2, bytes: 2 * size });
        assert_eq!(usage.other_builds, Part { files: 1, bytes: size });
        assert_eq!(usage.other, Part { files: 2, bytes: 5 });
        assert_eq!(ours.prune().unwrap(), Part { files: 3, bytes: size + 5 });
        assert_eq!(ours.usage().unwrap(), Usage { this_build: usage.this_build, ..Usage::default() });
        // What this build reuses is still there and still reads.
        assert_eq!(ours.load::<Vec<f64>>(&UnitKey { fingerprint: 1, seed: 1 }).unwrap(), Some(unit));
        assert_eq!(ours.clear().unwrap().files, 2);
        assert_eq!(ours.usage().unwrap(), Usage::default());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
