//! Spearman's ρ of each controller's final error and settle time with each drawn input, in
//! bounded memory and exact: ρ is the Pearson correlation of the two columns' average ranks
//! over the trials where both are defined, and with doubled ranks every deviation 2r − (n + 1)
//! is an integer, so its sums are exact integers in any order (the in-memory
//! [`crate::stats::spearman`] sums the same integers).
//!
//! Each metric is ranked once ([`Ranking`]: a sort by value, then by trial, to a tape of
//! deviations in trial order). Each drawn column is then sorted once by value with every
//! ranking's deviation of the trial beside it: the x ranks of a tie group follow from its
//! position and size, and Σ dx dy is summed group by group. A column undefined in some trials
//! where a metric is defined ranks both again within the trials they share.

use crate::stats;
use crate::table::spill::{
    ByTrial, ByValue, Item, Keyed, Pair, Spill, SpillSorter, Tape, TapeReader,
};
use crate::table::{Source, Want};

/// A trial outside a ranking (its metric undefined).
const LEFT_OUT: i32 = i32::MIN;

/// One metric of one controller ranked over the trials where it is defined: each trial's
/// doubled deviation 2r − (n + 1) from the mean rank (r its average rank), in trial order.
pub struct Ranking {
    tape: Tape<i32>,
    /// The ranked trials.
    n: u64,
    /// Σ (2r − (n + 1))², exact.
    syy: i128,
}

/// The doubled deviation from the mean rank of sorted positions `first..first + size` (0-based)
/// among `n`: their average rank is first + (size + 1)/2.
fn deviation(first: u64, size: u64, n: u64) -> i64 {
    (2 * first + size) as i64 - n as i64
}

/// Runs of equal values in a sorted stream, each handed over with its first position and its
/// members (gathered on a tape: a metric's ties can be many).
struct Groups<T: Item> {
    members: Tape<T>,
    value: f64,
    first: u64,
}

impl<T: Item> Groups<T> {
    fn new(spill: &Spill, budget: usize) -> Self {
        Groups {
            members: Tape::new(&spill.dir, budget),
            value: f64::NAN,
            first: 0,
        }
    }

    /// Takes the next value `v` of the stream and its member; a value unlike the group's
    /// closes the group, through `close(first, members)`.
    fn push(
        &mut self,
        v: f64,
        member: T,
        close: &mut impl FnMut(u64, &mut Tape<T>) -> anyhow::Result<()>,
    ) -> anyhow::Result<()> {
        // `==`: −0.0 and 0.0 tie, as in the in-memory ranks.
        if v != self.value && !self.members.is_empty() {
            self.close(close)?;
        }
        self.value = v;
        self.members.push(member)
    }

    fn close(
        &mut self,
        close: &mut impl FnMut(u64, &mut Tape<T>) -> anyhow::Result<()>,
    ) -> anyhow::Result<()> {
        if self.members.is_empty() {
            return Ok(());
        }
        close(self.first, &mut self.members)?;
        self.first += self.members.len();
        self.members.clear();
        Ok(())
    }
}

impl Ranking {
    /// The ranking of the (value, trial) pairs of the trials where a metric is defined, among
    /// `trials` trials, in `budget` bytes.
    pub fn of(
        values: SpillSorter<ByValue>,
        trials: u64,
        spill: &Spill,
        budget: usize,
    ) -> anyhow::Result<Ranking> {
        let n = values.len();
        let mut by_trial = SpillSorter::<ByTrial>::new(&spill.dir, budget / 2);
        let mut syy = 0i128;
        let mut groups = Groups::<u32>::new(spill, budget / 8);
        let mut close = |first: u64, members: &mut Tape<u32>| {
            let d = deviation(first, members.len(), n);
            syy += i128::from(members.len()) * i128::from(d) * i128::from(d);
            let mut r = members.read()?;
            while let Some(trial) = r.next_value()? {
                by_trial.push(ByTrial {
                    trial,
                    value: d as i32,
                })?;
            }
            Ok(())
        };
        let mut sorted = values.sorted()?;
        while let Some(v) = sorted.next_value()? {
            groups.push(v.value, v.trial, &mut close)?;
        }
        groups.close(&mut close)?;
        let mut tape = Tape::new(&spill.dir, budget / 4);
        let mut sorted = by_trial.sorted()?;
        let mut next = sorted.next_value()?;
        for t in 0..trials as u32 {
            match next {
                Some(b) if b.trial == t => {
                    tape.push(b.value)?;
                    next = sorted.next_value()?;
                }
                _ => tape.push(LEFT_OUT)?,
            }
        }
        Ok(Ranking { tape, n, syy })
    }
}

