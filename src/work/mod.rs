//! Work units: the pieces a study's computation splits into, so that a run can resume from the
//! units it already finished and a sweep can be sharded across machines. A unit is one seed of
//! one plan (an experiment's seed, an ablation condition's seed, or a baselines scenario's trained
//! seed and its evaluation episodes); it is a pure function of its plan and seed index, so a unit
//! computed anywhere is the same bytes.
//!
//! This module knows nothing of experiments: a study implements [`Work`]. The trait, the keys
//! and the shard arithmetic here are pure; [`store`] keeps finished units on disk (the resume
//! cache and shard folders) and [`slurm`] writes and submits job arrays.

pub mod slurm;
pub mod store;

use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;
use serde::Serialize;

/// FNV-1a 64-bit: a stable, dependency-free fingerprint of bytes (offset basis
/// `0xcbf29ce484222325`, prime `0x100000001b3`). Unlike `std`'s hasher it is the same on every
/// platform and Rust version, which is what a unit's file name needs.
///
/// ```
/// use qavoid::work::fnv1a64;
/// // The empty input is the offset basis; "a" is the published FNV-1a test vector.
/// assert_eq!(fnv1a64(b""), 0xcbf2_9ce4_8422_2325);
/// assert_eq!(fnv1a64(b"a"), 0xaf63_dc4c_8601_ec8c);
/// ```
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes
        .iter()
        .fold(0xcbf2_9ce4_8422_2325_u64, |h, &b| (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3))
}

/// A unit's identity: what it computes (`fingerprint`, which covers the resolved configuration
/// and the kind of unit) and which seed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct UnitKey {
    /// What the unit computes: the resolved configuration and the kind of unit.
    pub fingerprint: u64,
    /// The seed index within its plan.
    pub seed: u32,
}

impl UnitKey {
    /// The unit's file name in a store: the fingerprint in 16 hex digits, the seed in 5 decimal
    /// ones.
    ///
    /// ```
    /// use qavoid::work::UnitKey;
    /// let key = UnitKey { fingerprint: 0xbeef, seed: 7 };
    /// assert_eq!(key.file_name(), "000000000000beef-00007.unit");
    /// ```
    pub fn file_name(&self) -> String {
        format!("{:016x}-{:05}.unit", self.fingerprint, self.seed)
    }
}

/// The fingerprint of a whole unit list: two runs with the same one split into the same units.
pub fn units_fingerprint(keys: &[UnitKey]) -> u64 {
    let text: String = keys.iter().map(|k| format!("{}\n", k.file_name())).collect();
    fnv1a64(text.as_bytes())
}

/// An experiment's computation, cut into units in a fixed order.
pub trait Work: Sync {
    /// What one unit produces.
    type Unit: Serialize + DeserializeOwned + Send;
    /// Every unit, in the order shards are dealt and results assembled.
    fn units(&self) -> Vec<UnitKey>;
    /// The training episodes unit `u` runs (what progress counts).
    fn episodes(&self, u: usize) -> u64;
    /// Computes unit `u`, calling `progress` once per training episode.
    fn compute(&self, u: usize, progress: &(dyn Fn() + Sync)) -> Self::Unit;
    /// Units that one [`Work::compute_together`] call may compute at once share `Some((key,
    /// most))`, at most `most` of them per call (the seeds of one plan, trained in lanes).
    /// `None`, the default: unit `u` is computed alone.
    fn together(&self, _u: usize) -> Option<(usize, usize)> {
        None
    }
    /// Computes the units `us`, in order: one unit, or units of one [`Work::together`] group.
    /// Each must be what [`Work::compute`] gives it. The default computes them one by one.
    fn compute_together(&self, us: &[usize], progress: &(dyn Fn() + Sync)) -> Vec<Self::Unit> {
        us.iter().map(|&u| self.compute(u, progress)).collect()
    }
}

/// `positions` cut into the calls of [`Work::compute_together`], in order: runs of consecutive
/// units of one [`Work::together`] group, each call at most the group's `most` and, where the run
/// allows, with at least as many calls as the rayon pool has threads, so that a small run still
/// uses every thread; every other unit alone. The cut changes no unit, only how the work is
/// spread.
pub fn batches<W: Work>(work: &W, positions: &[usize]) -> Vec<Vec<usize>> {
    let threads = rayon::current_num_threads().max(1);
    let mut out = Vec::new();
    let mut i = 0;
    while i < positions.len() {
        let Some((key, most)) = work.together(positions[i]) else {
            out.push(vec![positions[i]]);
            i += 1;
            continue;
        };
        let run = positions[i..].iter().take_while(|&&p| work.together(p).map(|t| t.0) == Some(key)).count();
        let calls = run.div_ceil(most.max(1)).max(threads.min(run));
        out.extend(positions[i..i + run].chunks(run.div_ceil(calls)).map(<[usize]>::to_vec));
        i += run;
    }
    out
}

