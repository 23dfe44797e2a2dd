//! The world's geometry: spheres (in world space, tested one by one or through their own BVH)
//! and mesh instances (object-space BLAS under a top-level BVH; see [`super::instance`]; the
//! untransformed ones also merged into one BVH, [`Merged`]), and the queries the tracer needs
//! (closest hit, any hit, surface details).
//!
//! Geometry is immutable and shared through `Arc`; it is rebuilt only when an object's shape,
//! transform or file changes, never for material, light, camera or shading edits, and a
//! transform edit rebuilds only the top level (the mesh BLAS come from a [`BlasCache`]).

use super::hit_filter::{HitFilter, InstanceRules};
use super::instance::{BlasCache, Instance, MeshBlas, leaf_blocks, mesh_traversal_cost};
use super::obj::ObjMesh;
use super::transform::Transform;
use crate::accel::aabb::{RayBoxPrecomp, slab_entry};
use crate::accel::packet::{PACKET_RAYS, RayPacket};
use crate::accel::sphere::{SphereLanes, intersect_sphere, sphere_hit_point};
use crate::accel::triangle::{
    TriBlock, TriHit, TriRay, hit_point, intersect_block, intersect_block_where, occludes_block, occludes_block_where,
};
use crate::accel::{Aabb, Bvh, set_bits, triangle_bounds};
use crate::math::Ray;
use crate::scene_desc::NormalWeighting;
use glam::{Mat3, Vec2, Vec3};
use std::sync::Arc;

/// "No instance": what [`Geometry::intersect_skipping`] skips when nothing is skipped.
pub const NO_INSTANCE: u32 = u32::MAX;

/// Up to this many mesh instances are tested one by one, each after its world box; more go
/// through the top-level BVH (which is built either way).
pub const LINEAR_INSTANCES: usize = 4;

/// Untransformed meshes are merged into one BVH over their triangles ([`Merged`]) while
/// they have at most this many triangles together: its build (a few milliseconds at the
/// limit) is then redone on every geometry edit at no noticeable cost.
pub const MERGE_LIMIT: usize = 32_768;

/// Up to this many spheres are tested one by one; more get their own BVH.
pub const SPHERE_LINEAR_LIMIT: usize = SphereLanes::LANES;

/// An object, resolved and validated, ready to be turned into primitives.
#[derive(Clone, Debug)]
pub enum ObjectShape {
    Sphere {
        center: Vec3,
        radius: f32,
        /// The inverse of the object's linear transform, so texture coordinates turn with
        /// the object (identity for an untransformed sphere).
        object_from_world: Mat3,
    },
    Mesh {
        mesh: Arc<ObjMesh>,
        transform: Transform,
        weighting: NormalWeighting,
    },
    /// Several meshes placed as one object (a glTF file's node tree): each part becomes an
    /// instance of the object, and all share its material slots: one for triangles without
    /// a material, then one per file material (`materials` of them), which the parts'
    /// `triangle_material` index.
    MeshGroup {
        parts: Vec<(Arc<ObjMesh>, Transform)>,
        materials: usize,
        weighting: NormalWeighting,
    },
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpherePrim {
    pub center: Vec3,
    pub radius: f32,
    pub object: u32,
    pub slot: u32,
}

/// A material slot: which object it belongs to and, for OBJ materials, which MTL entry.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MaterialSlot {
    pub object: u32,
    /// Index into the object's OBJ materials; None for spheres and MTL-less faces.
    pub mtl: Option<u32>,
}

/// What a ray hit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PrimRef {
    Sphere(u32),
    Triangle(u32),
}

/// A closest hit: distance, primitive, and barycentrics of vertices 1 and 2 for triangles.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    pub t: f32,
    pub prim: PrimRef,
    pub b1: f32,
    pub b2: f32,
}

/// The surface at a hit.
#[derive(Clone, Copy, Debug)]
pub struct SurfaceHit {
    pub t: f32,
    pub p: Vec3,
    /// Absolute error bound of `p` per axis.
    pub p_error: Vec3,
    /// Unit geometric normal, outward (sphere outside, triangle winding).
    pub ng: Vec3,
    /// Unit shading normal (interpolated for smooth meshes), in `ng`'s hemisphere.
    pub n: Vec3,
    pub object: u32,
    pub slot: u32,
    /// The mesh instance hit (its index in [`Geometry::instances`]), [`NO_INSTANCE`] for a
    /// sphere: found once here, so the rays leaving the hit need no second lookup.
    pub instance: u32,
    /// Texture coordinates: interpolated from the mesh's `vt`, or the sphere's
    /// latitude-longitude mapping; None on triangles without coordinates.
    pub uv: Option<Vec2>,
    /// The interpolated vertex colour (glTF `COLOR_0`), None where the mesh has none.
    pub color: Option<Vec3>,
}

/// Counters of traversal work, for statistics and the cost view.
#[derive(Clone, Copy, Debug, Default)]
pub struct TraversalCost {
    pub nodes: u32,
    pub prims: u32,
}

