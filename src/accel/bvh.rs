//! A BVH built with the binned surface area heuristic (Wald 2007) as a binary tree, then
//! collapsed into an 8-wide tree (each node stores its children's boxes as structure-of-arrays
//! `[f32; 8]` lanes, so one node's eight slab tests compile to vector instructions) and
//! traversed front to back (closest hit) or in any order with early exit (any hit).
//!
//! The builder only sees primitive bounds; callers supply the primitive test, so one BVH type
//! serves triangles and spheres. The build is deterministic: the same bounds give the same
//! tree (parallel recursion splits work, never decisions).

use super::aabb::{Aabb, RayBoxPrecomp, SLAB_WIDEN, slab_entry};
use glam::{Vec3, Vec3A, Vec4};
use wide::{f32x4, f32x8};

/// A node of the binary build tree: a leaf when `count > 0` (primitives `first .. first +
/// count` of the order), else an interior node whose children are nodes `first` and `first + 1`.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub struct BvhNode {
    pub min: Vec3,
    pub first: u32,
    pub max: Vec3,
    pub count: u32,
}

/// Children per wide node.
pub const WIDTH: usize = 8;

/// A wide node: the boxes of up to [`WIDTH`] children, one lane each, and the child
/// references. `bounds` rows are min x, min y, min z, max x, max y, max z. `child[i]` is a node
/// index, or when its top bit is set a leaf: leaf `c & !LEAF_BIT` of [`Bvh::leaf`] (callers
/// that keep per-leaf data index it by that number). Lanes `n..WIDTH` are empty boxes
/// (min +inf, max -inf), which the slab test never hits whatever the ray.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
pub struct WideNode {
    pub bounds: [[f32; WIDTH]; 6],
    pub child: [u32; WIDTH],
    pub n: u32,
}

/// Marks a leaf reference in [`WideNode::child`].
pub const LEAF_BIT: u32 = 1 << 31;

/// The hierarchy and the primitive order its leaves index into.
#[derive(Clone, Debug, Default)]
pub struct Bvh {
    /// Wide nodes; node 0 is the root.
    pub nodes: Vec<WideNode>,
    /// `order[i]` is the caller's primitive index for leaf slot `i`.
    pub order: Vec<u32>,
    /// Per leaf, its first slot and slot count.
    leaves: Vec<[u32; 2]>,
    bounds: Aabb,
    /// Traversal stack entries this tree can need: (WIDTH - 1) per level of wide nodes.
    stack_need: usize,
    /// The leaf, when the whole tree is one leaf (a mesh of up to 8 triangles, such as a
    /// floor quad): its box is the tree's bounds, so the traversals test it right after the
    /// bounds, with no node test and no stack.
    single_leaf: Option<u32>,
}

/// Bins per axis of large nodes; a node of n < BINS primitives uses max(n, MIN_BINS) bins (as
/// many candidate planes as a sweep over its primitives would have, at a fraction of the fixed
/// cost of 16 bins, which dominates the build where most nodes are small).
const BINS: usize = 16;
// Bin indices are masked with BINS - 1, which keeps every index in range only for a power of two.
const _: () = assert!(BINS.is_power_of_two());
const MIN_BINS: usize = 4;
/// Leaves never hold more than this many primitives.
const MAX_LEAF: usize = 8;
/// SAH cost of a node visit relative to one primitive test, for [`Bvh::build`].
pub const TRAVERSAL_COST: f32 = 1.0;
/// Subtrees larger than this build their two halves in parallel.
const PARALLEL_THRESHOLD: usize = 4096;
/// The traversal stack depth; the builder caps the tree depth below it.
pub const MAX_DEPTH: usize = 60;

/// A primitive as the builder sees it, 32 bytes so that binning and partitioning move half
/// the memory of a box plus centroid: its box, with the caller's index in the `w` lane of the
/// minimum (the box operations only read x, y, z). The builder bins twice the centroid,
/// `min + max` (exact: `(min + max) * 0.5` only halves that), so no centroid is stored.
#[derive(Clone, Copy)]
#[repr(C)]
struct BuildPrim {
    lo: Vec4,
    hi: Vec3A,
}

impl BuildPrim {
    #[inline(always)]
    fn b(&self) -> Box3A {
        Box3A {
            min: Vec3A::from_vec4(self.lo),
            max: self.hi,
        }
    }

    /// Twice the centroid.
    #[inline(always)]
    fn c2(&self) -> Vec3A {
        Vec3A::from_vec4(self.lo) + self.hi
    }

    #[inline(always)]
    fn index(&self) -> u32 {
        self.lo.w.to_bits()
    }
}

/// Leaf numbers must fit the 31 bits of a leaf reference.
const MAX_PRIMS: usize = 1 << 31;

impl Bvh {
    /// Builds over primitive bounds. Empty or non-finite boxes are skipped (a primitive with
    /// NaN coordinates can never be hit and must not poison the SAH).
    pub fn build(bounds: &[Aabb]) -> Bvh {
        Bvh::build_with_cost(bounds, TRAVERSAL_COST)
    }

    /// [`Bvh::build`] with the SAH's node visit cost, relative to testing one primitive: a
    /// caller that tests a leaf's primitives together (and pays little per extra primitive)
    /// asks for a higher one, which makes larger leaves and fewer nodes.
    pub fn build_with_cost(bounds: &[Aabb], traversal_cost: f32) -> Bvh {
        use rayon::prelude::*;
        let usable = |b: &Aabb| !b.is_empty() && b.min.is_finite() && b.max.is_finite();
        // In parallel, in order, written in place (a filtered parallel collect gathers
        // pieces and copies them again); the rare unusable boxes are dropped after. Only
        // the first MAX_PRIMS boxes can be numbered.
        let bounds = &bounds[..bounds.len().min(MAX_PRIMS)];
        let mut prims: Vec<BuildPrim> = bounds
            .par_iter()
            .with_min_len(PARALLEL_THRESHOLD)
            .enumerate()
            .map(|(i, b)| BuildPrim {
                lo: b.min.extend(f32::from_bits(i as u32)),
                hi: b.max.into(),
            })
            .collect();
        if !bounds.par_iter().with_min_len(PARALLEL_THRESHOLD).all(usable) {
            prims.retain(|p| usable(&bounds[p.index() as usize]));
        }
        if prims.is_empty() {
            return Bvh::default();
        }
        let binary = build_tree(&mut prims, traversal_cost);
        let (nodes, leaves, depth) = collapse(&binary);
        let single_leaf = (nodes.len() == 1 && nodes[0].n == 1 && nodes[0].child[0] & LEAF_BIT != 0)
            .then_some(nodes[0].child[0] & !LEAF_BIT);
        Bvh {
            nodes,
            leaves,
            stack_need: (WIDTH - 1) * depth + 1,
            single_leaf,
            order: prims
                .par_iter()
                .with_min_len(PARALLEL_THRESHOLD)
                .map(BuildPrim::index)
                .collect(),
            bounds: Aabb {
                min: binary[0].min,
                max: binary[0].max,
            },
        }
    }

    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// Bounds of everything in the tree.
    pub fn bounds(&self) -> Aabb {
        self.bounds
    }

