//! The two levels of triangle geometry. A [`MeshBlas`] holds one mesh's triangles in object
//! space with their BVH; it is built once per mesh file and normal weighting and shared by
//! every object that uses it, across scene builds. An [`Instance`] places a BLAS in the world
//! with its object's transform; the top-level BVH over instances is all a transform edit
//! rebuilds.
//!
//! Rays are intersected in object space. Moving a hit point out to the world and a ray origin
//! back into object space both round (pbrt-v4 section 6.8.6), so a hit point's world error
//! bound covers both: the forward transform's rounding and the inverse transform's that the
//! next ray from there will suffer, mapped to world space. Secondary rays are offset by that
//! bound, so they start on the right side of the surface in object space too. (pbrt instead
//! advances every transformed ray origin by its error; that also moves camera rays and rays
//! starting in a hairline gap past a surface a fraction of a millimetre away, far from the
//! origin, which the stress suite's thin-gap test caught.)

use super::normals::vertex_normals;
use super::obj::ObjMesh;
use super::transform::Transform;
use crate::accel::bvh::TRAVERSAL_COST;
use crate::accel::triangle::{BLOCK_LANES, TriBlock};
use crate::accel::{Aabb, BUILD_CHUNK, Bvh, triangle_bounds};
use crate::math::float::gamma;
use crate::scene_desc::NormalWeighting;
use glam::{Affine3A, Mat3, Vec2, Vec3, Vec3A};
use rayon::prelude::*;
use std::collections::HashMap;
use std::sync::Arc;

/// One mesh's triangles in object space, in BVH leaf order, with their BVH.
#[derive(Debug, Default)]
pub struct MeshBlas {
    /// Triangle vertices (object space).
    pub tri_p: Vec<[Vec3; 3]>,
    /// Per-corner unit shading normals (object space): the file's, else computed, else the
    /// face normal.
    pub tri_n: Vec<[Vec3; 3]>,
    /// Per-corner texture coordinates; empty when the mesh has none, NaN for faces without.
    pub tri_uv: Vec<[Vec2; 3]>,
    /// Per-corner vertex colours; empty when the mesh has none, white for faces without.
    pub tri_color: Vec<[Vec3; 3]>,
    /// Per triangle: 0 for no MTL material, `k + 1` for the mesh's MTL material `k`.
    pub tri_mtl: Vec<u32>,
    pub bvh: Bvh,
    /// Per BVH leaf, its triangles as one vector block (the copy of `tri_p` that the ray
    /// queries read).
    pub blocks: Vec<TriBlock>,
    /// The axis on which every vertex has the same coordinate, if one does: the mesh lies in
    /// one plane (a floor, a wall), so a ray leaving it cannot come back to it.
    pub flat_axis: Option<usize>,
}

/// The SAH's node visit cost for mesh BVHs, relative to one triangle test. A leaf's up to 8
/// triangles are tested together, in one vector pass that costs little more than one scalar
/// test, so leaves fuller than the scalar-test optimum (1.0: mostly 2 triangles) pay. On the
/// bunny, 1 thread, primary / shadow Mrays/s: 1.0 gives 7.1 / 6.6, 2.0 7.5 / 7.1, 3.0 7.7 /
/// 7.3, 4.0 7.8 / 7.5, 5.0 and 6.0 the same within noise, 8.0 7.5 / 7.2.
pub const MESH_TRAVERSAL_COST: f32 = 4.0;

/// Meshes of at most this many triangles keep the scalar-test cost ([`TRAVERSAL_COST`]):
/// their triangles are large next to the mesh, so an 8-triangle leaf spans most of it and
/// nearly every ray tests one. The Cornell box (36 triangles), primary / shadow Mrays/s:
/// 12.9 / 33.9 with 1.0, 11.3 / 15.6 with 4.0. (The SAH does not see why: a shadow ray
/// leaving a wall starts outside that wall's flat leaf box, unless the leaf holds more.)
pub const SMALL_MESH: usize = 256;

/// The SAH node visit cost a mesh of `triangles` triangles is built with.
pub fn mesh_traversal_cost(triangles: usize) -> f32 {
    if triangles <= SMALL_MESH {
        TRAVERSAL_COST
    } else {
        MESH_TRAVERSAL_COST
    }
}

