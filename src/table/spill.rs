//! An external merge sort of f64 values in a bounded amount of memory: values are gathered up
//! to the budget, each full buffer sorted (`f64::total_cmp`, as the in-memory statistics sort)
//! and spilled as a run to a temporary file of the report's directory, and the runs are merged
//! back as one sorted stream. Values equal under `total_cmp` are bitwise equal, so the stream
//! is the in-memory sort's order exactly, and a statistic that reads it in that order (the mean
//! summed in sorted order, the quantiles) gives the same number to the last digit.
//!
//! The spill files are named as the report's other temporaries (`.spill-K.tmp-HOST-PID`):
//! removed when the sorter is dropped, and by `output::remove_temporaries` (a run's start,
//! `--resume`) after a kill.

use crate::output::temp_path;
use anyhow::Context;
use std::collections::BinaryHeap;
use std::fs::File;
use std::io::{BufReader, BufWriter, Read, Write};
use std::path::{Path, PathBuf};

/// What a spilled sort sorts: fixed-size records with a total order.
pub trait Item: Copy + Send {
    const BYTES: usize;
    fn to_bytes(self, out: &mut [u8]);
    fn from_bytes(bytes: &[u8]) -> Self;
    fn order(&self, other: &Self) -> std::cmp::Ordering;
}

/// A value in `f64::total_cmp` order, as the in-memory statistics sort.
impl Item for f64 {
    const BYTES: usize = 8;
    fn to_bytes(self, out: &mut [u8]) {
        out.copy_from_slice(&self.to_le_bytes());
    }
    fn from_bytes(bytes: &[u8]) -> Self {
        f64::from_le_bytes(bytes.try_into().expect("8 bytes"))
    }
    fn order(&self, other: &Self) -> std::cmp::Ordering {
        self.total_cmp(other)
    }
}

/// A signed difference in the order of its magnitude (then of its value): the order of the
/// signed-rank test's ranks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ByMagnitude(pub f64);

impl Item for ByMagnitude {
    const BYTES: usize = 8;
    fn to_bytes(self, out: &mut [u8]) {
        self.0.to_bytes(out);
    }
    fn from_bytes(bytes: &[u8]) -> Self {
        ByMagnitude(f64::from_bytes(bytes))
    }
    fn order(&self, other: &Self) -> std::cmp::Ordering {
        (self.0.abs().total_cmp(&other.0.abs())).then(self.0.total_cmp(&other.0))
    }
}
/// Runs merged at once (each an open file and its read buffer); more are first merged into
/// longer runs, this many at a time.
const FAN_IN: usize = 64;

/// Sorts values pushed one at a time in at most `budget` bytes of buffer.
pub struct SpillSorter<T: Item = f64> {
    dir: PathBuf,
    capacity: usize,
    buffer: Vec<T>,
    runs: Vec<PathBuf>,
    len: u64,
}

impl<T: Item> SpillSorter<T> {
    /// A sorter that spills to `dir` once `budget` bytes of values are held (at least one
    /// value per run).
    pub fn new(dir: &Path, budget: usize) -> Self {
        SpillSorter {
            dir: dir.to_path_buf(),
            capacity: (budget / T::BYTES).max(1),
            buffer: Vec::new(),
            runs: Vec::new(),
            len: 0,
        }
    }

    pub fn push(&mut self, v: T) -> anyhow::Result<()> {
        self.buffer.push(v);
        self.len += 1;
        if self.buffer.len() >= self.capacity {
            self.spill()?;
        }
        Ok(())
    }

