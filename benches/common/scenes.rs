//! Scenes and rays shared by the ray benches (`throughput`, `embree`): the bunny meshes
//! (one, two interlocking, a 4x4 grid of 16 merged into one mesh) and the Cornell box, primary
//! rays of a 1280x720 pinhole view framing each, and one shadow ray per primary hit.

use glam::Vec3;
use glint::accel::triangle::TriBlock;
use glint::accel::{Bvh, triangle_bounds};
use glint::math::Ray;
use glint::math::float::offset_ray_origin;
use glint::scene::Geometry;
use glint::scene::geometry::{ObjectShape, TraversalCost};
use glint::scene::instance::{leaf_blocks, mesh_traversal_cost};
use glint::scene::obj::{ObjMesh, load_obj_file};
use glint::scene::transform::Transform;
use glint::scene_desc::NormalWeighting;
use rayon::prelude::*;
use std::path::Path;
use std::sync::Arc;

pub const WIDTH: u32 = 1280;
pub const HEIGHT: u32 = 720;

pub struct BenchScene {
    pub name: &'static str,
    pub objects: Vec<ObjectShape>,
}

pub fn mesh_object(mesh: &Arc<ObjMesh>, scale: f32, translate: Vec3) -> ObjectShape {
    ObjectShape::Mesh {
        mesh: mesh.clone(),
        transform: Transform::from_parts(Vec3::splat(scale), Vec3::ZERO, translate),
        weighting: NormalWeighting::Angle,
    }
}

pub fn load(path: &str) -> Arc<ObjMesh> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join(path);
    Arc::new(load_obj_file(&p).unwrap_or_else(|e| panic!("{}: {e:?}", p.display())))
}

pub fn scenes() -> Vec<BenchScene> {
    let bunny = load("assets/stanford-bunny.obj");
    let cornell = load("assets/cornell_box.obj");
    let b = bunny_extent(&bunny);
    let grid = |nx: usize, ny: usize| -> Vec<ObjectShape> {
        vec![mesh_object(
            &merged_copies(&bunny, &grid_offsets(b, nx, ny)),
            1.0,
            Vec3::ZERO,
        )]
    };
    vec![
        BenchScene {
            name: "bunny",
            objects: grid(1, 1),
        },
        BenchScene {
            // No ogre mesh is shipped: two interlocking bunny copies give the same class
            // (139k triangles, overlapping bounds).
            name: "ogre-class (2 bunnies)",
            objects: grid(2, 1),
        },
        BenchScene {
            name: "16 bunnies",
            objects: grid(4, 4),
        },
        BenchScene {
            name: "cornell box",
            objects: vec![mesh_object(&cornell, 1.0, Vec3::ZERO)],
        },
    ]
}

/// Copies side by side, each offset by 0.8 of the bunny's extent so neighbours interlock a
/// little (overlapping bounds are the hard case for a BVH).
pub fn grid_offsets(extent: Vec3, nx: usize, ny: usize) -> Vec<Vec3> {
    let mut v = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            v.push(Vec3::new(
                i as f32 * extent.x * 0.8,
                j as f32 * extent.y * 0.8,
                (i + j) as f32 * extent.z * 0.1,
            ));
        }
    }
    v
}

/// One mesh holding a copy of `mesh` at each offset.
pub fn merged_copies(mesh: &ObjMesh, offsets: &[Vec3]) -> Arc<ObjMesh> {
    let mut m = ObjMesh::default();
    for &off in offsets {
        let base = m.positions.len() as u32;
        m.positions.extend(mesh.positions.iter().map(|&p| p + off));
        m.triangles.extend(mesh.triangles.iter().map(|t| t.map(|i| i + base)));
        m.normal_indices.extend(std::iter::repeat_n(None, mesh.triangles.len()));
        m.texcoord_indices
            .extend(std::iter::repeat_n(None, mesh.triangles.len()));
        m.triangle_material
            .extend(std::iter::repeat_n(None, mesh.triangles.len()));
    }
    Arc::new(m)
}

