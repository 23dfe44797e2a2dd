//! A scene for a glTF file opened on its own (`glint model.glb`, `glint render model.glb`):
//! the file as one object, seen by its own first perspective camera or else framed from a
//! three-quarter view, lit by its own punctual lights or else a key light, under a constant
//! sky, standing on a ground (a very large sphere) just below its lowest point. Only the
//! description is made here; the scene builder loads the file as for any scene.

use super::{GltfError, load_gltf_file};
use crate::scene_desc::{
    CameraDesc, EnvironmentDesc, LightDesc, LightKind, MaterialDesc, ObjectDesc, RenderDesc, SceneDesc,
};
use glam::Vec3;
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

/// The scene description for viewing the glTF file at `path` (the object's path is the file
/// name, relative to the file's folder, which the caller uses as the scene's base folder).
pub fn scene_for_model(path: &Path) -> Result<SceneDesc, GltfError> {
    let model = load_gltf_file(path)?;
    let name = path
        .file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    let (lo, hi) = model.bounds().unwrap_or((Vec3::splat(-1.0), Vec3::splat(1.0)));
    let center = 0.5 * (lo + hi);
    let radius = (0.5 * (hi - lo).length()).max(1e-3);
    let camera = match &model.camera {
        Some(c) => CameraDesc {
            position: c.position.to_array(),
            look_at: c.look_at.to_array(),
            up: c.up.to_array(),
            vfov_deg: c.vfov_deg,
            aperture_radius: 0.0,
            focus_distance: None,
        },
        None => framing_camera(center, radius),
    };
    let lights = if model.lights.is_empty() {
        vec![key_light()]
    } else {
        model.lights.clone()
    };
    let mut object = ObjectDesc::mesh(&name, None, crate::scene_desc::Shading::Smooth);
    object.shading = None;
    let ground_radius = GROUND_RADIUS_SCALE * radius;
    // The sphere's top touches the model's lowest point, less a sliver so they do not overlap.
    let ground_top = lo.y - 1e-3 * radius;
    let ground = ObjectDesc {
        name: Some("ground".into()),
        ..ObjectDesc::sphere(
            [center.x, ground_top - ground_radius, center.z],
            ground_radius,
            "ground",
        )
    };
    Ok(SceneDesc {
        camera,
        render: RenderDesc::default(),
        materials: vec![MaterialDesc::lambert("ground", [0.5, 0.5, 0.5])],
        lights,
        objects: vec![object, ground],
        environment: Some(EnvironmentDesc::constant(SKY)),
    })
}

/// A camera looking at the bounding sphere (`center`, `radius`) from a three-quarter view
/// (35 degrees round from +z toward +x, 25 degrees up), far enough that it fits the frame.
fn framing_camera(center: Vec3, radius: f32) -> CameraDesc {
    let (az, el) = (35f32.to_radians(), 25f32.to_radians());
    let dir = Vec3::new(az.sin() * el.cos(), el.sin(), az.cos() * el.cos());
    let distance = 1.15 * radius / (0.5 * VFOV_DEG.to_radians()).sin();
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
