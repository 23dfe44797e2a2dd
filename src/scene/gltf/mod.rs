//! glTF 2.0 import (`.gltf` with `.bin` files or base64 `data:` URIs, and `.glb`): each
//! glTF mesh becomes one shared [`ObjMesh`] (all its primitives, triangulated), the default
//! scene's node tree is flattened into instances of those meshes (parent times child, TRS or
//! matrix), materials are mapped onto Glint's (see the `materials` module), and the first
//! perspective camera and the `KHR_lights_punctual` lights are converted for opening a model
//! without a scene file. JSON parsing and validation come from the `gltf` crate; the bytes
//! (containers, buffers, accessors) are read here with every range checked, so a broken file
//! ends in a [`GltfError`] naming its JSON path (`meshes[2].primitives[0].indices: ...`),
//! within the OBJ reader's memory limits ([`ObjLimits`]).
//!
//! Deliberately not supported: animations and skins (the rest pose is used, with a warning),
//! morph targets (the base shape), points and lines (skipped with a warning), vertex colours,
//! orthographic cameras, compressed meshes (Draco, meshopt: an error when required) and
//! texture transforms.
//!
//! Units: glTF is right-handed, y up, in metres, like Glint. Light values are taken as they
//! are, as the Khronos sample viewer and three.js do: a point light's candela becomes Glint's
//! `intensity` (W/sr) and a directional light's lux its irradiance (W/m^2), times `color`. A
//! photometric conversion (1 W = 683 lm) would leave typical files black at exposure 0.

mod data;
mod materials;
mod standalone;

pub use materials::GltfMaterial;
pub use standalone::scene_for_model;

use super::obj::{MAX_OBJ_BYTES, ObjLimits, ObjMesh};
use crate::scene_desc::{LightDesc, LightKind};
use ::gltf::mesh::Mode;
use glam::{Mat3, Mat4, Vec2, Vec3};
use std::collections::BTreeSet;
use std::path::Path;
use std::sync::Arc;

/// Mesh nodes one file may place; more is refused (each instance costs a top-level BVH
/// entry, and a hostile tree could otherwise ask for billions).
pub const MAX_INSTANCES: usize = 1 << 20;
/// Triangles one file may place in all, counting every instance (triangle ids are 32-bit).
pub const MAX_PLACED_TRIANGLES: u64 = 1 << 30;

/// Extensions Glint reads (or, for quantization, needs nothing more to read).
const SUPPORTED_EXTENSIONS: &[&str] = &[
    "KHR_lights_punctual",
    "KHR_materials_emissive_strength",
    "KHR_materials_transmission",
    "KHR_materials_ior",
    "KHR_mesh_quantization",
];

/// A failed glTF load: the JSON path of the problem (empty for the file as a whole) and
/// what is wrong there.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct GltfError {
    pub path: String,
    pub message: String,
}

impl GltfError {
    pub fn new(path: &str, message: impl Into<String>) -> Self {
        Self {
            path: path.to_string(),
            message: message.into(),
        }
    }
}

impl std::fmt::Display for GltfError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.path.is_empty() {
            write!(f, "{}", self.message)
        } else {
            write!(f, "{}: {}", self.path, self.message)
        }
    }
}

impl std::error::Error for GltfError {}

/// One placed mesh: an index into [`GltfModel::meshes`] and the file-space transform of its
/// node (the product of its ancestors' transforms and its own).
#[derive(Clone, Debug, PartialEq)]
pub struct GltfInstance {
    pub mesh: usize,
    pub world_from_mesh: Mat4,
    /// The glTF node index, for messages.
    pub node: usize,
}

/// The file's first perspective camera, in file space.
#[derive(Clone, Debug, PartialEq)]
pub struct GltfCamera {
    pub position: Vec3,
    pub look_at: Vec3,
    pub up: Vec3,
    pub vfov_deg: f32,
}