pub fn bunny_extent(bunny: &ObjMesh) -> Vec3 {
    let mut lo = Vec3::splat(f32::INFINITY);
    let mut hi = Vec3::splat(f32::NEG_INFINITY);
    for &p in &bunny.positions {
        lo = lo.min(p);
        hi = hi.max(p);
    }
    hi - lo
}

/// Primary rays of a pinhole camera framing the geometry's bounds (bounding box fills the
/// frame vertically), looking from the front and a little above.
pub fn primary_rays(g: &Geometry) -> Vec<Ray> {
    let c = g.bounds.centroid();
    let e = g.bounds.extent();
    let vfov: f32 = 40.0;
    let aspect = WIDTH as f32 / HEIGHT as f32;
    // Fit the box's width to the image width (the box is cropped top and bottom when it is
    // taller than 16:9), seen from just beyond its front face: meshes then fill most pixels.
    let half = (e.y * 0.5 * 0.62).max(e.x * 0.5 / aspect);
    let dist = half / (vfov.to_radians() * 0.5).tan() * 0.8 + e.z * 0.5;
    let eye = c + Vec3::new(0.0, e.y * 0.08, dist);
    let cam = glint::scene::Camera::new(eye, c, Vec3::Y, vfov, WIDTH, HEIGHT);
    let mut rays = Vec::with_capacity((WIDTH * HEIGHT) as usize);
    for y in 0..HEIGHT {
        for x in 0..WIDTH {
            rays.push(Ray::new(eye, cam.direction_through(x as f32 + 0.5, y as f32 + 0.5)));
        }
    }
    rays
}

pub struct ShadowRay {
    pub ray: Ray,
    pub t_max: f32,
}

/// One shadow ray per primary hit, toward a point light above and in front of the view.
pub fn shadow_rays(g: &Geometry, primary: &[Ray]) -> Vec<ShadowRay> {
    let c = g.bounds.centroid();
    let e = g.bounds.extent();
    // Above and in front of meshes; inside the Cornell box (below its ceiling light), where
    // the blocks cast shadows.
    let light = if g.triangle_count() < 100 {
        c + Vec3::new(0.0, e.y * 0.4, 0.0)
    } else {
        c + Vec3::new(e.x * 0.6, e.y * 1.5, e.z * 1.5 + e.y)
    };
    primary
        .par_iter()
        .filter_map(|r| {
            let h = g.intersect(r, f32::INFINITY, &mut TraversalCost::default())?;
            let s = g.surface(r, &h, |_| false);
            let ng = if s.ng.dot(r.d) > 0.0 { -s.ng } else { s.ng };
            let to = light - s.p;
            let wi = to.normalize();
            let o = offset_ray_origin(s.p, s.p_error, ng, wi);
            let to = light - o;
            let len = to.length();
            Some(ShadowRay {
                ray: Ray::new(o, to / len),
                t_max: len * (1.0 - 1e-4),
            })
        })
        .collect()
}

pub fn mrays(n: usize, s: f64) -> f64 {
    n as f64 / s / 1e6
}

/// Bytes Glint's traversal touches: every BLAS's nodes, the top level's, and the leaf blocks
/// (288 bytes a leaf of up to 8 triangles). Shading data (normals, ids) is not counted.
pub fn glint_bytes(g: &Geometry) -> usize {
    g.instances.iter().map(|i| i.blas.bvh.memory_bytes()).sum::<usize>()
        + g.tlas.memory_bytes()
        + g.instances
            .iter()
            .map(|i| std::mem::size_of_val(i.blas.blocks.as_slice()))
            .sum::<usize>()
}

/// What the benches time as Glint's build of a mesh's BVH: the triangles' bounds, the BVH
/// (mesh traversal cost), and the triangles laid out for the leaf test, as `Geometry::build`
/// makes them. Run it on the pool whose threads it should use.
pub fn glint_mesh_build(tris: &[[Vec3; 3]]) -> (Bvh, Vec<TriBlock>) {
    let b = triangle_bounds(tris);
    let bvh = Bvh::build_with_cost(&b, mesh_traversal_cost(b.len()));
    let blocks = leaf_blocks(&bvh, |slot| tris[bvh.order[slot as usize] as usize]);
    (bvh, blocks)
}