#[derive(Debug, Default)]
pub struct Geometry {
    pub spheres: Vec<SpherePrim>,
    sphere_bvh: Bvh,
    /// Per sphere: its object's inverse linear transform, for texture coordinates.
    pub sphere_object_from_world: Vec<Mat3>,
    /// Meshes placed in the world, in object order; their triangles are numbered globally
    /// (instance `k`'s local triangle `i` is `instances[k].first_tri + i`).
    pub instances: Vec<Instance>,
    /// The top-level BVH over instance bounds: the only BVH a transform edit rebuilds.
    pub tlas: Bvh,
    pub slots: Vec<MaterialSlot>,
    pub bounds: Aabb,
    /// Whether small sphere sets skip the BVH (the "skip" can be switched off for tests).
    pub spheres_linear: bool,
    /// The spheres as vector lanes, when there are at most [`SPHERE_LINEAR_LIMIT`]: the
    /// linear test decides their clear misses in one pass.
    sphere_lanes: SphereLanes,
    /// Whether up to [`LINEAR_INSTANCES`] instances are tested one by one instead of through
    /// the top level (switchable like `spheres_linear`).
    pub instances_linear: bool,
    /// Seconds this geometry took to build: new BLAS (a cached one costs nothing), the TLAS
    /// and the sphere BVH.
    pub build_seconds: f64,
    /// The untransformed instances' triangles in one BVH, when there are two or more of
    /// them (see [`Merged`]).
    merged: Option<Merged>,
    /// Whether untransformed instances may be merged (switchable like `instances_linear`).
    pub instances_merged: bool,
    triangle_count: usize,
}

/// Untransformed instances merged: one BVH over all their triangles (in world space, which is
/// their object space), with leaf blocks of the same vertices, so a ray walks one tree
/// instead of a top level and a tree per instance, and never tests instances whose boxes it
/// merely crosses (a room's walls enclose everything else). The instances stay as they are
/// for shading (normals, texture coordinates, material slots by global triangle id) and for
/// rays under hit rules, which walk them one by one. A hit is found by the same triangle test
/// on the same vertices, so its distance and barycentrics are the per-instance walk's; where
/// two triangles are hit at exactly the same distance (a shared edge) the one reported may
/// differ.
#[derive(Debug, Default)]
struct Merged {
    bvh: Bvh,
    blocks: Vec<TriBlock>,
    /// Per BVH slot: the global triangle id.
    global: Vec<u32>,
    /// The instances not merged (transformed ones), tested as before.
    rest: Vec<u32>,
    /// The top level over `rest`, for more than [`LINEAR_INSTANCES`] of them.
    rest_tlas: Bvh,
}

impl Merged {
    /// The merge of `instances`' untransformed ones, if there are two or more with at most
    /// [`MERGE_LIMIT`] triangles together.
    fn build(instances: &[Instance]) -> Option<Merged> {
        let members: Vec<&Instance> = instances.iter().filter(|i| i.transform.is_none()).collect();
        let total: usize = members.iter().map(|i| i.blas.triangle_count()).sum();
        if members.len() < 2 || total > MERGE_LIMIT {
            return None;
        }
        let mut tris = Vec::with_capacity(total);
        let mut ids = Vec::with_capacity(total);
        for inst in &members {
            tris.extend_from_slice(&inst.blas.tri_p);
            ids.extend((0..inst.blas.triangle_count() as u32).map(|i| inst.first_tri + i));
        }
        let bounds = triangle_bounds(&tris);
        let mut bvh = Bvh::build_with_cost(&bounds, mesh_traversal_cost(total));
        let order = std::mem::take(&mut bvh.order);
        let blocks = leaf_blocks(&bvh, |slot| tris[order[slot as usize] as usize]);
        let global = order.iter().map(|&i| ids[i as usize]).collect();
        bvh.order = (0..order.len() as u32).collect();
        let rest: Vec<u32> = (0..instances.len() as u32)
            .filter(|&k| instances[k as usize].transform.is_some())
            .collect();
        let rest_bounds: Vec<Aabb> = rest.iter().map(|&k| instances[k as usize].bounds).collect();
        Some(Merged {
            bvh,
            blocks,
            global,
            rest_tlas: Bvh::build(&rest_bounds),
            rest,
        })
    }

    fn memory_bytes(&self) -> usize {
        self.bvh.memory_bytes()
            + self.blocks.len() * std::mem::size_of::<TriBlock>()
            + self.global.len() * 4
            + self.rest_tlas.memory_bytes()
    }
}

impl Geometry {
    /// Builds the world's geometry, building every mesh's BLAS afresh.
    pub fn build(objects: &[ObjectShape]) -> Geometry {
        Self::build_cached(objects, &mut BlasCache::default())
    }