    /// Values pushed so far.
    pub fn len(&self) -> u64 {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Runs spilled so far.
    pub fn runs(&self) -> usize {
        self.runs.len()
    }

    /// A new run file's writer (its path kept, so that it is removed with the others). The
    /// number is the process's, so that sorters sharing a directory never share a file.
    fn new_run(&mut self) -> anyhow::Result<(PathBuf, BufWriter<File>)> {
        static RUNS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
        let k = RUNS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let name = self.dir.join(format!("spill-{k}"));
        let path = temp_path(&name, "tmp")
            .with_context(|| format!("a spill file in {}", self.dir.display()))?;
        let file = File::create(&path)
            .with_context(|| format!("cannot write the spill file {}", path.display()))?;
        Ok((path, BufWriter::new(file)))
    }

    /// Sorts the buffer and writes it as a run.
    fn spill(&mut self) -> anyhow::Result<()> {
        self.buffer.sort_by(T::order);
        let (path, mut w) = self.new_run()?;
        self.runs.push(path.clone());
        for v in &self.buffer {
            write_item(&mut w, *v)?;
        }
        w.flush()
            .with_context(|| format!("cannot write the spill file {}", path.display()))?;
        self.buffer.clear();
        Ok(())
    }

    /// The runs `paths` merged as one stream (each file open while it is read).
    fn open(paths: &[PathBuf], last: Vec<T>) -> anyhow::Result<Merge<T>> {
        let mut sources: Vec<Run<T>> = Vec::with_capacity(paths.len() + 1);
        for path in paths {
            let file = File::open(path)
                .with_context(|| format!("cannot read the spill file {}", path.display()))?;
            sources.push(Run::File(BufReader::new(file)));
        }
        sources.push(Run::Memory(last.into_iter()));
        Merge::of(sources)
    }

    /// Merges the first [`FAN_IN`] runs into one, until at most that many are left.
    fn merge_passes(&mut self) -> anyhow::Result<()> {
        while self.runs.len() > FAN_IN {
            let first: Vec<PathBuf> = self.runs.drain(..FAN_IN).collect();
            let mut merge = Self::open(&first, Vec::new())?;
            let (path, mut w) = self.new_run()?;
            self.runs.push(path.clone());
            while let Some(v) = merge.next_value()? {
                write_item(&mut w, v)?;
            }
            w.flush()
                .with_context(|| format!("cannot write the spill file {}", path.display()))?;
            drop(merge);
            for p in first {
                let _ = std::fs::remove_file(p);
            }
        }
        Ok(())
    }

    /// The values in `total_cmp` order, merged from the runs and the buffer.
    pub fn sorted(mut self) -> anyhow::Result<Sorted<T>> {
        self.buffer.sort_by(T::order);
        self.merge_passes()?;
        let merge = Self::open(&self.runs, std::mem::take(&mut self.buffer))?;
        Ok(Sorted {
            merge,
            _spilled: self,
        })
    }
}

fn write_item<T: Item>(w: &mut BufWriter<File>, v: T) -> anyhow::Result<()> {
    let mut bytes = [0u8; 16];
    v.to_bytes(&mut bytes[..T::BYTES]);
    w.write_all(&bytes[..T::BYTES])?;
    Ok(())
}

/// A k-way merge of sorted runs.
struct Merge<T: Item> {
    sources: Vec<Run<T>>,
    heap: BinaryHeap<Head<T>>,
}

impl<T: Item> Merge<T> {
    fn of(mut sources: Vec<Run<T>>) -> anyhow::Result<Merge<T>> {
        let mut heap = BinaryHeap::new();
        for (i, s) in sources.iter_mut().enumerate() {
            if let Some(v) = s.next_value()? {
                heap.push(Head(v, i));
            }
        }
        Ok(Merge { sources, heap })
    }

