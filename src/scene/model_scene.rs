//! A scene for a model opened on its own (`glint model.glb`, `glint model.obj`, `glint render
//! model.glb`): the file as one object, seen by its own first perspective camera (glTF) or
//! else framed from a three-quarter view, lit by its own punctual lights (glTF) or else a key
//! light, under a constant sky, standing on a ground (a very large sphere) just below its
//! lowest point. Only the description is made here; the scene builder loads the file as for
//! any scene. Bounds are taken in f64, so a model at survey coordinates is framed as exactly
//! as one at the origin.

use super::gltf::{is_gltf_path, load_gltf_file};
use super::obj::load_obj_file;
use crate::scene_desc::{
    CameraDesc, EnvironmentDesc, LightDesc, LightKind, MaterialDesc, ObjectDesc, RenderDesc, SceneDesc, Shading,
};
use glam::{DVec3, Vec3};
use std::path::Path;

/// The default rig's vertical field of view, degrees.
const VFOV_DEG: f32 = 40.0;
/// Constant sky radiance (linear RGB): seen behind the model and in reflections, and
/// lighting it in path mode.
const SKY: [f32; 3] = [0.35, 0.4, 0.5];
/// The key light's irradiance, W/m^2: a white Lambert surface facing it shows about 0.8.
const KEY_IRRADIANCE: f32 = 2.5;
/// Ground radius as a multiple of the model's size: flat to within a hair under the model.
const GROUND_RADIUS_SCALE: f32 = 1000.0;

/// Whether `path` names a model file that opens as a scene of its own: glTF (`.gltf`,
/// `.glb`) or OBJ (`.obj`), by extension in any case.
pub fn is_model_path(path: &Path) -> bool {
    is_gltf_path(path)
        || path
            .extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| e.eq_ignore_ascii_case("obj"))
}

/// What framing and lighting need of a model: its bounds (file coordinates, f64) and the
/// file's own camera and lights, if it has them.
struct ModelFacts {
    bounds: Option<(DVec3, DVec3)>,
    camera: Option<CameraDesc>,
    lights: Vec<LightDesc>,
    /// The object's `shading`: none for glTF (smooth unless told otherwise), smooth for an
    /// OBJ that carries vertex normals (made to be interpolated), else flat.
    shading: Option<Shading>,
}

fn read_model(path: &Path) -> Result<ModelFacts, String> {
    if is_gltf_path(path) {
        let model = load_gltf_file(path).map_err(|e| e.to_string())?;
        return Ok(ModelFacts {
            bounds: model.bounds(),
            camera: model.camera.as_ref().map(|c| CameraDesc {
                position: c.position.to_array(),
                look_at: c.look_at.to_array(),
                up: c.up.to_array(),
                vfov_deg: c.vfov_deg,
                aperture_radius: 0.0,
                focus_distance: None,
            }),
            lights: model.lights.clone(),
            shading: None,
        });
    }
    let mesh = load_obj_file(path).map_err(|e| e.to_string())?;
    let bounds = mesh.positions.iter().fold(None, |b: Option<(DVec3, DVec3)>, p| {
        let p = mesh.origin + p.as_dvec3();
        Some(b.map_or((p, p), |(lo, hi)| (lo.min(p), hi.max(p))))
    });
    Ok(ModelFacts {
        bounds,
        camera: None,
        lights: Vec::new(),
        shading: Some(if mesh.normals.is_empty() {
            Shading::Flat
        } else {
            Shading::Smooth
        }),
    })
}

/// The scene description for viewing the model at `path` (the object's path is the file
/// name, relative to the file's folder, which the caller uses as the scene's base folder).
pub fn scene_for_model(path: &Path) -> Result<SceneDesc, String> {
    let model = read_model(path)?;
    let name = path
        .file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    let (lo, hi) = model.bounds.unwrap_or((DVec3::splat(-1.0), DVec3::splat(1.0)));
    let center = 0.5 * (lo + hi);
    let radius = (0.5 * (hi - lo).length()).max(1e-3);
    let camera = model.camera.unwrap_or_else(|| framing_camera(center, radius));
    let lights = if model.lights.is_empty() {
        vec![key_light()]
    } else {
        model.lights
    };
    let mut object = ObjectDesc::mesh(&name, None, Shading::Smooth);
    object.shading = model.shading;
    let ground_radius = f64::from(GROUND_RADIUS_SCALE) * radius;
    // The sphere's top touches the model's lowest point, less a sliver so they do not overlap.
    let ground_top = lo.y - 1e-3 * radius;
    let ground = ground(center.x, ground_top, center.z, ground_radius);
    Ok(SceneDesc {
        camera,
        render: RenderDesc::default(),
        materials: vec![MaterialDesc::lambert("ground", [0.5, 0.5, 0.5])],
        lights,
        objects: vec![object, ground],
        environment: Some(EnvironmentDesc::constant(SKY)),
    })
}

/// The scene File > New starts from: the same sky, key light and ground as a model opened
/// alone, a default material, and nothing else, seen as a model of radius 1 at the origin
/// would be.
pub fn empty_scene() -> SceneDesc {
    let ground = ground(0.0, 0.0, 0.0, f64::from(GROUND_RADIUS_SCALE));
    SceneDesc {
        camera: framing_camera(DVec3::new(0.0, 0.5, 0.0), 1.0),
        render: RenderDesc::default(),
        materials: vec![
            MaterialDesc::lambert("ground", [0.5, 0.5, 0.5]),
            MaterialDesc::lambert("default", [0.8, 0.8, 0.8]),
        ],
        lights: vec![key_light()],
        objects: vec![ground],
        environment: Some(EnvironmentDesc::constant(SKY)),
    }
}

/// The ground: a sphere of `radius` (material "ground") whose top is at (x, top, z).
fn ground(x: f64, top: f64, z: f64, radius: f64) -> ObjectDesc {
    ObjectDesc {
        name: Some("ground".into()),
        ..ObjectDesc::sphere([x, top - radius, z], radius as f32, "ground")
    }
}

/// A camera looking at the bounding sphere (`center`, `radius`) from a three-quarter view
/// (35 degrees round from +z toward +x, 25 degrees up), far enough that it fits the frame.
fn framing_camera(center: DVec3, radius: f64) -> CameraDesc {
    let (az, el) = (35f64.to_radians(), 25f64.to_radians());
    let dir = DVec3::new(az.sin() * el.cos(), el.sin(), az.cos() * el.cos());
    let distance = 1.15 * radius / (0.5 * f64::from(VFOV_DEG).to_radians()).sin();
    CameraDesc {
        position: (center + dir * distance).to_array(),
        look_at: center.to_array(),
        up: [0.0, 1.0, 0.0],
        vfov_deg: VFOV_DEG,
        aperture_radius: 0.0,
        focus_distance: None,
    }
}

/// Sunlight from above, front left of the default view.
fn key_light() -> LightDesc {
    LightDesc {
        kind: LightKind::Directional,
        name: Some("key".into()),
        position: None,
        direction: Some((-Vec3::new(-0.5, 1.0, 0.8)).normalize().to_array()),
        radius: None,
        edge_u: None,
        edge_v: None,
        color: [1.0, 1.0, 1.0],
        intensity: KEY_IRRADIANCE,
    }
}