    /// Builds the world's geometry, taking mesh BLAS from `cache` (and adding new ones to
    /// it): when only transforms changed, only the top level is built.
    pub fn build_cached(objects: &[ObjectShape], cache: &mut BlasCache) -> Geometry {
        let mut g = Geometry {
            spheres_linear: true,
            instances_linear: true,
            ..Default::default()
        };
        let start = std::time::Instant::now();
        for (oi, obj) in objects.iter().enumerate() {
            let object = oi as u32;
            match obj {
                ObjectShape::Sphere {
                    center,
                    radius,
                    object_from_world,
                } => {
                    g.sphere_object_from_world.push(*object_from_world);
                    let slot = g.slots.len() as u32;
                    g.slots.push(MaterialSlot { object, mtl: None });
                    g.spheres.push(SpherePrim {
                        center: *center,
                        radius: *radius,
                        object,
                        slot,
                    });
                }
                ObjectShape::Mesh {
                    mesh,
                    transform,
                    weighting,
                } => {
                    let slot_base = g.slots.len() as u32;
                    g.slots.push(MaterialSlot { object, mtl: None });
                    for i in 0..mesh.materials.len() {
                        g.slots.push(MaterialSlot {
                            object,
                            mtl: Some(i as u32),
                        });
                    }
                    let blas = cache.get(mesh, *weighting);
                    let first_tri = g.triangle_count as u32;
                    g.triangle_count += blas.triangle_count();
                    g.instances
                        .push(Instance::new(blas, transform, object, slot_base, first_tri));
                }
                ObjectShape::MeshGroup {
                    parts,
                    materials,
                    weighting,
                } => {
                    let slot_base = g.slots.len() as u32;
                    g.slots.push(MaterialSlot { object, mtl: None });
                    g.slots.extend((0..*materials).map(|i| MaterialSlot {
                        object,
                        mtl: Some(i as u32),
                    }));
                    for (mesh, transform) in parts {
                        let blas = cache.get(mesh, *weighting);
                        let first_tri = g.triangle_count as u32;
                        g.triangle_count += blas.triangle_count();
                        g.instances
                            .push(Instance::new(blas, transform, object, slot_base, first_tri));
                    }
                }
            }
        }
        let spheres: Vec<(Vec3, f32)> = g.spheres.iter().map(|s| (s.center, s.radius)).collect();
        g.sphere_lanes = SphereLanes::new(&spheres).unwrap_or_default();
        g.build_top_level();
        g.merged = Merged::build(&g.instances);
        g.instances_merged = true;
        g.build_seconds = start.elapsed().as_secs_f64();
        g.bounds = g.instances.iter().fold(Aabb::EMPTY, |b, i| b.union(i.bounds));
        for s in &g.spheres {
            g.bounds = g.bounds.union(Aabb {
                min: s.center - Vec3::splat(s.radius),
                max: s.center + Vec3::splat(s.radius),
            });
        }
        g
    }

    fn build_top_level(&mut self) {
        let bounds: Vec<Aabb> = self.instances.iter().map(|i| i.bounds).collect();
        self.tlas = Bvh::build(&bounds);
        // Built for any sphere count, so that switching the linear-test skip off (which the
        // builder decides after this) really walks a BVH.
        if !self.spheres.is_empty() {
            let sb: Vec<Aabb> = self
                .spheres
                .iter()
                .map(|s| Aabb {
                    min: s.center - Vec3::splat(s.radius),
                    max: s.center + Vec3::splat(s.radius),
                })
                .collect();
            self.sphere_bvh = Bvh::build(&sb);
        }
    }

    pub fn triangle_count(&self) -> usize {
        self.triangle_count
    }

    /// Distinct BLAS of this geometry (an instanced mesh counts once).
    fn unique_blas(&self) -> Vec<&MeshBlas> {
        let mut seen: Vec<&Arc<MeshBlas>> = Vec::new();
        for i in &self.instances {
            if !seen.iter().any(|b| Arc::ptr_eq(b, &i.blas)) {
                seen.push(&i.blas);
            }
        }
        seen.into_iter().map(|b| b.as_ref()).collect()
    }

    /// Bytes of triangle data and BVH nodes (a mesh used by several objects counts once).
    pub fn memory_bytes(&self) -> usize {
        self.unique_blas().iter().map(|b| b.memory_bytes()).sum::<usize>()
            + self.instances.len() * std::mem::size_of::<Instance>()
            + self.tlas.memory_bytes()
            + self.sphere_bvh.memory_bytes()
            + self.merged.as_ref().map_or(0, Merged::memory_bytes)
    }

    /// BVH nodes of every level (each distinct BLAS once, the TLAS and the sphere BVH).
    pub fn bvh_node_count(&self) -> usize {
        self.unique_blas().iter().map(|b| b.bvh.nodes.len()).sum::<usize>()
            + self.tlas.nodes.len()
            + self.sphere_bvh.nodes.len()
    }

    /// The instance holding global triangle `i`, and `i`'s index within it.
    #[inline]
    pub fn instance_of(&self, i: u32) -> (&Instance, usize) {
        let inst = &self.instances[self.instance_index(i)];
        (inst, (i - inst.first_tri) as usize)
    }

    /// The index (in `instances`) of the instance holding global triangle `i`.
    #[inline]
    pub fn instance_index(&self, i: u32) -> usize {
        crate::math::prefix_len(&self.instances, |inst| inst.first_tri <= i).saturating_sub(1)
    }

    /// The instance a ray leaving a hit on a triangle of instance `k` cannot hit again, or
    /// [`NO_INSTANCE`]: the triangle's mesh lies in one plane, `ng` (the unit geometric
    /// normal the ray's origin was offset along, to the side of `side`) is that plane's
    /// normal, and the ray's direction `d` goes clearly to the same side (`offset_ray_origin`
    /// put the origin strictly on that side, past the hit point's error bound, so the ray
    /// moves away from the plane). Rays within 1e-4 of parallel to the plane, or off a
    /// degenerate triangle (whose `ng` is not the plane's), are tested as usual.
    #[inline]
    pub fn plane_left_behind(&self, k: u32, ng: Vec3, side: Vec3, d: Vec3) -> u32 {
        let Some(plane) = self.instances.get(k as usize).and_then(|inst| inst.plane_normal) else {
            return NO_INSTANCE;
        };
        let away = if side.dot(ng) < 0.0 { -d.dot(ng) } else { d.dot(ng) };
        if ng.dot(plane).abs() >= 0.999 && away > 1e-4 {
            k
        } else {
            NO_INSTANCE
        }
    }

    /// The object global triangle `i` belongs to.
    pub fn triangle_object(&self, i: u32) -> u32 {
        self.instance_of(i).0.object
    }

