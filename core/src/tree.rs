//! The fixed-capacity arena tree every planner grows.
//!
//! Nodes live in a slice the caller provides (a `static` array on a
//! microcontroller, a boxed slice on a host), so the core never allocates
//! and the capacity is the caller's choice: 100 000 nodes on a host is a
//! 5 MB `Vec`, while a Cortex-M3 with 64 KiB of RAM holds about a thousand
//! Dubins nodes in a `static`.
//!
//! Nodes are addressed by [`NodeId`] (a `u32` index), never by pointer. Each
//! node stores the control and duration that reached it from its parent, its
//! cost-to-come, its child count and an *active* flag (SST marks dominated
//! nodes inactive). Removed slots go to a free list and are reused, so a
//! pruning planner can run forever in bounded memory.
//!
//! ```
//! use l4kde_core::tree::{Node, Tree};
//! let mut slots = [Node::<[f32; 3], [f32; 2]>::EMPTY; 4];
//! let mut tree = Tree::new(&mut slots);
//! let root = tree.add_root([0.0, 0.0, 0.0]).unwrap();
//! let a = tree.add_child(root, [1.0, 0.0, 0.0], [1.0, 0.0], 1.0).unwrap();
//! assert_eq!(tree.get(a).unwrap().cost, 1.0);
//! assert_eq!(tree.depth(a), 1);
//! ```

use crate::system::Vector;

const NONE: u32 = u32::MAX;
const LIVE: u8 = 1;
const ACTIVE: u8 = 2;

/// The index of a node in its tree.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct NodeId(pub u32);

impl NodeId {
    /// The index as `usize`.
    #[inline]
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// One slot of the arena.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Node<X, U> {
    /// The state.
    pub state: X,
    /// The control held from the parent to reach this node (zero at the root).
    pub control: U,
    /// How long the control was held, in s (0 at the root).
    pub duration: f32,
    /// Cost-to-come from the root (the sum of durations).
    pub cost: f32,
    parent: u32,
    children: u32,
    flags: u8,
}

impl<X: Vector, U: Vector> Node<X, U> {
    /// An unused slot, to initialise storage with.
    pub const EMPTY: Self = Node {
        state: X::ZERO,
        control: U::ZERO,
        duration: 0.0,
        cost: 0.0,
        parent: NONE,
        children: 0,
        flags: 0,
    };

    /// The parent, `None` at the root.
    #[inline]
    pub fn parent(&self) -> Option<NodeId> {
        (self.parent != NONE).then_some(NodeId(self.parent))
    }

    /// Number of live children.
    #[inline]
    pub fn children(&self) -> u32 {
        self.children
    }

    /// `false` once a planner has marked the node dominated.
    #[inline]
    pub fn is_active(&self) -> bool {
        self.flags & ACTIVE != 0
    }

    /// `true` when the slot holds a node (not on the free list).
    #[inline]
    pub fn is_live(&self) -> bool {
        self.flags & LIVE != 0
    }
}

/// Why the tree refused an operation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum TreeError {
    /// Every slot is in use.
    Full,
    /// The id does not name a live node.
    NoSuchNode,
    /// The tree already has a root.
    HasRoot,
    /// The node still has children and cannot be removed.
    HasChildren,
    /// The output buffer is too short for the path.
    PathTooLong,
}

impl core::fmt::Display for TreeError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            TreeError::Full => "the tree's arena is full",
            TreeError::NoSuchNode => "no live node with this id",
            TreeError::HasRoot => "the tree already has a root",
            TreeError::HasChildren => "a node with children cannot be removed",
            TreeError::PathTooLong => "the path does not fit the buffer",
        })
    }
}

impl core::error::Error for TreeError {}

/// The arena tree over caller-provided storage.
#[derive(Debug)]
pub struct Tree<'s, X, U> {
    slots: &'s mut [Node<X, U>],
    /// Slots `[0, high)` have been used at least once.
    high: u32,
    live: u32,
    /// Live nodes marked inactive.
    inactive: u32,
    free: u32,
}