/// Σ dx dy and Σ dx² of a column sorted by x, group by group, for one ranking: the x ranks
/// are those within the ranking's trials (n of them).
#[derive(Default)]
struct Sums {
    first: u64,
    size: u64,
    dy: i128,
    sxy: i128,
    sxx: i128,
}

impl Sums {
    fn take(&mut self, dy: i32) {
        if dy != LEFT_OUT {
            self.size += 1;
            self.dy += i128::from(dy);
        }
    }

    fn close(&mut self, n: u64) {
        let dx = i128::from(deviation(self.first, self.size, n));
        self.sxy += dx * self.dy;
        self.sxx += dx * dx * i128::from(self.size);
        self.first += self.size;
        (self.size, self.dy) = (0, 0);
    }
}

/// A drawn column taken trial by trial, sorted by value with every ranking's deviation of
/// the trial beside it ([`column_sort`]).
pub trait ColumnSort: Send {
    /// The next trial's value.
    fn push(&mut self, x: f64) -> anyhow::Result<()>;
    /// The sums of every ranking, group by group of the sorted values; `None` when no value was
    /// defined.
    fn finish(self: Box<Self>, rankings: &[u64]) -> anyhow::Result<Option<ColumnSums>>;
}

/// Σ dx dy and Σ dx² of one column for each ranking, and whether the column is undefined in
/// one of the ranking's trials (its ρ is then taken within the trials both define).
pub struct ColumnSums {
    sums: Vec<Sums>,
    undefined_in: Vec<bool>,
}

/// The sort of one column with `rankings` (their tapes read as the trials come), in `budget`.
pub fn column_sort<'a>(
    rankings: &'a mut [Ranking],
    spill: &Spill,
    budget: usize,
) -> anyhow::Result<Box<dyn ColumnSort + 'a>> {
    fn of<'a, const K: usize>(
        rankings: &'a mut [Ranking],
        spill: &Spill,
        budget: usize,
    ) -> anyhow::Result<Box<dyn ColumnSort + 'a>> {
        let readers = rankings
            .iter_mut()
            .map(|r| r.tape.read())
            .collect::<anyhow::Result<Vec<_>>>()?;
        Ok(Box::new(Sorting::<K> {
            readers,
            sorter: SpillSorter::new(&spill.dir, budget),
            undefined_in: [false; K],
        }))
    }
    match rankings.len() {
        1 => of::<1>(rankings, spill, budget),
        2 => of::<2>(rankings, spill, budget),
        4 => of::<4>(rankings, spill, budget),
        6 => of::<6>(rankings, spill, budget),
        8 => of::<8>(rankings, spill, budget),
        10 => of::<10>(rankings, spill, budget),
        12 => of::<12>(rankings, spill, budget),
        14 => of::<14>(rankings, spill, budget),
        16 => of::<16>(rankings, spill, budget),
        k => anyhow::bail!("{k} rankings: at most two per law of the registry"),
    }
}

/// [`ColumnSort`] with `K` rankings.
struct Sorting<'a, const K: usize> {
    readers: Vec<TapeReader<'a, i32>>,
    sorter: SpillSorter<Keyed<K>>,
    /// Per ranking: a trial it ranks where the column is undefined.
    undefined_in: [bool; K],
}