    /// Bytes used by nodes, leaves and the primitive order.
    pub fn memory_bytes(&self) -> usize {
        self.nodes.len() * std::mem::size_of::<WideNode>() + self.leaves.len() * 8 + self.order.len() * 4
    }

    /// Leaves in the tree; they are numbered `0..leaf_count()`.
    pub fn leaf_count(&self) -> usize {
        self.leaves.len()
    }

    /// The slots of leaf `leaf`: consecutive, at most 8 of them.
    #[inline(always)]
    pub fn leaf(&self, leaf: u32) -> std::ops::Range<u32> {
        let [first, count] = self.leaves[leaf as usize];
        first..first + count
    }

    /// The leaf, when the whole tree is one leaf.
    pub(super) fn single_leaf(&self) -> Option<u32> {
        self.single_leaf
    }

    /// Traversal stack entries this tree can need.
    pub(super) fn stack_need(&self) -> usize {
        self.stack_need
    }

    /// Closest-hit traversal. `test(slot, t_max)` tests leaf slot `slot` (the caller's
    /// primitive `order[slot]`) and returns the distance of a hit closer than `t_max`,
    /// recording it on the caller's side. Returns the number of box tests done.
    #[inline]
    pub fn traverse_closest(&self, o: Vec3, d: Vec3, t_max: f32, mut test: impl FnMut(u32, f32) -> Option<f32>) -> u32 {
        self.traverse_closest_leaves(o, d, t_max, |leaf, mut t_max| {
            let mut best = None;
            for slot in self.leaf(leaf) {
                if let Some(t) = test(slot, t_max) {
                    (t_max, best) = (t, Some(t));
                }
            }
            best
        })
    }

    /// [`Bvh::traverse_closest`] a leaf at a time: `test(leaf, t_max)` tests all of leaf
    /// `leaf`'s primitives and returns the distance of the nearest hit closer than `t_max`.
    #[inline]
    pub fn traverse_closest_leaves(
        &self,
        o: Vec3,
        d: Vec3,
        t_max: f32,
        mut test: impl FnMut(u32, f32) -> Option<f32>,
    ) -> u32 {
        if self.nodes.is_empty() {
            return 0;
        }
        let p = RayBoxPrecomp::new(o, d);
        if slab_entry(self.bounds.min, self.bounds.max, &p, t_max).is_infinite() {
            return 1;
        }
        if let Some(leaf) = self.single_leaf {
            // The leaf's box is the bounds just tested (the same conservative slab test).
            test(leaf, t_max);
            return 1;
        }
        let r = WideRay::new(&p);
        with_stack(self.stack_need, (0, 0.0), |stack| {
            self.closest_with(stack, &r, t_max, test)
        })
    }

    #[inline(always)]
    fn closest_with(
        &self,
        stack: &mut [(u32, f32)],
        r: &WideRay,
        mut t_max: f32,
        mut test: impl FnMut(u32, f32) -> Option<f32>,
    ) -> u32 {
        let mut visited = 1;
        let mut sp = 0usize;
        let mut cur = 0u32;
        loop {
            if cur & LEAF_BIT != 0 {
                if let Some(t) = test(cur & !LEAF_BIT, t_max) {
                    t_max = t;
                }
            } else {
                let node = &self.nodes[cur as usize];
                visited += node.n;
                let (t, mut mask) = r.entries(node, t_max);
                if mask != 0 {
                    // Hit children sorted near to far (insertion sort), the nearest visited next.
                    let mut hits = [(0u32, 0.0f32); WIDTH];
                    let mut k = 0usize;
                    while mask != 0 {
                        let i = mask.trailing_zeros() as usize;
                        mask &= mask - 1;
                        let mut j = k;
                        while j > 0 && hits[j - 1].1 > t[i] {
                            hits[j] = hits[j - 1];
                            j -= 1;
                        }
                        hits[j] = (node.child[i], t[i]);
                        k += 1;
                    }
                    for h in hits[1..k].iter().rev() {
                        stack[sp] = *h;
                        sp += 1;
                    }
                    cur = hits[0].0;
                    continue;
                }
            }
            // Pop the next node still closer than the best hit.
            loop {
                if sp == 0 {
                    return visited;
                }
                sp -= 1;
                let (c, t_entry) = stack[sp];
                if t_entry <= t_max {
                    cur = c;
                    break;
                }
            }
        }
    }

    /// Any-hit traversal: stops at the first leaf slot for which `test(slot)` returns true.
    #[inline]
    pub fn traverse_any(&self, o: Vec3, d: Vec3, t_max: f32, mut test: impl FnMut(u32) -> bool) -> bool {
        self.traverse_any_leaves(o, d, t_max, |leaf| self.leaf(leaf).any(&mut test))
    }

    /// [`Bvh::traverse_any`] a leaf at a time: stops at the first leaf for which
    /// `test(leaf)` (all of the leaf's primitives) returns true.
    #[inline]
    pub fn traverse_any_leaves(&self, o: Vec3, d: Vec3, t_max: f32, mut test: impl FnMut(u32) -> bool) -> bool {
        if self.nodes.is_empty() {
            return false;
        }
        let p = RayBoxPrecomp::new(o, d);
        if slab_entry(self.bounds.min, self.bounds.max, &p, t_max).is_infinite() {
            return false;
        }
        if let Some(leaf) = self.single_leaf {
            return test(leaf);
        }
        let r = WideRay::new(&p);
        with_stack(self.stack_need, 0, |stack| self.any_with(stack, &r, t_max, test))
    }

