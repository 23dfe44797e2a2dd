//! Diagnostic views: what a pixel's primary ray sees besides shaded radiance — shading and
//! geometric normals, depth, albedo, and traversal cost as a heat map. Each view's value is
//! display-ready linear RGB, so views go through the same film, progressive passes, PNG and
//! EXR paths as the shaded image:
//! - normals: `0.5 n + 0.5` (world space, the side facing the camera);
//! - depth: hit distance divided by `far` (camera to the far side of the scene's bounds),
//!   1 for misses;
//! - albedo: the hit material's albedo (its texture's value where it has one) times its local
//!   weight, plus its mirror and dielectric weights as grey (what the surface returns before
//!   lighting);
//! - cost: BVH nodes visited plus primitives tested by the primary ray, through a
//!   blue-green-yellow-red ramp where red is [`COST_SCALE`] or more.

use crate::math::Ray;
use crate::scene::Scene;
use crate::scene::geometry::TraversalCost;
use glam::Vec3;

/// Work (nodes + primitive tests) that maps to the top of the cost ramp.
pub const COST_SCALE: f32 = 256.0;

pub use crate::scene_desc::View;

impl View {
    pub const ALL: [View; 6] = [
        View::Shaded,
        View::Normals,
        View::GeometricNormals,
        View::Depth,
        View::Albedo,
        View::Cost,
    ];

    /// The name used by `glint render --view NAME`, `[render] view` and the viewer.
    pub fn name(&self) -> &'static str {
        match self {
            View::Shaded => "shaded",
            View::Normals => "normals",
            View::GeometricNormals => "geometric_normals",
            View::Depth => "depth",
            View::Albedo => "albedo",
            View::Cost => "cost",
        }
    }

    pub fn from_name(name: &str) -> Option<View> {
        View::ALL.into_iter().find(|v| v.name() == name)
    }
}

/// The far distance the depth view normalises by.
pub fn depth_far(scene: &Scene) -> f32 {
    let b = scene.geometry.bounds;
    if b.is_empty() {
        return 1.0;
    }
    let radius = 0.5 * b.extent().length();
    ((b.centroid() - scene.camera.position).length() + radius).max(f32::MIN_POSITIVE)
}

/// The value of a non-shaded view for one camera ray (`far` from [`depth_far`]).
pub fn view_value(scene: &Scene, view: View, ray: &Ray, far: f32) -> Vec3 {
    let mut cost = TraversalCost::default();
    let hit = scene.intersect(ray, f32::INFINITY, &mut cost);
    if view == View::Cost {
        return heat_ramp((cost.nodes + cost.prims) as f32 / COST_SCALE);
    }
    let Some(hit) = hit else {
        return match view {
            View::Depth => Vec3::ONE,
            _ => Vec3::ZERO,
        };
    };
    let si = match view {
        // The distance alone: no surface to reconstruct.
        View::Depth => return Vec3::splat((hit.t / far).min(1.0)),
        View::Shaded | View::Cost => return Vec3::ZERO,
        View::Normals | View::GeometricNormals | View::Albedo => {
            scene.geometry.surface(ray, &hit, |o| scene.is_smooth(o))
        }
    };
    // Show the side the camera sees (surfaces are two-sided); n stays in ng's hemisphere.
    let back = si.ng.dot(ray.d) > 0.0;
    let facing = |n: Vec3| if back { -n } else { n };
    match view {
        View::Normals => 0.5 * facing(si.n) + 0.5,
        View::GeometricNormals => 0.5 * facing(si.ng) + 0.5,
        View::Albedo => {
            let m = scene.material_of(si.slot);
            m.albedo_at(si.uv, si.color) * m.local_weight() + Vec3::splat(m.reflectivity + m.transparency)
        }
        // Answered above.
        View::Depth | View::Shaded | View::Cost => Vec3::ZERO,
    }
}

/// A perceptually ordered ramp: 0 blue, 1/3 green, 2/3 yellow, >= 1 red.
pub fn heat_ramp(x: f32) -> Vec3 {
    let stops = [
        Vec3::new(0.0, 0.0, 0.5),
        Vec3::new(0.0, 0.6, 0.2),
        Vec3::new(1.0, 0.9, 0.0),
        Vec3::new(1.0, 0.0, 0.0),
    ];
    let x = x.clamp(0.0, 1.0) * 3.0;
    let i = (x as usize).min(2);
    stops[i].lerp(stops[i + 1], x - i as f32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for v in View::ALL {
            assert_eq!(View::from_name(v.name()), Some(v));
        }
        assert_eq!(View::from_name("bogus"), None);
    }

    #[test]
    fn ramp_ends() {
        assert_eq!(heat_ramp(0.0), Vec3::new(0.0, 0.0, 0.5));
        assert_eq!(heat_ramp(5.0), Vec3::new(1.0, 0.0, 0.0));
        assert!(heat_ramp(0.5).is_finite());
    }
}
