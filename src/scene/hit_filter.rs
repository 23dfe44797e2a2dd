//! Mesh surfaces that are not solid everywhere: alpha-tested cut-outs (`alpha_cutoff`, glTF's
//! alphaMode MASK) and single-sided surfaces (`double_sided = false`, back faces culled). A
//! triangle hit that such a rule rejects is no hit at all, for every ray: camera, bounce and
//! shadow rays alike, so a leaf's shadow has the leaf's holes.
//!
//! A transmissive surface (glass) is always two-sided: light crosses it, and a refracted
//! ray must meet the far side of a closed glass mesh from inside. (glTF's `doubleSided`
//! defaults to false, a rasteriser's back-face culling, which most exporters leave on
//! closed meshes, where from outside it changes nothing.)
//!
//! The rules depend on the materials, which change without the geometry (a material edit
//! reuses the cached BVHs), so they live beside the geometry in the scene, per instance and
//! material slot, and the traversal takes them as an argument. Instances without rules (every
//! instance of most scenes) are traversed exactly as before; instances with rules go through
//! the same vector leaf test with the rule applied to each candidate lane.

use super::geometry::Geometry;
use super::instance::MeshBlas;
use super::material::{Cutout, Material};
use crate::accel::triangle::TriHit;
use glam::Vec3;

/// The rules of every instance that has any.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct HitFilter {
    /// Per instance, in geometry order: None where every triangle is solid and two-sided.
    instances: Vec<Option<InstanceRules>>,
    /// Whether no merged instance ([`Geometry::is_merged`]) has rules, so that rays may walk
    /// the merged BVH, which applies none.
    merged_clear: bool,
}

/// One instance's rules, by the BLAS's per-triangle material index (`tri_mtl`).
#[derive(Clone, Debug, PartialEq)]
pub struct InstanceRules {
    slots: Vec<Option<SlotRule>>,
}

#[derive(Clone, Debug, PartialEq)]
struct SlotRule {
    cull_back: bool,
    cutout: Option<Cutout>,
}

impl HitFilter {
    /// The rules for `geometry` under `materials` (by slot), or None when no mesh surface has
    /// any: the common case, which then costs nothing.
    pub fn build(geometry: &Geometry, slot_material: &[u32], materials: &[Material]) -> Option<Self> {
        let rule = |slot: u32| {
            let m = materials.get(*slot_material.get(slot as usize)? as usize)?;
            let cull_back = !m.double_sided && m.transparency <= 0.0;
            (m.cutout.is_some() || cull_back).then(|| SlotRule {
                cull_back,
                cutout: m.cutout.clone(),
            })
        };
        let instances: Vec<Option<InstanceRules>> = geometry
            .instances
            .iter()
            .map(|inst| {
                let count = inst.blas.tri_mtl.iter().copied().max().map_or(0, |k| k as usize + 1);
                let slots: Vec<Option<SlotRule>> = (0..count as u32).map(|k| rule(inst.slot_base + k)).collect();
                slots.iter().any(Option::is_some).then_some(InstanceRules { slots })
            })
            .collect();
        let merged_clear = instances
            .iter()
            .enumerate()
            .all(|(k, r)| r.is_none() || !geometry.is_merged(k));
        instances.iter().any(Option::is_some).then_some(Self {
            instances,
            merged_clear,
        })
    }

    /// Whether rays may walk the merged BVH of untransformed instances (none of them has
    /// rules).
    #[inline]
    pub fn merged_clear(&self) -> bool {
        self.merged_clear
    }

    /// Instance `k`'s rules, if it has any.
    #[inline]
    pub fn instance(&self, k: usize) -> Option<&InstanceRules> {
        self.instances.get(k).and_then(Option::as_ref)
    }
}

impl InstanceRules {
    /// Whether the hit `h` on local triangle `local` of `blas`, by a ray of object-space
    /// direction `d`, stands. A back face is one the ray meets along its winding normal;
    /// in object space that needs no transform (the world normal is the inverse transpose of
    /// the object's, and `dot(M^-T n, M d) = dot(n, d)`), mirrored instances included.
    #[inline]
    pub fn keeps(&self, blas: &MeshBlas, local: usize, d: Vec3, h: &TriHit) -> bool {
        let Some(rule) = blas
            .tri_mtl
            .get(local)
            .and_then(|&k| self.slots.get(k as usize))
            .and_then(Option::as_ref)
        else {
            return true;
        };
        if rule.cull_back {
            let [p0, p1, p2] = blas.tri_p[local];
            if (p1 - p0).cross(p2 - p0).dot(d) > 0.0 {
                return false;
            }
        }
        match &rule.cutout {
            None => true,
            Some(c) => {
                // The weights shading uses (`Geometry::surface_with`), so the test and the
                // texture lookup read the same coordinates.
                let b0 = 1.0 - h.b1 - h.b2;
                let uv = blas.tri_uv.get(local).and_then(|t| {
                    let uv = b0 * t[0] + h.b1 * t[1] + h.b2 * t[2];
                    uv.is_finite().then_some(uv)
                });
                c.keeps(uv)
            }
        }
    }
}