impl MeshBlas {
    /// Builds the object-space triangles and BVH of `mesh`.
    pub fn build(mesh: &ObjMesh, weighting: NormalWeighting) -> MeshBlas {
        let computed = vertex_normals(&mesh.positions, &mesh.triangles, weighting);
        let n = mesh.triangles.len();
        let mut tri_p = Vec::with_capacity(n);
        let mut tri_n = Vec::with_capacity(n);
        let with_uv = !mesh.texcoords.is_empty();
        let mut tri_uv = Vec::with_capacity(if with_uv { n } else { 0 });
        let with_color = !mesh.colors.is_empty();
        let mut tri_color = Vec::with_capacity(if with_color { n } else { 0 });
        let mut tri_mtl = Vec::with_capacity(n);
        for (ti, tri) in mesh.triangles.iter().enumerate() {
            let p = tri.map(|i| mesh.positions[i as usize]);
            let face = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero();
            let nidx = mesh.normal_indices[ti];
            let normals = std::array::from_fn(|k| {
                let from_file = nidx
                    .map(|ni| mesh.normals[ni[k] as usize])
                    .filter(|v| v.is_finite())
                    .map(Vec3::normalize_or_zero)
                    .filter(|v| *v != Vec3::ZERO);
                let computed_n = computed[tri[k] as usize];
                match from_file {
                    Some(v) => v,
                    None if computed_n != Vec3::ZERO => computed_n,
                    None => face,
                }
            });
            tri_p.push(p);
            tri_n.push(normals);
            if with_uv {
                let t = mesh.texcoord_indices.get(ti).copied().flatten();
                tri_uv.push(t.map_or([Vec2::NAN; 3], |t| t.map(|k| mesh.texcoords[k as usize])));
            }
            if with_color {
                let c = mesh.color_indices.get(ti).copied().flatten();
                tri_color.push(c.map_or([Vec3::ONE; 3], |c| c.map(|k| mesh.colors[k as usize])));
            }
            tri_mtl.push(mesh.triangle_material[ti].map_or(0, |m| m + 1));
        }
        let bounds = triangle_bounds(&tri_p);
        let mut bvh = Bvh::build_with_cost(&bounds, mesh_traversal_cost(bounds.len()));
        // Triangles in leaf order, so a leaf's triangles are contiguous in memory; the order
        // then becomes the identity (traversal hands out leaf slots = triangle indices).
        // Triangles the builder skipped (non-finite) go.
        let order = std::mem::take(&mut bvh.order);
        bvh.order = (0..order.len() as u32).collect();
        let tri_p: Vec<[Vec3; 3]> = order.iter().map(|&i| tri_p[i as usize]).collect();
        let blocks = leaf_blocks(&bvh, |slot| tri_p[slot as usize]);
        MeshBlas {
            blocks,
            flat_axis: flat_axis(&tri_p),
            tri_p,
            tri_n: order.iter().map(|&i| tri_n[i as usize]).collect(),
            tri_uv: order.iter().filter(|_| with_uv).map(|&i| tri_uv[i as usize]).collect(),
            tri_color: order
                .iter()
                .filter(|_| with_color)
                .map(|&i| tri_color[i as usize])
                .collect(),
            tri_mtl: order.iter().map(|&i| tri_mtl[i as usize]).collect(),
            bvh,
        }
    }

    pub fn triangle_count(&self) -> usize {
        self.tri_p.len()
    }

    /// Bytes of triangle data and BVH nodes.
    pub fn memory_bytes(&self) -> usize {
        self.tri_p.len() * (std::mem::size_of::<[Vec3; 3]>() * 2 + 4)
            + self.tri_uv.len() * std::mem::size_of::<[Vec2; 3]>()
            + self.blocks.len() * std::mem::size_of::<TriBlock>()
            + self.bvh.memory_bytes()
    }
}

/// The axis on which all of `tris`' vertices share one coordinate exactly (None for no
/// triangles or non-finite ones): an exact test, so "planar" never means "nearly planar".
fn flat_axis(tris: &[[Vec3; 3]]) -> Option<usize> {
    let first = tris.first()?[0];
    (0..3).find(|&a| first[a].is_finite() && tris.iter().all(|t| t.iter().all(|v| v[a] == first[a] && v.is_finite())))
}

