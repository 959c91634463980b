//! The cameras of a rig, one item per camera, held inline: the one shape every stage of a
//! trial (the true cameras, the laws' beliefs, the calibration) uses for "per camera".

/// Cameras a rig may have: camera 0 for every law, camera 1 for the trifocal ones.
pub const MAX_CAMERAS: usize = 2;

/// One item per camera of the rig (one or two), held inline: a trial's cameras cost no heap
/// allocation. Reads as a slice.
#[derive(Clone, Copy, Debug)]
pub struct Rig<T: Copy> {
    items: [T; MAX_CAMERAS],
    len: usize,
}

impl<T: Copy> Rig<T> {
    /// A rig of `len` items (1 ..= MAX_CAMERAS), item `i` from `f(i)`.
    pub fn try_from_fn<E>(len: usize, mut f: impl FnMut(usize) -> Result<T, E>) -> Result<Self, E> {
        assert!((1..=MAX_CAMERAS).contains(&len), "a rig has 1 or 2 cameras");
        let first = f(0)?;
        let mut items = [first; MAX_CAMERAS];
        for (i, item) in items.iter_mut().enumerate().take(len).skip(1) {
            *item = f(i)?;
        }
        Ok(Rig { items, len })
    }

    pub fn from_fn(len: usize, mut f: impl FnMut(usize) -> T) -> Self {
        Rig::try_from_fn(len, |i| Ok::<T, std::convert::Infallible>(f(i)))
            .unwrap_or_else(|e| match e {})
    }

    /// The rig of `items`, which must hold 1 or 2.
    pub fn from_slice(items: &[T]) -> Self {
        Rig::from_fn(items.len(), |i| items[i])
    }
}

impl<T: Copy> std::ops::Deref for Rig<T> {
    type Target = [T];
    fn deref(&self) -> &[T] {
        &self.items[..self.len]
    }
}

impl<T: Copy> std::ops::DerefMut for Rig<T> {
    fn deref_mut(&mut self) -> &mut [T] {
        &mut self.items[..self.len]
    }
}

impl<'a, T: Copy> IntoIterator for &'a Rig<T> {
    type Item = &'a T;
    type IntoIter = std::slice::Iter<'a, T>;
    fn into_iter(self) -> Self::IntoIter {
        self.iter()
    }
}

impl<T: Copy + PartialEq> PartialEq for Rig<T> {
    fn eq(&self, other: &Self) -> bool {
        **self == **other
    }
}
