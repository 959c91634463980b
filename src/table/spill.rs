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

/// Bytes of one value in memory and in a run.
const VALUE_BYTES: usize = 8;
/// Runs merged at once (each an open file and its read buffer); more are first merged into
/// longer runs, this many at a time.
const FAN_IN: usize = 64;

/// Sorts values pushed one at a time in at most `budget` bytes of buffer.
pub struct SpillSorter {
    dir: PathBuf,
    capacity: usize,
    buffer: Vec<f64>,
    runs: Vec<PathBuf>,
    /// Run files made so far (their names' numbers).
    made: usize,
    len: u64,
}

impl SpillSorter {
    /// A sorter that spills to `dir` once `budget` bytes of values are held (at least one
    /// value per run).
    pub fn new(dir: &Path, budget: usize) -> Self {
        SpillSorter {
            dir: dir.to_path_buf(),
            capacity: (budget / VALUE_BYTES).max(1),
            buffer: Vec::new(),
            runs: Vec::new(),
            made: 0,
            len: 0,
        }
    }

    pub fn push(&mut self, v: f64) -> anyhow::Result<()> {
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

    /// A new run file's writer (its path kept, so that it is removed with the others).
    fn new_run(&mut self) -> anyhow::Result<(PathBuf, BufWriter<File>)> {
        let name = self.dir.join(format!("spill-{}", self.made));
        self.made += 1;
        let path = temp_path(&name, "tmp")
            .with_context(|| format!("a spill file in {}", self.dir.display()))?;
        let file = File::create(&path)
            .with_context(|| format!("cannot write the spill file {}", path.display()))?;
        Ok((path, BufWriter::new(file)))
    }

    /// Sorts the buffer and writes it as a run.
    fn spill(&mut self) -> anyhow::Result<()> {
        self.buffer.sort_by(f64::total_cmp);
        let (path, mut w) = self.new_run()?;
        self.runs.push(path.clone());
        for v in &self.buffer {
            w.write_all(&v.to_le_bytes())?;
        }
        w.flush()
            .with_context(|| format!("cannot write the spill file {}", path.display()))?;
        self.buffer.clear();
        Ok(())
    }

    /// The runs `paths` merged as one stream (each file open while it is read).
    fn open(paths: &[PathBuf], last: Vec<f64>) -> anyhow::Result<Merge> {
        let mut sources: Vec<Run> = Vec::with_capacity(paths.len() + 1);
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
                w.write_all(&v.to_le_bytes())?;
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
    pub fn sorted(mut self) -> anyhow::Result<Sorted> {
        self.buffer.sort_by(f64::total_cmp);
        self.merge_passes()?;
        let merge = Self::open(&self.runs, std::mem::take(&mut self.buffer))?;
        Ok(Sorted {
            merge,
            _spilled: self,
        })
    }
}

/// A k-way merge of sorted runs.
struct Merge {
    sources: Vec<Run>,
    heap: BinaryHeap<Head>,
}

impl Merge {
    fn of(mut sources: Vec<Run>) -> anyhow::Result<Merge> {
        let mut heap = BinaryHeap::new();
        for (i, s) in sources.iter_mut().enumerate() {
            if let Some(v) = s.next_value()? {
                heap.push(Head(v, i));
            }
        }
        Ok(Merge { sources, heap })
    }

    fn next_value(&mut self) -> anyhow::Result<Option<f64>> {
        let Some(Head(v, i)) = self.heap.pop() else {
            return Ok(None);
        };
        if let Some(next) = self.sources[i].next_value()? {
            self.heap.push(Head(next, i));
        }
        Ok(Some(v))
    }
}

impl Drop for SpillSorter {
    fn drop(&mut self) {
        for path in &self.runs {
            let _ = std::fs::remove_file(path);
        }
    }
}

/// One sorted run: a spilled file or the last buffer.
enum Run {
    File(BufReader<File>),
    Memory(std::vec::IntoIter<f64>),
}

impl Run {
    fn next_value(&mut self) -> anyhow::Result<Option<f64>> {
        match self {
            Run::Memory(it) => Ok(it.next()),
            Run::File(r) => {
                let mut bytes = [0u8; VALUE_BYTES];
                match r.read_exact(&mut bytes) {
                    Ok(()) => Ok(Some(f64::from_le_bytes(bytes))),
                    Err(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => Ok(None),
                    Err(e) => Err(e).context("cannot read a spill file"),
                }
            }
        }
    }
}

/// A run's next value and the run's index, ordered so that the heap's top is the smallest
/// (ties by run index: equal values are bitwise equal, so which run gives one does not matter).
struct Head(f64, usize);

impl PartialEq for Head {
    fn eq(&self, o: &Self) -> bool {
        self.cmp(o).is_eq()
    }
}
impl Eq for Head {}
impl PartialOrd for Head {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Head {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        o.0.total_cmp(&self.0).then(o.1.cmp(&self.1))
    }
}

/// The merged stream; its spill files are removed when it is dropped.
pub struct Sorted {
    merge: Merge,
    _spilled: SpillSorter,
}

impl Sorted {
    /// The next value in order, or `None` after the last.
    pub fn next_value(&mut self) -> anyhow::Result<Option<f64>> {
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