    /// World-space vertices of global triangle `i`.
    pub fn world_triangle(&self, i: u32) -> [Vec3; 3] {
        let (inst, local) = self.instance_of(i);
        inst.world_triangle(local)
    }

    /// World-space unit vertex normals of global triangle `i`.
    pub fn world_vertex_normals(&self, i: u32) -> [Vec3; 3] {
        let (inst, local) = self.instance_of(i);
        inst.world_normals(local)
    }

    /// Every triangle in world space, in global order (for tests, benchmarks and oracles).
    pub fn world_triangles(&self) -> Vec<[Vec3; 3]> {
        let mut out = Vec::with_capacity(self.triangle_count);
        for inst in &self.instances {
            out.extend((0..inst.blas.triangle_count()).map(|i| inst.world_triangle(i)));
        }
        out
    }

    /// The merged untransformed instances, when rays under `filter` may walk them (no merged
    /// instance has hit rules).
    #[inline]
    fn merged_for(&self, filter: Option<&HitFilter>) -> Option<&Merged> {
        let m = self.merged.as_ref().filter(|_| self.instances_merged)?;
        filter.is_none_or(HitFilter::merged_clear).then_some(m)
    }

    /// Whether instance `k` is walked through the merged BVH (see [`Merged`]) when no hit
    /// rule applies to it.
    pub fn is_merged(&self, k: usize) -> bool {
        self.merged.is_some() && self.instances.get(k).is_some_and(|i| i.transform.is_none())
    }

    fn use_sphere_bvh(&self) -> bool {
        !self.sphere_bvh.is_empty() && (!self.spheres_linear || self.spheres.len() > SPHERE_LINEAR_LIMIT)
    }

    /// The closest hit in (0, t_max).
    #[inline]
    pub fn intersect(&self, ray: &Ray, t_max: f32, cost: &mut TraversalCost) -> Option<Hit> {
        self.intersect_skipping(ray, t_max, cost, NO_INSTANCE)
    }

    /// [`Self::intersect`], not testing instance `skip` (one the ray cannot hit: the tracer
    /// passes the planar mesh a secondary ray leaves, see [`Self::plane_left_behind`]).
    #[inline]
    pub fn intersect_skipping(&self, ray: &Ray, t_max: f32, cost: &mut TraversalCost, skip: u32) -> Option<Hit> {
        self.intersect_filtered(ray, t_max, cost, skip, None)
    }

    /// [`Self::intersect_skipping`] where `filter`'s rules reject some triangle hits
    /// (cut-outs, culled back faces; see [`HitFilter`]).
    #[inline]
    pub fn intersect_filtered(
        &self,
        ray: &Ray,
        t_max: f32,
        cost: &mut TraversalCost,
        skip: u32,
        filter: Option<&HitFilter>,
    ) -> Option<Hit> {
        let rules = |k: usize| filter.and_then(|f| f.instance(k));
        let mut best = self.closest_sphere(ray, t_max, cost);
        let mut t_best = best.map_or(t_max, |h| h.t);
        if let Some(m) = self.merged_for(filter) {
            let tr = TriRay::new(ray.o, ray.d);
            let mut prims = 0;
            cost.nodes += m.bvh.traverse_closest_leaves(ray.o, ray.d, t_best, |leaf, tm| {
                let slots = m.bvh.leaf(leaf);
                prims += slots.len() as u32;
                let (lane, h) = intersect_block(&tr, &m.blocks[leaf as usize], slots.len() as u32, tm)?;
                best = Some(Hit {
                    t: h.t,
                    prim: PrimRef::Triangle(m.global[(slots.start + lane) as usize]),
                    b1: h.b1,
                    b2: h.b2,
                });
                Some(h.t)
            });
            cost.prims += prims;
            if let Some(h) = best {
                t_best = h.t;
            }
            if self.instances_linear && m.rest.len() <= LINEAR_INSTANCES {
                let world = RayBoxPrecomp::new(ray.o, ray.d);
                for &k in &m.rest {
                    let inst = &self.instances[k as usize];
                    if k == skip || !enters(inst, &world, t_best) {
                        continue;
                    }
                    if let Some(h) = self.intersect_instance(inst, rules(k as usize), ray, t_best, cost) {
                        (t_best, best) = (h.t, Some(h));
                    }
                }
            } else {
                cost.nodes += m.rest_tlas.traverse_closest(ray.o, ray.d, t_best, |slot, tm| {
                    let k = m.rest[m.rest_tlas.order[slot as usize] as usize];
                    if k == skip {
                        return None;
                    }
                    let h = self.intersect_instance(&self.instances[k as usize], rules(k as usize), ray, tm, cost)?;
                    best = Some(h);
                    Some(h.t)
                });
            }
            return best;
        }
        match self.instances.len() {
            0 => {}
            // One mesh: no top level to walk.
            1 => {
                if skip != 0
                    && let Some(h) = self.intersect_instance(&self.instances[0], rules(0), ray, t_best, cost)
                {
                    best = Some(h);
                }
            }
            n if n <= LINEAR_INSTANCES && self.instances_linear => {
                let world = RayBoxPrecomp::new(ray.o, ray.d);
                for (k, inst) in self.instances.iter().enumerate() {
                    if k as u32 == skip || !enters(inst, &world, t_best) {
                        continue;
                    }
                    if let Some(h) = self.intersect_instance(inst, rules(k), ray, t_best, cost) {
                        (t_best, best) = (h.t, Some(h));
                    }
                }
            }
            _ => {
                cost.nodes += self.tlas.traverse_closest(ray.o, ray.d, t_best, |slot, tm| {
                    let k = self.tlas.order[slot as usize];
                    if k == skip {
                        return None;
                    }
                    let h = self.intersect_instance(&self.instances[k as usize], rules(k as usize), ray, tm, cost)?;
                    best = Some(h);
                    Some(h.t)
                });
            }
        }
        best
    }