    #[inline(always)]
    fn any_with(&self, stack: &mut [u32], r: &WideRay, t_max: f32, mut test: impl FnMut(u32) -> bool) -> bool {
        let mut sp = 0usize;
        let mut cur = 0u32;
        loop {
            if cur & LEAF_BIT != 0 {
                if test(cur & !LEAF_BIT) {
                    return true;
                }
            } else {
                let node = &self.nodes[cur as usize];
                let (t, mut mask) = r.entries(node, t_max);
                if mask != 0 {
                    // The nearest child next: an occluder near the origin ends the walk before
                    // the far subtrees are opened. The others go on the stack in lane order.
                    let mut near = mask.trailing_zeros() as usize;
                    mask &= mask - 1;
                    while mask != 0 {
                        let i = mask.trailing_zeros() as usize;
                        mask &= mask - 1;
                        let far = if t[i] < t[near] {
                            std::mem::replace(&mut near, i)
                        } else {
                            i
                        };
                        stack[sp] = node.child[far];
                        sp += 1;
                    }
                    cur = node.child[near];
                    continue;
                }
            }
            if sp == 0 {
                return false;
            }
            sp -= 1;
            cur = stack[sp];
        }
    }
}

/// Stack entries kept on the call stack (13 wide levels; 1.1M bunny triangles need 8); deeper
/// trees (degenerate inputs) use a heap-allocated stack of the size they need.
const SMALL_STACK: usize = 96;

/// A tree that needs at most this many entries gets a stack of this size: the stack is zeroed
/// for every ray, which on a tiny tree costs more than the traversal (the 36-triangle Cornell
/// box: 12.1-12.3 primary Mrays/s with the 96-entry stack, 15.7 with 16, one thread).
const TINY_STACK: usize = 24;

/// Runs `traverse` on a stack of at least `need` entries: a [`TINY_STACK`] or [`SMALL_STACK`]
/// array on the call stack, or the heap for deeper trees. Only the stack chosen is initialised,
/// and `traverse` has one call site, so the primitive test inlines into the traversal loop.
#[inline(always)]
pub(super) fn with_stack<T: Copy, R>(need: usize, zero: T, traverse: impl FnOnce(&mut [T]) -> R) -> R {
    let (mut tiny, mut small, mut big);
    let stack: &mut [T] = if need <= TINY_STACK {
        tiny = [zero; TINY_STACK];
        &mut tiny
    } else if need <= SMALL_STACK {
        small = [zero; SMALL_STACK];
        &mut small
    } else {
        big = vec![zero; need];
        &mut big
    };
    traverse(stack)
}

/// Per-ray constants of the wide slab test: the ray's origin and inverse direction per axis
/// (splat over the eight lanes), and per axis the `bounds` rows of the box side entered first
/// and last.
struct WideRay {
    o: [f32x8; 3],
    inv: [f32x8; 3],
    near: [usize; 3],
    far: [usize; 3],
}

impl WideRay {
    #[inline(always)]
    fn new(p: &RayBoxPrecomp) -> Self {
        let inv = p.inv_d.to_array();
        let near = std::array::from_fn(|a| if inv[a] < 0.0 { a + 3 } else { a });
        Self {
            o: p.o.to_array().map(f32x8::splat),
            inv: inv.map(f32x8::splat),
            near,
            far: near.map(|k| (k + 3) % 6),
        }
    }

    /// Entry distances of the child boxes within [0, t_max] and the mask of lanes hit: the
    /// same arithmetic as [`slab_entry`], all eight lanes per vector operation (one AVX
    /// register; two SSE halves where AVX is missing).
    #[inline(always)]
    fn entries(&self, n: &WideNode, t_max: f32) -> ([f32; WIDTH], u32) {
        let b = &n.bounds;
        let slab = |row: usize, a: usize| (f32x8::from_array(b[row]) - self.o[a]) * self.inv[a];
        let near = std::array::from_fn(|a| slab(self.near[a], a));
        let far = std::array::from_fn(|a| slab(self.far[a], a));
        let (tnear, hit) = slab_hits(near, far, f32x8::splat(t_max));
        (tnear.to_array(), hit)
    }
}

/// The wide slab test's last step, shared by the single-ray and packet traversals: from the
/// per-axis distances at which a ray meets eight boxes' near (`near`) and far (`far`) sides,
/// the entry distances (clamped at 0) and the mask of boxes entered within `limit`, lane by
/// lane: [`slab_entry`]'s arithmetic, the exit widened by [`SLAB_WIDEN`]. Vector min / max
/// (one instruction each, the `fast_` forms): no operand is NaN for a finite ray (empty
/// lanes give infinities), where they equal f32::min / max.
#[inline(always)]
pub(super) fn slab_hits(near: [f32x8; 3], far: [f32x8; 3], limit: f32x8) -> (f32x8, u32) {
    let tnear = near[0].fast_max(near[1]).fast_max(near[2]).fast_max(f32x8::ZERO);
    let tfar = far[0].fast_min(far[1]).fast_min(far[2]) * f32x8::splat(SLAB_WIDEN);
    (tnear, (tnear.simd_le(tfar) & tnear.simd_le(limit)).to_bitmask())
}

