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

/// Where the statistics' sorts spill and how much memory they hold at most, bytes.
#[derive(Clone, Debug)]
pub struct Spill {
    pub dir: PathBuf,
    pub bytes: usize,
}

impl Spill {
    /// The budget of the statistics of a report in `dir`, `memory_mb` megabytes.
    pub fn new(dir: &Path, memory_mb: f64) -> Spill {
        Spill {
            dir: dir.to_path_buf(),
            bytes: (memory_mb * 1e6) as usize,
        }
    }
}

/// The largest [`Item`] a spill file holds, bytes.
pub const MAX_ITEM_BYTES: usize = 72;

/// What a spilled sort sorts: fixed-size records (at most [`MAX_ITEM_BYTES`]) with a total
/// order.
pub trait Item: Copy + Send + Sync {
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
/// A value and the trial it belongs to, in the value's `total_cmp` order (then the trial's).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ByValue {
    pub value: f64,
    pub trial: u32,
}

impl Item for ByValue {
    const BYTES: usize = 12;
    fn to_bytes(self, out: &mut [u8]) {
        out[..8].copy_from_slice(&self.value.to_le_bytes());
        out[8..12].copy_from_slice(&self.trial.to_le_bytes());
    }
    fn from_bytes(b: &[u8]) -> Self {
        ByValue {
            value: f64::from_bytes(&b[..8]),
            trial: u32::from_le_bytes(b[8..12].try_into().expect("4 bytes")),
        }
    }
    fn order(&self, other: &Self) -> std::cmp::Ordering {
        self.value
            .total_cmp(&other.value)
            .then(self.trial.cmp(&other.trial))
    }
}

/// A number that belongs to a trial, in trial order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ByTrial {
    pub trial: u32,
    pub value: i32,
}

impl Item for ByTrial {
    const BYTES: usize = 8;
    fn to_bytes(self, out: &mut [u8]) {
        out[..4].copy_from_slice(&self.trial.to_le_bytes());
        out[4..8].copy_from_slice(&self.value.to_le_bytes());
    }
    fn from_bytes(b: &[u8]) -> Self {
        ByTrial {
            trial: u32::from_le_bytes(b[..4].try_into().expect("4 bytes")),
            value: i32::from_le_bytes(b[4..8].try_into().expect("4 bytes")),
        }
    }
    fn order(&self, other: &Self) -> std::cmp::Ordering {
        self.trial
            .cmp(&other.trial)
            .then(self.value.cmp(&other.value))
    }
}

/// Two numbers in the first's `total_cmp` order (then the second's).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pair {
    pub key: f64,
    pub value: f64,
}

impl Item for Pair {
    const BYTES: usize = 16;
    fn to_bytes(self, out: &mut [u8]) {
        out[..8].copy_from_slice(&self.key.to_le_bytes());
        out[8..16].copy_from_slice(&self.value.to_le_bytes());
    }
    fn from_bytes(b: &[u8]) -> Self {
        Pair {
            key: f64::from_bytes(&b[..8]),
            value: f64::from_bytes(&b[8..16]),
        }
    }
    fn order(&self, other: &Self) -> std::cmp::Ordering {
        self.key
            .total_cmp(&other.key)
            .then(self.value.total_cmp(&other.value))
    }
}

/// A fit's group (x, trials, successes), in the `total_cmp` order of its numbers.
impl Item for crate::stats::Group {
    const BYTES: usize = 24;
    fn to_bytes(self, out: &mut [u8]) {
        for (k, v) in [self.x, self.m, self.k].iter().enumerate() {
            out[8 * k..8 * k + 8].copy_from_slice(&v.to_le_bytes());
        }
    }
    fn from_bytes(b: &[u8]) -> Self {
        let v = |k: usize| f64::from_bytes(&b[8 * k..8 * k + 8]);
        crate::stats::Group {
            x: v(0),
            m: v(1),
            k: v(2),
        }
    }
    fn order(&self, o: &Self) -> std::cmp::Ordering {
        (self.x.total_cmp(&o.x))
            .then(self.m.total_cmp(&o.m))
            .then(self.k.total_cmp(&o.k))
    }
}