/// A loaded glTF file, ready for the scene builder.
#[derive(Clone, Debug, Default)]
pub struct GltfModel {
    /// The meshes the default scene places, in order of first use; each mesh's
    /// `triangle_material` indexes [`GltfModel::materials`] (its own `materials` is empty).
    pub meshes: Vec<Arc<ObjMesh>>,
    pub instances: Vec<GltfInstance>,
    pub materials: Vec<GltfMaterial>,
    pub camera: Option<GltfCamera>,
    /// Punctual lights, converted (see the module docs for units).
    pub lights: Vec<LightDesc>,
    /// Things worth telling the user that did not stop the load.
    pub warnings: Vec<String>,
}

impl GltfModel {
    /// Whether any placed mesh has texture coordinates.
    pub fn has_texcoords(&self) -> bool {
        self.meshes.iter().any(|m| !m.texcoords.is_empty())
    }

    /// Bounds of every placed vertex in file space (None when nothing is placed or no vertex
    /// is finite).
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        let mut lo = Vec3::INFINITY;
        let mut hi = Vec3::NEG_INFINITY;
        for inst in &self.instances {
            for p in &self.meshes[inst.mesh].positions {
                let w = inst.world_from_mesh.transform_point3(*p);
                if w.is_finite() {
                    lo = lo.min(w);
                    hi = hi.max(w);
                }
            }
        }
        (lo.x <= hi.x).then_some((lo, hi))
    }
}

/// Whether `path` names a glTF file (by extension, `.gltf` or `.glb`, any case).
pub fn is_gltf_path(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("gltf") || e.eq_ignore_ascii_case("glb"))
}

/// Reads the glTF or GLB file at `path` (buffers and images relative to it).
pub fn load_gltf_file(path: &Path) -> Result<GltfModel, GltfError> {
    load_gltf_file_with(path, &ObjLimits::default())
}

/// [`load_gltf_file`] with explicit limits (the vertex and triangle limits of an OBJ load).
pub fn load_gltf_file_with(path: &Path, limits: &ObjLimits) -> Result<GltfModel, GltfError> {
    let meta = std::fs::metadata(path).map_err(|e| GltfError::new("", format!("cannot open: {e}")))?;
    if meta.is_dir() {
        return Err(GltfError::new("", "is a directory, not a glTF file"));
    }
    if !meta.is_file() {
        return Err(GltfError::new("", "is not a regular file"));
    }
    if meta.len() > MAX_OBJ_BYTES {
        return Err(GltfError::new(
            "",
            format!("file is {} bytes, above the {MAX_OBJ_BYTES} byte limit", meta.len()),
        ));
    }
    let bytes = std::fs::read(path).map_err(|e| GltfError::new("", format!("cannot read: {e}")))?;
    let dir = path.parent().unwrap_or(Path::new(""));
    let label = path
        .file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    load_gltf_bytes(&bytes, dir, &label, limits)
}

