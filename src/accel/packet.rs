//! Packet traversal: up to [`PACKET_RAYS`] coherent rays (the camera rays of a pixel block,
//! which share their origin and the signs of their direction) walk the wide BVH together.
//!
//! Each node's eight child boxes are tested once for the whole packet, against the interval
//! of the packet's origins and inverse directions. The slab arithmetic is monotonic in the
//! origin and in the inverse direction (rounding is monotonic, and the signs of the inverse
//! directions agree), so each ray's entry and exit distances lie between those computed at
//! the interval's corners: a box that some ray of the packet enters always passes the
//! packet's test, and one that none can enter usually fails it. Leaves are tested ray by
//! ray: each ray's own slab test of the leaf's box (eight rays per vector operation, the
//! same arithmetic as the single-ray traversal's), then the caller's exact primitive test
//! with that ray's nearest hit so far. So every ray ends with the hit its own traversal
//! finds (the same distance; of two primitives hit at exactly the same distance the packet
//! may report the other), for one node test per packet instead of one per ray.
//!
//! A packet whose rays disagree on a direction sign (it straddles an axis plane of the
//! view), or holds a NaN, is traced ray by ray.
//!
//! The renderer does not trace its camera rays this way yet. Which of two triangles hit at
//! exactly the same distance a walk reports depends on the order it tests leaves in (a leaf
//! whose computed entry distance rounds above the tie's distance is pruned once the other is
//! found), and a packet's order depends on which rays it holds; the renderer's packets would
//! follow its tiles, whose size follows the thread count, while its images must be the same
//! bits for any thread count and any progressive schedule. That needs ties settled by a rule
//! no visiting order can change.

use super::aabb::RayBoxPrecomp;
use super::bvh::{Bvh, LEAF_BIT, WIDTH, WideNode, slab_hits, with_stack};
use super::set_bits;
use glam::Vec3;
use wide::f32x8;

/// Rays a packet holds at most: an 8x8 pixel block.
pub const PACKET_RAYS: usize = 64;
/// Rays per vector of the per-ray leaf filter.
const LANES: usize = 8;
const CHUNKS: usize = PACKET_RAYS / LANES;

/// The rays of a packet, as the traversal reads them.
pub struct RayPacket<'a> {
    /// Origin and direction per ray (for the ray-by-ray fallback).
    rays: &'a [(Vec3, Vec3)],
    /// Per chunk of eight rays, per axis: origins and inverse directions, one lane a ray
    /// (padding lanes are zero; their limit is -inf, so they never pass a test).
    o8: [[[f32; LANES]; 3]; CHUNKS],
    inv8: [[[f32; LANES]; 3]; CHUNKS],
    /// The interval of the rays' origins and inverse directions, per axis.
    o_lo: [f32; 3],
    o_hi: [f32; 3],
    inv_lo: [f32; 3],
    inv_hi: [f32; 3],
    /// Per axis, the `bounds` row entered first and the one left last (shared by every ray
    /// when `coherent`).
    near: [usize; 3],
    far: [usize; 3],
    /// Every ray's inverse direction has the same sign per axis and none is NaN.
    coherent: bool,
    /// Every ray starts at the same point.
    one_origin: bool,
}

