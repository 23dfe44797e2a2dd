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
//! morph targets (the base shape), points and lines (skipped with a warning), the alpha of
//! vertex colours (`COLOR_0`'s RGB multiplies the base colour), orthographic cameras,
//! compressed meshes (Draco, meshopt: an error when required) and texture rotation
//! (`KHR_texture_transform`'s offset and scale are applied).
//!
//! Units: glTF is right-handed, y up, in metres, like Glint. Light values are taken as they
//! are, as the Khronos sample viewer and three.js do: a point light's candela becomes Glint's
//! `intensity` (W/sr) and a directional light's lux its irradiance (W/m^2), times `color`. A
//! photometric conversion (1 W = 683 lm) would leave typical files black at exposure 0.

mod data;
mod materials;
mod meshes;
mod nodes;

pub use materials::GltfMaterial;

use super::obj::{MAX_OBJ_BYTES, ObjLimits, ObjMesh};
use crate::scene_desc::LightDesc;
use glam::{DMat4, DVec3, Vec3};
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
    "KHR_texture_transform",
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
    pub world_from_mesh: DMat4,
    /// The glTF node index, for messages.
    pub node: usize,
}

/// The file's first perspective camera, in file space.
#[derive(Clone, Debug, PartialEq)]
pub struct GltfCamera {
    pub position: DVec3,
    pub look_at: DVec3,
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
    pub fn bounds(&self) -> Option<(DVec3, DVec3)> {
        let mut lo = DVec3::INFINITY;
        let mut hi = DVec3::NEG_INFINITY;
        for inst in &self.instances {
            for p in &self.meshes[inst.mesh].positions {
                let w = inst.world_from_mesh.transform_point3(p.as_dvec3());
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
    let flat = nodes::flatten_default_scene(&doc, container.json, &mut model.warnings)?;
    let mut mesh_slot = vec![None; doc.meshes().count()];
    let meshes: Vec<gltf::Mesh> = doc.meshes().collect();
    let mut budget = meshes::Budget {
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
                let mesh = meshes::read_mesh(&meshes[gm], &buffers, &mut budget, &mut ignored)?;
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
    // The gltf crate's validation indexes the accessor of every POSITION attribute without
    // checking it (gltf-json 1.4.1, mesh.rs), so out-of-range ones are refused first.
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, prim) in mesh.primitives.iter().enumerate() {
            let key = gltf::json::validation::Checked::Valid(gltf::Semantic::Positions);
            if let Some(a) = prim.attributes.get(&key)
                && a.value() >= root.accessors.len()
            {
                return Err(GltfError::new(
                    &format!("meshes[{m}].primitives[{p}].attributes.POSITION"),
                    format!(
                        "refers to accessor {}, but the file has {}",
                        a.value(),
                        root.accessors.len()
                    ),
                ));
            }
        }
    }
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
