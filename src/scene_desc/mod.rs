//! The scene description: the TOML format exactly as users write it, every field documented
//! in `docs/scene-format.md`. Parsing checks syntax and types only; meaning (ranges, names,
//! finite numbers) is validated once, when a [`crate::scene::Scene`] is built from it.

mod error;
mod locate;
mod parse;

pub use error::{FileLocation, SceneError};
pub use locate::locate_field;
pub use parse::{load_scene_file, parse_scene_str, read_scene_text, save_scene_file, scene_to_toml};

use serde::{Deserialize, Serialize};

/// A position in the scene file: f64, so that a scene at survey coordinates (1e5 to 1e7 from
/// the origin, as CAD, GIS and scanned models are) keeps its detail until the builder takes
/// out a local origin near the camera and converts to the tracer's f32. Directions, sizes and
/// colours stay f32.
pub type Point = [f64; 3];

/// Largest magnitude of a coordinate in a scene file: the tracer's f32 range.
pub const MAX_COORDINATE: f64 = f32::MAX as f64;

/// A whole scene file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneDesc {
    pub camera: CameraDesc,
    #[serde(default)]
    pub render: RenderDesc,
    #[serde(default)]
    pub materials: Vec<MaterialDesc>,
    #[serde(default)]
    pub lights: Vec<LightDesc>,
    #[serde(default)]
    pub objects: Vec<ObjectDesc>,
    /// `[environment]`: light from every direction at infinity; without it, rays that escape
    /// see `render.background`, which lights nothing.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub environment: Option<EnvironmentDesc>,
}

impl SceneDesc {
    /// Whether `self` and `other` differ in their camera alone (every other table equal).
    pub fn same_but_camera(&self, other: &SceneDesc) -> bool {
        // Destructured so that a new table cannot be forgotten here.
        let SceneDesc {
            camera: _,
            render,
            materials,
            lights,
            objects,
            environment,
        } = self;
        *render == other.render
            && *materials == other.materials
            && *lights == other.lights
            && *objects == other.objects
            && *environment == other.environment
    }
}

/// `[environment]`: a constant radiance (`color`) or a latitude-longitude map (`map`), seen by
/// rays that escape in both integrators and lighting the scene in path mode.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnvironmentDesc {
    /// Constant linear RGB radiance from every direction, each >= 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub color: Option<[f32; 3]>,
    /// A latitude-longitude radiance map (Radiance `.hdr` or EXR), relative to the scene file;
    /// Mitsuba 3's `envmap` convention: direction d reads `u = atan2(d.x, -d.z) / 2pi`
    /// (wrapped to [0, 1)), `v = acos(d.y) / pi`, row 0 straight up.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub map: Option<String>,
    /// Scale of the radiance, >= 0. Default 1.
    #[serde(default = "default_one", skip_serializing_if = "is_one")]
    pub intensity: f32,
    /// The map turned about +y by this many degrees (right-handed). Default 0.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub rotate_deg: f32,
}

impl EnvironmentDesc {
    /// A constant sky of radiance `color`.
    pub fn constant(color: [f32; 3]) -> Self {
        Self {
            color: Some(color),
            map: None,
            intensity: 1.0,
            rotate_deg: 0.0,
        }
    }
}

fn default_one() -> f32 {
    1.0
}
fn is_one(v: &f32) -> bool {
    *v == 1.0
}

/// `[camera]`: a pinhole (or thin-lens) perspective camera.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraDesc {
    /// Eye position, world units (f64, like every position in the file: see [`Point`]).
    pub position: Point,
    /// The point the camera looks at; `look_at - position` must be non-zero.
    pub look_at: Point,
    /// Up hint; must not be parallel to the view direction. Default `[0, 1, 0]`.
    #[serde(default = "default_up")]
    pub up: [f32; 3],
    /// Vertical field of view in degrees, in (0, 180). Default 40.
    #[serde(default = "default_vfov")]
    pub vfov_deg: f32,
    /// Thin-lens aperture radius, world units; 0 (default) is a pinhole.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub aperture_radius: f32,
    /// Distance from the eye to the plane in focus; default: distance to `look_at`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub focus_distance: Option<f32>,
}