/// Collapses the binary tree into wide nodes: each wide node adopts its binary node's
/// children, then repeatedly opens the interior child with the largest surface area until
/// it has [`WIDTH`]. Deterministic (ties broken by child order). Returns the nodes, the
/// leaves (numbered in the order the wide nodes reach them) and the depth of the wide tree
/// (levels of wide nodes).
#[allow(clippy::type_complexity)]
fn collapse(binary: &[BvhNode]) -> (Vec<WideNode>, Vec<[u32; 2]>, usize) {
    let mut out: Vec<WideNode> = Vec::with_capacity(binary.len() / 4 + 1);
    let mut leaves = Vec::with_capacity(binary.len() / 2 + 1);
    let mut leaf_ref = |n: &BvhNode| {
        leaves.push([n.first, n.count]);
        LEAF_BIT | (leaves.len() - 1) as u32
    };
    let root = &binary[0];
    if root.count > 0 {
        let mut w = empty_wide();
        set_lane(&mut w, 0, root, leaf_ref(root));
        w.n = 1;
        out.push(w);
        return (out, leaves, 1);
    }
    // (wide node index, binary node index, depth) still to fill.
    let mut todo = vec![(0usize, 0usize, 1usize)];
    let mut max_depth = 1;
    out.push(empty_wide());
    let mut kids = Vec::with_capacity(WIDTH);
    while let Some((wi, bi, depth)) = todo.pop() {
        max_depth = max_depth.max(depth);
        let b = &binary[bi];
        kids.clear();
        kids.extend([b.first as usize, b.first as usize + 1]);
        while kids.len() < WIDTH {
            let best = kids
                .iter()
                .enumerate()
                .filter(|(_, k)| binary[**k].count == 0)
                .max_by(|a, b| {
                    let area = |k: usize| {
                        let n = &binary[k];
                        Aabb { min: n.min, max: n.max }.half_area()
                    };
                    area(*a.1).total_cmp(&area(*b.1)).then(b.0.cmp(&a.0))
                })
                .map(|(i, _)| i);
            let Some(i) = best else { break };
            let k = kids[i];
            let f = binary[k].first as usize;
            kids[i] = f;
            kids.insert(i + 1, f + 1);
        }
        let mut w = empty_wide();
        w.n = kids.len() as u32;
        for (lane, &k) in kids.iter().enumerate() {
            let n = &binary[k];
            let c = if n.count > 0 {
                leaf_ref(n)
            } else {
                let idx = out.len();
                out.push(empty_wide());
                todo.push((idx, k, depth + 1));
                idx as u32
            };
            set_lane(&mut w, lane, n, c);
        }
        out[wi] = w;
    }
    (out, leaves, max_depth)
}

fn empty_wide() -> WideNode {
    let (e, ne) = ([f32::INFINITY; WIDTH], [f32::NEG_INFINITY; WIDTH]);
    WideNode {
        bounds: [e, e, e, ne, ne, ne],
        child: [0; WIDTH],
        n: 0,
    }
}

fn set_lane(w: &mut WideNode, lane: usize, n: &BvhNode, child: u32) {
    for a in 0..3 {
        w.bounds[a][lane] = n.min[a];
        w.bounds[a + 3][lane] = n.max[a];
    }
    w.child[lane] = child;
}

/// The builder's box: 16-byte lanes so unions are single vector min/max instructions.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Box3A {
    min: Vec3A,
    max: Vec3A,
}

impl Box3A {
    const EMPTY: Box3A = Box3A {
        min: Vec3A::splat(f32::INFINITY),
        max: Vec3A::splat(f32::NEG_INFINITY),
    };

    #[inline(always)]
    fn union(self, o: Box3A) -> Box3A {
        Box3A {
            min: self.min.min(o.min),
            max: self.max.max(o.max),
        }
    }

    #[inline(always)]
    fn grow(self, p: Vec3A) -> Box3A {
        Box3A {
            min: self.min.min(p),
            max: self.max.max(p),
        }
    }

    /// The same value as [`Aabb::extent`] / [`Aabb::half_area`] of the equivalent box.
    #[inline(always)]
    fn extent(&self) -> Vec3A {
        if self.min.x > self.max.x || self.min.y > self.max.y || self.min.z > self.max.z {
            Vec3A::ZERO
        } else {
            self.max - self.min
        }
    }

    /// [`Self::half_area`] of a box known to be non-empty (or whose area is then unused:
    /// the SAH sweep weights it by a zero count).
    #[inline(always)]
    fn half_area_nonempty(&self) -> f32 {
        let e = self.max - self.min;
        e.x * e.y + e.y * e.z + e.z * e.x
    }

    #[inline(always)]
    fn half_area(&self) -> f32 {
        let e = self.extent();
        e.x * e.y + e.y * e.z + e.z * e.x
    }
}

fn leaf(bounds: Box3A, first: usize, count: usize) -> BvhNode {
    BvhNode {
        min: bounds.min.into(),
        max: bounds.max.into(),
        first: first as u32,
        count: count as u32,
    }
}

/// Bounds of the primitives' boxes and of their doubled centroids.
fn bounds_of(prims: &[BuildPrim]) -> (Box3A, Box3A) {
    prims.iter().fold((Box3A::EMPTY, Box3A::EMPTY), |(b, c), p| {
        (b.union(p.b()), c.grow(p.c2()))
    })
}

/// Builds the whole binary tree: root at 0, sibling children adjacent.
fn build_tree(prims: &mut [BuildPrim], traversal_cost: f32) -> Vec<BvhNode> {
    let (bounds, cbounds) = bounds_of(prims);
    let at = Subtree {
        offset: 0,
        depth: 0,
        bounds,
        cbounds,
    };
    let built = build_parallel(prims, at, traversal_cost);
    let mut nodes = Vec::with_capacity(built.len());
    nodes.push(leaf(bounds, 0, 0));
    built.flatten_into(&mut nodes, 0);
    nodes
}

/// Where a subtree sits: its first leaf slot, its depth, its bounds and centroid bounds.
#[derive(Clone, Copy)]
struct Subtree {
    offset: usize,
    depth: usize,
    bounds: Box3A,
    cbounds: Box3A,
}

/// A subtree from the parallel top of the build: built by one task into its own array
/// (root at 0, links relative to it), or a split whose halves were built in parallel.
/// Flattened once at the end, so each node is copied once, not once per parallel level
/// above it (those copies and the memory they touched were a tenth of a large build).
enum Built {
    Nodes(Vec<BvhNode>),
    Split {
        node: BvhNode,
        left: Box<Built>,
        right: Box<Built>,
    },
}

impl Built {
    fn len(&self) -> usize {
        match self {
            Built::Nodes(v) => v.len(),
            Built::Split { left, right, .. } => 1 + left.len() + right.len(),
        }
    }

