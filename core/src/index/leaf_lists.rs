//! Contiguous copies of the kd-tree's leaf lists, for searches that open
//! many leaves: what they are for, when a copy is made and when it is
//! forgotten is told at [`LeafListStorage`], the caller's storage for
//! them; an index without it walks the lists as before
//! ([`KdIndex::keep_leaf_lists`](super::KdIndex::keep_leaf_lists)). A
//! copy is used only when it was made in the current generation and not
//! invalidated since; the slab starts over under a new generation when
//! it is full.

use super::kd::Link;

/// A leaf's copy in the slab: where it starts, how many ids, the
/// generation it was made in (0: none), and whether a search's visitor
/// has filled its own per-slot data for it (see
/// [`Visitor::slab_point_bounds`](super::Visitor::slab_point_bounds)).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LeafList {
    start: u32,
    len: u32,
    generation: u32,
    filled: bool,
}

impl LeafList {
    /// No copy, to initialise storage with.
    pub const EMPTY: Self = LeafList {
        start: 0,
        len: 0,
        generation: 0,
        filled: false,
    };
}

/// A leaf's copy as a search reads it: its ids, the slab slot of the
/// first, and whether the visitor's data for these slots was filled since
/// the copy was made. A visitor may keep, per slab slot, what it reads
/// for each point (the learned selectors: the node's state, prepared
/// quantities and cost), written the first time it bounds the copy
/// ([`Visitor::slab_point_bounds`](super::Visitor::slab_point_bounds));
/// as a copy is remade whenever its leaf changes, such data stays in
/// step with the leaf's points as long as the points themselves do not
/// change while indexed.
#[derive(Clone, Copy, Debug)]
pub(super) struct LeafCopy<'a> {
    pub(super) ids: &'a [u32],
    pub(super) start: usize,
    pub(super) filled: bool,
}

/// The caller's storage for the contiguous copies of an index's leaf
/// lists ([`KdIndex::keep_leaf_lists`](super::KdIndex::keep_leaf_lists)):
/// one entry per kd-tree node (as many as the index's node storage) and
/// a slab of ids (as many as the index holds points, or more: a larger
/// slab starts over less often).
///
/// A leaf's points are a linked list through the per-id links, and
/// walking it is one dependent load per point. A search that bounds every
/// point of the leaves it opens (the learned and exact selectors open
/// 5–30 leaves per query) reads the leaf's copy instead: consecutive ids,
/// made the first time a search walks the leaf, used until the leaf
/// changes. The index forgets a leaf's copy whenever a point is inserted
/// into it or unlinked from it or it splits, and every copy at a rebuild,
/// a clear, or when the slab is full and starts over; so a copy in use
/// always holds exactly its leaf's list, in the list's order, and the
/// searches' answers are the same with or without copies.
#[derive(Debug)]
pub struct LeafListStorage<'s> {
    /// One entry per kd-tree node.
    pub entries: &'s mut [LeafList],
    /// The ids of the copies.
    pub ids: &'s mut [u32],
}

/// The copies of the leaf lists (see the module docs).
#[derive(Debug)]
pub(super) struct LeafLists<'s> {
    entries: &'s mut [LeafList],
    ids: &'s mut [u32],
    /// Slab slots in use.
    used: usize,
    /// The current generation (never 0).
    generation: u32,
}

impl<'s> LeafLists<'s> {
    /// Empty copies over `storage`.
    pub(super) fn new(storage: LeafListStorage<'s>) -> Self {
        let LeafListStorage { entries, ids } = storage;
        entries.fill(LeafList::EMPTY);
        // Slab offsets are `u32`s.
        let n = ids.len().min(u32::MAX as usize);
        let ids = &mut ids[..n];
        LeafLists {
            entries,
            ids,
            used: 0,
            generation: 1,
        }
    }

    /// Forgets the copy of node `n` (its list may change).
    #[inline]
    pub(super) fn invalidate(&mut self, n: usize) {
        if let Some(e) = self.entries.get_mut(n) {
            e.generation = 0;
        }
    }

    /// Forgets every copy, and empties the slab.
    pub(super) fn clear(&mut self) {
        self.used = 0;
        self.generation = self.generation.wrapping_add(1);
        if self.generation == 0 {
            // After 2³² generations old entries could match again.
            self.entries.fill(LeafList::EMPTY);
            self.generation = 1;
        }
    }

    /// The copy of leaf `n`, whose list starts at `head`: made now from
    /// the list (through `links`, not filled) if it has none; `None` if the
    /// list does not fit in the slab (the caller walks it).
    #[inline]
    pub(super) fn list(&mut self, n: usize, head: u32, links: &[Link]) -> Option<LeafCopy<'_>> {
        let e = *self.entries.get(n)?;
        if e.generation != self.generation {
            self.copy(n, head, links)?;
        }
        let e = self.entries.get(n)?;
        let start = e.start as usize;
        Some(LeafCopy {
            ids: self.ids.get(start..start + e.len as usize)?,
            start,
            filled: e.filled,
        })
    }

    /// Records that the visitor's data for leaf `n`'s current copy is
    /// filled (see [`LeafCopy`]).
    #[inline]
    pub(super) fn set_filled(&mut self, n: usize) {
        if let Some(e) = self.entries.get_mut(n) {
            e.filled = e.generation == self.generation;
        }
    }

    /// Copies leaf `n`'s list into the slab (starting the slab over when
    /// the rest of it is too short); `None` if it does not fit at all.
    fn copy(&mut self, n: usize, head: u32, links: &[Link]) -> Option<()> {
        loop {
            let start = self.used;
            let mut at = start;
            let mut id = head;
            let mut fits = true;
            while let Some(&next) = links.get(id as usize) {
                let Some(slot) = self.ids.get_mut(at) else {
                    fits = false;
                    break;
                };
                *slot = id;
                at += 1;
                id = next.0;
            }
            if fits {
                self.used = at;
                *self.entries.get_mut(n)? = LeafList {
                    start: start as u32,
                    len: (at - start) as u32,
                    generation: self.generation,
                    filled: false,
                };
                return Some(());
            }
            if start == 0 {
                return None;
            }
            self.clear();
        }
    }
}
