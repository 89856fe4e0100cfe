//! What the learned and exact selectors read per node to bound it, kept
//! contiguous beside the index's leaf-list copies.
//!
//! Bounding the nodes of an opened leaf reads, per node, its state and
//! cost from its tree slot and its prepared quantities from the
//! selector's cache: two loads from places scattered over the arena, one
//! pair per node, and a learned query bounds a few hundred nodes (the
//! pocket scene at Ω = 0.5: about 280 per query in about 8 leaves, of
//! which about 13 are visited). The index keeps each opened leaf's ids in
//! a slab ([`LeafListStorage`](crate::index::LeafListStorage)), remade
//! whenever the leaf changes; [`LeafDataStorage`] holds, per slot of that
//! slab, the node's state, prepared quantities and cost, written the first
//! time a query bounds the copy and read by every later query until the
//! leaf changes (an RRT iteration changes one leaf, a query opens several).
//! So a leaf's bound inputs are read as consecutive memory.
//!
//! A node's state, prepared quantities and cost do not change while it is
//! indexed (the planners insert a node with them and unlink it before its
//! slot is reused), so the data of a filled copy are those of its nodes.
//! The active flag (SST, Anytime-RRT's kept path) can change, so queries
//! under an active-only filter read the tree as without the data while
//! the index holds inactive nodes. It does not when the planner tells the
//! selector which nodes it marks inactive
//! ([`NodeSelector::deactivated`](crate::select::NodeSelector::deactivated)),
//! as SST and Anytime-RRT do: the selector then leaves them out of the
//! index, and every node it bounds is active.
//!
//! Measured on a 2-core AMD EPYC Zen 5 against reading the tree (the same
//! trees, `scripts/ab-wall.sh`, both orders, 40 seeds × 3): learned RRT
//! −5.1 % / −6.5 % wall time on the pocket at Ω = 0.5, −6.4 % / −8.2 %
//! on the trailer's walls, −5.7 % on the maze (20 × 3); AO-RRT's anytime
//! phase on the open scene unchanged (its cost-weighing rule raises most
//! bounds through the copying path).

use crate::system::Prepared;

/// The caller's storage for the selector's per-slot node data: as many
/// entries in each slice as the index's leaf-list slab has ids
/// ([`LeafListStorage::ids`](crate::index::LeafListStorage::ids)); slots
/// beyond the shortest slice are bounded from the tree, as without it.
#[derive(Debug)]
pub struct LeafDataStorage<'s, X> {
    /// The node's state, per slab slot.
    pub states: &'s mut [X],
    /// The node's prepared quantities, per slab slot.
    pub prepared: &'s mut [Prepared],
    /// The node's cost-to-come, per slab slot.
    pub costs: &'s mut [f32],
}

/// The per-slot node data (see the module docs); empty when the caller
/// gave none.
#[derive(Debug)]
pub(super) struct LeafData<'s, X> {
    states: &'s mut [X],
    prepared: &'s mut [Prepared],
    costs: &'s mut [f32],
}

/// The data of a range of slots, as the bounds read them.
pub(super) struct Slots<'d, X> {
    pub(super) states: &'d [X],
    pub(super) prepared: &'d [Prepared],
    pub(super) costs: &'d [f32],
}

impl<'s, X: Copy> LeafData<'s, X> {
    /// No data: every query reads the tree.
    pub(super) fn none() -> Self {
        LeafData {
            states: &mut [],
            prepared: &mut [],
            costs: &mut [],
        }
    }

    /// Data over `storage`, cut to its shortest slice.
    pub(super) fn new(storage: LeafDataStorage<'s, X>) -> Self {
        let LeafDataStorage {
            states,
            prepared,
            costs,
        } = storage;
        let n = states.len().min(prepared.len()).min(costs.len());
        LeafData {
            states: &mut states[..n],
            prepared: &mut prepared[..n],
            costs: &mut costs[..n],
        }
    }

    /// Whether slots `start..start + n` exist.
    #[inline]
    pub(super) fn covers(&self, start: usize, n: usize) -> bool {
        start
            .checked_add(n)
            .is_some_and(|end| end <= self.costs.len())
    }

    /// Writes slot `at` (nothing beyond the storage).
    #[inline]
    pub(super) fn write(&mut self, at: usize, state: X, prepared: Prepared, cost: f32) {
        if let (Some(s), Some(p), Some(c)) = (
            self.states.get_mut(at),
            self.prepared.get_mut(at),
            self.costs.get_mut(at),
        ) {
            *s = state;
            *p = prepared;
            *c = cost;
        }
    }

    /// Slots `start..start + n`, if they exist.
    #[inline]
    pub(super) fn slots(&self, start: usize, n: usize) -> Option<Slots<'_, X>> {
        let end = start.checked_add(n)?;
        Some(Slots {
            states: self.states.get(start..end)?,
            prepared: self.prepared.get(start..end)?,
            costs: self.costs.get(start..end)?,
        })
    }
}
