//! glTF meshes read into Glint's [`ObjMesh`]: every triangle primitive of a mesh appended
//! (triangle lists, strips and fans; points and lines skipped with a warning), positions,
//! normals and the first texture coordinates read through the checked accessors of the `data`
//! module, within the file's vertex and triangle limits.

use super::GltfError;
use super::data;
use crate::scene::obj::{ObjLimits, ObjMesh};
use ::gltf::mesh::Mode;
use glam::{Vec2, Vec3};
use std::collections::BTreeSet;

/// Vertices and triangles read so far, against the file's limits.
pub struct Budget {
    pub vertices: usize,
    pub triangles: usize,
    pub limits: ObjLimits,
}

impl Budget {
    fn vertices_left(&self) -> usize {
        self.limits.max_vertices - self.vertices
    }
    fn triangles_left(&self) -> usize {
        self.limits.max_triangles - self.triangles
    }
    /// The error for a primitive that would take the file past a limit.
    fn exceeded(&self, path: &str, what: &str, adding: usize, max: usize, so_far: usize) -> GltfError {
        GltfError::new(
            path,
            format!("{adding} {what} would take the file past the limit of {max} {what} ({so_far} read before)"),
        )
    }
}

/// Reads one glTF mesh: every triangle primitive appended (vertices numbered per primitive,
/// so computed normals do not blend across primitives, as across OBJ groups).
pub fn read_mesh(
    mesh: &gltf::Mesh,
    buffers: &[Vec<u8>],
    budget: &mut Budget,
    ignored: &mut BTreeSet<&'static str>,
) -> Result<ObjMesh, GltfError> {
    let mut out = ObjMesh::default();
    let any_uv = mesh
        .primitives()
        .any(|p| p.get(&gltf::Semantic::TexCoords(0)).is_some());
    let mut any_color = false;
    for prim in mesh.primitives() {
        let path = format!("meshes[{}].primitives[{}]", mesh.index(), prim.index());
        if matches!(
            prim.mode(),
            Mode::Points | Mode::Lines | Mode::LineLoop | Mode::LineStrip
        ) {
            out.warnings
                .push(format!("{path}: points and lines are not rendered; skipped"));
            continue;
        }
        let Some(pos) = prim.get(&gltf::Semantic::Positions) else {
            out.warnings.push(format!("{path}: no POSITION attribute; skipped"));
            continue;
        };
        let attr = |name: &str| format!("{path}.attributes.{name}");
        if pos.count() > budget.vertices_left() {
            let (max, so_far) = (budget.limits.max_vertices, budget.vertices);
            return Err(budget.exceeded(&attr("POSITION"), "vertices", pos.count(), max, so_far));
        }
        let (p, _) = data::read_floats(&pos, buffers, &[3], budget.vertices_left(), &attr("POSITION"))?;
        let nverts = p.len() / 3;
        budget.vertices += nverts;
        let indices = match prim.indices() {
            Some(a) => {
                // A list, strip or fan of n indices makes at most n triangles.
                let cap = budget.triangles_left().saturating_mul(3).saturating_add(2);
                if a.count() > cap {
                    let (max, so_far) = (budget.limits.max_triangles, budget.triangles);
                    let adding = a.count() / 3;
                    return Err(budget.exceeded(&format!("{path}.indices"), "triangles", adding, max, so_far));
                }
                data::read_indices(&a, buffers, cap, &format!("{path}.indices"))?
            }
            None => (0..nverts as u32).collect(),
        };
        if let Some(&bad) = indices.iter().find(|&&i| i as usize >= nverts) {
            return Err(GltfError::new(
                &format!("{path}.indices"),
                format!("index {bad} out of range for {nverts} vertices"),
            ));
        }
        let (tris, leftover) = triangulate(prim.mode(), &indices);
        if leftover > 0 {
            out.warnings.push(format!(
                "{path}: {leftover} trailing indices do not make a whole triangle; ignored"
            ));
        }
        if tris.len() > budget.triangles_left() {
            let (max, so_far) = (budget.limits.max_triangles, budget.triangles);
            return Err(budget.exceeded(&path, "triangles", tris.len(), max, so_far));
        }
        budget.triangles += tris.len();
        // Every attribute has one element per vertex (glTF 2.0 section 3.7.2.1).
        let same_count = |name: &str, a: &gltf::Accessor| -> Result<(), GltfError> {
            if a.count() != nverts {
                return Err(GltfError::new(
                    &attr(name),
                    format!(
                        "accessors[{}] has {} elements for {nverts} vertices",
                        a.index(),
                        a.count()
                    ),
                ));
            }
            Ok(())
        };
        // An optional per-vertex attribute: its floats and components per element.
        let attribute = |semantic: gltf::Semantic, name: &str, comps: &[usize]| match prim.get(&semantic) {
            Some(a) => {
                same_count(name, &a)?;
                data::read_floats(&a, buffers, comps, nverts, &attr(name)).map(Some)
            }
            None => Ok(None),
        };
        let normals = attribute(gltf::Semantic::Normals, "NORMAL", &[3])?.map(|(n, _)| n);
        let uvs = attribute(gltf::Semantic::TexCoords(0), "TEXCOORD_0", &[2])?.map(|(t, _)| t);
        // COLOR_0 (RGB or RGBA, float or normalised integers; linear) multiplies the base
        // colour; its alpha is not used.
        let colors = attribute(gltf::Semantic::Colors(0), "COLOR_0", &[3, 4])?.map(|(c, n)| {
            let unit = |v: f32| if v.is_finite() { v.clamp(0.0, 1.0) } else { 1.0 };
            c.chunks_exact(n)
                .map(|c| Vec3::new(unit(c[0]), unit(c[1]), unit(c[2])))
                .collect::<Vec<Vec3>>()
        });
        any_color |= colors.is_some();
        if prim.morph_targets().next().is_some() {
            ignored.insert("morph targets (the base shape is used)");
        }
        let base = out.positions.len() as u32;
        out.positions
            .extend(p.chunks_exact(3).map(|c| Vec3::new(c[0], c[1], c[2])));
        let nbase = out.normals.len() as u32;
        if let Some(n) = &normals {
            out.normals
                .extend(n.chunks_exact(3).map(|c| Vec3::new(c[0], c[1], c[2])));
        }
        let tbase = out.texcoords.len() as u32;
        if let Some(t) = &uvs {
            // glTF's v runs down the image, Glint's up (OBJ's convention).
            out.texcoords
                .extend(t.chunks_exact(2).map(|c| Vec2::new(c[0], 1.0 - c[1])));
        }
        let cbase = out.colors.len() as u32;
        if let Some(c) = &colors {
            out.colors.extend_from_slice(c);
        }
        let material = prim.material().index().map(|m| m as u32);
        for t in tris {
            out.color_indices.push(colors.as_ref().map(|_| t.map(|i| cbase + i)));
            out.triangles.push(t.map(|i| base + i));
            out.normal_indices.push(normals.as_ref().map(|_| t.map(|i| nbase + i)));
            out.texcoord_indices.push(uvs.as_ref().map(|_| t.map(|i| tbase + i)));
            out.triangle_material.push(material);
        }
    }
    if !any_uv {
        out.texcoord_indices.clear();
    }
    if !any_color {
        out.color_indices.clear();
    }
    Ok(out)
}

