//! A Saltelli design's table seen through its A runs.

use super::{Block, Schema, Source, Want};

/// The table's A runs only, as a table of their own (trial j of it is run j (d + 2)): what the
/// usual statistics are computed from.
pub struct ARuns<'a> {
    pub inner: &'a mut dyn Source,
    pub step: usize,
}

impl Source for ARuns<'_> {
    fn schema(&self) -> &Schema {
        self.inner.schema()
    }
    fn points(&self) -> u32 {
        self.inner.points()
    }
    fn read(&mut self, point: u32, want: &Want) -> anyhow::Result<Block> {
        Ok(self.inner.read(point, want)?.every(self.step))
    }
    fn for_each_block(
        &mut self,
        point: u32,
        want: &Want,
        f: &mut dyn FnMut(&Block) -> anyhow::Result<()>,
    ) -> anyhow::Result<()> {
        let step = self.step;
        self.inner.for_each_block(point, want, &mut |b| {
            // The block's first A run, and its index among the A runs.
            let skip = (step - b.first as usize % step) % step;
            if skip >= b.len {
                return Ok(());
            }
            let mut runs = b.slice(skip, b.len).every(step);
            runs.first = (b.first + skip as u32) / step as u32;
            f(&runs)
        })
    }
}