fn default_up() -> [f32; 3] {
    [0.0, 1.0, 0.0]
}
fn default_vfov() -> f32 {
    40.0
}
fn is_zero(v: &f32) -> bool {
    *v == 0.0
}

/// Global shading override: `auto` uses each mesh's own `shading`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ShadingOverride {
    #[default]
    Auto,
    Flat,
    Smooth,
}

/// A mesh's shading normal: the geometric normal, or the interpolated vertex normals.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Shading {
    #[default]
    Flat,
    Smooth,
}

/// How computed vertex normals weight the faces around a vertex.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NormalWeighting {
    /// By the face's corner angle at the vertex (independent of tessellation; default).
    #[default]
    Angle,
    /// By face area (the paper's "linear combination of face normals").
    Area,
}

/// `[render]`: image size, sampling and recursion settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RenderDesc {
    /// Image width in pixels, 1..=16384. Default 640.
    pub width: u32,
    /// Image height in pixels, 1..=16384. Default 480.
    pub height: u32,
    /// Target samples per pixel of the finished image, >= 1. Default 16.
    pub spp: u32,
    /// Reflection/refraction bounces after the primary hit; 0 = direct light only. Default 8.
    pub max_depth: u32,
    /// Linear RGB radiance seen by rays that miss everything; lights nothing. Default black.
    pub background: [f32; 3],
    /// Global flat/smooth override. Default `auto`.
    pub shading: ShadingOverride,
    /// Seed of the sample sequences. Default 0.
    pub seed: u64,
    /// A branch of the ray tree whose throughput falls below this is not traced. Default 1e-4;
    /// 0 traces every branch to `max_depth`.
    pub min_contribution: f32,
    /// Adaptive sampling: a pixel stops taking samples once its estimated relative error is
    /// below this (after `adaptive_min_spp`). 0 (default) samples every pixel uniformly.
    pub adaptive_threshold: f32,
    /// Minimum samples before adaptive sampling may stop a pixel. Default 4 (the
    /// neighbourhood rule, `adaptive_radius`, is what makes so few safe).
    pub adaptive_min_spp: u32,
    /// Adaptive sampling stops a pixel only when every pixel within this many pixels of it
    /// (a square neighbourhood) has converged too, so an edge whose first samples agree by
    /// chance in one pixel keeps sampling while its neighbours along the edge disagree.
    /// 0 = each pixel on its own estimate. Default 1.
    pub adaptive_radius: u32,
    /// Display exposure in stops (multiplies radiance by 2^ev before sRGB). Default 0.
    pub exposure_ev: f32,
    /// What the image shows: `shaded` (default), `normals`, `geometric_normals`, `depth`,
    /// `albedo` or `cost` (see `tracer::views`).
    pub view: View,
    /// The light transport: `whitted` (default, the paper's recursion) or `path` (path
    /// tracing with next-event estimation and multiple importance sampling).
    #[serde(skip_serializing_if = "Integrator::is_whitted")]
    pub integrator: Integrator,
    /// Path mode: Russian roulette ends paths from this bounce on (unbiased). Default 5.
    #[serde(skip_serializing_if = "is_default_rr_depth")]
    pub rr_depth: u32,
}

/// Which light-transport algorithm renders the shaded view.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Integrator {
    /// Whitted ray tracing: direct light with shadow rays, perfect mirror and dielectric
    /// branches (the course paper's algorithm).
    #[default]
    Whitted,
    /// Unidirectional path tracing (global illumination).
    Path,
}

impl Integrator {
    pub fn is_whitted(&self) -> bool {
        *self == Integrator::Whitted
    }

    pub fn name(self) -> &'static str {
        match self {
            Integrator::Whitted => "whitted",
            Integrator::Path => "path",
        }
    }
}