/// An instance's transform with what the queries need precomputed.
#[derive(Clone, Copy, Debug)]
pub struct InstanceTransform {
    pub world_from_object: Affine3A,
    pub object_from_world: Affine3A,
    /// Maps object-space normals to world space (inverse transpose of the linear part).
    pub normal_matrix: Mat3,
    /// Element-wise absolute values of the two linear parts, for error bounds.
    abs_world_from_object: Mat3,
    abs_object_from_world: Mat3,
}

impl InstanceTransform {
    /// None for the identity (object space is world space: no per-ray work).
    pub fn new(t: &Transform) -> Option<Self> {
        if t.world_from_object == glam::Mat4::IDENTITY {
            return None;
        }
        let world_from_object = Affine3A::from_mat4(t.world_from_object);
        let object_from_world = world_from_object.inverse();
        let abs = |m: Mat3| Mat3::from_cols(m.x_axis.abs(), m.y_axis.abs(), m.z_axis.abs());
        Some(Self {
            world_from_object,
            object_from_world,
            normal_matrix: t.normal_matrix,
            abs_world_from_object: abs(Mat3::from(world_from_object.matrix3)),
            abs_object_from_world: abs(Mat3::from(object_from_world.matrix3)),
        })
    }

    /// The ray `o + t d` in object space: origin and direction (not renormalised, so distances
    /// `t` are the same in both spaces).
    #[inline]
    pub fn ray_to_object(&self, o: Vec3, d: Vec3) -> (Vec3, Vec3) {
        let m = &self.object_from_world;
        let oo = Vec3::from(m.transform_point3a(Vec3A::from(o)));
        let od = Vec3::from(m.transform_vector3a(Vec3A::from(d)));
        (oo, od)
    }

    /// An object-space point with absolute error `err` in world space, with an error bound
    /// that also covers moving a ray origin near it back to object space (see the module
    /// docs): pbrt-v4's bound for transforming a `Point3fi`, plus the inverse transform's
    /// rounding mapped to world space.
    #[inline]
    pub fn point_to_world(&self, p: Vec3, err: Vec3) -> (Vec3, Vec3) {
        let m = &self.world_from_object;
        let wp = Vec3::from(m.transform_point3a(Vec3A::from(p)));
        let a = self.abs_world_from_object;
        let forward = (gamma(3) + 1.0) * (a * err) + gamma(3) * (a * p.abs() + Vec3::from(m.translation).abs());
        let inv = &self.object_from_world;
        // A point within `forward` of wp lands within this of its image in object space.
        let back = gamma(3) * (self.abs_object_from_world * (wp.abs() + forward) + Vec3::from(inv.translation).abs());
        (wp, forward + (gamma(1) + 1.0) * (a * back))
    }

    /// A world-space point (no error term: for display and the terminator fix's geometry).
    #[inline]
    pub fn point(&self, p: Vec3) -> Vec3 {
        Vec3::from(self.world_from_object.transform_point3a(Vec3A::from(p)))
    }

    /// An object-space normal in world space, unit length.
    #[inline]
    pub fn normal(&self, n: Vec3) -> Vec3 {
        (self.normal_matrix * n).normalize_or_zero()
    }
}

/// A BLAS placed in the world by an object's transform.
#[derive(Clone, Debug)]
pub struct Instance {
    pub blas: Arc<MeshBlas>,
    /// None: the identity transform.
    pub transform: Option<InstanceTransform>,
    pub object: u32,
    /// The geometry material slot of the instance's triangles with no MTL material; slot
    /// `slot_base + k + 1` is MTL material `k`.
    pub slot_base: u32,
    /// Global index of the BLAS's triangle 0 (triangle ids are global across instances).
    pub first_tri: u32,
    /// World-space bounds.
    pub bounds: Aabb,
    /// For a mesh in one plane ([`MeshBlas::flat_axis`]), the plane's world-space unit normal.
    pub plane_normal: Option<Vec3>,
}