    /// The closest hits of `rays` in (0, t_max): `out[i]` is what [`Self::intersect`] gives
    /// `rays[i]` (the same distance; of two triangles hit at exactly the same distance, the
    /// other may be reported). Meshes are walked by up to [`PACKET_RAYS`] rays at a time
    /// ([`RayPacket`]), which pays for coherent rays: the camera rays of a pixel block (an
    /// 8x8 block is one packet). Spheres are tested ray by ray, and a scene with more mesh
    /// instances than are tested one by one ([`LINEAR_INSTANCES`]) is traced ray by ray.
    pub fn intersect_packet(&self, rays: &[Ray], t_max: f32, cost: &mut TraversalCost, out: &mut [Option<Hit>]) {
        assert_eq!(rays.len(), out.len(), "one answer per ray");
        for (rays, out) in rays.chunks(PACKET_RAYS).zip(out.chunks_mut(PACKET_RAYS)) {
            self.intersect_packet_of(rays, t_max, cost, out);
        }
    }

    fn intersect_packet_of(&self, rays: &[Ray], t_max: f32, cost: &mut TraversalCost, out: &mut [Option<Hit>]) {
        let merged = self.merged_for(None);
        if !self.instances_one_by_one(merged) {
            for (ray, hit) in rays.iter().zip(out.iter_mut()) {
                *hit = self.intersect(ray, t_max, cost);
            }
            return;
        }
        let mut t_best = [t_max; PACKET_RAYS];
        for (i, ray) in rays.iter().enumerate() {
            out[i] = self.closest_sphere(ray, t_max, cost);
            if let Some(h) = out[i] {
                t_best[i] = h.t;
            }
        }
        let t_best = &mut t_best[..rays.len()];
        self.for_each_packet_tree(merged, rays, |bvh, blocks, global, local| {
            packet_blocks(bvh, blocks, global, local, t_best, out, cost);
            true
        });
    }

    /// The closest sphere hit in (0, t_max).
    #[inline(always)]
    fn closest_sphere(&self, ray: &Ray, t_max: f32, cost: &mut TraversalCost) -> Option<Hit> {
        let mut best: Option<Hit> = None;
        let mut t_best = t_max;
        if self.use_sphere_bvh() {
            cost.nodes += self.sphere_bvh.traverse_closest(ray.o, ray.d, t_best, |slot, tm| {
                cost.prims += 1;
                let i = self.sphere_bvh.order[slot as usize];
                let s = &self.spheres[i as usize];
                let t = intersect_sphere(ray.o, ray.d, s.center, s.radius, tm)?;
                best = Some(Hit {
                    t,
                    prim: PrimRef::Sphere(i),
                    b1: 0.0,
                    b2: 0.0,
                });
                Some(t)
            });
        } else {
            cost.prims += self.spheres.len() as u32;
            for i in set_bits(self.sphere_lanes.candidates(ray.o, ray.d)) {
                let s = &self.spheres[i];
                if let Some(t) = intersect_sphere(ray.o, ray.d, s.center, s.radius, t_best) {
                    t_best = t;
                    best = Some(Hit {
                        t,
                        prim: PrimRef::Sphere(i as u32),
                        b1: 0.0,
                        b2: 0.0,
                    });
                }
            }
        }
        best
    }

    /// The closest hit on one instance's triangles in (0, t_max), with a global triangle id
    /// and the world-space distance.
    #[inline]
    fn intersect_instance(
        &self,
        inst: &Instance,
        rules: Option<&InstanceRules>,
        ray: &Ray,
        t_max: f32,
        cost: &mut TraversalCost,
    ) -> Option<Hit> {
        let (o, d) = match &inst.transform {
            None => (ray.o, ray.d),
            Some(t) => t.ray_to_object(ray.o, ray.d),
        };
        let blas = &inst.blas;
        let tr = TriRay::new(o, d);
        let mut best = None;
        let mut prims = 0;
        // Two loops rather than one with a branch per leaf: the unfiltered one, every
        // instance of most scenes, compiles exactly as it did before there were rules.
        match rules {
            None => {
                cost.nodes += blas.bvh.traverse_closest_leaves(o, d, t_max, |leaf, tm| {
                    let slots = blas.bvh.leaf(leaf);
                    prims += slots.len() as u32;
                    let (lane, h) = intersect_block(&tr, &blas.blocks[leaf as usize], slots.len() as u32, tm)?;
                    best = Some(Hit {
                        t: h.t,
                        prim: PrimRef::Triangle(inst.first_tri + slots.start + lane),
                        b1: h.b1,
                        b2: h.b2,
                    });
                    Some(h.t)
                });
            }
            Some(r) => {
                cost.nodes += blas.bvh.traverse_closest_leaves(o, d, t_max, |leaf, tm| {
                    let slots = blas.bvh.leaf(leaf);
                    prims += slots.len() as u32;
                    let keep = |lane: u32, h: &TriHit| r.keeps(blas, (slots.start + lane) as usize, d, h);
                    let (lane, h) =
                        intersect_block_where(&tr, &blas.blocks[leaf as usize], slots.len() as u32, tm, keep)?;
                    best = Some(Hit {
                        t: h.t,
                        prim: PrimRef::Triangle(inst.first_tri + slots.start + lane),
                        b1: h.b1,
                        b2: h.b2,
                    });
                    Some(h.t)
                });
            }
        }
        cost.prims += prims;
        best
    }