impl<'a> RayPacket<'a> {
    /// A packet of `rays` (origin, direction); at most [`PACKET_RAYS`] of them.
    pub fn new(rays: &'a [(Vec3, Vec3)]) -> RayPacket<'a> {
        assert!(
            !rays.is_empty() && rays.len() <= PACKET_RAYS,
            "a packet holds 1 to {PACKET_RAYS} rays"
        );
        let first_inv = RayBoxPrecomp::new(rays[0].0, rays[0].1).inv_d;
        let near = std::array::from_fn(|a| if first_inv[a] < 0.0 { a + 3 } else { a });
        let mut p = RayPacket {
            rays,
            o8: [[[0.0; LANES]; 3]; CHUNKS],
            inv8: [[[0.0; LANES]; 3]; CHUNKS],
            o_lo: rays[0].0.to_array(),
            o_hi: rays[0].0.to_array(),
            inv_lo: first_inv.to_array(),
            inv_hi: first_inv.to_array(),
            near,
            far: near.map(|k: usize| (k + 3) % 6),
            coherent: true,
            one_origin: true,
        };
        let first_signs = first_inv.is_negative_bitmask();
        for (i, &(o, d)) in rays.iter().enumerate() {
            let inv = RayBoxPrecomp::new(o, d).inv_d;
            p.coherent &= inv.is_negative_bitmask() == first_signs && !inv.is_nan() && !o.is_nan();
            p.one_origin &= o == rays[0].0;
            let (c, l) = (i / LANES, i % LANES);
            for a in 0..3 {
                p.o8[c][a][l] = o[a];
                p.inv8[c][a][l] = inv[a];
                p.o_lo[a] = p.o_lo[a].min(o[a]);
                p.o_hi[a] = p.o_hi[a].max(o[a]);
                p.inv_lo[a] = p.inv_lo[a].min(inv[a]);
                p.inv_hi[a] = p.inv_hi[a].max(inv[a]);
            }
        }
        p
    }

    /// The number of rays.
    pub fn len(&self) -> usize {
        self.rays.len()
    }

    /// Always false: a packet holds at least one ray.
    pub fn is_empty(&self) -> bool {
        self.rays.is_empty()
    }

    /// Whether the packet walks the tree together (else ray by ray).
    pub fn is_coherent(&self) -> bool {
        self.coherent
    }

    /// Lower bounds of the rays' entry distances into each of `n`'s child boxes, and the
    /// mask of the boxes some ray within `t_hi` may enter (a superset of those any ray
    /// enters; see the module docs).
    #[inline(always)]
    fn entries(&self, n: &WideNode, t_hi: f32) -> ([f32; WIDTH], u32) {
        let b = &n.bounds;
        // Per axis, the range of (side - o) * inv over the rectangle of origins and inverse
        // directions: its extremes lie at the corners (two when the rays share their origin,
        // as a pinhole camera's do).
        let range = |row: usize, a: usize| {
            let side = f32x8::from(b[row]);
            let (i_lo, i_hi) = (f32x8::splat(self.inv_lo[a]), f32x8::splat(self.inv_hi[a]));
            let d_lo = side - f32x8::splat(self.o_hi[a]);
            let (p, q) = (d_lo * i_lo, d_lo * i_hi);
            if self.one_origin {
                return (p.fast_min(q), p.fast_max(q));
            }
            let d_hi = side - f32x8::splat(self.o_lo[a]);
            let (r, s) = (d_hi * i_lo, d_hi * i_hi);
            (
                p.fast_min(q).fast_min(r.fast_min(s)),
                p.fast_max(q).fast_max(r.fast_max(s)),
            )
        };
        let near = std::array::from_fn(|a| range(self.near[a], a).0);
        let far = std::array::from_fn(|a| range(self.far[a], a).1);
        let (tnear, hit) = slab_hits(near, far, f32x8::splat(t_hi));
        (tnear.to_array(), hit)
    }

    /// The rays of chunk `c` that enter the box (`lo`, `hi`) within their limits `tm`: each
    /// ray's own slab test (the single-ray traversal's arithmetic), eight rays at a time.
    #[inline(always)]
    fn chunk_enters(&self, c: usize, lo: [f32; 3], hi: [f32; 3], tm: f32x8) -> u32 {
        let side = |a: usize, row: usize| if row < 3 { lo[a] } else { hi[a] };
        let slab = |a: usize, row: usize| {
            (f32x8::splat(side(a, row)) - f32x8::from(self.o8[c][a])) * f32x8::from(self.inv8[c][a])
        };
        let near = std::array::from_fn(|a| slab(a, self.near[a]));
        let far = std::array::from_fn(|a| slab(a, self.far[a]));
        slab_hits(near, far, tm).1
    }
}

/// A traversal stack entry: a node or leaf reference, the packet's lower bound on its entry
/// distance, and where its box is (node and lane) for a leaf's per-ray test.
#[derive(Clone, Copy, Default)]
struct Entry {
    child: u32,
    t: f32,
    parent: u32,
    lane: u32,
}

impl Bvh {
    /// Closest-hit traversal of a packet: `t_max[i]` is ray `i`'s limit, lowered to the
    /// distance of each hit `test(i, leaf, t_max[i])` reports (the nearest in leaf `leaf`
    /// closer than the limit, recorded on the caller's side, as for
    /// [`Bvh::traverse_closest_leaves`]). Returns the number of box tests done.
    pub fn traverse_closest_packet(
        &self,
        p: &RayPacket,
        t_max: &mut [f32],
        mut test: impl FnMut(usize, u32, f32) -> Option<f32>,
    ) -> u32 {
        assert_eq!(t_max.len(), p.len(), "one limit per ray");
        if self.nodes.is_empty() {
            return 0;
        }
        if !p.coherent {
            let mut visited = 0;
            for (i, limit) in t_max.iter_mut().enumerate() {
                let (o, d) = p.rays[i];
                visited += self.traverse_closest_leaves(o, d, *limit, |leaf, tm| {
                    let t = test(i, leaf, tm)?;
                    *limit = t;
                    Some(t)
                });
            }
            return visited;
        }
        let mut tm = [f32::NEG_INFINITY; PACKET_RAYS];
        tm[..p.len()].copy_from_slice(t_max);
        let visited = self.packet_walk(p, &mut tm, &mut test);
        t_max.copy_from_slice(&tm[..p.len()]);
        visited
    }