/// The triangles of a triangle list, strip or fan (glTF 2.0 section 3.7.2.1), as indices
/// into the primitive's vertices, and the count of trailing list indices left over.
fn triangulate(mode: Mode, idx: &[u32]) -> (Vec<[u32; 3]>, usize) {
    match mode {
        Mode::TriangleStrip => {
            // Every other triangle is flipped so all keep the first one's winding.
            let tris = (0..idx.len().saturating_sub(2))
                .map(|i| {
                    if i % 2 == 0 {
                        [idx[i], idx[i + 1], idx[i + 2]]
                    } else {
                        [idx[i], idx[i + 2], idx[i + 1]]
                    }
                })
                .collect();
            (tris, 0)
        }
        Mode::TriangleFan => {
            let tris = (1..idx.len().saturating_sub(1))
                .map(|i| [idx[i], idx[i + 1], idx[0]])
                .collect();
            (tris, 0)
        }
        _ => (idx.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(), idx.len() % 3),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strips_and_fans_keep_the_winding_of_their_first_triangle() {
        let (s, _) = triangulate(Mode::TriangleStrip, &[0, 1, 2, 3, 4]);
        assert_eq!(s, vec![[0, 1, 2], [1, 3, 2], [2, 3, 4]]);
        let (f, _) = triangulate(Mode::TriangleFan, &[0, 1, 2, 3]);
        assert_eq!(f, vec![[1, 2, 0], [2, 3, 0]]);
        let (l, left) = triangulate(Mode::Triangles, &[0, 1, 2, 3, 4]);
        assert_eq!((l, left), (vec![[0, 1, 2]], 2));
        assert!(triangulate(Mode::TriangleStrip, &[0, 1]).0.is_empty());
        assert!(triangulate(Mode::TriangleFan, &[]).0.is_empty());
    }
}