    /// Writes the root to `nodes[at]` and appends its descendants: the layout a sequential
    /// build makes, whatever the thread count.
    fn flatten_into(self, nodes: &mut Vec<BvhNode>, at: usize) {
        match self {
            Built::Nodes(v) => {
                // Descendant j of `v` (j >= 1) lands at base + j - 1.
                let base = nodes.len();
                let shift = |mut node: BvhNode| {
                    if node.count == 0 {
                        node.first = (base + node.first as usize - 1) as u32;
                    }
                    node
                };
                nodes[at] = shift(v[0]);
                nodes.extend(v[1..].iter().map(|&nd| shift(nd)));
            }
            Built::Split { mut node, left, right } => {
                let c0 = nodes.len();
                node.first = c0 as u32;
                nodes[at] = node;
                nodes.extend([node; 2]);
                left.flatten_into(nodes, c0);
                right.flatten_into(nodes, c0 + 1);
            }
        }
    }
}

/// A split: the number of primitives that go left, and the (bounds, centroid bounds) of
/// both halves.
type Split = (usize, (Box3A, Box3A), (Box3A, Box3A));

/// The split of the node over `prims` (partitioned by it), or None for a leaf.
fn choose_split(prims: &mut [BuildPrim], at: Subtree, traversal_cost: f32, scratch: &mut BinScratch) -> Option<Split> {
    let n = prims.len();
    // A split costs the node visit plus a non-negative SAH term, so a leaf of at most that
    // many primitives always wins: no binning needed to say so (most nodes near the leaves).
    let leaf_wins = n <= MAX_LEAF && n as f32 <= traversal_cost;
    let split = if at.depth < MAX_DEPTH && n > 1 && !leaf_wins {
        sah_split(prims, at.bounds, at.cbounds, traversal_cost, scratch)
    } else {
        None
    };
    match split {
        Some(s) => Some(s),
        None if n <= MAX_LEAF => None,
        None => {
            // No useful SAH split (e.g. equal centroids) or the depth cap: a median split on
            // the widest axis. Always progresses, so leaves never exceed MAX_LEAF (which the
            // leaf reference encoding relies on); this adds at most log2(n) levels.
            let axis = at.bounds.extent().max_position();
            prims.sort_by(|a, b| a.c2()[axis].total_cmp(&b.c2()[axis]).then(a.index().cmp(&b.index())));
            let mid = n / 2;
            Some((mid, bounds_of(&prims[..mid]), bounds_of(&prims[mid..])))
        }
    }
}

/// The halves of the two subtrees a split makes.
fn halves(at: Subtree, mid: usize, lb: (Box3A, Box3A), rb: (Box3A, Box3A)) -> (Subtree, Subtree) {
    let left = Subtree {
        offset: at.offset,
        depth: at.depth + 1,
        bounds: lb.0,
        cbounds: lb.1,
    };
    let right = Subtree {
        offset: at.offset + mid,
        bounds: rb.0,
        cbounds: rb.1,
        ..left
    };
    (left, right)
}

/// Builds the subtree over `prims`: large ones near the root split here and build their
/// halves in parallel (each half's decisions depend only on its primitives), the rest in
/// one task.
fn build_parallel(prims: &mut [BuildPrim], at: Subtree, traversal_cost: f32) -> Built {
    let n = prims.len();
    let mut scratch = BinScratch::new();
    if n <= PARALLEL_THRESHOLD || at.depth >= PARALLEL_DEPTH {
        // A binary tree over n primitives has at most 2n - 1 nodes: no reallocation.
        let mut nodes = Vec::with_capacity(2 * n);
        nodes.push(leaf(at.bounds, 0, 0));
        build_node(prims, at, &mut nodes, 0, traversal_cost, &mut scratch);
        return Built::Nodes(nodes);
    }
    let Some((mid, lb, rb)) = choose_split(prims, at, traversal_cost, &mut scratch) else {
        return Built::Nodes(vec![leaf(at.bounds, at.offset, n)]);
    };
    let (left_at, right_at) = halves(at, mid, lb, rb);
    let (left, right) = prims.split_at_mut(mid);
    let (l, r) = rayon::join(
        || build_parallel(left, left_at, traversal_cost),
        || build_parallel(right, right_at, traversal_cost),
    );
    Built::Split {
        node: BvhNode {
            min: at.bounds.min.into(),
            max: at.bounds.max.into(),
            first: 0,
            count: 0,
        },
        left: Box::new(l),
        right: Box::new(r),
    }
}

/// Builds the subtree over `prims` into `nodes[at]`, appending its descendants to `nodes`.
fn build_node(
    prims: &mut [BuildPrim],
    sub: Subtree,
    nodes: &mut Vec<BvhNode>,
    at: usize,
    traversal_cost: f32,
    scratch: &mut BinScratch,
) {
    let Some((mid, lb, rb)) = choose_split(prims, sub, traversal_cost, scratch) else {
        nodes[at] = leaf(sub.bounds, sub.offset, prims.len());
        return;
    };
    let c0 = nodes.len();
    nodes[at] = BvhNode {
        min: sub.bounds.min.into(),
        max: sub.bounds.max.into(),
        first: c0 as u32,
        count: 0,
    };
    nodes.push(leaf(lb.0, 0, 0));
    nodes.push(leaf(rb.0, 0, 0));
    let (left_at, right_at) = halves(sub, mid, lb, rb);
    let (left, right) = prims.split_at_mut(mid);
    build_node(left, left_at, nodes, c0, traversal_cost, scratch);
    build_node(right, right_at, nodes, c0 + 1, traversal_cost, scratch);
}

/// Per-axis bins: box and count of the primitives whose centroids fall in each bin.
#[derive(Clone, Copy)]
struct Bins {
    bounds: [[Box3A; BINS]; 3],
    count: [[u32; BINS]; 3],
    /// Bins in use: `bins..BINS` stay empty.
    bins: usize,
}

impl Bins {
    fn new(bins: usize) -> Self {
        Self {
            bounds: [[Box3A::EMPTY; BINS]; 3],
            count: [[0; BINS]; 3],
            bins,
        }
    }

    /// Empties the first `bins` bins and uses only those.
    fn reset(&mut self, bins: usize) {
        for a in 0..3 {
            self.bounds[a][..bins].fill(Box3A::EMPTY);
            self.count[a][..bins].fill(0);
        }
        self.bins = bins;
    }

    /// Adds `o`'s bins into these, in place (the bins are 1.7 KB: merging by value copied
    /// them through memcpy, a tenth of a build). Exact whatever the order of merging (min,
    /// max and integer sums), so a parallel binning gives the same bins as a sequential one.
    fn merge_from(&mut self, o: &Bins) {
        for a in 0..3 {
            for i in 0..self.bins {
                self.bounds[a][i] = self.bounds[a][i].union(o.bounds[a][i]);
                self.count[a][i] += o.count[a][i];
            }
        }
    }
}