/// Where unit `u` lies when units are plans' seeds laid end to end: (the plan's position, the
/// seed), for plans with `seeds` seeds each, in order.
///
/// # Panics
/// If `u` is not below the total number of seeds.
///
/// ```
/// use qavoid::work::locate;
/// // Three plans with 3, 0 and 2 seeds: units 0–2 are the first's, 3–4 the third's.
/// assert_eq!(locate([3, 0, 2], 2), (0, 2));
/// assert_eq!(locate([3, 0, 2], 3), (2, 0));
/// assert_eq!(locate([3, 0, 2], 4), (2, 1));
/// ```
pub fn locate(seeds: impl IntoIterator<Item = u32>, mut u: usize) -> (usize, u32) {
    for (k, n) in seeds.into_iter().enumerate() {
        if u < n as usize {
            return (k, u as u32);
        }
        u -= n as usize;
    }
    panic!("unit beyond the plan");
}

/// Computes every unit of `work`, in parallel on the current rayon pool, in unit order. The
/// result does not depend on the number of threads.
pub fn compute_all<W: Work>(work: &W, progress: &(dyn Fn() + Sync)) -> Vec<W::Unit> {
    let all: Vec<usize> = (0..work.units().len()).collect();
    let cut = batches(work, &all);
    let done = longest_first(&cut, |b| episodes(work, b), |b| work.compute_together(b, progress));
    done.into_iter().flatten().collect()
}

/// The training episodes of the units `us`: what [`longest_first`] orders the calls of
/// [`batches`] by.
pub fn episodes<W: Work>(work: &W, us: &[usize]) -> u64 {
    us.iter().map(|&u| work.episodes(u)).sum()
}

/// `f` of every item, returned in the items' order, computed on the rayon pool's threads in
/// order of decreasing `cost` (ties in the items' order), each thread taking the next item as
/// it comes free: a greedy list schedule, longest first, so that a long item does not start
/// last and run alone while the other threads idle. Which thread computes an item changes no
/// result.
pub fn longest_first<T: Sync, R: Send>(
    items: &[T],
    cost: impl Fn(&T) -> u64,
    f: impl Fn(&T) -> R + Sync,
) -> Vec<R> {
    let mut order: Vec<usize> = (0..items.len()).collect();
    order.sort_by_key(|&i| std::cmp::Reverse(cost(&items[i])));
    let next = std::sync::atomic::AtomicUsize::new(0);
    let done: Vec<std::sync::Mutex<Option<R>>> = items.iter().map(|_| std::sync::Mutex::new(None)).collect();
    let worker = || loop {
        let k = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let Some(&i) = order.get(k) else { break };
        let r = f(&items[i]);
        *done[i].lock().expect("no worker panicked holding a result") = Some(r);
    };
    rayon::scope(|s| {
        for _ in 1..rayon::current_num_threads().min(items.len()) {
            s.spawn(|_| worker());
        }
        worker();
    });
    done.into_iter()
        .map(|m| m.into_inner().expect("no worker panicked holding a result").expect("every item computed"))
        .collect()
}

/// Which share of the units a process computes: shard `index` of `count` (0-based, as Slurm
/// numbers array tasks) takes the units at positions `index`, `index + count`, … Dealing round
/// robin spreads every condition over the shards; the split depends only on the plan.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// This shard's number, 0 ≤ index < count.
    pub index: u32,
    /// How many shards the units are dealt to.
    pub count: u32,
}

/// A `--shard` argument that is not `K/N` with 0 ≤ K < N.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("--shard {0:?}: expected K/N with 0 ≤ K < N, e.g. 0/4")]
pub struct ShardSyntax(pub String);

impl Shard {
    /// Parses `K/N` (0 ≤ K < N; spaces around either number are allowed).
    ///
    /// ```
    /// use qavoid::work::Shard;
    /// let shard = Shard::parse("2/7").unwrap();
    /// assert_eq!((shard.index, shard.count), (2, 7));
    /// // Of 20 units it takes every seventh, from position 2.
    /// assert_eq!(shard.positions(20), vec![2, 9, 16]);
    /// assert_eq!(Shard::owner(16, 7), 2);
    /// assert!(Shard::parse("7/7").is_err());
    /// ```
    pub fn parse(text: &str) -> Result<Shard, ShardSyntax> {
        let bad = || ShardSyntax(text.to_owned());
        let (k, n) = text.split_once('/').ok_or_else(bad)?;
        let index: u32 = k.trim().parse().map_err(|_| bad())?;
        let count: u32 = n.trim().parse().map_err(|_| bad())?;
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }

    /// The unit positions (of `total`) this shard computes.
    pub fn positions(&self, total: usize) -> Vec<usize> {
        (self.index as usize..total).step_by(self.count as usize).collect()
    }

    /// The shard that computes the unit at `position`.
    pub fn owner(position: usize, count: u32) -> u32 {
        (position % count as usize) as u32
    }
}

