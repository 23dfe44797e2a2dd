//! The node tree of a glTF file's default scene, flattened: transforms composed parent times
//! child, mesh nodes listed with their file-space transforms, the first perspective camera and
//! the punctual lights converted (see the parent module for units). Nodes must form trees; a
//! cycle or a node with two parents is an error naming the node.
//!
//! Transforms are composed in f64, with each node's translation (or matrix) read from the JSON
//! text in f64 ([`precise_locals`]): a file placed at survey coordinates by its node
//! translations (as GIS and CAD exports are) keeps its precision until the scene builder takes
//! out the local origin. (The `gltf` crate parses them as f32, quantised to half a unit at 5e6.)

use super::{GltfCamera, GltfError, MAX_INSTANCES};
use crate::scene_desc::{LightDesc, LightKind};
use glam::{DMat3, DMat4, DQuat, DVec3, Vec3};

/// What the default scene's node tree holds, flattened.
pub struct Flat {
    /// Mesh nodes in depth-first order: node index, mesh index, file-space transform.
    pub mesh_nodes: Vec<(usize, usize, DMat4)>,
    pub camera: Option<GltfCamera>,
    pub lights: Vec<LightDesc>,
}

/// Walks the default scene (or the first scene; or, with no scenes, every node without a
/// parent) depth first, composing transforms parent times child. Nodes must form trees: a
/// node with two parents, or a cycle, is an error.
pub fn flatten_default_scene(doc: &gltf::Document, json: &[u8], warnings: &mut Vec<String>) -> Result<Flat, GltfError> {
    let precise = precise_locals(doc, json);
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
    let mut stack: Vec<(usize, DMat4)> = Vec::new();
    for (k, &r) in roots.iter().enumerate().rev() {
        if let Some(p) = parent[r] {
            return Err(GltfError::new(
                &format!("{scene_path}.nodes[{k}]"),
                format!("node {r} is a child of node {p}, not a root"),
            ));
        }
        stack.push((r, DMat4::IDENTITY));
    }
    while let Some((i, parent_world)) = stack.pop() {
        if std::mem::replace(&mut seen[i], true) {
            return Err(GltfError::new(
                &format!("{scene_path}.nodes"),
                format!("node {i} is listed more than once"),
            ));
        }
        let node = &nodes[i];
        let local = match precise.get(i).copied().flatten() {
            Some(m) => m,
            None => glam::Mat4::from_cols_array_2d(&node.transform().matrix()).as_dmat4(),
        };
        if !local.is_finite() {
            return Err(GltfError::new(
                &format!("nodes[{i}]"),
                "its transform is not finite (matrix, translation, rotation or scale)",
            ));
        }
        let world = parent_world * local;
        if let Some(mesh) = node.mesh() {
            let det = DMat3::from_mat4(world).as_mat3().determinant();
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
            flat.camera = convert_camera(doc, &cam, world, i, warnings);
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

fn convert_camera(
    doc: &gltf::Document,
    cam: &gltf::Camera,
    world: DMat4,
    node: usize,
    warnings: &mut Vec<String>,
) -> Option<GltfCamera> {
    use gltf::json::camera::Type;
    use gltf::json::validation::Checked;
    // From the JSON, not `Camera::projection`, which panics when `type` names the one of
    // `perspective` and `orthographic` that is absent.
    let json = doc.as_json().cameras.get(cam.index())?;
    let (Checked::Valid(Type::Perspective), Some(p)) = (&json.type_, &json.perspective) else {
        warnings.push(format!(
            "cameras[{}] (nodes[{node}]) is not a perspective camera with its `perspective` values; not used",
            cam.index()
        ));
        return None;
    };
    // A glTF camera looks down its local -z with +y up.
    let position = world.transform_point3(DVec3::ZERO);
    let forward = world.transform_vector3(DVec3::NEG_Z).normalize_or_zero().as_vec3();
    let up = world.transform_vector3(DVec3::Y).normalize_or_zero().as_vec3();
    let vfov_deg = p.yfov.to_degrees();
    if !position.is_finite() || forward == Vec3::ZERO || up == Vec3::ZERO || forward.cross(up).length() < 1e-4 {
        warnings.push(format!(
            "cameras[{}] (nodes[{node}]): its transform is degenerate; not used",
            cam.index()
        ));
        return None;
    }
    Some(GltfCamera {
        position,
        look_at: position + forward.as_dvec3(),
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
    world: DMat4,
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
    let position = world.transform_point3(DVec3::ZERO);
    let direction = world.transform_vector3(DVec3::NEG_Z).normalize_or_zero().as_vec3();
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

/// Each node's local transform in f64 where the JSON text spells its translation or matrix
/// (None: use the crate's f32 values). A value is taken only when it rounds to the crate's own
/// and is finite there (so the two readings agree on everything but the precision, and a
/// value beyond f32's range is refused as the crate's reading is); rotation and scale are the
/// crate's, widened (their f32 rounding is relative, not absolute).
fn precise_locals(doc: &gltf::Document, json: &[u8]) -> Vec<Option<DMat4>> {
    let Ok(value) = serde_json::from_slice::<serde_json::Value>(json) else {
        return Vec::new();
    };
    let Some(nodes) = value.get("nodes").and_then(|n| n.as_array()) else {
        return Vec::new();
    };
    let numbers = |v: Option<&serde_json::Value>, n: usize| -> Option<Vec<f64>> {
        let a = v?.as_array()?;
        (a.len() == n).then_some(())?;
        a.iter().map(serde_json::Value::as_f64).collect()
    };
    doc.nodes()
        .map(|node| {
            let j = nodes.get(node.index())?;
            match node.transform() {
                gltf::scene::Transform::Matrix { matrix } => {
                    let m = numbers(j.get("matrix"), 16)?;
                    let flat: Vec<f32> = matrix.iter().flatten().copied().collect();
                    m.iter()
                        .zip(&flat)
                        .all(|(a, b)| *a as f32 == *b && b.is_finite())
                        .then(|| DMat4::from_cols_slice(&m))
                }
                gltf::scene::Transform::Decomposed {
                    translation,
                    rotation,
                    scale,
                } => {
                    let t = numbers(j.get("translation"), 3)?;
                    t.iter()
                        .zip(&translation)
                        .all(|(a, b)| *a as f32 == *b && b.is_finite())
                        .then(|| {
                            let r = glam::Quat::from_array(rotation).as_dquat();
                            let r = if r.is_finite() && r.length_squared() > 0.0 {
                                r.normalize()
                            } else {
                                DQuat::IDENTITY
                            };
                            DMat4::from_scale_rotation_translation(
                                Vec3::from(scale).as_dvec3(),
                                r,
                                DVec3::new(t[0], t[1], t[2]),
                            )
                        })
                }
            }
        })
        .collect()
}