/// Default `render.rr_depth`.
pub const DEFAULT_RR_DEPTH: u32 = 5;

fn is_default_rr_depth(v: &u32) -> bool {
    *v == DEFAULT_RR_DEPTH
}

/// What the film accumulates: shaded radiance or a diagnostic view of the primary hits.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum View {
    #[default]
    Shaded,
    Normals,
    GeometricNormals,
    Depth,
    Albedo,
    Cost,
}

impl Default for RenderDesc {
    fn default() -> Self {
        Self {
            width: 640,
            height: 480,
            spp: 16,
            max_depth: 8,
            background: [0.0; 3],
            shading: ShadingOverride::Auto,
            seed: 0,
            min_contribution: 1e-4,
            adaptive_threshold: 0.0,
            adaptive_min_spp: 4,
            adaptive_radius: 1,
            exposure_ev: 0.0,
            view: View::Shaded,
            integrator: Integrator::Whitted,
            rr_depth: DEFAULT_RR_DEPTH,
        }
    }
}

/// The local shading model of a material.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MaterialKind {
    #[default]
    Lambert,
    BlinnPhong,
    /// A conductor: `albedo` is the reflectance at normal incidence (Schlick Fresnel), GGX
    /// microfacets with alpha = roughness^2; roughness 0 is a perfect mirror.
    Metal,
    /// A dielectric coat (`ior`, GGX roughness) over a Lambert base (`albedo`), with Mitsuba
    /// 3's `plastic` / `roughplastic` energy bookkeeping (`nonlinear = false`).
    Plastic,
}

/// `[[materials]]`: a named material.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialDesc {
    /// Unique name objects refer to.
    pub name: String,
    /// `lambert` (default) or `blinn_phong`.
    #[serde(default)]
    pub kind: MaterialKind,
    /// Diffuse reflectance, linear RGB, each in [0, 1]. Default 0.8 grey.
    #[serde(default = "default_albedo")]
    pub albedo: [f32; 3],
    /// Blinn-Phong specular colour, linear RGB in [0, 1]. Default 0.04.
    #[serde(default = "default_specular")]
    pub specular: [f32; 3],
    /// Blinn-Phong exponent, in [0, 1e6]. Default 32.
    #[serde(default = "default_shininess")]
    pub shininess: f32,
    /// Weight of the perfect mirror, in [0, 1]. Default 0.
    #[serde(default)]
    pub reflectivity: f32,
    /// Weight of the smooth dielectric, in [0, 1]; `reflectivity + transparency <= 1`. Default 0.
    #[serde(default)]
    pub transparency: f32,
    /// Index of refraction of the inside relative to the outside, > 0. Default 1.5.
    #[serde(default = "default_ior")]
    pub ior: f32,
    /// Exact Fresnel split of the dielectric (true, default), or the paper's F = 0.
    #[serde(default = "default_true")]
    pub fresnel: bool,
    /// Metal and plastic: microfacet roughness in [0, 1] (GGX alpha = roughness^2); 0 is
    /// perfectly smooth. Default 0.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub roughness: f32,
    /// Radiance emitted from the front side (triangle winding, sphere outside) of every
    /// surface with this material, linear RGB, each >= 0. Such objects are lights.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub emission: Option<[f32; 3]>,
    /// Diffuse colour from an image file (PNG, JPEG or EXR; 8/16-bit images are sRGB and
    /// decoded to linear), relative to the scene file, or for MTL materials (`map_Kd`) to the
    /// MTL file. It replaces `albedo` on surfaces with texture coordinates (meshes with `vt`,
    /// and spheres); elsewhere, or when the file cannot be read (a warning), `albedo` is used.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub albedo_texture: Option<String>,
    /// How texture coordinates outside [0, 1] wrap: `repeat` (default) or `clamp`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub texture_wrap: Option<TextureWrap>,
    /// Texture coordinates are mapped to `uv * texture_scale + texture_offset` before the
    /// lookup (MTL `-s` and `-o`); e.g. `[8, 8]` tiles a texture eight times. Default `[1, 1]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub texture_scale: Option<[f32; 2]>,
    /// See `texture_scale`. Default `[0, 0]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub texture_offset: Option<[f32; 2]>,
    /// Metal: the weight of the metal lobe in [0, 1] (default 1); the rest is a plastic of the
    /// same `albedo`, `roughness` and `ior`, blended as glTF's metallic-roughness model is
    /// (its Appendix B: `mix(dielectric, metal, metallic)`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub metallic: Option<f32>,
    /// Metal and plastic: an image whose green channel multiplies `roughness` and whose blue
    /// channel multiplies `metallic`, read as linear data (glTF's metallicRoughnessTexture),
    /// with the albedo texture's wrapping and `texture_scale` / `texture_offset`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub metallic_roughness_texture: Option<String>,
    /// An sRGB image that multiplies `emission` (glTF's emissiveTexture), looked up like the
    /// albedo texture.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub emission_texture: Option<String>,
    /// Alpha-tested cut-outs: where the albedo texture's alpha is below this value (in [0, 1])
    /// the surface is not there, for every ray, shadow rays included (glTF's alphaMode MASK).
    /// Unset (default): opaque everywhere.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alpha_cutoff: Option<f32>,
    /// Meshes: `false` makes the surface invisible from behind (its back faces, by triangle
    /// winding, are culled for every ray, as glTF's `doubleSided = false` asks). Default true.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub double_sided: Option<bool>,
}