impl<const K: usize> ColumnSort for Sorting<'_, K> {
    fn push(&mut self, x: f64) -> anyhow::Result<()> {
        let mut values = [LEFT_OUT; K];
        for (v, r) in values.iter_mut().zip(self.readers.iter_mut()) {
            *v = r.next_value()?.expect("a deviation per trial");
        }
        if x.is_nan() {
            for (u, v) in self.undefined_in.iter_mut().zip(values) {
                *u |= v != LEFT_OUT;
            }
            return Ok(());
        }
        self.sorter.push(Keyed { key: x, values })
    }

    fn finish(self: Box<Self>, n: &[u64]) -> anyhow::Result<Option<ColumnSums>> {
        let Sorting {
            readers,
            sorter,
            undefined_in,
        } = *self;
        drop(readers);
        if sorter.is_empty() {
            return Ok(None);
        }
        let mut sums: [Sums; K] = std::array::from_fn(|_| Sums::default());
        let mut sorted = sorter.sorted()?;
        let (mut value, mut started) = (f64::NAN, false);
        while let Some(item) = sorted.next_value()? {
            if started && item.key != value {
                for (s, n) in sums.iter_mut().zip(n) {
                    s.close(*n);
                }
            }
            (started, value) = (true, item.key);
            for (s, dy) in sums.iter_mut().zip(item.values) {
                s.take(dy);
            }
        }
        for (s, n) in sums.iter_mut().zip(n) {
            s.close(*n);
        }
        Ok(Some(ColumnSums {
            sums: sums.into(),
            undefined_in: undefined_in.into(),
        }))
    }
}

impl Ranking {
    /// The ranked trials.
    pub fn len(&self) -> u64 {
        self.n
    }

    pub fn is_empty(&self) -> bool {
        self.n == 0
    }
}

/// Each ranking's ρ with a column from its sums (`None` where undefined), the column's values
/// by trial on `column` for the rankings it does not cover.
pub fn rhos(
    sums: ColumnSums,
    rankings: &mut [Ranking],
    column: &mut Tape<f64>,
    spill: &Spill,
) -> anyhow::Result<Vec<Option<f64>>> {
    let mut out = Vec::with_capacity(rankings.len());
    for ((s, undefined), r) in sums.sums.iter().zip(sums.undefined_in).zip(rankings) {
        out.push(if undefined {
            within(column, r, spill)?
        } else {
            stats::spearman_of_sums(r.n, s.sxy, s.sxx, r.syy)
        });
    }
    Ok(out)
}

/// Each ranking's ρ with draw column `column` of point `p` (`None` where undefined); `None`
/// when the column is defined in no trial.
pub fn sensitivities(
    source: &mut dyn Source,
    p: u32,
    column: usize,
    rankings: &mut [Ranking],
    spill: &Spill,
) -> anyhow::Result<Option<Vec<Option<f64>>>> {
    let mut values = Tape::new(&spill.dir, spill.bytes / 4);
    let n: Vec<u64> = rankings.iter().map(Ranking::len).collect();
    let mut sort = column_sort(rankings, spill, spill.bytes / 2)?;
    let want = Want {
        draws: vec![column],
        ..Default::default()
    };
    source.for_each_block(p, &want, &mut |block| {
        for x in block.draws[column].numbers() {
            sort.push(x)?;
            values.push(x)?;
        }
        Ok(())
    })?;
    let Some(sums) = sort.finish(&n)? else {
        return Ok(None);
    };
    Ok(Some(rhos(sums, rankings, &mut values, spill)?))
}