/// A number and `K` more, in the first's `total_cmp` order (then the others').
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Keyed<const K: usize> {
    pub key: f64,
    pub values: [i32; K],
}

impl<const K: usize> Item for Keyed<K> {
    const BYTES: usize = 8 + 4 * K;
    fn to_bytes(self, out: &mut [u8]) {
        out[..8].copy_from_slice(&self.key.to_le_bytes());
        for (k, v) in self.values.iter().enumerate() {
            out[8 + 4 * k..12 + 4 * k].copy_from_slice(&v.to_le_bytes());
        }
    }
    fn from_bytes(b: &[u8]) -> Self {
        Keyed {
            key: f64::from_bytes(&b[..8]),
            values: std::array::from_fn(|k| i32::from_bytes(&b[8 + 4 * k..12 + 4 * k])),
        }
    }
    fn order(&self, other: &Self) -> std::cmp::Ordering {
        self.key
            .total_cmp(&other.key)
            .then(self.values.cmp(&other.values))
    }
}

/// A number, for [`Tape`]s (unsorted).
impl Item for u32 {
    const BYTES: usize = 4;
    fn to_bytes(self, out: &mut [u8]) {
        out.copy_from_slice(&self.to_le_bytes());
    }
    fn from_bytes(b: &[u8]) -> Self {
        u32::from_le_bytes(b.try_into().expect("4 bytes"))
    }
    fn order(&self, other: &Self) -> std::cmp::Ordering {
        self.cmp(other)
    }
}

/// A number, for [`Tape`]s (unsorted).
impl Item for i32 {
    const BYTES: usize = 4;
    fn to_bytes(self, out: &mut [u8]) {
        out.copy_from_slice(&self.to_le_bytes());
    }
    fn from_bytes(b: &[u8]) -> Self {
        i32::from_le_bytes(b.try_into().expect("4 bytes"))
    }
    fn order(&self, other: &Self) -> std::cmp::Ordering {
        self.cmp(other)
    }
}

/// Runs merged at once (each an open file and its read buffer); more are first merged into
/// longer runs, this many at a time.
const FAN_IN: usize = 64;

/// Bytes this process has written to spill files.
static SPILLED: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

/// Bytes written to spill files by this process so far (what a report's `run.spilled_mb`
/// counts over its statistics).
pub fn spilled_bytes() -> u64 {
    SPILLED.load(std::sync::atomic::Ordering::Relaxed)
}

fn count_spilled<T: Item>(items: usize) {
    let bytes = (items * T::BYTES) as u64;
    SPILLED.fetch_add(bytes, std::sync::atomic::Ordering::Relaxed);
}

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
        grow(&mut self.buffer, self.capacity);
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
        let (path, w) = new_spill_file(&self.dir)?;
        self.runs.push(path.clone());
        Ok((path, w))
    }

    /// Sorts the buffer and writes it as a run.
    fn spill(&mut self) -> anyhow::Result<()> {
        use rayon::slice::ParallelSliceMut;
        // Items equal in their order are bitwise equal: an unstable sort gives the same run.
        self.buffer.par_sort_unstable_by(T::order);
        let (path, mut w) = self.new_run()?;
        for v in &self.buffer {
            write_item(&mut w, *v)?;
        }
        w.flush()
            .with_context(|| format!("cannot write the spill file {}", path.display()))?;
        count_spilled::<T>(self.buffer.len());
        self.buffer.clear();
        // A kill here leaves spill files for `--resume` to remove (tests/resume.rs).
        crate::output::fault("spill");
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
            let mut items = 0;
            while let Some(v) = merge.next_value()? {
                write_item(&mut w, v)?;
                items += 1;
            }
            count_spilled::<T>(items);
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
        use rayon::slice::ParallelSliceMut;
        self.buffer.par_sort_unstable_by(T::order);
        self.merge_passes()?;
        let merge = Self::open(&self.runs, std::mem::take(&mut self.buffer))?;
        Ok(Sorted {
            merge,
            _spilled: self,
        })
    }
}