/// How a texture lookup outside [0, 1] is brought back into the image.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TextureWrap {
    /// Tile the image (the fractional part of the coordinate).
    #[default]
    Repeat,
    /// Hold the edge texels.
    Clamp,
    /// Tile the image, every other copy mirrored (glTF's `MIRRORED_REPEAT`).
    Mirror,
}

impl MaterialDesc {
    /// A grey Lambert material called `name`.
    pub fn lambert(name: &str, albedo: [f32; 3]) -> Self {
        Self {
            name: name.to_string(),
            kind: MaterialKind::Lambert,
            albedo,
            specular: default_specular(),
            shininess: default_shininess(),
            reflectivity: 0.0,
            transparency: 0.0,
            ior: default_ior(),
            fresnel: true,
            roughness: 0.0,
            emission: None,
            albedo_texture: None,
            texture_wrap: None,
            texture_scale: None,
            texture_offset: None,
            metallic: None,
            metallic_roughness_texture: None,
            emission_texture: None,
            alpha_cutoff: None,
            double_sided: None,
        }
    }
}

fn default_albedo() -> [f32; 3] {
    [0.8; 3]
}
fn default_specular() -> [f32; 3] {
    [0.04; 3]
}
fn default_shininess() -> f32 {
    32.0
}
fn default_ior() -> f32 {
    1.5
}
fn default_true() -> bool {
    true
}

/// The kind of a light.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LightKind {
    Point,
    Directional,
    /// A spherical area light (`position`, `radius`): soft shadows; radius 0 is a point light.
    Sphere,
    /// A one-sided rectangular area light (`position` = centre, `edge_u`, `edge_v`).
    Quad,
}

/// `[[lights]]`. A point light uses `position`, a directional one `direction`, a sphere light
/// `position` and `radius`, a quad light `position`, `edge_u` and `edge_v`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LightDesc {
    pub kind: LightKind,
    /// Optional display name.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Point light position, world units.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub position: Option<Point>,
    /// Directional light: the direction the light travels (need not be unit length).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub direction: Option<[f32; 3]>,
    /// Sphere light radius, >= 0, world units.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radius: Option<f32>,
    /// Quad light edges (full lengths); it emits toward `edge_u x edge_v`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub edge_u: Option<[f32; 3]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub edge_v: Option<[f32; 3]>,
    /// Linear RGB tint, each >= 0. Default white.
    #[serde(default = "default_color")]
    pub color: [f32; 3],
    /// Radiant intensity in W/sr (point, sphere; along the normal for a quad) or irradiance
    /// in W/m^2 (directional), >= 0, times `color`.
    pub intensity: f32,
}