    /// Any-hit traversal of a packet: `blocked[i]` is set for each ray `i` (not already
    /// blocked) for which `test(i, leaf)` finds an occluder within `t_max[i]` in leaf
    /// `leaf`; the walk ends when every ray is blocked.
    pub fn traverse_any_packet(
        &self,
        p: &RayPacket,
        t_max: &[f32],
        blocked: &mut [bool],
        mut test: impl FnMut(usize, u32) -> bool,
    ) {
        assert!(
            t_max.len() == p.len() && blocked.len() == p.len(),
            "one limit and answer per ray"
        );
        if self.nodes.is_empty() {
            return;
        }
        if !p.coherent {
            for (i, b) in blocked.iter_mut().enumerate() {
                let (o, d) = p.rays[i];
                *b = *b || self.traverse_any_leaves(o, d, t_max[i], |leaf| test(i, leaf));
            }
            return;
        }
        // A blocked ray's limit is -inf: no box test passes it again.
        let mut tm = [f32::NEG_INFINITY; PACKET_RAYS];
        for i in 0..p.len() {
            tm[i] = if blocked[i] { f32::NEG_INFINITY } else { t_max[i] };
        }
        self.packet_walk(p, &mut tm, &mut |i, leaf, _| test(i, leaf).then_some(f32::NEG_INFINITY));
        for (b, t) in blocked.iter_mut().zip(&tm) {
            *b = *t == f32::NEG_INFINITY;
        }
    }