/// Parses glTF or GLB bytes; `dir` resolves relative buffer and image URIs and `label` names
/// the file in texture labels.
pub fn load_gltf_bytes(bytes: &[u8], dir: &Path, label: &str, limits: &ObjLimits) -> Result<GltfModel, GltfError> {
    let container = data::split_container(bytes)?;
    let doc = parse_document(container.json)?;
    let mut model = GltfModel::default();
    for ext in doc.extensions_used() {
        if !SUPPORTED_EXTENSIONS.contains(&ext) {
            model
                .warnings
                .push(format!("extension {ext} is not supported; the file is read without it"));
        }
    }
    let buffers = data::load_buffers(&doc, container.bin, dir, MAX_OBJ_BYTES)?;
    let flat = flatten_default_scene(&doc, &mut model.warnings)?;
    let mut mesh_slot = vec![None; doc.meshes().count()];
    let meshes: Vec<gltf::Mesh> = doc.meshes().collect();
    let mut budget = Budget {
        vertices: 0,
        triangles: 0,
        limits: *limits,
    };
    let mut placed = 0u64;
    let mut ignored = BTreeSet::new();
    for (node, gm, world) in flat.mesh_nodes {
        let slot = match mesh_slot[gm] {
            Some(s) => s,
            None => {
                let mesh = read_mesh(&meshes[gm], &buffers, &mut budget, &mut ignored)?;
                model.meshes.push(Arc::new(mesh));
                let s = model.meshes.len() - 1;
                mesh_slot[gm] = Some(s);
                s
            }
        };
        placed += model.meshes[slot].triangles.len() as u64;
        if placed > MAX_PLACED_TRIANGLES {
            return Err(GltfError::new(
                &format!("nodes[{node}]"),
                format!("the scene places more than {MAX_PLACED_TRIANGLES} triangles in all (counting instances)"),
            ));
        }
        model.instances.push(GltfInstance {
            mesh: slot,
            world_from_mesh: world,
            node,
        });
    }
    model.camera = flat.camera;
    model.lights = flat.lights;
    let mut images = materials::Images::new(&doc, &buffers, dir, label);
    model.materials = materials::convert_materials(&mut images, &mut ignored, &mut model.warnings);
    if doc.animations().count() > 0 {
        ignored.insert("animations (the rest pose is used)");
    }
    if doc.skins().count() > 0 {
        ignored.insert("skins (the rest pose is used)");
    }
    if !ignored.is_empty() {
        let list: Vec<&str> = ignored.into_iter().collect();
        model.warnings.push(format!("not used by Glint: {}", list.join("; ")));
    }
    Ok(model)
}

/// Parses and validates the JSON: a type error names its JSON path (through
/// `serde_path_to_error`), a validation error the path the `gltf` crate reports, and a
/// required extension Glint cannot read is refused by name.
fn parse_document(json: &[u8]) -> Result<gltf::Document, GltfError> {
    let mut de = serde_json::Deserializer::from_slice(json);
    let root: gltf::json::Root = serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let path = e.path().to_string();
        let path = if path == "." { String::new() } else { path };
        GltfError::new(&path, format!("not valid glTF JSON: {}", e.inner()))
    })?;
    for (i, ext) in root.extensions_required.iter().enumerate() {
        if !SUPPORTED_EXTENSIONS.contains(&ext.as_str()) {
            return Err(GltfError::new(
                &format!("extensionsRequired[{i}]"),
                format!("the file requires extension {ext}, which Glint cannot read"),
            ));
        }
    }
    gltf::Document::from_json(root).map_err(|e| match e {
        gltf::Error::Validation(list) => {
            let (path, first) = match list.first() {
                Some((p, err)) => (p.to_string(), err.to_string()),
                None => (String::new(), "invalid".into()),
            };
            let more = match list.len() {
                0 | 1 => String::new(),
                n => format!(" (and {} more problems)", n - 1),
            };
            GltfError::new(&path, format!("{}{more}", first.to_lowercase()))
        }
        other => GltfError::new("", other.to_string()),
    })
}

/// What the default scene's node tree holds, flattened.
struct Flat {
    /// Mesh nodes in depth-first order: node index, mesh index, file-space transform.
    mesh_nodes: Vec<(usize, usize, Mat4)>,
    camera: Option<GltfCamera>,
    lights: Vec<LightDesc>,
}

