//! Vertex normals for smooth shading (the paper's section 7, Phong normal interpolation).
//! Computed normals weight each face by its corner angle (Thurmer and Wuthrich 1998;
//! tessellation-independent, the default) or by its area (the paper's "linear combination of
//! face normals"). Zero-area faces contribute nothing; a vertex whose sum is zero gets
//! `Vec3::ZERO`, which callers replace by the face normal.

use crate::scene_desc::NormalWeighting;
use glam::Vec3;

pub fn vertex_normals(positions: &[Vec3], triangles: &[[u32; 3]], weighting: NormalWeighting) -> Vec<Vec3> {
    let mut acc = vec![glam::DVec3::ZERO; positions.len()];
    for t in triangles {
        let p = t.map(|i| positions[i as usize].as_dvec3());
        let cross = (p[1] - p[0]).cross(p[2] - p[0]);
        let len = cross.length();
        if len == 0.0 || !len.is_finite() {
            continue;
        }
        let n = cross / len;
        for k in 0..3 {
            let w = match weighting {
                NormalWeighting::Area => len * 0.5,
                NormalWeighting::Angle => {
                    let a = (p[(k + 1) % 3] - p[k]).normalize_or_zero();
                    let b = (p[(k + 2) % 3] - p[k]).normalize_or_zero();
                    a.dot(b).clamp(-1.0, 1.0).acos()
                }
            };
            acc[t[k] as usize] += w * n;
        }
    }
    acc.into_iter().map(|n| n.normalize_or_zero().as_vec3()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn angle_weighting_ignores_tessellation() {
        // Vertex 0 is shared by the plane z = 0 (split into two 45-degree triangles) and the
        // plane x = 0 (one 90-degree triangle): angle weighting gives both planes equal
        // weight, so the normal bisects them whatever the split.
        let p = vec![Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y, Vec3::Z];
        let tris = vec![[0, 1, 2], [0, 2, 3], [0, 3, 4]];
        let ang = vertex_normals(&p, &tris, NormalWeighting::Angle);
        let want = Vec3::new(1.0, 0.0, 1.0).normalize();
        assert!((ang[0] - want).length() < 1e-5, "{}", ang[0]);
        // Area weighting leans toward the plane with more area at the vertex (z = 0 here).
        let area = vertex_normals(&p, &tris, NormalWeighting::Area);
        assert!(area[0].z > ang[0].z);
    }

    #[test]
    fn degenerate_faces_contribute_nothing() {
        let p = vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::X * 2.0];
        let n = vertex_normals(&p, &[[0, 1, 2], [0, 1, 3]], NormalWeighting::Angle);
        assert!((n[0] - Vec3::Z).length() < 1e-6);
        assert_eq!(n[3], Vec3::ZERO);
    }
}