    /// The walk both traversals share: `leaf_test(i, leaf, limit)` answers ray `i`'s new
    /// limit (its nearest hit's distance, or -inf once it is blocked) when it has one.
    #[inline(always)]
    fn packet_walk(
        &self,
        p: &RayPacket,
        tm: &mut [f32; PACKET_RAYS],
        test: &mut impl FnMut(usize, u32, f32) -> Option<f32>,
    ) -> u32 {
        let chunks = p.len().div_ceil(LANES);
        let widest = |tm: &[f32; PACKET_RAYS]| tm[..p.len()].iter().copied().fold(f32::NEG_INFINITY, f32::max);
        let bounds = self.bounds();
        let (lo, hi) = (bounds.min.to_array(), bounds.max.to_array());
        // Tests a leaf ray by ray; returns whether any ray's limit changed (only then does the
        // packet's widest limit move).
        let mut leaf_rays = |leaf: u32, lo: [f32; 3], hi: [f32; 3], tm: &mut [f32; PACKET_RAYS]| {
            let mut changed = false;
            for c in 0..chunks {
                let limits = f32x8::from(std::array::from_fn::<f32, LANES, _>(|l| tm[c * LANES + l]));
                for l in set_bits(p.chunk_enters(c, lo, hi, limits)) {
                    let i = c * LANES + l;
                    if let Some(t) = test(i, leaf, tm[i]) {
                        tm[i] = t;
                        changed = true;
                    }
                }
            }
            changed
        };
        // A one-leaf tree: its box is the bounds, tested ray by ray.
        if let Some(leaf) = self.single_leaf() {
            leaf_rays(leaf, lo, hi, tm);
            return 1;
        }
        let mut t_hi = widest(tm);
        let mut visited = 1;
        with_stack(self.stack_need(), Entry::default(), |stack| {
            let mut sp = 0usize;
            let mut cur = Entry::default();
            loop {
                if cur.child & LEAF_BIT != 0 {
                    let b = &self.nodes[cur.parent as usize].bounds;
                    let lane = cur.lane as usize;
                    let (lo, hi) = (
                        [b[0][lane], b[1][lane], b[2][lane]],
                        [b[3][lane], b[4][lane], b[5][lane]],
                    );
                    if leaf_rays(cur.child & !LEAF_BIT, lo, hi, tm) {
                        t_hi = widest(tm);
                    }
                    if t_hi == f32::NEG_INFINITY {
                        // Every ray is blocked (any hit): nothing left to find.
                        return visited;
                    }
                } else {
                    let node = &self.nodes[cur.child as usize];
                    visited += node.n;
                    let (t, mut mask) = p.entries(node, t_hi);
                    if mask != 0 {
                        // Hit children sorted near to far (insertion sort), the nearest next.
                        let mut hits = [Entry::default(); WIDTH];
                        let mut k = 0usize;
                        while mask != 0 {
                            let i = mask.trailing_zeros() as usize;
                            mask &= mask - 1;
                            let mut j = k;
                            while j > 0 && hits[j - 1].t > t[i] {
                                hits[j] = hits[j - 1];
                                j -= 1;
                            }
                            hits[j] = Entry {
                                child: node.child[i],
                                t: t[i],
                                parent: cur.child,
                                lane: i as u32,
                            };
                            k += 1;
                        }
                        for h in hits[1..k].iter().rev() {
                            stack[sp] = *h;
                            sp += 1;
                        }
                        cur = hits[0];
                        continue;
                    }
                }
                // Pop the next entry some ray may still reach before its nearest hit.
                loop {
                    if sp == 0 {
                        return visited;
                    }
                    sp -= 1;
                    if stack[sp].t <= t_hi {
                        cur = stack[sp];
                        break;
                    }
                }
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accel::triangle::{TriRay, intersect_triangle};
    use crate::accel::unit_stream;

    /// A closed, finely cut surface (a bumpy sphere of 2 * rings^2 triangles, centre 0,
    /// radius about 2) and random triangles around it: many small leaves, as a scanned mesh.
    fn mesh(rings: usize) -> Vec<[Vec3; 3]> {
        let at = |i: usize, j: usize| {
            let (th, ph) = (
                std::f32::consts::PI * i as f32 / rings as f32,
                std::f32::consts::TAU * j as f32 / rings as f32,
            );
            let r = 2.0 + 0.1 * (5.0 * th).sin() * (3.0 * ph).cos();
            Vec3::new(th.sin() * ph.cos(), th.cos(), th.sin() * ph.sin()) * r
        };
        let mut tris = Vec::new();
        for i in 0..rings {
            for j in 0..rings {
                let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
                tris.extend([[a, b, c], [a, c, d]]);
            }
        }
        let mut u = unit_stream(99);
        for _ in 0..300 {
            let c = Vec3::new(u(), u(), u()) * 8.0 - 4.0;
            let mut v = || c + (Vec3::new(u(), u(), u()) - 0.5) * 0.6;
            tris.push([v(), v(), v()]);
        }
        tris
    }

    fn tree(tris: &[[Vec3; 3]], cost: f32) -> Bvh {
        Bvh::build_with_cost(&crate::accel::triangle_bounds(tris), cost)
    }

    /// Each ray alone: its closest hit (distance bits, primitive) through the tree.
    fn alone(bvh: &Bvh, tris: &[[Vec3; 3]], o: Vec3, d: Vec3, t_max: f32) -> Option<(u32, u32)> {
        let tr = TriRay::new(o, d);
        let mut best = None;
        bvh.traverse_closest(o, d, t_max, |slot, tm| {
            let p = &tris[bvh.order[slot as usize] as usize];
            let h = intersect_triangle(&tr, p[0], p[1], p[2], tm)?;
            best = Some((h.t.to_bits(), bvh.order[slot as usize]));
            Some(h.t)
        });
        best
    }

    /// Each ray's closest hit alone.
    fn each_alone(bvh: &Bvh, tris: &[[Vec3; 3]], rays: &[(Vec3, Vec3)], t_max: &[f32]) -> Vec<Option<(u32, u32)>> {
        rays.iter()
            .zip(t_max)
            .map(|(&(o, d), &t)| alone(bvh, tris, o, d, t))
            .collect()
    }

    /// The packet's closest hits, recording each ray's (distance bits, primitive).
    fn together(
        bvh: &Bvh,
        tris: &[[Vec3; 3]],
        rays: &[(Vec3, Vec3)],
        t_max: &[f32],
    ) -> (Vec<Option<(u32, u32)>>, bool) {
        let p = RayPacket::new(rays);
        let trs: Vec<TriRay> = rays.iter().map(|&(o, d)| TriRay::new(o, d)).collect();
        let mut best = vec![None; rays.len()];
        let mut limits = t_max.to_vec();
        bvh.traverse_closest_packet(&p, &mut limits, |i, leaf, mut tm| {
            let mut hit = None;
            for slot in bvh.leaf(leaf) {
                let q = &tris[bvh.order[slot as usize] as usize];
                if let Some(h) = intersect_triangle(&trs[i], q[0], q[1], q[2], tm) {
                    tm = h.t;
                    hit = Some(h.t);
                    best[i] = Some((h.t.to_bits(), bvh.order[slot as usize]));
                }
            }
            hit
        });
        for (i, b) in best.iter().enumerate() {
            assert_eq!(
                limits[i],
                b.map_or(t_max[i], |(t, _)| f32::from_bits(t)),
                "limit of ray {i}"
            );
        }
        (best, p.is_coherent())
    }

    /// Distances must be the same bits; primitives may differ only on an exact tie.
    fn same_hits(a: &[Option<(u32, u32)>], b: &[Option<(u32, u32)>], tag: &str) -> usize {
        let mut hits = 0;
        for (i, (x, y)) in a.iter().zip(b).enumerate() {
            assert_eq!(x.map(|h| h.0), y.map(|h| h.0), "{tag}: ray {i}");
            hits += usize::from(x.is_some());
        }
        hits
    }

    #[test]
    fn camera_blocks_hit_what_each_ray_hits_alone() {
        let tris = mesh(60);
        let (mut coherent, mut hits, mut rays_total) = (0, 0, 0);
        for cost in [1.0, 4.0] {
            let bvh = tree(&tris, cost);
            // A pinhole at several distances, 8x8 pixel blocks over a 96x64 image.
            for (e, eye) in [
                Vec3::new(0.3, 0.8, 7.0),
                Vec3::new(-5.0, 2.0, -3.0),
                Vec3::new(0.0, 0.0, 2.5),
            ]
            .into_iter()
            .enumerate()
            {
                let fwd = (-eye).normalize();
                let right = fwd.cross(Vec3::Y).normalize();
                let up = right.cross(fwd);
                for by in 0..8 {
                    for bx in 0..12 {
                        let rays: Vec<(Vec3, Vec3)> = (0..64)
                            .map(|k| {
                                let (x, y) = ((bx * 8 + k % 8) as f32 + 0.5, (by * 8 + k / 8) as f32 + 0.5);
                                let (sx, sy) = ((x / 96.0 - 0.5) * 1.5, (0.5 - y / 64.0));
                                (eye, (fwd + sx * right + sy * up).normalize())
                            })
                            .collect();
                        // Some rays with a short limit, as a shadow ray toward a near light.
                        let t_max: Vec<f32> = (0..64)
                            .map(|k| if (k + e) % 5 == 0 { 4.0 } else { f32::INFINITY })
                            .collect();
                        let single = each_alone(&bvh, &tris, &rays, &t_max);
                        let (packet, c) = together(&bvh, &tris, &rays, &t_max);
                        hits += same_hits(&single, &packet, "camera block");
                        coherent += usize::from(c);
                        rays_total += 64;
                    }
                }
            }
        }
        // Blocks that straddle the view's axis planes go ray by ray; most walk together.
        let packets = rays_total / 64;
        assert!(coherent * 5 > packets * 4, "{coherent} of {packets} packets coherent");
        assert!(hits > rays_total / 3, "{hits} hits of {rays_total} rays");
    }

    #[test]
    fn scattered_origins_mixed_signs_short_packets_and_nan_rays_agree_too() {
        let tris = mesh(24);
        let bvh = tree(&tris, 4.0);
        let mut u = unit_stream(7);
        let mut hits = 0;
        for case in 0..400 {
            let len = 1 + case % PACKET_RAYS;
            let base = Vec3::new(u(), u(), u()) * 12.0 - 6.0;
            let aim = (Vec3::new(u(), u(), u()) * 2.0 - 1.0 - base * 0.1).normalize_or(Vec3::Z);
            let spread = [0.0, 0.05, 0.5, 2.0][case % 4];
            let rays: Vec<(Vec3, Vec3)> = (0..len)
                .map(|k| {
                    let o = base + (Vec3::new(u(), u(), u()) - 0.5) * spread;
                    let d = aim + (Vec3::new(u(), u(), u()) - 0.5) * spread;
                    match (case % 37, k) {
                        (0, 3) => (o, Vec3::NAN),
                        (1, 0) => (Vec3::new(f32::NAN, 0.0, 0.0), d),
                        // An axis-parallel ray: exact zero components.
                        (2, _) => (o, Vec3::new(0.0, 0.0, -1.0)),
                        _ => (o, d),
                    }
                })
                .collect();
            let t_max: Vec<f32> = (0..len)
                .map(|_| if u() < 0.2 { u() * 5.0 } else { f32::INFINITY })
                .collect();
            let single = each_alone(&bvh, &tris, &rays, &t_max);
            hits += same_hits(&single, &together(&bvh, &tris, &rays, &t_max).0, "scattered");
        }
        assert!(hits > 1000, "{hits} hits");
    }

    #[test]
    fn any_hit_packets_block_the_rays_each_ray_alone_finds_blocked() {
        let tris = mesh(30);
        let bvh = tree(&tris, 4.0);
        let occluded_alone = |o: Vec3, d: Vec3, t: f32| {
            let tr = TriRay::new(o, d);
            bvh.traverse_any(o, d, t, |slot| {
                let q = &tris[bvh.order[slot as usize] as usize];
                intersect_triangle(&tr, q[0], q[1], q[2], t).is_some()
            })
        };
        let mut u = unit_stream(31);
        let (mut blocked_total, mut rays_total) = (0, 0);
        for case in 0..300 {
            let len = 1 + (case * 7) % PACKET_RAYS;
            // Shadow rays from points near the surface toward one light, as a pixel block's,
            // and now and then scattered ones.
            let light = Vec3::new(u() - 0.5, 1.0, u() - 0.5) * 9.0;
            let centre = Vec3::new(u() - 0.5, u() - 0.5, u() - 0.5).normalize_or(Vec3::X) * 2.3;
            let spread = if case % 5 == 0 { 4.0 } else { 0.3 };
            let rays: Vec<(Vec3, Vec3)> = (0..len)
                .map(|_| {
                    let o = centre + (Vec3::new(u(), u(), u()) - 0.5) * spread;
                    (o, (light - o).normalize())
                })
                .collect();
            let t_max: Vec<f32> = rays
                .iter()
                .map(|(o, _)| {
                    if case % 3 == 0 {
                        f32::INFINITY
                    } else {
                        (light - *o).length() * u()
                    }
                })
                .collect();
            // Some rays come in already blocked (by another mesh): they stay so.
            let given: Vec<bool> = (0..len).map(|k| case % 4 == 1 && k % 3 == 0).collect();
            let mut blocked = given.clone();
            let trs: Vec<TriRay> = rays.iter().map(|&(o, d)| TriRay::new(o, d)).collect();
            bvh.traverse_any_packet(&RayPacket::new(&rays), &t_max, &mut blocked, |i, leaf| {
                bvh.leaf(leaf).any(|slot| {
                    let q = &tris[bvh.order[slot as usize] as usize];
                    intersect_triangle(&trs[i], q[0], q[1], q[2], t_max[i]).is_some()
                })
            });
            for (i, &(o, d)) in rays.iter().enumerate() {
                let want = given[i] || occluded_alone(o, d, t_max[i]);
                assert_eq!(blocked[i], want, "case {case}, ray {i}");
                blocked_total += usize::from(want);
            }
            rays_total += len;
        }
        assert!(
            blocked_total > rays_total / 5 && blocked_total < rays_total * 4 / 5,
            "{blocked_total} of {rays_total}"
        );
    }

    #[test]
    fn one_leaf_trees_and_empty_trees_answer_every_ray() {
        let tris: Vec<[Vec3; 3]> = vec![
            [
                Vec3::new(-1.0, 0.0, -1.0),
                Vec3::new(1.0, 0.0, -1.0),
                Vec3::new(1.0, 0.0, 1.0),
            ],
            [
                Vec3::new(-1.0, 0.0, -1.0),
                Vec3::new(1.0, 0.0, 1.0),
                Vec3::new(-1.0, 0.0, 1.0),
            ],
        ];
        let bvh = tree(&tris, 1.0);
        assert!(bvh.single_leaf().is_some());
        let rays: Vec<(Vec3, Vec3)> = (0..64)
            .map(|k| {
                (
                    Vec3::new(0.0, 2.0, 0.0),
                    Vec3::new((k % 8) as f32 * 0.2 - 0.7, -1.0, (k / 8) as f32 * 0.2 - 0.7),
                )
            })
            .collect();
        let t_max = vec![f32::INFINITY; 64];
        let single = each_alone(&bvh, &tris, &rays, &t_max);
        let hits = same_hits(&single, &together(&bvh, &tris, &rays, &t_max).0, "one leaf");
        assert!(hits > 20 && hits < 64, "{hits}");
        let empty = Bvh::build(&[]);
        let mut limits = t_max.clone();
        empty.traverse_closest_packet(&RayPacket::new(&rays), &mut limits, |_, _, _| panic!("no leaf"));
        assert_eq!(limits, t_max);
    }
}