    fn next_value(&mut self) -> anyhow::Result<Option<T>> {
        let Some(Head(v, i)) = self.heap.pop() else {
            return Ok(None);
        };
        if let Some(next) = self.sources[i].next_value()? {
            self.heap.push(Head(next, i));
        }
        Ok(Some(v))
    }
}

impl<T: Item> Drop for SpillSorter<T> {
    fn drop(&mut self) {
        for path in &self.runs {
            let _ = std::fs::remove_file(path);
        }
    }
}

/// One sorted run: a spilled file or the last buffer.
enum Run<T: Item> {
    File(BufReader<File>),
    Memory(std::vec::IntoIter<T>),
}

impl<T: Item> Run<T> {
    fn next_value(&mut self) -> anyhow::Result<Option<T>> {
        match self {
            Run::Memory(it) => Ok(it.next()),
            Run::File(r) => {
                let mut bytes = [0u8; 16];
                match r.read_exact(&mut bytes[..T::BYTES]) {
                    Ok(()) => Ok(Some(T::from_bytes(&bytes[..T::BYTES]))),
                    Err(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => Ok(None),
                    Err(e) => Err(e).context("cannot read a spill file"),
                }
            }
        }
    }
}

/// A run's next value and the run's index, ordered so that the heap's top is the smallest
/// (ties by run index: items equal in their order are bitwise equal, so which run gives one
/// does not matter).
struct Head<T: Item>(T, usize);

impl<T: Item> PartialEq for Head<T> {
    fn eq(&self, o: &Self) -> bool {
        self.cmp(o).is_eq()
    }
}
impl<T: Item> Eq for Head<T> {}
impl<T: Item> PartialOrd for Head<T> {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl<T: Item> Ord for Head<T> {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        o.0.order(&self.0).then(o.1.cmp(&self.1))
    }
}

/// The merged stream; its spill files are removed when it is dropped.
pub struct Sorted<T: Item = f64> {
    merge: Merge<T>,
    _spilled: SpillSorter<T>,
}

impl<T: Item> Sorted<T> {
    /// The next value in order, or `None` after the last.
    pub fn next_value(&mut self) -> anyhow::Result<Option<T>> {
        self.merge.next_value()
    }
}

/// [`crate::stats::summarize`] of the values of `sorter`, read once in sorted order: the mean
/// summed in that order and the quantiles at their order statistics, equal to the in-memory
/// summary to the last digit.
pub fn summarize_spilled(sorter: SpillSorter) -> anyhow::Result<Option<crate::stats::Summary>> {
    let n = sorter.len();
    if n == 0 {
        return Ok(None);
    }
    let mut stream = sorter.sorted()?;
    let wanted = [0.5, 0.9, 0.99].map(|q| Quantile::at(n, q));
    let mut values = [0.0; 3];
    let (mut sum, mut last) = (0.0, 0.0);
    let mut k = 0u64;
    while let Some(v) = stream.next_value()? {
        sum += v;
        for (w, out) in wanted.iter().zip(values.iter_mut()) {
            w.take(k, v, out);
        }
        last = v;
        k += 1;
    }
    Ok(Some(crate::stats::Summary {
        mean: sum / n as f64,
        p50: values[0],
        p90: values[1],
        p99: values[2],
        max: last,
    }))
}

/// [`crate::stats::wilcoxon_signed_rank`] of the differences `diffs`, out of core: the non-zero
/// differences sorted by magnitude (their tie groups' average ranks summed over the positive
/// ones: multiples of ½, so the sum is exact in any order below 2⁵² and equals the in-memory
/// one) and every difference sorted for the median, each sorter in half of `budget`.
pub fn wilcoxon_spilled(
    diffs: impl IntoIterator<Item = f64>,
    dir: &Path,
    budget: usize,
) -> anyhow::Result<Option<crate::stats::WilcoxonResult>> {
    let mut magnitudes = SpillSorter::<ByMagnitude>::new(dir, budget / 2);
    let mut all = SpillSorter::<f64>::new(dir, budget / 2);
    for d in diffs {
        if d.is_nan() {
            return Ok(None);
        }
        if d != 0.0 {
            magnitudes.push(ByMagnitude(d))?;
        }
        all.push(d)?;
    }
    let n = magnitudes.len();
    if n == 0 {
        return Ok(None);
    }
    let (w_plus, ties) = signed_ranks(magnitudes.sorted()?)?;
    let median = median_of(all)?;
    Ok(Some(crate::stats::wilcoxon_of(
        n as usize, w_plus, ties, median,
    )))
}

/// W⁺ and the tie groups from the differences in order of magnitude.
fn signed_ranks(mut sorted: Sorted<ByMagnitude>) -> anyhow::Result<(f64, crate::stats::Ties)> {
    let (mut w_plus, mut ties) = (0.0, crate::stats::Ties::default());
    // The current group: its first position (0-based), size, positives and magnitude.
    let (mut first, mut size, mut positives, mut magnitude) = (0u64, 0u64, 0u64, f64::NAN);
    let mut close = |first: u64, size: u64, positives: u64, w: &mut f64| {
        if size > 0 {
            // Sorted positions first..first + size hold ranks first + 1 ..= first + size.
            let rank = (2 * first + 1 + size) as f64 / 2.0;
            *w += rank * positives as f64;
            ties.add(size as usize);
        }
    };
    while let Some(ByMagnitude(d)) = sorted.next_value()? {
        if d.abs() != magnitude {
            close(first, size, positives, &mut w_plus);
            (first, size, positives, magnitude) = (first + size, 0, 0, d.abs());
        }
        size += 1;
        positives += u64::from(d > 0.0);
    }
    close(first, size, positives, &mut w_plus);
    Ok((w_plus, ties))
}

/// The median (Hyndman & Fan 7) of the sorter's values.
fn median_of(all: SpillSorter<f64>) -> anyhow::Result<f64> {
    let n = all.len();
    let q = Quantile::at(n, 0.5);
    let mut stream = all.sorted()?;
    let (mut out, mut k) = (f64::NAN, 0u64);
    while let Some(v) = stream.next_value()? {
        q.take(k, v, &mut out);
        k += 1;
        if k > q.lo + 1 {
            break;
        }
    }
    Ok(out)
}

/// Where a quantile falls among n sorted values (`stats::quantile_sorted`'s definition 7):
/// the order statistic `lo` and the fraction toward the next.
struct Quantile {
    lo: u64,
    frac: f64,
    single: bool,
}

impl Quantile {
    fn at(n: u64, q: f64) -> Quantile {
        let h = (n - 1) as f64 * q;
        let lo = h.floor() as u64;
        let frac = h - lo as f64;
        Quantile {
            lo,
            frac,
            single: frac == 0.0 || lo + 1 >= n,
        }
    }