impl<'s, X: Vector, U: Vector> Tree<'s, X, U> {
    /// An empty tree over `slots` (their previous contents are ignored).
    /// Capacity is `min(slots.len(), u32::MAX - 1)`.
    pub fn new(slots: &'s mut [Node<X, U>]) -> Self {
        let cap = slots.len().min((u32::MAX - 1) as usize);
        let slots = &mut slots[..cap];
        Tree {
            slots,
            high: 0,
            live: 0,
            inactive: 0,
            free: NONE,
        }
    }

    /// Forgets every node; the storage is kept.
    pub fn clear(&mut self) {
        self.high = 0;
        self.live = 0;
        self.inactive = 0;
        self.free = NONE;
    }

    /// Maximum number of nodes.
    #[inline]
    pub fn capacity(&self) -> usize {
        self.slots.len()
    }

    /// Number of live nodes.
    #[inline]
    pub fn len(&self) -> usize {
        self.live as usize
    }

    /// `true` without nodes.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.live == 0
    }

    /// `true` when no slot is left.
    #[inline]
    pub fn is_full(&self) -> bool {
        self.free == NONE && self.high as usize >= self.slots.len()
    }

    /// One past the highest slot ever used: iterate `0..slot_bound()` and
    /// skip dead slots to visit every node in a fixed order.
    #[inline]
    pub fn slot_bound(&self) -> usize {
        self.high as usize
    }

    /// The root (the first node added), if any.
    pub fn root(&self) -> Option<NodeId> {
        self.get(NodeId(0))
            .filter(|n| n.parent == NONE)
            .map(|_| NodeId(0))
    }

    /// The node at `id`, if live.
    #[inline]
    pub fn get(&self, id: NodeId) -> Option<&Node<X, U>> {
        self.slots
            .get(id.index())
            .filter(|n| id.0 < self.high && n.is_live())
    }

    /// The slot at `index` if it holds a live node (for scans over `0..slot_bound()`).
    #[inline]
    pub fn slot(&self, index: usize) -> Option<&Node<X, U>> {
        if index < self.high as usize {
            self.slots.get(index).filter(|n| n.is_live())
        } else {
            None
        }
    }

    /// Asks the CPU to start loading the slot at `index` into its cache
    /// (a hint: nothing is read, and an index out of range is ignored).
    /// On x86-64 one `prefetcht0`; elsewhere nothing.
    #[inline(always)]
    pub fn prefetch(&self, index: usize) {
        prefetch_slice(self.slots, index);
    }

    /// Every live node with its id, in slot order.
    pub fn iter(&self) -> impl Iterator<Item = (NodeId, &Node<X, U>)> + '_ {
        self.slots[..self.high as usize]
            .iter()
            .enumerate()
            .filter(|(_, n)| n.is_live())
            .map(|(i, n)| (NodeId(i as u32), n))
    }

    fn alloc(&mut self, node: Node<X, U>) -> Result<NodeId, TreeError> {
        let id = if self.free != NONE {
            let id = self.free;
            // A dead slot's `parent` field links the free list.
            self.free = self.slots[id as usize].parent;
            id
        } else if (self.high as usize) < self.slots.len() {
            self.high += 1;
            self.high - 1
        } else {
            return Err(TreeError::Full);
        };
        self.slots[id as usize] = node;
        self.live += 1;
        Ok(NodeId(id))
    }

    /// Adds the root. Fails if the tree is not empty.
    pub fn add_root(&mut self, state: X) -> Result<NodeId, TreeError> {
        if self.high != 0 {
            return Err(TreeError::HasRoot);
        }
        self.alloc(Node {
            state,
            control: U::default(),
            duration: 0.0,
            cost: 0.0,
            parent: NONE,
            children: 0,
            flags: LIVE | ACTIVE,
        })
    }

    /// Adds a child of `parent` reached by holding `control` for `duration`;
    /// its cost is the parent's plus `duration`.
    pub fn add_child(
        &mut self,
        parent: NodeId,
        state: X,
        control: U,
        duration: f32,
    ) -> Result<NodeId, TreeError> {
        let parent_cost = self.get(parent).ok_or(TreeError::NoSuchNode)?.cost;
        let id = self.alloc(Node {
            state,
            control,
            duration,
            cost: parent_cost + duration,
            parent: parent.0,
            children: 0,
            flags: LIVE | ACTIVE,
        })?;
        self.slots[parent.index()].children += 1;
        Ok(id)
    }

    /// Marks a node active or inactive.
    pub fn set_active(&mut self, id: NodeId, active: bool) -> Result<(), TreeError> {
        self.get(id).ok_or(TreeError::NoSuchNode)?;
        let n = &mut self.slots[id.index()];
        let was = n.flags & ACTIVE != 0;
        if active {
            n.flags |= ACTIVE;
        } else {
            n.flags &= !ACTIVE;
        }
        match (was, active) {
            (true, false) => self.inactive = self.inactive.saturating_add(1),
            (false, true) => self.inactive = self.inactive.saturating_sub(1),
            _ => {}
        }
        Ok(())
    }

    /// Whether every live node is active (then a filter on the active
    /// flag keeps every node).
    #[inline]
    pub fn all_active(&self) -> bool {
        self.inactive == 0
    }

    /// Number of live nodes marked inactive.
    #[inline]
    pub fn inactive_len(&self) -> usize {
        self.inactive as usize
    }

    /// Removes a leaf and returns its slot to the free list; returns the
    /// parent (whose child count dropped by one).
    pub fn remove_leaf(&mut self, id: NodeId) -> Result<Option<NodeId>, TreeError> {
        let n = *self.get(id).ok_or(TreeError::NoSuchNode)?;
        if n.children != 0 {
            return Err(TreeError::HasChildren);
        }
        let parent = n.parent();
        if let Some(p) = parent {
            self.slots[p.index()].children -= 1;
        }
        if !n.is_active() {
            self.inactive = self.inactive.saturating_sub(1);
        }
        let slot = &mut self.slots[id.index()];
        slot.flags = 0;
        slot.parent = self.free;
        self.free = id.0;
        self.live -= 1;
        Ok(parent)
    }

    /// Number of edges from the root to `id` (0 for an unknown id).
    pub fn depth(&self, id: NodeId) -> usize {
        self.ancestors(id).count().saturating_sub(1)
    }

    /// `id`, its parent, ..., the root.
    pub fn ancestors(&self, id: NodeId) -> Ancestors<'_, 's, X, U> {
        Ancestors {
            tree: self,
            next: self.get(id).map(|_| id),
        }
    }

    /// Writes the path root → `id` into `out` and returns its length.
    pub fn path_to(&self, id: NodeId, out: &mut [NodeId]) -> Result<usize, TreeError> {
        self.get(id).ok_or(TreeError::NoSuchNode)?;
        let len = self.ancestors(id).count();
        if len > out.len() {
            return Err(TreeError::PathTooLong);
        }
        for (k, a) in self.ancestors(id).enumerate() {
            out[len - 1 - k] = a;
        }
        Ok(len)
    }
}

