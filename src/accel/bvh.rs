//! A binary BVH built with the binned surface area heuristic (Wald 2007), stored as compact
//! 32-byte nodes with sibling children adjacent, and traversed front to back.
//!
//! The builder only sees primitive bounds; callers supply the primitive test, so one BVH type
//! serves triangles and spheres. The build is deterministic: the same bounds give the same
//! tree (parallel recursion splits work, never decisions).

use super::aabb::{Aabb, RayBoxPrecomp, slab_entry};
use glam::Vec3;

/// A node: a leaf when `count > 0` (primitives `first .. first + count` of the order), else an
/// interior node whose children are nodes `first` and `first + 1`.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub struct BvhNode {
    pub min: Vec3,
    pub first: u32,
    pub max: Vec3,
    pub count: u32,
}

/// The hierarchy and the primitive order its leaves index into.
#[derive(Clone, Debug, Default)]
pub struct Bvh {
    pub nodes: Vec<BvhNode>,
    /// `order[i]` is the caller's primitive index for leaf slot `i`.
    pub order: Vec<u32>,
}

const BINS: usize = 16;
/// Leaves never hold more than this many primitives.
const MAX_LEAF: usize = 8;
/// SAH costs relative to one primitive test.
const TRAVERSAL_COST: f32 = 1.0;
/// Subtrees larger than this build their two halves in parallel.
const PARALLEL_THRESHOLD: usize = 4096;
/// The traversal stack depth; the builder caps the tree depth below it.
pub const MAX_DEPTH: usize = 60;

#[derive(Clone, Copy)]
struct BuildPrim {
    bounds: Aabb,
    centroid: Vec3,
    index: u32,
}

/// A subtree built on its own, later spliced into the node array.
struct Subtree {
    nodes: Vec<BvhNode>,
}