/// Two sets of bins reused by every split of one build task: a fresh 1.7 KB set per node,
/// made on the stack and copied into place, cost a tenth of the build in memcpy.
struct BinScratch {
    even: Bins,
    odd: Bins,
}

impl BinScratch {
    fn new() -> Self {
        Self {
            even: Bins::new(BINS),
            odd: Bins::new(BINS),
        }
    }
}

/// Binning of at least this many primitives alternates between two sets of bins.
const TWO_BIN_SETS: usize = 64;
/// Binning above this many primitives runs in parallel chunks.
const PARALLEL_BINNING: usize = 1 << 15;
/// Subtrees are built in parallel only this close to the root (enough tasks for any core
/// count this tracer targets, few array copies).
const PARALLEL_DEPTH: usize = 6;

/// Finds the best binned-SAH split over all three axes in one pass; partitions `prims` and
/// returns the split point with the (bounds, centroid bounds) of both halves, or None when a
/// leaf is cheaper (and small enough) or no bin boundary separates the centroids.
#[allow(clippy::needless_range_loop)]
fn sah_split(
    prims: &mut [BuildPrim],
    bounds: Box3A,
    cb: Box3A,
    traversal_cost: f32,
    scratch: &mut BinScratch,
) -> Option<Split> {
    let ext = cb.extent();
    let nb = prims.len().clamp(MIN_BINS, BINS);
    let mut scale = [0.0f32; 3];
    for a in 0..3 {
        if ext[a] > 0.0 && ext[a].is_finite() {
            scale[a] = nb as f32 / ext[a];
        }
    }
    if scale == [0.0; 3] {
        return None;
    }
    let cmin = f32x4::from(cb.min.extend(0.0).to_array());
    let scale_v = f32x4::from([scale[0], scale[1], scale[2], 0.0]);
    let top = f32x4::splat((nb - 1) as f32);
    // All three axes' bins of a primitive at once. The values lie in [0, nb - 1] (centroids
    // lie in cb, so no difference is negative), where truncation is the floor: one vector
    // conversion, and indices masked below BINS that need no bounds check.
    let bins_of = move |c: Vec3A| {
        let f = ((f32x4::from(c.extend(0.0).to_array()) - cmin) * scale_v).fast_min(top);
        f.trunc_int().to_array().map(|v| (v & (BINS as i32 - 1)) as usize)
    };
    let add = |bins: &mut Bins, p: &BuildPrim| {
        let (k, b) = (bins_of(p.c2()), p.b());
        for a in 0..3 {
            bins.bounds[a][k[a]] = bins.bounds[a][k[a]].union(b);
            bins.count[a][k[a]] += 1;
        }
    };
    // Bins `chunk` into `bins` (empty on entry), with `odd` as the second set for chunks of
    // TWO_BIN_SETS or more (then empty on entry too; smaller ones leave it alone).
    let bin_into = |chunk: &[BuildPrim], bins: &mut Bins, odd: &mut Bins| {
        if chunk.len() < TWO_BIN_SETS {
            chunk.iter().for_each(|p| add(bins, p));
            return;
        }
        // Neighbouring primitives often share a bin: alternating between two sets of bins
        // halves the chain of dependent read-modify-writes through one bin.
        let pairs = chunk.chunks_exact(2);
        let rest = pairs.remainder();
        for pair in pairs {
            add(bins, &pair[0]);
            add(odd, &pair[1]);
        }
        rest.iter().for_each(|p| add(bins, p));
        bins.merge_from(odd);
    };
    let BinScratch { even: bins, odd } = scratch;
    bins.reset(nb);
    if prims.len() >= TWO_BIN_SETS {
        odd.reset(nb);
    }
    if prims.len() > PARALLEL_BINNING {
        use rayon::prelude::*;
        let parts: Vec<Bins> = prims
            .par_chunks(PARALLEL_BINNING / 4)
            .map(|chunk| {
                let (mut part, mut part_odd) = (Bins::new(nb), Bins::new(nb));
                bin_into(chunk, &mut part, &mut part_odd);
                part
            })
            .collect();
        parts.iter().for_each(|part| bins.merge_from(part));
    } else {
        bin_into(prims, bins, odd);
    }
    // Every candidate's cost first, axis by axis (the sweeps carry only their running box
    // and count), then the cheapest, the first of equal ones: the search's compare-and-keep
    // chain no longer waits on each cost. A split must leave primitives on both sides;
    // other candidates, and costs that overflowed to NaN, count as infinitely dear. When
    // every split is infinitely dear the first one is taken.
    let mut costs = [f32::INFINITY; 3 * BINS];
    let mut first_split = usize::MAX;
    for axis in 0..3 {
        if scale[axis] == 0.0 {
            continue;
        }
        let (bb, bc) = (&bins.bounds[axis], &bins.count[axis]);
        // Sweep from the right to get suffix areas and counts.
        let mut right_area = [0.0f32; BINS];
        let mut right_count = [0u32; BINS];
        let mut acc = Box3A::EMPTY;
        let mut cnt = 0;
        for i in (1..nb).rev() {
            acc = acc.union(bb[i]);
            cnt += bc[i];
            right_area[i] = acc.half_area_nonempty();
            right_count[i] = cnt;
        }
        let mut acc = Box3A::EMPTY;
        let mut cnt = 0;
        for i in 0..nb - 1 {
            acc = acc.union(bb[i]);
            cnt += bc[i];
            let right = right_count[i + 1];
            let cost = acc.half_area_nonempty() * cnt as f32 + right_area[i + 1] * right as f32;
            let splits = (cnt != 0) & (right != 0);
            costs[axis * BINS + i] = if splits & (cost < f32::INFINITY) {
                cost
            } else {
                f32::INFINITY
            };
            first_split = if splits & (first_split == usize::MAX) {
                axis * BINS + i
            } else {
                first_split
            };
        }
    }
    if first_split == usize::MAX {
        return None;
    }
    let lanes: [f32x8; 3 * BINS / 8] = std::array::from_fn(|k| f32x8::from(&costs[8 * k..8 * k + 8]));
    let cheapest = lanes.iter().fold(f32x8::splat(f32::INFINITY), |m, &v| m.fast_min(v));
    let cost = cheapest.to_array().into_iter().fold(f32::INFINITY, f32::min);
    let best_at = if cost == f32::INFINITY {
        first_split
    } else {
        lanes
            .iter()
            .enumerate()
            .find_map(|(k, v)| {
                let hits = v.simd_eq(f32x8::splat(cost)).to_bitmask();
                (hits != 0).then(|| 8 * k + hits.trailing_zeros() as usize)
            })
            .unwrap_or(first_split)
    };
    let (axis, split) = (best_at / BINS, best_at % BINS);
    let n = prims.len();
    let leaf_cost = n as f32;
    let split_cost = traversal_cost + cost / bounds.half_area().max(f32::MIN_POSITIVE);
    if n <= MAX_LEAF && leaf_cost <= split_cost {
        return None;
    }
    // Stable-order, deterministic partition, gathering both halves' bounds as it goes.
    let (mut l, mut r) = ((Box3A::EMPTY, Box3A::EMPTY), (Box3A::EMPTY, Box3A::EMPTY));
    let mut mid = 0;
    // bin <= split, i.e. floor(x) <= split, is x < split + 1 (x >= 0; the clamp to nb - 1
    // does not matter since split < nb - 1): one axis, no conversion.
    let (c_min, c_scale, c_limit) = (cb.min[axis], scale[axis], (split + 1) as f32);
    for i in 0..n {
        let p = prims[i];
        if (p.c2()[axis] - c_min) * c_scale < c_limit {
            l = (l.0.union(p.b()), l.1.grow(p.c2()));
            prims.swap(i, mid);
            mid += 1;
        } else {
            r = (r.0.union(p.b()), r.1.grow(p.c2()));
        }
    }
    (mid > 0 && mid < n).then_some((mid, l, r))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accel::triangle::{TriRay, intersect_triangle};
    use crate::accel::triangle_bounds;
    use crate::math::sampling::{hash4, unit_f32};

    fn random_triangles(n: usize, seed: u64) -> Vec<[Vec3; 3]> {
        let mut k = 0u32;
        let mut r = || {
            k += 1;
            unit_f32(hash4(seed, k, 0, 0, 0))
        };
        (0..n)
            .map(|_| {
                let c = Vec3::new(r(), r(), r()) * 10.0 - 5.0;
                let mut v = || c + (Vec3::new(r(), r(), r()) - 0.5) * 1.5;
                [v(), v(), v()]
            })
            .collect()
    }

    #[test]
    fn closest_and_any_hit_match_brute_force() {
        let tris = random_triangles(3000, 11);
        let bvh = Bvh::build(&triangle_bounds(&tris));
        let mut k = 1000u32;
        let mut r = || {
            k += 1;
            unit_f32(hash4(5, k, 0, 0, 0))
        };
        let mut hits = 0;
        for _ in 0..2000 {
            let o = Vec3::new(r(), r(), r()) * 20.0 - 10.0;
            let d = (Vec3::new(r(), r(), r()) - 0.5).normalize();
            let tr = TriRay::new(o, d);
            let brute = tris
                .iter()
                .enumerate()
                .filter_map(|(i, t)| intersect_triangle(&tr, t[0], t[1], t[2], f32::INFINITY).map(|h| (h.t, i)))
                .min_by(|a, b| a.0.total_cmp(&b.0));
            let mut best = None;
            bvh.traverse_closest(o, d, f32::INFINITY, |slot, t_max| {
                let i = bvh.order[slot as usize];
                let t = &tris[i as usize];
                let h = intersect_triangle(&tr, t[0], t[1], t[2], t_max)?;
                best = Some((h.t, i as usize));
                Some(h.t)
            });
            assert_eq!(best.map(|b| b.0), brute.map(|b| b.0));
            let any = bvh.traverse_any(o, d, f32::INFINITY, |slot| {
                let t = &tris[bvh.order[slot as usize] as usize];
                intersect_triangle(&tr, t[0], t[1], t[2], f32::INFINITY).is_some()
            });
            assert_eq!(any, brute.is_some());
            hits += brute.is_some() as u32;
        }
        assert!(hits > 200, "the test must exercise hits: {hits}");
    }

    #[test]
    fn build_is_deterministic_and_covers_every_primitive() {
        let tris = random_triangles(20000, 3);
        let a = Bvh::build(&triangle_bounds(&tris));
        let b = Bvh::build(&triangle_bounds(&tris));
        assert_eq!(a.nodes, b.nodes);
        assert_eq!(a.order, b.order);
        let mut seen = a.order.clone();
        seen.sort_unstable();
        assert_eq!(seen, (0..20000).collect::<Vec<u32>>());
    }

    #[test]
    fn parallel_build_matches_single_thread_and_leaves_are_small() {
        // Above PARALLEL_BINNING, so the root bins in parallel chunks too.
        let b = triangle_bounds(&random_triangles(40000, 9));
        let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().expect("pool");
        let two = rayon::ThreadPoolBuilder::new().num_threads(2).build().expect("pool");
        let a = one.install(|| Bvh::build(&b));
        let c = two.install(|| Bvh::build(&b));
        assert_eq!(a.nodes, c.nodes);
        assert_eq!(a.order, c.order);
        // Every slot is in exactly one leaf, and every wide node has 1..=WIDTH lanes.
        let mut covered = vec![0u32; b.len()];
        for n in &a.nodes {
            assert!((1..=WIDTH as u32).contains(&n.n));
            for &c in &n.child[..n.n as usize] {
                if c & LEAF_BIT != 0 {
                    let r = a.leaf(c & !LEAF_BIT);
                    assert!(r.len() <= MAX_LEAF);
                    for s in r {
                        covered[s as usize] += 1;
                    }
                }
            }
        }
        assert!(covered.iter().all(|&c| c == 1));
    }

    /// Rays alternately random and aimed at a triangle: asserts that every tree in `others`
    /// gives `own`'s closest hit (distance and slot) and any-hit answers (unbounded and with
    /// t_max 5), and returns how many rays hit.
    fn hits_agree(tris: &[[Vec3; 3]], own: &Bvh, others: &[Bvh], tag: u64, seed: u32, rays: usize) -> u32 {
        let mut k = 0u32;
        let mut r = || {
            k += 1;
            unit_f32(hash4(tag, k, seed, 0, 0))
        };
        let mut hits = 0;
        for i in 0..rays {
            let o = Vec3::new(r(), r(), r()) * 20.0 - 10.0;
            // Every other ray aimed at a triangle, so small trees are hit too.
            let aim = tris[i % tris.len()].iter().sum::<Vec3>() / 3.0;
            let random = Vec3::new(r(), r(), r()) - 0.5;
            let d = if i % 2 == 0 { random } else { aim - o }.normalize();
            let tr = TriRay::new(o, d);
            let closest = |b: &Bvh| {
                let mut best = None;
                b.traverse_closest(o, d, f32::INFINITY, |slot, t_max| {
                    let t = &tris[b.order[slot as usize] as usize];
                    let h = intersect_triangle(&tr, t[0], t[1], t[2], t_max)?;
                    best = Some((h.t, b.order[slot as usize]));
                    Some(h.t)
                });
                best
            };
            let any = |b: &Bvh, t_max: f32| {
                b.traverse_any(o, d, t_max, |slot| {
                    let t = &tris[b.order[slot as usize] as usize];
                    intersect_triangle(&tr, t[0], t[1], t[2], t_max).is_some()
                })
            };
            for b in others {
                assert_eq!(closest(own), closest(b), "ray {i}");
                for t_max in [f32::INFINITY, 5.0] {
                    assert_eq!(any(own, t_max), any(b, t_max), "ray {i}");
                }
            }
            hits += closest(own).is_some() as u32;
        }
        hits
    }

    #[test]
    fn every_traversal_stack_gives_the_same_hits() {
        // Shallow trees traverse with a TINY_STACK array, others with a SMALL_STACK one, and
        // trees whose stack bound exceeds SMALL_STACK with a heap stack: force the larger
        // stacks on ordinary trees and compare with the path each tree takes.
        for (n, seed) in [(2000, 21), (40, 22)] {
            let tris = random_triangles(n, seed);
            let own = Bvh::build(&triangle_bounds(&tris));
            assert!(own.stack_need <= SMALL_STACK);
            let tiny = own.stack_need <= TINY_STACK;
            assert_eq!(tiny, n == 40, "the small tree takes the tiny stack, the other not");
            let mut forced = vec![];
            for need in [TINY_STACK + 1, SMALL_STACK + 1] {
                if need > own.stack_need {
                    let mut b = own.clone();
                    b.stack_need = need;
                    forced.push(b);
                }
            }
            let hits = hits_agree(&tris, &own, &forced, 8, seed as u32, 500);
            assert!(hits > 200, "{n} triangles: {hits}");
        }
    }

    #[test]
    fn a_one_leaf_tree_skips_its_node_with_the_same_hits() {
        for n in [1usize, 2, 5, 8] {
            let tris = random_triangles(n, 30 + n as u64);
            // A high node cost keeps up to 8 primitives in one leaf.
            let own = Bvh::build_with_cost(&triangle_bounds(&tris), 100.0);
            assert!(own.single_leaf.is_some(), "{n} triangles make one leaf");
            let mut walked = own.clone();
            walked.single_leaf = None;
            let hits = hits_agree(&tris, &own, &[walked], 9, n as u32, 400);
            assert!(hits > 100, "{n} triangles: {hits} hits");
        }
        // Deeper trees never take the shortcut.
        assert!(
            Bvh::build(&triangle_bounds(&random_triangles(100, 3)))
                .single_leaf
                .is_none()
        );
    }

    #[test]
    fn boxes_whose_areas_overflow_still_split_into_small_leaves() {
        // Extents near f32::MAX overflow the SAH's areas to infinity (and to NaN where an
        // infinite extent meets a zero one): such candidates are infinitely dear, the build
        // falls back to a split that still progresses, and every triangle stays reachable.
        let big = 1e37f32;
        let mut tris = random_triangles(2000, 8);
        for (i, t) in tris.iter_mut().enumerate() {
            for v in t.iter_mut() {
                *v *= big;
                if i % 3 == 0 {
                    v.z = 0.0;
                }
            }
        }
        let bvh = Bvh::build(&triangle_bounds(&tris));
        let mut seen = bvh.order.clone();
        seen.sort_unstable();
        assert_eq!(seen, (0..2000).collect::<Vec<u32>>());
        assert!((0..bvh.leaf_count() as u32).all(|l| bvh.leaf(l).len() <= MAX_LEAF));
        // A ray through each triangle's centroid enters every box above it: the traversal
        // reaches that triangle's leaf. (The triangle test itself would overflow here.)
        for (i, t) in tris.iter().enumerate() {
            let o = Vec3::new(0.3, -0.2, 0.1) * big * 20.0;
            // Scaled first: the squared length of a difference this large overflows.
            let to = t[0] / 3.0 + t[1] / 3.0 + t[2] / 3.0 - o;
            let d = (to / to.abs().max_element()).normalize();
            let found = bvh.traverse_any(o, d, f32::INFINITY, |slot| bvh.order[slot as usize] as usize == i);
            assert!(found, "triangle {i} unreachable");
        }
    }

    #[test]
    fn empty_and_non_finite_boxes_are_left_out() {
        let tris = random_triangles(10000, 4);
        let mut b = triangle_bounds(&tris);
        let bad = [7usize, 4096, 4097, 9999];
        b[7].min.x = f32::NAN;
        b[4096] = Aabb::EMPTY;
        b[4097].max.y = f32::INFINITY;
        b[9999].min.z = f32::NEG_INFINITY;
        let bvh = Bvh::build(&b);
        let mut seen = bvh.order.clone();
        seen.sort_unstable();
        let expected: Vec<u32> = (0..10000u32).filter(|i| !bad.contains(&(*i as usize))).collect();
        assert_eq!(seen, expected);
        assert!(Bvh::build(&[Aabb::EMPTY; 3]).is_empty());
    }

    #[test]
    fn identical_primitives_do_not_recurse_forever() {
        let t = [Vec3::ZERO, Vec3::X, Vec3::Y];
        let tris = vec![t; 1000];
        let bvh = Bvh::build(&triangle_bounds(&tris));
        assert_eq!(bvh.order.len(), 1000);
    }
}