/// The folder of a run's outputs unless `--out` names one: `results/<id>`.
pub fn default_out(id: &str) -> PathBuf {
    PathBuf::from("results").join(id)
}

/// The folder of shard `shard` of study `id` unless `--out` names one:
/// `results/.shards/<id>/K-of-N`.
pub fn default_shard_out(id: &str, shard: Shard) -> PathBuf {
    PathBuf::from("results").join(".shards").join(id).join(format!("{}-of-{}", shard.index, shard.count))
}

/// The resume cache of an output folder unless `--cache` names one: `.qavoid-cache` in its
/// parent, shared by the studies written there.
pub fn default_cache(out: &Path) -> PathBuf {
    out.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new(".")).join(".qavoid-cache")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv_matches_the_reference_vectors() {
        assert_eq!(fnv1a64(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a64(b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(fnv1a64(b"foobar"), 0x8594_4171_f739_67e8);
    }

    /// Units 0–9 of group 0 (at most 4 together), 10–11 alone, 12–14 of group 1.
    struct Groups;
    impl Work for Groups {
        type Unit = usize;
        fn units(&self) -> Vec<UnitKey> {
            (0..15).map(|seed| UnitKey { fingerprint: 1, seed }).collect()
        }
        fn episodes(&self, _: usize) -> u64 {
            1
        }
        fn compute(&self, u: usize, _: &(dyn Fn() + Sync)) -> usize {
            u
        }
        fn together(&self, u: usize) -> Option<(usize, usize)> {
            match u {
                0..=9 => Some((0, 4)),
                12..=14 => Some((1, 4)),
                _ => None,
            }
        }
    }

    #[test]
    fn batches_keep_the_order_cut_groups_evenly_and_leave_the_rest_alone() {
        let all: Vec<usize> = (0..15).collect();
        let pool = |threads| rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let one = pool(1).install(|| batches(&Groups, &all));
        assert_eq!(
            one,
            vec![vec![0, 1, 2, 3], vec![4, 5, 6, 7], vec![8, 9], vec![10], vec![11], vec![12, 13, 14]]
        );
        // Four threads: group 1's three units go one per call, so that they spread.
        let four = pool(4).install(|| batches(&Groups, &all));
        assert_eq!(four[4..], [vec![10], vec![11], vec![12], vec![13], vec![14]]);
        // A gap splits a group; the flattened cut is the positions, in order.
        let some = [0, 1, 5, 11, 6, 7];
        let cut = pool(1).install(|| batches(&Groups, &some));
        assert_eq!(cut, vec![vec![0, 1, 5], vec![11], vec![6, 7]]);
        assert_eq!(pool(2).install(|| compute_all(&Groups, &|| ())), all);
    }

    /// The results come back in the items' order, each item computed once, whatever the pool;
    /// one thread computes the items longest first, ties in order. (With more threads the order
    /// in which they record is a race, so only one thread's is checked.)
    #[test]
    fn longest_first_starts_the_longest_and_returns_in_order() {
        let costs = [3u64, 9, 1, 9, 5, 0, 7];
        let pool = |threads| rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        for threads in [1, 2, 4] {
            let started = std::sync::Mutex::new(Vec::new());
            let got = pool(threads).install(|| {
                longest_first(
                    &costs,
                    |&c| c,
                    |&c| {
                        started.lock().unwrap().push(c);
                        c * 10
                    },
                )
            });
            assert_eq!(got, costs.map(|c| c * 10), "{threads} threads");
            let mut started = started.into_inner().unwrap();
            if threads == 1 {
                assert_eq!(started, [9, 9, 7, 5, 3, 1, 0]);
            }
            started.sort_unstable();
            assert_eq!(started, [0, 1, 3, 5, 7, 9, 9], "{threads} threads: each item once");
        }
        assert!(longest_first(&[] as &[u64], |&c| c, |&c| c).is_empty());
    }

    #[test]
    fn shards_partition_the_units() {
        for count in 1..=7 {
            let mut all: Vec<usize> =
                (0..count).flat_map(|k| Shard { index: k, count }.positions(23)).collect();
            all.sort_unstable();
            assert_eq!(all, (0..23).collect::<Vec<_>>(), "{count} shards");
            for p in 0..23 {
                assert!(Shard { index: Shard::owner(p, count), count }.positions(23).contains(&p));
            }
        }
        assert_eq!(Shard { index: 1, count: 3 }.positions(8), vec![1, 4, 7]);
        // More shards than units: the extra shards have nothing to do, and that is fine.
        assert!(Shard { index: 5, count: 7 }.positions(3).is_empty());
    }

    #[test]
    fn shard_syntax() {
        assert_eq!(Shard::parse("0/4"), Ok(Shard { index: 0, count: 4 }));
        assert_eq!(Shard::parse("3/4"), Ok(Shard { index: 3, count: 4 }));
        for bad in ["4/4", "1/0", "x/2", "2", "-1/3", "1/2/3"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
    }
}
