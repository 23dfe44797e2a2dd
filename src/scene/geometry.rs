//! World-space geometry: spheres and the triangles of every mesh (transformed once), their
//! BVHs, and the queries the tracer needs (closest hit, any hit, surface details).
//!
//! Geometry is immutable and shared through `Arc`; it is rebuilt only when an object's shape,
//! transform or file changes, never for material, light, camera or shading edits.

use super::normals::vertex_normals;
use super::obj::ObjMesh;
use super::transform::Transform;
use crate::accel::sphere::{intersect_sphere, sphere_hit_point};
use crate::accel::triangle::{TriRay, hit_point, intersect_triangle};
use crate::accel::{Aabb, Bvh};
use crate::math::Ray;
use crate::scene_desc::NormalWeighting;
use glam::{Mat3, Vec2, Vec3};
use std::sync::Arc;

/// Up to this many spheres are tested one by one; more get their own BVH.
pub const SPHERE_LINEAR_LIMIT: usize = 8;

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
    /// Texture coordinates: interpolated from the mesh's `vt`, or the sphere's
    /// latitude-longitude mapping; None on triangles without coordinates.
    pub uv: Option<Vec2>,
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
    /// Triangle vertices in BVH leaf order.
    pub tri_p: Vec<[Vec3; 3]>,
    /// Per-corner unit shading normals (world space), same order.
    pub tri_n: Vec<[Vec3; 3]>,
    /// Per-corner texture coordinates, same order; empty when no mesh has any (the common
    /// case costs no memory), NaN for triangles without them.
    pub tri_uv: Vec<[Vec2; 3]>,
    /// Per sphere: its object's inverse linear transform, for texture coordinates.
    pub sphere_object_from_world: Vec<Mat3>,
    pub tri_object: Vec<u32>,
    pub tri_slot: Vec<u32>,
    pub bvh: Bvh,
    pub slots: Vec<MaterialSlot>,
    pub bounds: Aabb,
    /// Whether small sphere sets skip the BVH (the "skip" can be switched off for tests).
    pub spheres_linear: bool,
    pub build_seconds: f64,
}