fn default_color() -> [f32; 3] {
    [1.0; 3]
}

/// The kind of an object.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObjectKind {
    Sphere,
    Mesh,
}

/// A uniform or per-axis scale.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Scale {
    Uniform(f32),
    PerAxis([f32; 3]),
}

impl Scale {
    pub fn as_vec(&self) -> [f32; 3] {
        match *self {
            Scale::Uniform(s) => [s; 3],
            Scale::PerAxis(v) => v,
        }
    }
}

/// `[[objects]]`: a sphere (`center`, `radius`) or an OBJ mesh (`path`), with an optional
/// transform applied as scale, then rotation about x, y, z (degrees), then translation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectDesc {
    pub kind: ObjectKind,
    /// Optional display name.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Material name; required for spheres, optional for meshes (overrides the MTL).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub material: Option<String>,
    /// Sphere centre (object space), world units.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub center: Option<Point>,
    /// Sphere radius, > 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radius: Option<f32>,
    /// Mesh OBJ path, relative to the scene file or absolute.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub path: Option<String>,
    /// Mesh shading, `flat` (default) or `smooth`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shading: Option<Shading>,
    /// Computed vertex normals: `angle` (default) or `area` weighting.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub normal_weighting: Option<NormalWeighting>,
    /// Meshes only, opt-in: start shadow rays from the point lifted onto the curved surface
    /// the vertex normals describe (Hanika, "Hacking the Shadow Terminator", Ray Tracing Gems
    /// II ch. 4), which removes the faceted dark band near the terminator of coarse smooth
    /// meshes. Default false (shadow rays leave from the flat triangle).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub terminator_fix: Option<bool>,
    /// `false` hides the object: it is not rendered, hit or lit by (an emissive one lights
    /// nothing), and stays in the file. Default true.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub visible: Option<bool>,
    /// Translation, applied last.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub translate: Option<Point>,
    /// Rotation in degrees about x, then y, then z.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rotate_deg: Option<[f32; 3]>,
    /// Scale, applied first; each factor non-zero. Spheres accept uniform scale only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scale: Option<Scale>,
}

impl ObjectDesc {
    /// A sphere object with no transform.
    pub fn sphere(center: Point, radius: f32, material: &str) -> Self {
        Self {
            kind: ObjectKind::Sphere,
            name: None,
            material: Some(material.to_string()),
            center: Some(center),
            radius: Some(radius),
            path: None,
            shading: None,
            normal_weighting: None,
            terminator_fix: None,
            visible: None,
            translate: None,
            rotate_deg: None,
            scale: None,
        }
    }

    /// A mesh object loaded from `path`, with no transform.
    pub fn mesh(path: &str, material: Option<&str>, shading: Shading) -> Self {
        Self {
            kind: ObjectKind::Mesh,
            name: None,
            material: material.map(str::to_string),
            center: None,
            radius: None,
            path: Some(path.to_string()),
            shading: Some(shading),
            normal_weighting: None,
            terminator_fix: None,
            visible: None,
            translate: None,
            rotate_deg: None,
            scale: None,
        }
    }

    /// A name to show for object number `index`.
    pub fn display_name(&self, index: usize) -> String {
        if let Some(n) = &self.name {
            return n.clone();
        }
        match self.kind {
            ObjectKind::Sphere => format!("sphere {index}"),
            ObjectKind::Mesh => {
                let file = self
                    .path
                    .as_deref()
                    .and_then(|p| std::path::Path::new(p).file_stem())
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_else(|| "mesh".into());
                format!("{file} {index}")
            }
        }
    }
}