    /// Whether a sphere blocks the ray in (0, t_max).
    #[inline(always)]
    fn sphere_blocks(&self, ray: &Ray, t_max: f32) -> bool {
        let sphere_hit = |s: &SpherePrim| intersect_sphere(ray.o, ray.d, s.center, s.radius, t_max).is_some();
        if self.use_sphere_bvh() {
            self.sphere_bvh.traverse_any(ray.o, ray.d, t_max, |slot| {
                sphere_hit(&self.spheres[self.sphere_bvh.order[slot as usize] as usize])
            })
        } else {
            set_bits(self.sphere_lanes.candidates(ray.o, ray.d)).any(|i| sphere_hit(&self.spheres[i]))
        }
    }

    /// Whether anything blocks each of `rays` within its `t_max`: `blocked[i]` is what
    /// [`Self::occluded`] answers for `rays[i]`. Meshes are walked by up to [`PACKET_RAYS`]
    /// rays at a time, as for [`Self::intersect_packet`] (which says when that pays).
    pub fn occluded_packet(&self, rays: &[Ray], t_max: &[f32], blocked: &mut [bool]) {
        assert!(
            rays.len() == t_max.len() && rays.len() == blocked.len(),
            "one limit and answer per ray"
        );
        for ((rays, t_max), blocked) in rays
            .chunks(PACKET_RAYS)
            .zip(t_max.chunks(PACKET_RAYS))
            .zip(blocked.chunks_mut(PACKET_RAYS))
        {
            self.occluded_packet_of(rays, t_max, blocked);
        }
    }

    fn occluded_packet_of(&self, rays: &[Ray], t_max: &[f32], blocked: &mut [bool]) {
        let merged = self.merged_for(None);
        if !self.instances_one_by_one(merged) {
            for ((ray, &t), b) in rays.iter().zip(t_max).zip(blocked.iter_mut()) {
                *b = self.occluded(ray, t);
            }
            return;
        }
        for ((ray, &t), b) in rays.iter().zip(t_max).zip(blocked.iter_mut()) {
            *b = self.sphere_blocks(ray, t);
        }
        self.for_each_packet_tree(merged, rays, |bvh, blocks, _, local| {
            packet_occluders(bvh, blocks, local, t_max, blocked);
            !blocked.iter().all(|&b| b)
        });
    }

    /// Runs `walk(tree, leaf blocks, global triangle id of a leaf slot, the rays in the
    /// tree's space)` for each mesh tree the packet queries walk, while it returns true: the
    /// merged meshes, then the instances left out of the merge; with no merge, every instance.
    fn for_each_packet_tree(
        &self,
        merged: Option<&Merged>,
        rays: &[Ray],
        mut walk: impl FnMut(&Bvh, &[TriBlock], &dyn Fn(u32) -> u32, &[(Vec3, Vec3)]) -> bool,
    ) {
        let n = rays.len();
        let world: [(Vec3, Vec3); PACKET_RAYS] =
            std::array::from_fn(|i| rays.get(i).map(|r| (r.o, r.d)).unwrap_or_default());
        let world = &world[..n];
        let instances = match merged {
            Some(m) => {
                if !walk(&m.bvh, &m.blocks, &|slot| m.global[slot as usize], world) {
                    return;
                }
                &m.rest[..]
            }
            None => &[][..],
        };
        let all = merged.is_none().then_some(0..self.instances.len() as u32);
        for k in instances.iter().copied().chain(all.into_iter().flatten()) {
            let inst = &self.instances[k as usize];
            let blas = &inst.blas;
            let global = |slot| inst.first_tri + slot;
            let going_on = match &inst.transform {
                None => walk(&blas.bvh, &blas.blocks, &global, world),
                Some(t) => {
                    let local: [(Vec3, Vec3); PACKET_RAYS] =
                        std::array::from_fn(|i| world.get(i).map(|&(o, d)| t.ray_to_object(o, d)).unwrap_or_default());
                    walk(&blas.bvh, &blas.blocks, &global, &local[..n])
                }
            };
            if !going_on {
                return;
            }
        }
    }

    /// Whether the packet queries walk the mesh instances one by one (or merged), as the
    /// single-ray queries do for up to [`LINEAR_INSTANCES`] of them; else they go ray by ray.
    fn instances_one_by_one(&self, merged: Option<&Merged>) -> bool {
        match merged {
            Some(m) => self.instances_linear && m.rest.len() <= LINEAR_INSTANCES,
            None => self.instances.len() <= 1 || (self.instances_linear && self.instances.len() <= LINEAR_INSTANCES),
        }
    }

    /// Whether anything blocks the ray in (0, t_max); stops at the first occluder.
    #[inline]
    pub fn occluded(&self, ray: &Ray, t_max: f32) -> bool {
        self.occluded_skipping(ray, t_max, NO_INSTANCE)
    }

    /// [`Self::occluded`], not testing instance `skip`.
    #[inline]
    pub fn occluded_skipping(&self, ray: &Ray, t_max: f32, skip: u32) -> bool {
        self.occluded_filtered(ray, t_max, skip, None)
    }