impl Geometry {
    /// Transforms every object into world space and builds the acceleration structures.
    pub fn build(objects: &[ObjectShape]) -> Geometry {
        let mut g = Geometry {
            spheres_linear: true,
            ..Default::default()
        };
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
                } => g.add_mesh(object, mesh, transform, *weighting),
            }
        }
        let start = std::time::Instant::now();
        g.build_bvhs();
        g.build_seconds = start.elapsed().as_secs_f64();
        g.bounds = g.bvh.bounds();
        for s in &g.spheres {
            g.bounds = g.bounds.union(Aabb {
                min: s.center - Vec3::splat(s.radius),
                max: s.center + Vec3::splat(s.radius),
            });
        }
        g
    }

    fn add_mesh(&mut self, object: u32, mesh: &ObjMesh, transform: &Transform, weighting: NormalWeighting) {
        let slot_base = self.slots.len() as u32;
        self.slots.push(MaterialSlot { object, mtl: None });
        for i in 0..mesh.materials.len() {
            self.slots.push(MaterialSlot {
                object,
                mtl: Some(i as u32),
            });
        }
        let computed = vertex_normals(&mesh.positions, &mesh.triangles, weighting);
        // From the first mesh with coordinates on, every triangle has an entry (earlier ones
        // are filled with "none").
        let with_uv = !mesh.texcoords.is_empty() || !self.tri_uv.is_empty();
        if with_uv {
            self.tri_uv.resize(self.tri_p.len(), [Vec2::NAN; 3]);
        }
        let world: Vec<Vec3> = mesh.positions.iter().map(|&p| transform.point(p)).collect();
        for (ti, tri) in mesh.triangles.iter().enumerate() {
            let mut idx = *tri;
            let mut nidx = mesh.normal_indices[ti];
            let mut tidx = mesh.texcoord_indices.get(ti).copied().flatten();
            // A mirroring transform reverses the winding; swap two corners so the geometric
            // normal stays on the same (outer) side.
            if transform.flips_winding {
                idx.swap(1, 2);
                if let Some(n) = nidx.as_mut() {
                    n.swap(1, 2);
                }
                if let Some(t) = tidx.as_mut() {
                    t.swap(1, 2);
                }
            }
            if with_uv {
                self.tri_uv
                    .push(tidx.map_or([Vec2::NAN; 3], |t| t.map(|k| mesh.texcoords[k as usize])));
            }
            let p = idx.map(|i| world[i as usize]);
            let face = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero();
            let mut n = [Vec3::ZERO; 3];
            for k in 0..3 {
                let from_file = nidx
                    .map(|ni| mesh.normals[ni[k] as usize])
                    .filter(|v| v.is_finite() && v.length_squared() > 0.0)
                    .map(|v| transform.normal(v));
                let computed_n = transform.normal(computed[idx[k] as usize]);
                n[k] = match from_file {
                    Some(v) if v != Vec3::ZERO => v,
                    _ if computed_n != Vec3::ZERO => computed_n,
                    _ => face,
                };
            }
            self.tri_p.push(p);
            self.tri_n.push(n);
            self.tri_object.push(object);
            let local = mesh.triangle_material[ti].map_or(0, |m| m + 1);
            self.tri_slot.push(slot_base + local);
        }
    }

    fn build_bvhs(&mut self) {
        let bounds: Vec<Aabb> = self
            .tri_p
            .iter()
            .map(|t| Aabb::from_point(t[0]).grow(t[1]).grow(t[2]))
            .collect();
        let mut bvh = Bvh::build(&bounds);
        // Store triangles in leaf order so a leaf's triangles are contiguous in memory; the
        // order then becomes the identity (traversal hands out leaf slots = triangle indices). Triangles the builder skipped (non-finite) go.
        let order = std::mem::take(&mut bvh.order);
        self.tri_p = order.iter().map(|&i| self.tri_p[i as usize]).collect();
        self.tri_n = order.iter().map(|&i| self.tri_n[i as usize]).collect();
        if !self.tri_uv.is_empty() {
            debug_assert_eq!(self.tri_uv.len(), self.tri_n.len());
            self.tri_uv = order.iter().map(|&i| self.tri_uv[i as usize]).collect();
        }
        self.tri_object = order.iter().map(|&i| self.tri_object[i as usize]).collect();
        self.tri_slot = order.iter().map(|&i| self.tri_slot[i as usize]).collect();
        bvh.order = (0..order.len() as u32).collect();
        self.bvh = bvh;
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
        self.tri_p.len()
    }

    /// Bytes of triangle data and BVH nodes.
    pub fn memory_bytes(&self) -> usize {
        self.tri_p.len() * (std::mem::size_of::<[Vec3; 3]>() * 2 + 8)
            + self.tri_uv.len() * std::mem::size_of::<[Vec2; 3]>()
            + self.bvh.memory_bytes()
            + self.sphere_bvh.memory_bytes()
    }

    fn use_sphere_bvh(&self) -> bool {
        !self.sphere_bvh.is_empty() && (!self.spheres_linear || self.spheres.len() > SPHERE_LINEAR_LIMIT)
    }

    /// The closest hit in (0, t_max).
    #[inline]
    pub fn intersect(&self, ray: &Ray, t_max: f32, cost: &mut TraversalCost) -> Option<Hit> {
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
            if let Some(h) = best {
                t_best = h.t;
            }
        } else {
            for (i, s) in self.spheres.iter().enumerate() {
                cost.prims += 1;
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
        if !self.bvh.is_empty() {
            let tr = TriRay::new(ray.o, ray.d);
            let mut prims = 0;
            cost.nodes += self.bvh.traverse_closest(ray.o, ray.d, t_best, |i, tm| {
                prims += 1;
                let p = &self.tri_p[i as usize];
                let h = intersect_triangle(&tr, p[0], p[1], p[2], tm)?;
                best = Some(Hit {
                    t: h.t,
                    prim: PrimRef::Triangle(i),
                    b1: h.b1,
                    b2: h.b2,
                });
                Some(h.t)
            });
            cost.prims += prims;
        }
        best
    }

    /// Whether anything blocks the ray in (0, t_max); stops at the first occluder.
    #[inline]
    pub fn occluded(&self, ray: &Ray, t_max: f32) -> bool {
        let sphere_hit = |s: &SpherePrim| intersect_sphere(ray.o, ray.d, s.center, s.radius, t_max).is_some();
        if self.use_sphere_bvh() {
            if self.sphere_bvh.traverse_any(ray.o, ray.d, t_max, |slot| {
                sphere_hit(&self.spheres[self.sphere_bvh.order[slot as usize] as usize])
            }) {
                return true;
            }
        } else if self.spheres.iter().any(sphere_hit) {
            return true;
        }
        if self.bvh.is_empty() {
            return false;
        }
        let tr = TriRay::new(ray.o, ray.d);
        self.bvh.traverse_any(ray.o, ray.d, t_max, |i| {
            let p = &self.tri_p[i as usize];
            intersect_triangle(&tr, p[0], p[1], p[2], t_max).is_some()
        })
    }

    /// Surface details of a hit. `smooth` says whether the hit object uses interpolated
    /// normals (flat objects skip the interpolation entirely).
    #[inline]
    pub fn surface(&self, ray: &Ray, hit: &Hit, smooth: impl Fn(u32) -> bool) -> SurfaceHit {
        match hit.prim {
            PrimRef::Sphere(i) => {
                let s = &self.spheres[i as usize];
                let (p, p_error, ng) = sphere_hit_point(ray.o, ray.d, hit.t, s.center, s.radius);
                let frame = self
                    .sphere_object_from_world
                    .get(i as usize)
                    .copied()
                    .unwrap_or(Mat3::IDENTITY);
                SurfaceHit {
                    t: hit.t,
                    p,
                    p_error,
                    ng,
                    n: ng,
                    object: s.object,
                    slot: s.slot,
                    uv: Some(sphere_uv((frame * ng).normalize_or_zero())),
                }
            }
            PrimRef::Triangle(i) => {
                let i = i as usize;
                let [p0, p1, p2] = self.tri_p[i];
                let b0 = 1.0 - hit.b1 - hit.b2;
                let th = crate::accel::triangle::TriHit {
                    t: hit.t,
                    b0,
                    b1: hit.b1,
                    b2: hit.b2,
                };
                let (p, p_error) = hit_point(p0, p1, p2, &th);
                let mut ng = (p1 - p0).cross(p2 - p0).normalize_or_zero();
                if ng == Vec3::ZERO {
                    ng = -ray.d;
                }
                let object = self.tri_object[i];
                let mut n = ng;
                if smooth(object) {
                    let c = self.tri_n[i];
                    let interp = (b0 * c[0] + hit.b1 * c[1] + hit.b2 * c[2]).normalize_or_zero();
                    if interp != Vec3::ZERO {
                        // Keep the shading normal in the geometric hemisphere: OBJ normals that
                        // disagree with the winding are flipped rather than trusted blindly.
                        n = if interp.dot(ng) < 0.0 { -interp } else { interp };
                    }
                }
                let uv = self.tri_uv.get(i).and_then(|t| {
                    let uv = b0 * t[0] + hit.b1 * t[1] + hit.b2 * t[2];
                    uv.is_finite().then_some(uv)
                });
                SurfaceHit {
                    t: hit.t,
                    p,
                    p_error,
                    ng,
                    n,
                    object,
                    slot: self.tri_slot[i],
                    uv,
                }
            }
        }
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