/// ρ of `ranking` with the column whose values by trial are on `column`, over the trials both
/// define: the ranking's deviations ranked again within them (the map from a value to its
/// rank keeps order and ties), then the column sorted by value with them.
fn within(
    column: &mut Tape<f64>,
    ranking: &mut Ranking,
    spill: &Spill,
) -> anyhow::Result<Option<f64>> {
    let mut by_rank = SpillSorter::<Pair>::new(&spill.dir, spill.bytes / 2);
    {
        let mut reader = ranking.tape.read()?;
        let mut values = column.read()?;
        while let Some(x) = values.next_value()? {
            let d = reader.next_value()?.expect("a deviation per trial");
            if !x.is_nan() && d != LEFT_OUT {
                by_rank.push(Pair {
                    key: f64::from(d),
                    value: x,
                })?;
            }
        }
    }
    let n = by_rank.len();
    let mut by_x = SpillSorter::<Pair>::new(&spill.dir, spill.bytes / 4);
    let mut syy = 0i128;
    let mut groups = Groups::<f64>::new(spill, spill.bytes / 8);
    let mut close = |first: u64, members: &mut Tape<f64>| {
        let d = deviation(first, members.len(), n);
        syy += i128::from(members.len()) * i128::from(d) * i128::from(d);
        let mut r = members.read()?;
        while let Some(x) = r.next_value()? {
            by_x.push(Pair {
                key: x,
                value: d as f64,
            })?;
        }
        Ok(())
    };
    let mut sorted = by_rank.sorted()?;
    while let Some(v) = sorted.next_value()? {
        groups.push(v.key, v.value, &mut close)?;
    }
    groups.close(&mut close)?;
    let mut sums = Sums::default();
    let (mut value, mut started) = (f64::NAN, false);
    let mut sorted = by_x.sorted()?;
    while let Some(v) = sorted.next_value()? {
        if started && v.key != value {
            sums.close(n);
        }
        (started, value) = (true, v.key);
        sums.take(v.value as i32);
    }
    sums.close(n);
    Ok(stats::spearman_of_sums(n, sums.sxy, sums.sxx, syy))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Law;
    use crate::table::{Block, DrawColumn, DrawKind, DrawValues, Schema};

    /// One point's draw column `x`, in blocks of `block` trials.
    struct Column {
        schema: Schema,
        blocks: Vec<Block>,
    }

    impl Column {
        fn new(x: &[f64], block: usize) -> Column {
            let schema = Schema {
                draws: vec![DrawColumn {
                    name: "x".into(),
                    kind: DrawKind::Number,
                }],
                controllers: vec![Law::Standard],
                tracking: false,
                stereo: false,
                incoherent: false,
            };
            let blocks = x
                .chunks(block)
                .enumerate()
                .map(|(k, values)| {
                    let mut b = schema.block(0, (k * block) as u32, values.len());
                    b.len = values.len();
                    b.draws[0] = DrawValues::Number(values.to_vec());
                    b
                })
                .collect();
            Column { schema, blocks }
        }
    }

    impl Source for Column {
        fn schema(&self) -> &Schema {
            &self.schema
        }
        fn points(&self) -> u32 {
            1
        }
        fn read(&mut self, _: u32, _: &Want) -> anyhow::Result<Block> {
            unreachable!("read block by block")
        }
        fn for_each_block(
            &mut self,
            _: u32,
            _: &Want,
            f: &mut dyn FnMut(&Block) -> anyhow::Result<()>,
        ) -> anyhow::Result<()> {
            self.blocks.iter().try_for_each(f)
        }
    }

    fn ranking(y: &[f64], spill: &Spill) -> Ranking {
        let mut values = SpillSorter::new(&spill.dir, spill.bytes);
        for (t, v) in y.iter().enumerate() {
            if !v.is_nan() {
                values
                    .push(ByValue {
                        value: *v,
                        trial: t as u32,
                    })
                    .unwrap();
            }
        }
        Ranking::of(values, y.len() as u64, spill, spill.bytes).unwrap()
    }

    /// Average ranks by counting (no sort): 1 + #smaller + (#equal − 1)/2.
    fn naive_ranks(v: &[f64]) -> Vec<f64> {
        v.iter()
            .map(|a| {
                let below = v.iter().filter(|b| *b < a).count() as f64;
                let equal = v.iter().filter(|b| *b == a).count() as f64;
                1.0 + below + (equal - 1.0) / 2.0
            })
            .collect()
    }

    /// Pearson's r of the naive ranks of the pairs where both are defined.
    fn naive_rho(x: &[f64], y: &[f64]) -> Option<f64> {
        let (a, b): (Vec<f64>, Vec<f64>) = x
            .iter()
            .zip(y)
            .filter(|(a, b)| !a.is_nan() && !b.is_nan())
            .map(|(a, b)| (*a, *b))
            .unzip();
        let (ra, rb) = (naive_ranks(&a), naive_ranks(&b));
        let n = ra.len() as f64;
        let (ma, mb) = (ra.iter().sum::<f64>() / n, rb.iter().sum::<f64>() / n);
        let sxy: f64 = ra.iter().zip(&rb).map(|(p, q)| (p - ma) * (q - mb)).sum();
        let sxx: f64 = ra.iter().map(|p| (p - ma).powi(2)).sum();
        let syy: f64 = rb.iter().map(|q| (q - mb).powi(2)).sum();
        (n >= 2.0 && sxx > 0.0 && syy > 0.0).then(|| sxy / (sxx * syy).sqrt())
    }

    fn spill(dir: &Path, bytes: usize) -> Spill {
        Spill {
            dir: dir.to_path_buf(),
            bytes,
        }
    }
    use std::path::Path;

    #[test]
    fn a_textbook_example_by_hand() {
        // IQ against hours of TV (Wikipedia, "Spearman's rank correlation coefficient"):
        // Σd² = 194, ρ = 1 − 6·194/(10·99) = −29/165.
        let x = [106., 86., 100., 101., 99., 103., 97., 113., 112., 110.];
        let y = [7., 0., 27., 50., 28., 29., 20., 12., 6., 17.];
        let dir = tempfile::tempdir().unwrap();
        let s = spill(dir.path(), 64);
        let mut r = vec![ranking(&y, &s)];
        let rho = sensitivities(&mut Column::new(&x, 3), 0, 0, &mut r, &s).unwrap();
        let rho = rho.unwrap()[0].unwrap();
        assert!((rho + 29.0 / 165.0).abs() < 1e-15, "{rho}");
    }

    #[test]
    fn spilled_rankings_give_the_naive_rho_with_ties_and_gaps() {
        let dir = tempfile::tempdir().unwrap();
        let n = 700;
        let hash = |i: usize, k: u64| {
            ((i as u64 ^ k).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 40) as f64 / (1u64 << 24) as f64
        };
        // x with ties (a tenth of the values on a grid of 5) and, in the second case, gaps.
        let xs = |gaps: bool| -> Vec<f64> {
            (0..n)
                .map(|i| match i % 10 {
                    0 => (hash(i, 1) * 5.0).floor(),
                    3 if gaps => f64::NAN,
                    _ => hash(i, 2) + hash(i, 3) * 0.2,
                })
                .collect()
        };
        // y1 continuous and related to x; y2 on a grid of 40 (a settle time), undefined in a
        // quarter of the trials.
        let y1: Vec<f64> = (0..n).map(|i| hash(i, 2) * 2.0 + hash(i, 4)).collect();
        let y2: Vec<f64> = (0..n)
            .map(|i| {
                if i % 4 == 1 {
                    f64::NAN
                } else {
                    (hash(i, 5) * 40.0).floor() * 0.01
                }
            })
            .collect();
        for gaps in [false, true] {
            let x = xs(gaps);
            // From a few values per run to all in memory.
            for bytes in [64, 4096, 1 << 24] {
                let s = spill(dir.path(), bytes);
                let mut r = vec![ranking(&y1, &s), ranking(&y2, &s)];
                let rho = sensitivities(&mut Column::new(&x, 64), 0, 0, &mut r, &s)
                    .unwrap()
                    .unwrap();
                for (got, y) in rho.iter().zip([&y1, &y2]) {
                    let want = naive_rho(&x, y).unwrap();
                    assert!((got.unwrap() - want).abs() < 1e-12, "{got:?} {want}");
                    // The in-memory path sums the same integers: the same number.
                    let (a, b): (Vec<f64>, Vec<f64>) = x
                        .iter()
                        .zip(y.iter())
                        .filter(|(a, b)| !a.is_nan() && !b.is_nan())
                        .map(|(a, b)| (*a, *b))
                        .unzip();
                    assert_eq!(
                        got.unwrap().to_bits(),
                        stats::spearman(&a, &b).unwrap().to_bits()
                    );
                }
            }
        }
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }

    #[test]
    fn undefined_columns_and_constant_sides() {
        let dir = tempfile::tempdir().unwrap();
        let s = spill(dir.path(), 64);
        let y = [1.0, 2.0, 3.0, 4.0];
        let mut r = vec![ranking(&y, &s)];
        let nowhere = [f64::NAN; 4];
        let none = sensitivities(&mut Column::new(&nowhere, 3), 0, 0, &mut r, &s).unwrap();
        assert_eq!(none, None);
        let constant = [2.0; 4];
        let rho = sensitivities(&mut Column::new(&constant, 3), 0, 0, &mut r, &s).unwrap();
        assert_eq!(rho, Some(vec![None]));
        // One pair left: undefined.
        let one = [f64::NAN, f64::NAN, f64::NAN, 5.0];
        let rho = sensitivities(&mut Column::new(&one, 3), 0, 0, &mut r, &s).unwrap();
        assert_eq!(rho, Some(vec![None]));
    }
}