    /// [`Self::occluded_skipping`] under `filter`'s rules (see [`Self::intersect_filtered`]).
    #[inline]
    pub fn occluded_filtered(&self, ray: &Ray, t_max: f32, skip: u32, filter: Option<&HitFilter>) -> bool {
        let rules = |k: usize| filter.and_then(|f| f.instance(k));
        if self.sphere_blocks(ray, t_max) {
            return true;
        }
        if let Some(m) = self.merged_for(filter) {
            let tr = TriRay::new(ray.o, ray.d);
            let blocked = m.bvh.traverse_any_leaves(ray.o, ray.d, t_max, |leaf| {
                occludes_block(&tr, &m.blocks[leaf as usize], m.bvh.leaf(leaf).len() as u32, t_max)
            });
            return blocked
                || if self.instances_linear && m.rest.len() <= LINEAR_INSTANCES {
                    let world = RayBoxPrecomp::new(ray.o, ray.d);
                    m.rest.iter().any(|&k| {
                        let inst = &self.instances[k as usize];
                        k != skip
                            && enters(inst, &world, t_max)
                            && occluded_instance(inst, rules(k as usize), ray, t_max)
                    })
                } else {
                    m.rest_tlas.traverse_any(ray.o, ray.d, t_max, |slot| {
                        let k = m.rest[m.rest_tlas.order[slot as usize] as usize];
                        k != skip && occluded_instance(&self.instances[k as usize], rules(k as usize), ray, t_max)
                    })
                };
        }
        match self.instances.len() {
            0 => false,
            1 => skip != 0 && occluded_instance(&self.instances[0], rules(0), ray, t_max),
            n if n <= LINEAR_INSTANCES && self.instances_linear => {
                let world = RayBoxPrecomp::new(ray.o, ray.d);
                self.instances.iter().enumerate().any(|(k, inst)| {
                    k as u32 != skip && enters(inst, &world, t_max) && occluded_instance(inst, rules(k), ray, t_max)
                })
            }
            _ => self.tlas.traverse_any(ray.o, ray.d, t_max, |slot| {
                let k = self.tlas.order[slot as usize];
                k != skip && occluded_instance(&self.instances[k as usize], rules(k as usize), ray, t_max)
            }),
        }
    }

    /// Surface details of a hit. `smooth` says whether the hit object uses interpolated
    /// normals (flat objects skip the interpolation entirely).
    #[inline]
    pub fn surface(&self, ray: &Ray, hit: &Hit, smooth: impl Fn(u32) -> bool) -> SurfaceHit {
        self.surface_with(ray, hit, smooth, |_| true)
    }

    /// [`Geometry::surface`], with a sphere's texture coordinates (an `atan2` and an `asin`)
    /// computed only when `wants_uv` says its material slot needs them (`uv` is None
    /// otherwise): an untextured sphere's shading never reads them.
    #[inline]
    pub fn surface_with(
        &self,
        ray: &Ray,
        hit: &Hit,
        smooth: impl Fn(u32) -> bool,
        wants_uv: impl Fn(u32) -> bool,
    ) -> SurfaceHit {
        match hit.prim {
            PrimRef::Sphere(i) => {
                let s = &self.spheres[i as usize];
                let (p, p_error, ng) = sphere_hit_point(ray.o, ray.d, hit.t, s.center, s.radius);
                let uv = wants_uv(s.slot).then(|| {
                    let frame = self
                        .sphere_object_from_world
                        .get(i as usize)
                        .copied()
                        .unwrap_or(Mat3::IDENTITY);
                    sphere_uv((frame * ng).normalize_or_zero())
                });
                SurfaceHit {
                    t: hit.t,
                    p,
                    p_error,
                    ng,
                    n: ng,
                    object: s.object,
                    slot: s.slot,
                    instance: NO_INSTANCE,
                    uv,
                    color: None,
                }
            }
            PrimRef::Triangle(i) => {
                let k = self.instance_index(i);
                let inst = &self.instances[k];
                let local = (i - inst.first_tri) as usize;
                let blas = &inst.blas;
                let [p0, p1, p2] = blas.tri_p[local];
                let b0 = 1.0 - hit.b1 - hit.b2;
                let th = crate::accel::triangle::TriHit {
                    t: hit.t,
                    b0,
                    b1: hit.b1,
                    b2: hit.b2,
                };
                // Point and normals in object space, then moved to the world with the
                // transform's rounding added to the point's error bound.
                let (p, p_error) = hit_point(p0, p1, p2, &th);
                let face = (p1 - p0).cross(p2 - p0);
                let object = inst.object;
                // Corner normals go to the world before they are interpolated, so a transformed
                // mesh shades exactly like the same mesh written out pre-transformed (under a
                // non-uniform scale, interpolating first would weight the corners differently).
                let corners = smooth(object).then(|| match &inst.transform {
                    None => blas.tri_n[local],
                    Some(t) => blas.tri_n[local].map(|n| t.normal(n)),
                });
                let interp = corners.map_or(Vec3::ZERO, |c| {
                    (b0 * c[0] + hit.b1 * c[1] + hit.b2 * c[2]).normalize_or_zero()
                });
                let (p, p_error, mut ng) = match &inst.transform {
                    None => (p, p_error, face.normalize_or_zero()),
                    Some(t) => {
                        let (wp, werr) = t.point_to_world(p, p_error);
                        (wp, werr, t.normal(face))
                    }
                };
                if ng == Vec3::ZERO {
                    ng = -ray.d;
                }
                // Keep the shading normal in the geometric hemisphere: OBJ normals that
                // disagree with the winding are flipped rather than trusted blindly.
                let n = match interp {
                    Vec3::ZERO => ng,
                    v if v.dot(ng) < 0.0 => -v,
                    v => v,
                };
                let uv = blas.tri_uv.get(local).and_then(|t| {
                    let uv = b0 * t[0] + hit.b1 * t[1] + hit.b2 * t[2];
                    uv.is_finite().then_some(uv)
                });
                let local_slot = blas.tri_mtl[local];
                let color = blas
                    .tri_color
                    .get(local)
                    .map(|c| (b0 * c[0] + hit.b1 * c[1] + hit.b2 * c[2]).max(Vec3::ZERO));
                SurfaceHit {
                    t: hit.t,
                    p,
                    p_error,
                    ng,
                    n,
                    object,
                    slot: inst.slot_base + local_slot,
                    instance: k as u32,
                    uv,
                    color,
                }
            }
        }
    }
}