impl Instance {
    pub fn new(blas: Arc<MeshBlas>, transform: &Transform, object: u32, slot_base: u32, first_tri: u32) -> Self {
        let transform = InstanceTransform::new(transform);
        let ob = blas.bvh.bounds();
        let bounds = match (&transform, blas.bvh.is_empty()) {
            (_, true) => Aabb::EMPTY,
            (None, false) => ob,
            (Some(t), false) => (0..8).fold(Aabb::EMPTY, |b, k| {
                let corner = Vec3::new(
                    if k & 1 == 0 { ob.min.x } else { ob.max.x },
                    if k & 2 == 0 { ob.min.y } else { ob.max.y },
                    if k & 4 == 0 { ob.min.z } else { ob.max.z },
                );
                b.grow(t.point(corner))
            }),
        };
        // The box's own transform rounds; widen it by a relative bound so it stays
        // conservative (the slab test already widens by SLAB_WIDEN for the ray side).
        let pad = gamma(8) * bounds.min.abs().max(bounds.max.abs());
        let bounds = if transform.is_some() && !blas.bvh.is_empty() {
            Aabb {
                min: bounds.min - pad,
                max: bounds.max + pad,
            }
        } else {
            bounds
        };
        let plane_normal = blas.flat_axis.map(|a| {
            let axis = Vec3::AXES[a];
            transform.as_ref().map_or(axis, |t| t.normal(axis))
        });
        Self {
            blas,
            transform,
            object,
            slot_base,
            first_tri,
            bounds,
            plane_normal: plane_normal.filter(|n| *n != Vec3::ZERO),
        }
    }

    /// World-space vertices of local triangle `i`.
    pub fn world_triangle(&self, i: usize) -> [Vec3; 3] {
        let p = self.blas.tri_p[i];
        match &self.transform {
            None => p,
            Some(t) => p.map(|v| t.point(v)),
        }
    }

    /// World-space unit vertex normals of local triangle `i`.
    pub fn world_normals(&self, i: usize) -> [Vec3; 3] {
        let n = self.blas.tri_n[i];
        match &self.transform {
            None => n,
            Some(t) => n.map(|v| t.normal(v)),
        }
    }
}

/// BLAS kept between scene builds, by mesh (the loaded mesh's identity: the scene builder
/// hands out the same `Arc` while the file is unchanged) and normal weighting.
#[derive(Default)]
pub struct BlasCache {
    entries: HashMap<(usize, NormalWeighting), (Arc<ObjMesh>, Arc<MeshBlas>)>,
}

impl BlasCache {
    /// The BLAS of `mesh`, built on first use.
    pub fn get(&mut self, mesh: &Arc<ObjMesh>, weighting: NormalWeighting) -> Arc<MeshBlas> {
        let key = (Arc::as_ptr(mesh) as usize, weighting);
        if let Some((m, b)) = self.entries.get(&key)
            && Arc::ptr_eq(m, mesh)
        {
            return b.clone();
        }
        let blas = Arc::new(MeshBlas::build(mesh, weighting));
        self.entries.insert(key, (mesh.clone(), blas.clone()));
        blas
    }

    /// Forgets every BLAS not used by `keep` (called after a build, so memory follows the
    /// current scene).
    pub fn retain_used(&mut self, keep: &[Instance]) {
        self.entries
            .retain(|_, (_, b)| keep.iter().any(|i| Arc::ptr_eq(&i.blas, b)));
    }
}

/// One [`TriBlock`] per leaf of `bvh`, `triangle(slot)` giving the triangle in each slot;
/// in parallel, in leaf order.
pub fn leaf_blocks(bvh: &Bvh, triangle: impl Fn(u32) -> [Vec3; 3] + Sync) -> Vec<TriBlock> {
    (0..bvh.leaf_count() as u32)
        .into_par_iter()
        .with_min_len(BUILD_CHUNK / 4)
        .map(|leaf| {
            let mut tris = [[Vec3::ZERO; 3]; BLOCK_LANES];
            let slots = bvh.leaf(leaf);
            let n = slots.len().min(BLOCK_LANES);
            for (t, slot) in tris.iter_mut().zip(slots) {
                *t = triangle(slot);
            }
            TriBlock::new(&tris[..n])
        })
        .collect()
}