/// Walks the default scene (or the first scene; or, with no scenes, every node without a
/// parent) depth first, composing transforms parent times child. Nodes must form trees: a
/// node with two parents, or a cycle, is an error.
fn flatten_default_scene(doc: &gltf::Document, warnings: &mut Vec<String>) -> Result<Flat, GltfError> {
    let nodes: Vec<gltf::Node> = doc.nodes().collect();
    let mut parent: Vec<Option<usize>> = vec![None; nodes.len()];
    for n in &nodes {
        for (k, c) in n.children().enumerate() {
            let ci = c.index();
            if let Some(p) = parent[ci] {
                return Err(GltfError::new(
                    &format!("nodes[{}].children[{k}]", n.index()),
                    format!("node {ci} is already a child of node {p}; glTF nodes form trees"),
                ));
            }
            parent[ci] = Some(n.index());
        }
    }
    // With one parent each, a node is in a tree exactly when it is reachable from a node
    // without a parent; the rest lie on (or under) a cycle.
    let mut reachable = vec![false; nodes.len()];
    let mut stack: Vec<usize> = (0..nodes.len()).filter(|&i| parent[i].is_none()).collect();
    while let Some(i) = stack.pop() {
        reachable[i] = true;
        stack.extend(nodes[i].children().map(|c| c.index()));
    }
    if let Some(i) = reachable.iter().position(|r| !r) {
        return Err(GltfError::new(
            &format!("nodes[{i}]"),
            "is part of a cycle of children; glTF nodes form trees",
        ));
    }
    let (roots, scene_path): (Vec<usize>, String) = match doc.default_scene().or_else(|| doc.scenes().next()) {
        Some(s) => (s.nodes().map(|n| n.index()).collect(), format!("scenes[{}]", s.index())),
        None => (
            (0..nodes.len()).filter(|&i| parent[i].is_none()).collect(),
            String::new(),
        ),
    };
    let mut flat = Flat {
        mesh_nodes: Vec::new(),
        camera: None,
        lights: Vec::new(),
    };
    let mut seen = vec![false; nodes.len()];
    let mut stack: Vec<(usize, Mat4)> = Vec::new();
    for (k, &r) in roots.iter().enumerate().rev() {
        if let Some(p) = parent[r] {
            return Err(GltfError::new(
                &format!("{scene_path}.nodes[{k}]"),
                format!("node {r} is a child of node {p}, not a root"),
            ));
        }
        stack.push((r, Mat4::IDENTITY));
    }
    while let Some((i, parent_world)) = stack.pop() {
        if std::mem::replace(&mut seen[i], true) {
            return Err(GltfError::new(
                &format!("{scene_path}.nodes"),
                format!("node {i} is listed more than once"),
            ));
        }
        let node = &nodes[i];
        let local = Mat4::from_cols_array_2d(&node.transform().matrix());
        if !local.is_finite() {
            return Err(GltfError::new(
                &format!("nodes[{i}]"),
                "its transform is not finite (matrix, translation, rotation or scale)",
            ));
        }
        let world = parent_world * local;
        if let Some(mesh) = node.mesh() {
            let det = Mat3::from_mat4(world).determinant();
            if !world.is_finite() || !det.is_finite() || det == 0.0 {
                warnings.push(format!(
                    "nodes[{i}]: its transform is singular or overflows (a zero scale?); its mesh is not placed"
                ));
            } else if flat.mesh_nodes.len() >= MAX_INSTANCES {
                return Err(GltfError::new(
                    &format!("nodes[{i}]"),
                    format!("the scene places more than {MAX_INSTANCES} meshes"),
                ));
            } else {
                flat.mesh_nodes.push((i, mesh.index(), world));
            }
        }
        if let Some(cam) = node.camera()
            && flat.camera.is_none()
        {
            flat.camera = convert_camera(&cam, world, i, warnings);
        }
        if let Some(light) = node.light()
            && let Some(l) = convert_light(&light, world, i, warnings)
        {
            flat.lights.push(l);
        }
        let children: Vec<usize> = node.children().map(|c| c.index()).collect();
        stack.extend(children.into_iter().rev().map(|c| (c, world)));
    }
    Ok(flat)
}

fn convert_camera(cam: &gltf::Camera, world: Mat4, node: usize, warnings: &mut Vec<String>) -> Option<GltfCamera> {
    let gltf::camera::Projection::Perspective(p) = cam.projection() else {
        warnings.push(format!(
            "cameras[{}] (nodes[{node}]) is orthographic; Glint's camera is perspective, so it is not used",
            cam.index()
        ));
        return None;
    };
    // A glTF camera looks down its local -z with +y up.
    let position = world.transform_point3(Vec3::ZERO);
    let forward = world.transform_vector3(Vec3::NEG_Z).normalize_or_zero();
    let up = world.transform_vector3(Vec3::Y).normalize_or_zero();
    let vfov_deg = p.yfov().to_degrees();
    if !position.is_finite() || forward == Vec3::ZERO || up == Vec3::ZERO || forward.cross(up).length() < 1e-4 {
        warnings.push(format!(
            "cameras[{}] (nodes[{node}]): its transform is degenerate; not used",
            cam.index()
        ));
        return None;
    }
    Some(GltfCamera {
        position,
        look_at: position + forward,
        up,
        vfov_deg: if vfov_deg.is_finite() {
            vfov_deg.clamp(0.01, 179.0)
        } else {
            40.0
        },
    })
}