impl Bvh {
    /// Builds over primitive bounds. Empty or non-finite boxes are skipped (a primitive with
    /// NaN coordinates can never be hit and must not poison the SAH).
    pub fn build(bounds: &[Aabb]) -> Bvh {
        let mut prims: Vec<BuildPrim> = bounds
            .iter()
            .enumerate()
            .filter(|(_, b)| !b.is_empty() && b.min.is_finite() && b.max.is_finite())
            .map(|(i, b)| BuildPrim {
                bounds: *b,
                centroid: b.centroid(),
                index: i as u32,
            })
            .collect();
        if prims.is_empty() {
            return Bvh::default();
        }
        let tree = build_recursive(&mut prims, 0, 0);
        Bvh {
            nodes: tree.nodes,
            order: prims.iter().map(|p| p.index).collect(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// Bounds of everything in the tree.
    pub fn bounds(&self) -> Aabb {
        self.nodes
            .first()
            .map_or(Aabb::EMPTY, |n| Aabb { min: n.min, max: n.max })
    }

    /// Bytes used by nodes and the primitive order.
    pub fn memory_bytes(&self) -> usize {
        self.nodes.len() * std::mem::size_of::<BvhNode>() + self.order.len() * 4
    }

    /// Closest-hit traversal. `test(prim, t_max)` returns the distance of a hit closer than
    /// `t_max`, recording it on the caller's side. Returns the number of nodes visited.
    #[inline]
    pub fn traverse_closest(
        &self,
        o: Vec3,
        d: Vec3,
        mut t_max: f32,
        mut test: impl FnMut(u32, f32) -> Option<f32>,
    ) -> u32 {
        if self.nodes.is_empty() {
            return 0;
        }
        let r = RayBoxPrecomp::new(o, d);
        let root = &self.nodes[0];
        if slab_entry(root.min, root.max, &r, t_max).is_infinite() {
            return 1;
        }
        let mut visited = 1;
        let mut stack = [(0u32, 0.0f32); MAX_DEPTH + 4];
        let mut sp = 0usize;
        let mut node = 0usize;
        loop {
            let n = &self.nodes[node];
            if n.count > 0 {
                for slot in n.first..n.first + n.count {
                    if let Some(t) = test(self.order[slot as usize], t_max) {
                        t_max = t;
                    }
                }
            } else {
                let c0 = n.first as usize;
                let (a, b) = (&self.nodes[c0], &self.nodes[c0 + 1]);
                let ta = slab_entry(a.min, a.max, &r, t_max);
                let tb = slab_entry(b.min, b.max, &r, t_max);
                visited += 2;
                let (near, far, tn, tf) = if ta <= tb {
                    (c0, c0 + 1, ta, tb)
                } else {
                    (c0 + 1, c0, tb, ta)
                };
                if tn.is_finite() {
                    if tf.is_finite() {
                        stack[sp] = (far as u32, tf);
                        sp += 1;
                    }
                    node = near;
                    continue;
                }
            }
            // Pop the next node still closer than the best hit.
            loop {
                if sp == 0 {
                    return visited;
                }
                sp -= 1;
                let (idx, t_entry) = stack[sp];
                if t_entry <= t_max {
                    node = idx as usize;
                    break;
                }
            }
        }
    }

    /// Any-hit traversal: stops at the first primitive for which `test` returns true.
    #[inline]
    pub fn traverse_any(&self, o: Vec3, d: Vec3, t_max: f32, mut test: impl FnMut(u32) -> bool) -> bool {
        if self.nodes.is_empty() {
            return false;
        }
        let r = RayBoxPrecomp::new(o, d);
        let root = &self.nodes[0];
        if slab_entry(root.min, root.max, &r, t_max).is_infinite() {
            return false;
        }
        let mut stack = [0u32; MAX_DEPTH + 4];
        let mut sp = 0usize;
        let mut node = 0usize;
        loop {
            let n = &self.nodes[node];
            if n.count > 0 {
                for slot in n.first..n.first + n.count {
                    if test(self.order[slot as usize]) {
                        return true;
                    }
                }
            } else {
                let c0 = n.first as usize;
                let (a, b) = (&self.nodes[c0], &self.nodes[c0 + 1]);
                let ha = slab_entry(a.min, a.max, &r, t_max).is_finite();
                let hb = slab_entry(b.min, b.max, &r, t_max).is_finite();
                match (ha, hb) {
                    (true, true) => {
                        stack[sp] = (c0 + 1) as u32;
                        sp += 1;
                        node = c0;
                        continue;
                    }
                    (true, false) => {
                        node = c0;
                        continue;
                    }
                    (false, true) => {
                        node = c0 + 1;
                        continue;
                    }
                    (false, false) => {}
                }
            }
            if sp == 0 {
                return false;
            }
            sp -= 1;
            node = stack[sp] as usize;
        }
    }
}

fn leaf(bounds: Aabb, first: usize, count: usize) -> BvhNode {
    BvhNode {
        min: bounds.min,
        max: bounds.max,
        first: first as u32,
        count: count as u32,
    }
}

/// Builds the subtree over `prims` (whose first element is primitive slot `offset`), returning
/// nodes with child links relative to the subtree's own node array.
fn build_recursive(prims: &mut [BuildPrim], offset: usize, depth: usize) -> Subtree {
    let bounds = prims.iter().fold(Aabb::EMPTY, |b, p| b.union(p.bounds));
    let n = prims.len();
    if n <= 2 || depth >= MAX_DEPTH {
        return split_or_leaf(prims, offset, bounds, depth);
    }
    let Some(mid) = sah_split(prims, bounds) else {
        return split_or_leaf(prims, offset, bounds, depth);
    };
    let (left, right) = prims.split_at_mut(mid);
    let (l, r) = if n > PARALLEL_THRESHOLD {
        rayon::join(
            || build_recursive(left, offset, depth + 1),
            || build_recursive(right, offset + mid, depth + 1),
        )
    } else {
        (
            build_recursive(left, offset, depth + 1),
            build_recursive(right, offset + mid, depth + 1),
        )
    };
    splice(bounds, l, r)
}

/// A leaf if small enough, else a median split (used when the SAH finds no useful split,
/// e.g. all centroids equal, or when the depth cap is reached).
fn split_or_leaf(prims: &mut [BuildPrim], offset: usize, bounds: Aabb, depth: usize) -> Subtree {
    let n = prims.len();
    if n <= MAX_LEAF || depth >= MAX_DEPTH + 2 {
        return Subtree {
            nodes: vec![leaf(bounds, offset, n)],
        };
    }
    let axis = bounds.extent().max_position();
    prims.sort_by(|a, b| {
        a.centroid[axis]
            .total_cmp(&b.centroid[axis])
            .then(a.index.cmp(&b.index))
    });
    let mid = n / 2;
    let (left, right) = prims.split_at_mut(mid);
    let l = split_or_leaf(
        left,
        offset,
        left.iter().fold(Aabb::EMPTY, |b, p| b.union(p.bounds)),
        depth + 1,
    );
    let r = split_or_leaf(
        right,
        offset + mid,
        right.iter().fold(Aabb::EMPTY, |b, p| b.union(p.bounds)),
        depth + 1,
    );
    splice(bounds, l, r)
}

/// Joins two subtrees under a new root: root, then both child roots adjacent, then the rest.
fn splice(bounds: Aabb, l: Subtree, r: Subtree) -> Subtree {
    let mut nodes = Vec::with_capacity(1 + l.nodes.len() + r.nodes.len());
    nodes.push(BvhNode {
        min: bounds.min,
        max: bounds.max,
        first: 1,
        count: 0,
    });
    // Layout: [root, l_root, r_root, l_rest..., r_rest...].
    let l_rest_base = 3;
    let r_rest_base = 3 + l.nodes.len() - 1;
    let remap = |node: &BvhNode, rest_base: usize| -> BvhNode {
        let mut n = *node;
        if n.count == 0 {
            // Child index c (>= 1 within the subtree) moves to rest_base + c - 1.
            n.first = (rest_base + n.first as usize - 1) as u32;
        }
        n
    };
    nodes.push(remap(&l.nodes[0], l_rest_base));
    nodes.push(remap(&r.nodes[0], r_rest_base));
    nodes.extend(l.nodes[1..].iter().map(|n| remap(n, l_rest_base)));
    nodes.extend(r.nodes[1..].iter().map(|n| remap(n, r_rest_base)));
    Subtree { nodes }
}

/// Finds the best binned-SAH split; partitions `prims` and returns the split point, or None
/// when a leaf is cheaper (and small enough) or no bin boundary separates the centroids.
fn sah_split(prims: &mut [BuildPrim], bounds: Aabb) -> Option<usize> {
    let cb = prims.iter().fold(Aabb::EMPTY, |b, p| b.grow(p.centroid));
    let ext = cb.extent();
    let mut best: Option<(f32, usize, usize)> = None; // (cost, axis, split bin)
    for axis in 0..3 {
        if ext[axis] <= 0.0 || !ext[axis].is_finite() {
            continue;
        }
        let scale = BINS as f32 / ext[axis];
        let bin_of = |c: f32| (((c - cb.min[axis]) * scale) as usize).min(BINS - 1);
        let mut bin_bounds = [Aabb::EMPTY; BINS];
        let mut bin_count = [0usize; BINS];
        for p in prims.iter() {
            let b = bin_of(p.centroid[axis]);
            bin_bounds[b] = bin_bounds[b].union(p.bounds);
            bin_count[b] += 1;
        }
        // Sweep from the right to get suffix areas and counts.
        let mut right_area = [0.0f32; BINS];
        let mut right_count = [0usize; BINS];
        let mut acc = Aabb::EMPTY;
        let mut cnt = 0;
        for i in (1..BINS).rev() {
            acc = acc.union(bin_bounds[i]);
            cnt += bin_count[i];
            right_area[i] = acc.half_area();
            right_count[i] = cnt;
        }
        let mut acc = Aabb::EMPTY;
        let mut cnt = 0;
        for i in 0..BINS - 1 {
            acc = acc.union(bin_bounds[i]);
            cnt += bin_count[i];
            if cnt == 0 || right_count[i + 1] == 0 {
                continue;
            }
            let cost = acc.half_area() * cnt as f32 + right_area[i + 1] * right_count[i + 1] as f32;
            if best.is_none_or(|(c, _, _)| cost < c) {
                best = Some((cost, axis, i));
            }
        }
    }
    let (cost, axis, split) = best?;
    let n = prims.len();
    let leaf_cost = n as f32;
    let split_cost = TRAVERSAL_COST + cost / bounds.half_area().max(f32::MIN_POSITIVE);
    if n <= MAX_LEAF && leaf_cost <= split_cost {
        return None;
    }
    let scale = BINS as f32 / ext[axis];
    let min = cb.min[axis];
    let goes_left = |p: &BuildPrim| ((((p.centroid[axis] - min) * scale) as usize).min(BINS - 1)) <= split;
    // Stable, deterministic partition.
    let mut mid = 0;
    for i in 0..n {
        if goes_left(&prims[i]) {
            prims.swap(i, mid);
            mid += 1;
        }
    }
    (mid > 0 && mid < n).then_some(mid)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accel::triangle::{TriRay, intersect_triangle};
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

    fn bounds(tris: &[[Vec3; 3]]) -> Vec<Aabb> {
        tris.iter()
            .map(|t| Aabb::from_point(t[0]).grow(t[1]).grow(t[2]))
            .collect()
    }

    #[test]
    fn closest_and_any_hit_match_brute_force() {
        let tris = random_triangles(3000, 11);
        let bvh = Bvh::build(&bounds(&tris));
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
            bvh.traverse_closest(o, d, f32::INFINITY, |i, t_max| {
                let t = &tris[i as usize];
                let h = intersect_triangle(&tr, t[0], t[1], t[2], t_max)?;
                best = Some((h.t, i as usize));
                Some(h.t)
            });
            assert_eq!(best.map(|b| b.0), brute.map(|b| b.0));
            let any = bvh.traverse_any(o, d, f32::INFINITY, |i| {
                let t = &tris[i as usize];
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
        let a = Bvh::build(&bounds(&tris));
        let b = Bvh::build(&bounds(&tris));
        assert_eq!(a.nodes, b.nodes);
        assert_eq!(a.order, b.order);
        let mut seen = a.order.clone();
        seen.sort_unstable();
        assert_eq!(seen, (0..20000).collect::<Vec<u32>>());
    }

    #[test]
    fn identical_primitives_do_not_recurse_forever() {
        let t = [Vec3::ZERO, Vec3::X, Vec3::Y];
        let tris = vec![t; 1000];
        let bvh = Bvh::build(&bounds(&tris));
        assert_eq!(bvh.order.len(), 1000);
    }
}