    /// Takes the k-th value `v` where the quantile needs it, as `quantile_sorted` combines them.
    fn take(&self, k: u64, v: f64, out: &mut f64) {
        if k == self.lo {
            *out = v;
        } else if k == self.lo + 1 && !self.single {
            let a = *out;
            if a != v {
                *out = a + self.frac * (v - a);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stats::summarize;

    /// Values with ties, infinities, signed zeros and a NaN, in a scrambled order.
    fn awkward(n: usize) -> Vec<f64> {
        (0..n)
            .map(|i| {
                let x = ((i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 11) as f64
                    / (1u64 << 53) as f64;
                match i % 97 {
                    0 => f64::INFINITY,
                    1 => -0.0,
                    2 => 0.0,
                    3 => (x * 10.0).round(),
                    4 if i > 500 => f64::NAN,
                    _ => x * 3.0 - 1.0,
                }
            })
            .collect()
    }

    fn spilled(values: &[f64], dir: &Path, budget: usize) -> Option<crate::stats::Summary> {
        let mut s = SpillSorter::new(dir, budget);
        for v in values {
            s.push(*v).unwrap();
        }
        summarize_spilled(s).unwrap()
    }

    #[test]
    fn a_spilled_summary_is_the_in_memory_one_to_the_last_digit() {
        let dir = tempfile::tempdir().unwrap();
        for n in [1, 2, 3, 10, 101, 1000, 25_000] {
            let values = awkward(n);
            let want = summarize(&mut values.clone());
            // Budgets from one value per run to everything in memory.
            for budget in [8, 64, 1000, 1 << 20] {
                let got = spilled(&values, dir.path(), budget);
                let bits = |s: Option<crate::stats::Summary>| {
                    s.map(|s| [s.mean, s.p50, s.p90, s.p99, s.max].map(f64::to_bits))
                };
                assert_eq!(bits(got), bits(want), "n = {n}, budget {budget}");
            }
        }
    }

    #[test]
    fn a_spilled_signed_rank_test_is_the_in_memory_one_to_the_last_digit() {
        use crate::stats::wilcoxon_signed_rank;
        let dir = tempfile::tempdir().unwrap();
        // Ties of magnitude across signs, zeros, and small samples (the exact p).
        let tied = |n: usize| -> Vec<f64> {
            (0..n)
                .map(|i| ((i * 7919) % 23) as f64 - 11.0 + if i % 5 == 0 { 0.5 } else { 0.0 })
                .collect()
        };
        let untied =
            |n: usize| -> Vec<f64> { awkward(n).into_iter().filter(|v| v.is_finite()).collect() };
        for values in [tied(7), tied(24), tied(3000), untied(20), untied(5000)] {
            let want = wilcoxon_signed_rank(&values);
            assert!(want.is_some());
            for budget in [16, 160, 1 << 20] {
                let got = wilcoxon_spilled(values.iter().copied(), dir.path(), budget).unwrap();
                let bits = |r: &Option<crate::stats::WilcoxonResult>| {
                    r.as_ref()
                        .map(|r| (r.n, [r.w_plus, r.p, r.median_diff].map(f64::to_bits)))
                };
                assert_eq!(
                    bits(&got),
                    bits(&want),
                    "n = {}, budget {budget}",
                    values.len()
                );
            }
        }
        let with_nan = [1.0, f64::NAN, -2.0];
        assert!(
            wilcoxon_spilled(with_nan, dir.path(), 16)
                .unwrap()
                .is_none()
        );
        assert!(
            wilcoxon_spilled([0.0, 0.0], dir.path(), 16)
                .unwrap()
                .is_none()
        );
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }

    #[test]
    fn spill_files_are_made_and_removed() {
        let dir = tempfile::tempdir().unwrap();
        let mut s = SpillSorter::new(dir.path(), 80);
        for v in awkward(1000) {
            s.push(v).unwrap();
        }
        assert!(s.runs() >= 99, "{} runs", s.runs());
        let files = || std::fs::read_dir(dir.path()).unwrap().count();
        assert_eq!(files(), s.runs());
        let sorted = s.sorted().unwrap();
        drop(sorted);
        assert_eq!(files(), 0, "spill files left behind");
        // A killed run's files are what a resume removes.
        let mut left = SpillSorter::new(dir.path(), 8);
        left.push(1.0).unwrap();
        std::mem::forget(left);
        crate::output::remove_temporaries(dir.path(), "--resume").unwrap();
        assert_eq!(files(), 0);
    }

    #[test]
    fn a_spill_directory_that_is_missing_is_named() {
        let mut s = SpillSorter::new(Path::new("/nonexistent/laservs-spill"), 8);
        let e = s.push(1.0).unwrap_err();
        assert!(
            format!("{e:#}").contains("/nonexistent/laservs-spill"),
            "{e:#}"
        );
    }
}