fn convert_light(
    light: &gltf::khr_lights_punctual::Light,
    world: Mat4,
    node: usize,
    warnings: &mut Vec<String>,
) -> Option<LightDesc> {
    use gltf::khr_lights_punctual::Kind;
    let label = format!("KHR_lights_punctual lights[{}] (nodes[{node}])", light.index());
    let color = light
        .color()
        .map(|c| if c.is_finite() { c.clamp(0.0, 1e6) } else { 0.0 });
    let intensity = light.intensity();
    let intensity = if intensity.is_finite() {
        intensity.clamp(0.0, 1e12)
    } else {
        0.0
    };
    let position = world.transform_point3(Vec3::ZERO);
    let direction = world.transform_vector3(Vec3::NEG_Z).normalize_or_zero();
    let mut desc = LightDesc {
        kind: LightKind::Point,
        name: light.name().map(str::to_string),
        position: None,
        direction: None,
        radius: None,
        edge_u: None,
        edge_v: None,
        color,
        intensity,
    };
    match light.kind() {
        Kind::Directional => {
            if direction == Vec3::ZERO || !direction.is_finite() {
                warnings.push(format!("{label}: its direction is degenerate; not used"));
                return None;
            }
            desc.kind = LightKind::Directional;
            desc.direction = Some(direction.to_array());
        }
        kind => {
            if matches!(kind, Kind::Spot { .. }) {
                warnings.push(format!(
                    "{label}: a spot light; Glint lights it as a point light (no cone)"
                ));
            }
            if !position.is_finite() {
                warnings.push(format!("{label}: its position is not finite; not used"));
                return None;
            }
            desc.position = Some(position.to_array());
        }
    }
    Some(desc)
}

/// Vertices and triangles read so far, against the file's limits.
struct Budget {
    vertices: usize,
    triangles: usize,
    limits: ObjLimits,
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
fn read_mesh(
    mesh: &gltf::Mesh,
    buffers: &[Vec<u8>],
    budget: &mut Budget,
    ignored: &mut BTreeSet<&'static str>,
) -> Result<ObjMesh, GltfError> {
    let mut out = ObjMesh::default();
    let any_uv = mesh
        .primitives()
        .any(|p| p.get(&gltf::Semantic::TexCoords(0)).is_some());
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
        let normals = match prim.get(&gltf::Semantic::Normals) {
            Some(a) => {
                same_count("NORMAL", &a)?;
                let (n, _) = data::read_floats(&a, buffers, &[3], nverts, &attr("NORMAL"))?;
                Some(n)
            }
            None => None,
        };
        let uvs = match prim.get(&gltf::Semantic::TexCoords(0)) {
            Some(a) => {
                same_count("TEXCOORD_0", &a)?;
                let (t, _) = data::read_floats(&a, buffers, &[2], nverts, &attr("TEXCOORD_0"))?;
                Some(t)
            }
            None => None,
        };
        if prim.get(&gltf::Semantic::Colors(0)).is_some() {
            ignored.insert("vertex colours (COLOR_0)");
        }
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
        let material = prim.material().index().map(|m| m as u32);
        for t in tris {
            out.triangles.push(t.map(|i| base + i));
            out.normal_indices.push(normals.as_ref().map(|_| t.map(|i| nbase + i)));
            out.texcoord_indices.push(uvs.as_ref().map(|_| t.map(|i| tbase + i)));
            out.triangle_material.push(material);
        }
    }
    if !any_uv {
        out.texcoord_indices.clear();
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