/// Room for one more item in `v`, which holds at most `capacity`: doubled up to it, never past
/// (a vector left to double alone would hold up to twice its share of the budget).
fn grow<T>(v: &mut Vec<T>, capacity: usize) {
    if v.len() == v.capacity() {
        let target = (2 * v.capacity()).max(1024).min(capacity).max(v.len() + 1);
        v.reserve_exact(target - v.len());
    }
}

/// A new spill file in `dir` and its writer. The number is the process's, so that sorts
/// sharing a directory never share a file.
fn new_spill_file(dir: &Path) -> anyhow::Result<(PathBuf, BufWriter<File>)> {
    static FILES: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let k = FILES.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let name = dir.join(format!("spill-{k}"));
    let path =
        temp_path(&name, "tmp").with_context(|| format!("a spill file in {}", dir.display()))?;
    let file = File::create(&path)
        .with_context(|| format!("cannot write the spill file {}", path.display()))?;
    Ok((path, BufWriter::new(file)))
}

fn write_item<T: Item>(w: &mut BufWriter<File>, v: T) -> anyhow::Result<()> {
    let mut bytes = [0u8; MAX_ITEM_BYTES];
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
pub enum Run<T: Item> {
    File(BufReader<File>),
    Memory(std::vec::IntoIter<T>),
}

impl<T: Item> Run<T> {
    pub fn next_value(&mut self) -> anyhow::Result<Option<T>> {
        match self {
            Run::Memory(it) => Ok(it.next()),
            Run::File(r) => {
                let mut bytes = [0u8; MAX_ITEM_BYTES];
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

/// Items kept in the order they were pushed, to be read back from the start as often as
/// needed: in memory up to `budget` bytes, in one spill file beyond.
pub struct Tape<T: Item> {
    dir: PathBuf,
    capacity: usize,
    memory: Vec<T>,
    /// The spill file, and its writer until the tape is sealed.
    file: Option<(PathBuf, Option<BufWriter<File>>)>,
    len: u64,
}

impl<T: Item> Tape<T> {
    pub fn new(dir: &Path, budget: usize) -> Self {
        Tape {
            dir: dir.to_path_buf(),
            capacity: (budget / T::BYTES).max(1),
            memory: Vec::new(),
            file: None,
            len: 0,
        }
    }

    pub fn len(&self) -> u64 {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    pub fn push(&mut self, v: T) -> anyhow::Result<()> {
        self.len += 1;
        if let Some((path, w)) = self.file.as_mut() {
            let w = w
                .as_mut()
                .ok_or_else(|| anyhow::anyhow!("{}: a sealed tape", path.display()))?;
            count_spilled::<T>(1);
            return write_item(w, v)
                .with_context(|| format!("cannot write the spill file {}", path.display()));
        }
        grow(&mut self.memory, self.capacity);
        self.memory.push(v);
        if self.memory.len() >= self.capacity {
            // Past the budget: everything so far, and what follows, goes to the file.
            let (path, mut w) = new_spill_file(&self.dir)?;
            for v in self.memory.drain(..) {
                write_item(&mut w, v)?;
            }
            count_spilled::<T>(self.capacity);
            self.memory = Vec::new();
            self.file = Some((path, Some(w)));
        }
        Ok(())
    }

    /// Empties the tape (its file removed).
    pub fn clear(&mut self) {
        if let Some((path, _)) = self.file.take() {
            let _ = std::fs::remove_file(path);
        }
        self.memory.clear();
        self.len = 0;
    }

    /// Ends the writing: what was pushed is on the tape (or in its file), to be read.
    pub fn seal(&mut self) -> anyhow::Result<()> {
        if let Some((path, w)) = self.file.as_mut()
            && let Some(mut w) = w.take()
        {
            w.flush()
                .with_context(|| format!("cannot write the spill file {}", path.display()))?;
        }
        Ok(())
    }

    /// The items from the first, in the order pushed (the tape sealed).
    pub fn read(&mut self) -> anyhow::Result<TapeReader<'_, T>> {
        self.seal()?;
        self.read_sealed()
    }

    /// The items of a sealed tape in order, handed to `f` a run at a time (all at once when
    /// they are in memory).
    pub fn runs(&self, f: &mut dyn FnMut(&[T])) -> anyhow::Result<()> {
        let mut reader = match &self.file {
            None => {
                f(&self.memory);
                return Ok(());
            }
            Some(_) => self.read_sealed()?,
        };
        let mut run = Vec::with_capacity(4096);
        while let Some(v) = reader.next_value()? {
            run.push(v);
            if run.len() == run.capacity() {
                f(&run);
                run.clear();
            }
        }
        f(&run);
        Ok(())
    }

    /// [`Tape::read`] of a sealed tape, which many may read at once.
    pub fn read_sealed(&self) -> anyhow::Result<TapeReader<'_, T>> {
        match &self.file {
            None => Ok(TapeReader::Memory(self.memory.iter())),
            Some((path, None)) => {
                let file = File::open(path)
                    .with_context(|| format!("cannot read the spill file {}", path.display()))?;
                Ok(TapeReader::File(Run::File(BufReader::new(file))))
            }
            Some((path, Some(_))) => Err(anyhow::anyhow!("{}: a tape not sealed", path.display())),
        }
    }
}

impl<T: Item> Drop for Tape<T> {
    fn drop(&mut self) {
        if let Some((path, _)) = self.file.take() {
            let _ = std::fs::remove_file(path);
        }
    }
}

/// A [`Tape`] read from its first item.
pub enum TapeReader<'a, T: Item> {
    Memory(std::slice::Iter<'a, T>),
    File(Run<T>),
}

impl<T: Item> TapeReader<'_, T> {
    pub fn next_value(&mut self) -> anyhow::Result<Option<T>> {
        match self {
            TapeReader::Memory(it) => Ok(it.next().copied()),
            TapeReader::File(run) => run.next_value(),
        }
    }
}

/// [`crate::stats::summarize`] of the values of `sorter`, read once in sorted order: the mean
/// summed in that order and the quantiles at their order statistics, equal to the in-memory
/// summary to the last digit.
pub fn summarize_spilled(sorter: SpillSorter) -> anyhow::Result<Option<crate::stats::Summary>> {
    let n = sorter.len();
    Ok(summarize_spilled_over(sorter, n)?.0)
}

/// The 0.5, 0.9 and 0.99 quantiles over `n` values of which the sorter's are the smallest and
/// the others sort after every one of them, as +∞ (a settle time over every trial, the
/// unsettled ones later than the horizon); `None` when `n` is 0.
pub type OverAll = Option<[f64; 3]>;

/// [`summarize_spilled`] of `sorter`'s values, with their [`OverAll`] quantiles over `n` ≥ its
/// length values, in one read of the sorted stream.
pub fn summarize_spilled_over(
    sorter: SpillSorter,
    n: u64,
) -> anyhow::Result<(Option<crate::stats::Summary>, OverAll)> {
    let len = sorter.len();
    debug_assert!(n >= len);
    let quantiles = [0.5, 0.9, 0.99];
    let own = quantiles.map(|q| (len > 0).then(|| Quantile::at(len, q)));
    let over = quantiles.map(|q| (n > 0).then(|| Quantile::at(n, q)));
    let (mut values, mut over_values) = ([0.0; 3], [0.0; 3]);
    let mut take = |k: u64, v: f64, own_too: bool| {
        for (w, out) in over.iter().zip(over_values.iter_mut()) {
            if let Some(w) = w {
                w.take(k, v, out);
            }
        }
        if own_too {
            for (w, out) in own.iter().zip(values.iter_mut()) {
                if let Some(w) = w {
                    w.take(k, v, out);
                }
            }
        }
    };
    // As `Iterator::sum` of f64, from −0.0 (the sum of −0.0 alone is −0.0).
    let (mut sum, mut last) = (-0.0, 0.0);
    let mut stream = sorter.sorted()?;
    let mut k = 0u64;
    while let Some(v) = stream.next_value()? {
        sum += v;
        take(k, v, true);
        last = v;
        k += 1;
    }
    // The values beyond the sorter's, as far as a quantile over all of them reaches.
    let reach = over
        .iter()
        .flatten()
        .map(|q| q.lo + 2)
        .max()
        .unwrap_or(0)
        .min(n);
    while k < reach {
        take(k, f64::INFINITY, false);
        k += 1;
    }
    let summary = (len > 0).then(|| crate::stats::Summary {
        mean: sum / len as f64,
        p50: values[0],
        p90: values[1],
        p99: values[2],
        max: last,
    });
    Ok((summary, (n > 0).then_some(over_values)))
}

/// The signed-rank test of differences pushed one at a time, out of core: the non-zero ones
/// sorted by magnitude, every one sorted for the median.
pub struct SignedRanks {
    magnitudes: SpillSorter<ByMagnitude>,
    all: SpillSorter<f64>,
    nan: bool,
}

impl SignedRanks {
    /// The test's sorts, each in half of `budget` bytes, spilling to `dir`.
    pub fn new(dir: &Path, budget: usize) -> Self {
        SignedRanks {
            magnitudes: SpillSorter::new(dir, budget / 2),
            all: SpillSorter::new(dir, budget / 2),
            nan: false,
        }
    }

    pub fn push(&mut self, d: f64) -> anyhow::Result<()> {
        if d.is_nan() {
            // The test is undefined: nothing more is kept.
            self.nan = true;
        }
        if self.nan {
            return Ok(());
        }
        if d != 0.0 {
            self.magnitudes.push(ByMagnitude(d))?;
        }
        self.all.push(d)
    }

    /// [`crate::stats::wilcoxon_signed_rank`] of the differences pushed: `None` with a NaN
    /// among them or no non-zero one.
    pub fn finish(self) -> anyhow::Result<Option<crate::stats::WilcoxonResult>> {
        let n = self.magnitudes.len();
        if self.nan || n == 0 {
            return Ok(None);
        }
        let (w_plus, ties) = signed_ranks(self.magnitudes.sorted()?)?;
        let median = median_of(self.all)?;
        Ok(Some(crate::stats::wilcoxon_of(
            n as usize, w_plus, ties, median,
        )))
    }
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
    let mut test = SignedRanks::new(dir, budget);
    for d in diffs {
        test.push(d)?;
    }
    test.finish()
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
    fn quantiles_over_all_count_the_missing_values_as_later_than_every_one() {
        use crate::stats::quantile_sorted;
        let dir = tempfile::tempdir().unwrap();
        for (len, missing) in [
            (0, 1),
            (1, 0),
            (3, 2),
            (10, 1),
            (99, 1),
            (500, 7),
            (40, 400),
        ] {
            let mut values: Vec<f64> = (0..len).map(|i| ((i * 37) % 101) as f64 / 7.0).collect();
            let mut s = SpillSorter::new(dir.path(), 40);
            for v in &values {
                s.push(*v).unwrap();
            }
            let n = (len + missing) as u64;
            let (_, over) = summarize_spilled_over(s, n).unwrap();
            values.sort_by(f64::total_cmp);
            values.resize(len + missing, f64::INFINITY);
            let want = [0.5, 0.9, 0.99].map(|q| quantile_sorted(&values, q).unwrap().to_bits());
            assert_eq!(over.unwrap().map(f64::to_bits), want, "{len} + {missing}");
        }
        let none = SpillSorter::new(dir.path(), 40);
        assert_eq!(summarize_spilled_over(none, 0).unwrap(), (None, None));
        // The mean of −0.0 alone is −0.0, as `Iterator::sum` gives it.
        let mut zero = SpillSorter::new(dir.path(), 40);
        zero.push(-0.0).unwrap();
        let mean = summarize_spilled(zero).unwrap().unwrap().mean;
        assert!(mean == 0.0 && mean.is_sign_negative());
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