/// The closest hits of a packet of `rays` (in the tree's space) on the triangles of one tree
/// and its leaf blocks, closer than each ray's `t_best`: recorded in `out` with the global
/// triangle id `global(slot)`, lowering `t_best`.
fn packet_blocks(
    bvh: &Bvh,
    blocks: &[TriBlock],
    global: &dyn Fn(u32) -> u32,
    rays: &[(Vec3, Vec3)],
    t_best: &mut [f32],
    out: &mut [Option<Hit>],
    cost: &mut TraversalCost,
) {
    let packet = RayPacket::new(rays);
    let tri_rays = packet_tri_rays(rays);
    let mut prims = 0;
    cost.nodes += bvh.traverse_closest_packet(&packet, t_best, |i, leaf, tm| {
        let slots = bvh.leaf(leaf);
        prims += slots.len() as u32;
        let (lane, h) = intersect_block(&tri_rays[i], &blocks[leaf as usize], slots.len() as u32, tm)?;
        out[i] = Some(Hit {
            t: h.t,
            prim: PrimRef::Triangle(global(slots.start + lane)),
            b1: h.b1,
            b2: h.b2,
        });
        Some(h.t)
    });
    cost.prims += prims;
}

/// The watertight test's per-ray constants of a packet's rays (the rest of the array
/// repeats the first). Filled in place: an array built by `array::from_fn` is copied out,
/// 3.5 KB a packet, which cost a sixth of a packet's time.
#[inline(always)]
fn packet_tri_rays(rays: &[(Vec3, Vec3)]) -> [TriRay; PACKET_RAYS] {
    let mut out = [TriRay::new(rays[0].0, rays[0].1); PACKET_RAYS];
    for (t, &(o, d)) in out.iter_mut().zip(rays).skip(1) {
        *t = TriRay::new(o, d);
    }
    out
}

/// Which of a packet of `rays` (in the tree's space) the triangles of one tree block within
/// their `t_max`: sets `blocked` (rays already blocked are not traced).
fn packet_occluders(bvh: &Bvh, blocks: &[TriBlock], rays: &[(Vec3, Vec3)], t_max: &[f32], blocked: &mut [bool]) {
    let packet = RayPacket::new(rays);
    let tri_rays = packet_tri_rays(rays);
    bvh.traverse_any_packet(&packet, t_max, blocked, |i, leaf| {
        occludes_block(
            &tri_rays[i],
            &blocks[leaf as usize],
            bvh.leaf(leaf).len() as u32,
            t_max[i],
        )
    });
}

/// Whether the ray enters instance `inst`'s world box before `t_max` (the box is
/// conservative: padded for the transform's rounding, and the slab test widened).
#[inline]
fn enters(inst: &Instance, world: &RayBoxPrecomp, t_max: f32) -> bool {
    slab_entry(inst.bounds.min, inst.bounds.max, world, t_max).is_finite()
}

/// Whether anything in one instance blocks the ray in (0, t_max).
#[inline]
fn occluded_instance(inst: &Instance, rules: Option<&InstanceRules>, ray: &Ray, t_max: f32) -> bool {
    let (o, d) = match &inst.transform {
        None => (ray.o, ray.d),
        Some(t) => t.ray_to_object(ray.o, ray.d),
    };
    let blas = &inst.blas;
    let tr = TriRay::new(o, d);
    match rules {
        None => blas.bvh.traverse_any_leaves(o, d, t_max, |leaf| {
            occludes_block(
                &tr,
                &blas.blocks[leaf as usize],
                blas.bvh.leaf(leaf).len() as u32,
                t_max,
            )
        }),
        Some(r) => blas.bvh.traverse_any_leaves(o, d, t_max, |leaf| {
            let first = blas.bvh.leaf(leaf).start;
            occludes_block_where(
                &tr,
                &blas.blocks[leaf as usize],
                blas.bvh.leaf(leaf).len() as u32,
                t_max,
                |lane, h| r.keeps(blas, (first + lane) as usize, d, h),
            )
        }),
    }
}

/// Latitude-longitude texture coordinates of a unit direction from a sphere's centre (in the
/// object's frame, y up): `u = 0.5 + atan2(x, z) / 2pi` (0.5 faces +z, growing toward +x, so
/// an equirectangular image seen from +z is not mirrored), `v = 0.5 + asin(y) / pi` (1 at the
/// north pole, the image's top row).
#[inline]
pub fn sphere_uv(d: Vec3) -> Vec2 {
    let u = 0.5 + d.x.atan2(d.z) * (0.5 * std::f32::consts::FRAC_1_PI);
    let v = 0.5 + d.y.clamp(-1.0, 1.0).asin() * std::f32::consts::FRAC_1_PI;
    Vec2::new(u, v)
}