/// Iterator from a node up to the root.
pub struct Ancestors<'t, 's, X, U> {
    tree: &'t Tree<'s, X, U>,
    next: Option<NodeId>,
}

impl<X: Vector, U: Vector> Iterator for Ancestors<'_, '_, X, U> {
    type Item = NodeId;
    fn next(&mut self) -> Option<NodeId> {
        let id = self.next?;
        self.next = self.tree.get(id).and_then(|n| n.parent());
        Some(id)
    }
}

/// Asks the CPU to start loading `items[index]` into its cache, if it
/// exists (see [`Tree::prefetch`]).
#[inline(always)]
pub(crate) fn prefetch_slice<T>(items: &[T], index: usize) {
    #[cfg(target_arch = "x86_64")]
    if let Some(item) = items.get(index) {
        use core::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        // SAFETY: SSE is part of the x86-64 baseline, and a prefetch only
        // hints at an address (here of a live element); it reads nothing.
        unsafe { _mm_prefetch::<_MM_HINT_T0>((item as *const T).cast::<i8>()) };
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (items, index);
}

#[cfg(test)]
mod tests {
    use super::*;
    extern crate std;
    use std::vec;

    type N = Node<[f32; 3], [f32; 2]>;

    #[test]
    fn grow_remove_reuse() {
        let mut slots = [N::EMPTY; 3];
        let mut t = Tree::new(&mut slots);
        let r = t.add_root([0.0; 3]).unwrap();
        assert_eq!(t.add_root([0.0; 3]), Err(TreeError::HasRoot));
        let a = t.add_child(r, [1.0; 3], [1.0, 0.0], 0.5).unwrap();
        let b = t.add_child(a, [2.0; 3], [1.0, 0.0], 0.25).unwrap();
        assert_eq!(t.get(b).unwrap().cost, 0.75);
        assert!(t.is_full());
        assert_eq!(
            t.add_child(r, [0.0; 3], [0.0; 2], 1.0),
            Err(TreeError::Full)
        );
        assert_eq!(t.remove_leaf(a), Err(TreeError::HasChildren));
        assert_eq!(t.remove_leaf(b), Ok(Some(a)));
        assert_eq!(t.get(a).unwrap().children(), 0);
        assert!(t.get(b).is_none());
        let c = t.add_child(r, [3.0; 3], [1.0, 0.1], 1.0).unwrap();
        assert_eq!(c, b, "freed slot reused");
        let mut path = [NodeId(0); 3];
        assert_eq!(t.path_to(c, &mut path), Ok(2));
        assert_eq!(&path[..2], &[r, c]);
        assert_eq!(t.len(), 3);
        assert_eq!(t.iter().count(), 3);
    }

    #[test]
    fn counts_inactive_nodes_through_flags_removals_and_clears() {
        let mut slots = [N::EMPTY; 4];
        let mut t = Tree::new(&mut slots);
        let r = t.add_root([0.0; 3]).unwrap();
        let a = t.add_child(r, [1.0; 3], [1.0, 0.0], 0.5).unwrap();
        let b = t.add_child(r, [2.0; 3], [1.0, 0.0], 0.5).unwrap();
        assert!(t.all_active());
        t.set_active(a, false).unwrap();
        t.set_active(a, false).unwrap(); // twice: still one
        t.set_active(b, false).unwrap();
        assert!(!t.all_active());
        t.set_active(b, true).unwrap();
        t.set_active(b, true).unwrap();
        assert!(!t.all_active(), "a is still inactive");
        t.remove_leaf(a).unwrap();
        assert!(t.all_active(), "the inactive node was removed");
        t.set_active(b, false).unwrap();
        t.clear();
        assert!(t.all_active());
    }

    #[test]
    fn holds_a_hundred_thousand_nodes_without_recursion() {
        let mut slots = vec![N::EMPTY; 100_000];
        let mut t = Tree::new(&mut slots);
        let mut last = t.add_root([0.0; 3]).unwrap();
        for i in 1..100_000 {
            last = t
                .add_child(last, [i as f32, 0.0, 0.0], [1.0, 0.0], 1.0)
                .unwrap();
        }
        assert!(t.is_full());
        assert_eq!(t.depth(last), 99_999);
        assert_eq!(t.get(last).unwrap().cost, 99_999.0);
    }

    #[test]
    fn node_is_small() {
        assert!(
            core::mem::size_of::<N>() <= 40,
            "{}",
            core::mem::size_of::<N>()
        );
    }
}
