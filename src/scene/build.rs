//! Building a [`Scene`] from a [`SceneDesc`]: the single place where descriptions are
//! validated (finite numbers, ranges, resolvable names, normalisable vectors), so that every
//! later stage is infallible. Meshes are cached by path and modification time, and the whole
//! geometry is reused when no object's shape changed.

use super::emitters::Emitters;
use super::environment::Environment;
use super::geometry::{Geometry, ObjectShape};
use super::gltf::{GltfModel, is_gltf_path, load_gltf_file};
use super::hit_filter::HitFilter;
use super::instance::BlasCache;
use super::light::QuadLight;
use super::material::Cutout;
use super::obj::{ObjLimits, ObjMesh, load_obj_bytes, load_obj_file_with};
use super::texture::{Texture, TextureMap, TextureRead, load_radiance_image};
use super::transform::{Transform, local_origin};
use super::{Camera, Light, Material, RenderSettings, Scene};
use crate::scene_desc::{
    LightKind, MAX_COORDINATE, MaterialKind, NormalWeighting, ObjectDesc, ObjectKind, Point, Scale, SceneDesc,
    SceneError, Shading, ShadingOverride, parse_scene_str, read_scene_text,
};
use glam::{DVec3, Mat3, Vec2, Vec3};
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::SystemTime;

/// Largest image side, and largest pixel count, Glint accepts.
pub const MAX_IMAGE_SIDE: u32 = 16384;
pub const MAX_PIXELS: u64 = 8192 * 8192;
/// Bytes a rendered pixel needs: the film's accumulator (40) plus the linear image and its
/// encoded copy when written (12 + 12); for the memory figure in resolution errors.
pub const RENDER_BYTES_PER_PIXEL: u64 = 64;

/// Checks an image size against [`MAX_IMAGE_SIDE`] and [`MAX_PIXELS`]; the message of a
/// refused size states the memory it would need, so the user sees why.
pub fn check_resolution(width: u32, height: u32) -> Result<(), String> {
    if width == 0 || height == 0 {
        return Err(format!(
            "{width}x{height}: width and height must each be at least 1 pixel"
        ));
    }
    let pixels = width as u64 * height as u64;
    if width > MAX_IMAGE_SIDE || height > MAX_IMAGE_SIDE || pixels > MAX_PIXELS {
        let gib = (pixels * RENDER_BYTES_PER_PIXEL) as f64 / (1u64 << 30) as f64;
        return Err(format!(
            "{width}x{height} would need {gib:.1} GiB of memory to render; the limits are \
             {MAX_IMAGE_SIDE} pixels a side and {MAX_PIXELS} pixels in all"
        ));
    }
    Ok(())
}

/// Where a description came from: the file named in messages, the folder relative paths are
/// resolved against, and the text (to find line numbers of validation errors).
#[derive(Clone, Debug, Default)]
pub struct SceneSource {
    pub file: PathBuf,
    pub base_dir: PathBuf,
    pub text: Option<String>,
}

impl SceneSource {
    /// Reads and parses a scene file; a model file (glTF or OBJ) opens as a scene made for
    /// it (see [`super::model_scene::scene_for_model`]).
    pub fn read(path: &Path) -> Result<(SceneDesc, SceneSource), SceneError> {
        if super::model_scene::is_model_path(path) {
            let desc = super::model_scene::scene_for_model(path).map_err(|e| SceneError::Field {
                path: path.to_path_buf(),
                at: None,
                field: String::new(),
                message: if path.exists() {
                    e.to_string()
                } else {
                    "file not found".into()
                },
            })?;
            return Ok((desc, SceneSource::for_file(path, None)));
        }
        // One read: the text used for line numbers is exactly the text that was parsed.
        let text = read_scene_text(path)?;
        let desc = parse_scene_str(&text, path)?;
        Ok((desc, SceneSource::for_file(path, Some(text))))
    }

    pub fn for_file(path: &Path, text: Option<String>) -> Self {
        let base_dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Self {
            file: path.to_path_buf(),
            base_dir,
            text,
        }
    }

    /// Where `field` is written in the scene file's text, when the text is known.
    fn locate(&self, field: &str) -> Option<crate::scene_desc::FileLocation> {
        self.text
            .as_deref()
            .and_then(|t| crate::scene_desc::locate_field(t, field))
    }

    fn err(&self, field: &str, message: impl Into<String>) -> SceneError {
        SceneError::Field {
            path: self.file.clone(),
            at: self.locate(field),
            field: field.to_string(),
            message: message.into(),
        }
    }

    /// A mesh file `mesh_path` named by `field` could not be loaded (`line` in it, if known).
    fn mesh_err(&self, field: &str, mesh_path: &Path, line: Option<usize>, message: String) -> SceneError {
        SceneError::Mesh {
            path: self.file.clone(),
            at: self.locate(field),
            field: field.to_string(),
            mesh_path: mesh_path.to_path_buf(),
            line,
            message,
        }
    }
}

/// A decoded environment map: the file's modification time, the bits of the intensity and
/// rotation it was built for, and the map (or why it could not be read).
type CachedEnvironment = (Option<SystemTime>, u32, u32, Result<Arc<Environment>, String>);

/// Builds scenes, caching loaded meshes and the last geometry between builds.
#[derive(Default)]
pub struct SceneBuilder {
    meshes: HashMap<PathBuf, (Option<SystemTime>, Arc<ObjMesh>)>,
    /// Loaded glTF files by path and modification time (their meshes' `Arc`s keep the BLAS
    /// cache hitting across builds).
    gltf_models: HashMap<PathBuf, (Option<SystemTime>, Arc<GltfModel>)>,
    /// Decoded textures (or why they could not be read) by path and modification time, so
    /// a material edit does not decode its image again.
    textures: HashMap<(PathBuf, TextureRead), (Option<SystemTime>, TextureLoad)>,
    last_geometry: Option<(Vec<String>, Arc<Geometry>)>,
    /// Mesh BVHs kept across builds: a transform edit rebuilds only the top level.
    blas: BlasCache,
    /// Environment maps by path and modification time, with the intensity and rotation
    /// they were built for: a material edit does not decode or re-tabulate the sky.
    environments: HashMap<PathBuf, CachedEnvironment>,
    /// Whether small sphere sets skip the BVH (on by default; off only to test the skip).
    pub disable_sphere_linear: bool,
    /// Whether a few mesh instances skip the top-level BVH (on by default; off only to test
    /// the skip).
    pub disable_instance_linear: bool,
    /// Walk untransformed meshes one by one instead of through their merged BVH (see
    /// `geometry::Merged`; for tests and the skips bench).
    pub disable_instance_merge: bool,
    /// Whether the scene is built at the file's own origin instead of a local one near the
    /// camera (off by default; on only to show what the local origin fixes).
    pub disable_local_origin: bool,
    /// Called while a mesh file is read with its path and the fraction read, in [0, 1]
    /// (about every 1% of a large file). None (default): no progress reports.
    pub load_progress: Option<LoadProgress>,
}

/// The file behind a mesh object: an OBJ mesh, or a glTF file's meshes and materials.
#[derive(Clone)]
enum MeshSource {
    Obj(Arc<ObjMesh>),
    Gltf(Arc<GltfModel>),
}

impl MeshSource {
    fn has_texcoords(&self) -> bool {
        match self {
            MeshSource::Obj(m) => !m.texcoords.is_empty(),
            MeshSource::Gltf(g) => g.has_texcoords(),
        }
    }
}

/// A decoded texture (None: an alpha channel the image lacks), or why it could not be read.
type TextureLoad = Result<Option<Arc<Texture>>, String>;

/// A mesh-loading progress callback: the file and the fraction of it read.
pub type LoadProgress = Arc<dyn Fn(&Path, f64) + Send + Sync>;

impl SceneBuilder {
    /// `prev` (built from `prev_desc` read through `prev_src`) with `desc`'s camera: the scene
    /// [`Self::build`] would give for `desc`, without validating or placing anything else (the
    /// camera reaches a scene only through its validation and the local origin). None, to
    /// build anew, unless `desc` differs from `prev_desc` in its camera alone and is read from
    /// the same folder, and the camera stays at the same local origin (where it moves, every
    /// position of the scene moves with it).
    pub fn with_camera(
        &self,
        (prev, prev_desc, prev_src): (&Scene, &SceneDesc, &SceneSource),
        desc: &SceneDesc,
        src: &SceneSource,
    ) -> Option<Result<Scene, SceneError>> {
        if !desc.same_but_camera(prev_desc) || src.base_dir != prev_src.base_dir {
            return None;
        }
        let (w, h) = (prev.settings.width, prev.settings.height);
        match validate_camera(desc, src, w, h, !self.disable_local_origin) {
            Err(e) => Some(Err(e)),
            Ok((camera, origin)) => (origin == prev.origin).then(|| {
                Ok(Scene {
                    camera,
                    load_seconds: 0.0,
                    ..prev.clone()
                })
            }),
        }
    }

    /// Validates `desc` and builds the scene, reusing cached meshes and geometry.
    pub fn build(&mut self, desc: &SceneDesc, src: &SceneSource) -> Result<Scene, SceneError> {
        let settings = validate_render(desc, src)?;
        let (camera, origin) = validate_camera(desc, src, settings.width, settings.height, !self.disable_local_origin)?;
        let mut materials = validate_materials(desc, src)?;
        let mut warnings = Vec::new();
        for (i, (m, d)) in materials.iter_mut().zip(&desc.materials).enumerate() {
            self.load_material_textures(m, d, &src.base_dir, &format!("materials[{i}]"), &mut warnings);
        }
        let lights = validate_lights(desc, src, origin)?;
        let environment = self.environment(desc, src, &mut warnings)?;
        let material_index: HashMap<&str, u32> = desc
            .materials
            .iter()
            .enumerate()
            .map(|(i, m)| (m.name.as_str(), i as u32))
            .collect();
        check_unique_names(desc, src)?;

        let load_start = std::time::Instant::now();
        let mut shapes = Vec::with_capacity(desc.objects.len());
        let mut keys = Vec::with_capacity(desc.objects.len());
        let mut object_material = Vec::with_capacity(desc.objects.len());
        let mut meshes_of_objects = Vec::with_capacity(desc.objects.len());
        let mut object_smooth = Vec::with_capacity(desc.objects.len());
        let mut object_terminator_fix = Vec::with_capacity(desc.objects.len());
        for (i, o) in desc.objects.iter().enumerate() {
            let field = format!("objects[{i}]");
            let mat = match &o.material {
                Some(name) => Some(*material_index.get(name.as_str()).ok_or_else(|| {
                    src.err(
                        &format!("{field}.material"),
                        format!("no material named \"{name}\" (materials: {})", list_names(desc)),
                    )
                })?),
                None => None,
            };
            object_material.push(mat);
            let (shape, key, mesh) = self.validate_object(o, &field, src, origin, &mut warnings)?;
            // A hidden object is validated (and its mesh stays cached, so showing it again is
            // instant) but places nothing.
            let (shape, key) = if o.visible == Some(false) {
                let hidden = ObjectShape::MeshGroup {
                    parts: Vec::new(),
                    materials: 0,
                    weighting: NormalWeighting::Angle,
                };
                (hidden, format!("hidden {key}"))
            } else {
                (shape, key)
            };
            if let (Some(m), Some(mesh)) = (mat, &mesh)
                && materials[m as usize].albedo_map.is_some()
                && !mesh.has_texcoords()
            {
                warnings.push(format!(
                    "{field}: material \"{}\" has an albedo_texture, but the mesh has no texture coordinates \
                     (vt); its albedo is used",
                    materials[m as usize].name
                ));
            }
            shapes.push(shape);
            keys.push(key);
            object_terminator_fix.push(o.terminator_fix.unwrap_or(false));
            // glTF normals are meant to be interpolated (a flat-shaded export splits its
            // vertices), so a glTF file is smooth unless the object says otherwise.
            let own = match (o.shading, &mesh) {
                (Some(s), _) => s == Shading::Smooth,
                (None, Some(MeshSource::Gltf(_))) => true,
                (None, _) => false,
            };
            object_smooth.push(match settings.shading {
                ShadingOverride::Auto => own,
                ShadingOverride::Flat => false,
                ShadingOverride::Smooth => true,
            });
            meshes_of_objects.push(mesh);
        }
        let load_seconds = load_start.elapsed().as_secs_f64();

        let geometry = match &self.last_geometry {
            Some((k, g))
                if *k == keys
                    && g.spheres_linear != self.disable_sphere_linear
                    && g.instances_linear != self.disable_instance_linear
                    && g.instances_merged != self.disable_instance_merge =>
            {
                g.clone()
            }
            _ => {
                let mut g = Geometry::build_cached(&shapes, &mut self.blas);
                self.blas.retain_used(&g.instances);
                g.spheres_linear = !self.disable_sphere_linear;
                g.instances_linear = !self.disable_instance_linear;
                g.instances_merged = !self.disable_instance_merge;
                let g = Arc::new(g);
                self.last_geometry = Some((keys, g.clone()));
                g
            }
        };

        // Resolve material slots: the object's scene material, else its MTL material, else
        // the default grey (added once, only if needed).
        let mut mtl_index: HashMap<(u32, u32), u32> = HashMap::new();
        let mut default_index = None;
        let mut slot_material = Vec::with_capacity(geometry.slots.len());
        for slot in &geometry.slots {
            let oi = slot.object as usize;
            let m = match (object_material[oi], slot.mtl, &meshes_of_objects[oi]) {
                (Some(m), _, _) => m,
                (None, Some(k), Some(MeshSource::Gltf(model))) => match mtl_index.get(&(slot.object, k)) {
                    Some(&m) => m,
                    None => {
                        let gm = &model.materials[k as usize];
                        let mut mat = gm.material();
                        mat.name = format!("{}:{}", desc.objects[oi].display_name(oi), mat.name);
                        materials.push(mat);
                        let m = (materials.len() - 1) as u32;
                        mtl_index.insert((slot.object, k), m);
                        m
                    }
                },
                (None, Some(k), Some(MeshSource::Obj(mesh))) => match mtl_index.get(&(slot.object, k)) {
                    Some(&m) => m,
                    None => {
                        let mtl = &mesh.materials[k as usize];
                        let mut mat = Material::from_desc(mtl);
                        mat.name = format!("{}:{}", desc.objects[oi].display_name(oi), mat.name);
                        // map_Kd paths are relative to the OBJ's folder (see the obj module).
                        let mesh_dir = desc.objects[oi]
                            .path
                            .as_deref()
                            .and_then(|p| src.base_dir.join(p).parent().map(Path::to_path_buf))
                            .unwrap_or_default();
                        let label = format!("objects[{oi}] material \"{}\"", mtl.name);
                        self.load_material_textures(&mut mat, mtl, &mesh_dir, &label, &mut warnings);
                        materials.push(mat);
                        let m = (materials.len() - 1) as u32;
                        mtl_index.insert((slot.object, k), m);
                        m
                    }
                },
                _ => *default_index.get_or_insert_with(|| {
                    materials.push(Material::default_grey());
                    (materials.len() - 1) as u32
                }),
            };
            slot_material.push(m);
        }
        if let Some(w) = branching_warning(&settings, &materials) {
            warnings.push(w);
        }
        let emitters = Arc::new(Emitters::build(&geometry, &slot_material, &materials));
        let hit_filter = HitFilter::build(&geometry, &slot_material, &materials).map(Arc::new);

        Ok(Scene {
            camera,
            origin,
            settings,
            materials,
            slot_material,
            object_smooth,
            object_terminator_fix,
            lights,
            environment,
            emitters,
            geometry,
            hit_filter,
            load_seconds,
            warnings,
            revisions: None,
        })
    }

    fn validate_object(
        &mut self,
        o: &ObjectDesc,
        field: &str,
        src: &SceneSource,
        origin: DVec3,
        warnings: &mut Vec<String>,
    ) -> Result<(ObjectShape, String, Option<MeshSource>), SceneError> {
        let forbid = |present: bool, key: &str, kind: &str| -> Result<(), SceneError> {
            if present {
                Err(src.err(
                    &format!("{field}.{key}"),
                    format!("`{key}` is not used by a {kind}; remove it"),
                ))
            } else {
                Ok(())
            }
        };
        let translate = point(o.translate.unwrap_or([0.0; 3]), &format!("{field}.translate"), src)?;
        let rotate = finite3(o.rotate_deg.unwrap_or([0.0; 3]), &format!("{field}.rotate_deg"), src)?;
        let scale = o.scale.unwrap_or(Scale::Uniform(1.0)).as_vec();
        let scale_field = format!("{field}.scale");
        let scale = finite3(scale, &scale_field, src)?;
        if scale
            .to_array()
            .iter()
            .any(|&s| s == 0.0 || s.abs() < 1e-12 || s.abs() > 1e12)
        {
            return Err(src.err(
                &scale_field,
                "each scale factor must be non-zero (magnitude within 1e-12..1e12)",
            ));
        }
        // Relative to the scene's origin; a mesh far from its own origin is placed again below.
        let transform = Transform::placed(scale, rotate, translate, origin, DVec3::ZERO);
        match o.kind {
            ObjectKind::Sphere => {
                forbid(o.path.is_some(), "path", "sphere")?;
                forbid(o.shading.is_some(), "shading", "sphere")?;
                forbid(o.normal_weighting.is_some(), "normal_weighting", "sphere")?;
                forbid(o.terminator_fix.is_some(), "terminator_fix", "sphere")?;
                if o.material.is_none() {
                    return Err(src.err(&format!("{field}.material"), "a sphere needs a `material`"));
                }
                let center = point(
                    o.center
                        .ok_or_else(|| src.err(&format!("{field}.center"), "a sphere needs a `center`"))?,
                    &format!("{field}.center"),
                    src,
                )?;
                let rf = format!("{field}.radius");
                let radius = o.radius.ok_or_else(|| src.err(&rf, "a sphere needs a `radius`"))?;
                if !radius.is_finite() || radius <= 0.0 {
                    return Err(src.err(&rf, format!("radius must be a finite number > 0, got {radius}")));
                }
                if (scale.x.abs() - scale.y.abs()).abs() > 1e-6 * scale.x.abs()
                    || (scale.x.abs() - scale.z.abs()).abs() > 1e-6 * scale.x.abs()
                {
                    return Err(src.err(
                        &scale_field,
                        "a sphere takes a uniform scale only (a non-uniformly scaled sphere is an ellipsoid; use a mesh)",
                    ));
                }
                let world_center = Transform::placed_point(scale, rotate, translate, origin, center);
                let world_radius = radius * scale.x.abs();
                if !world_center.is_finite() || !world_radius.is_finite() || world_radius <= 0.0 {
                    return Err(src.err(field, "the transformed sphere is not finite"));
                }
                let object_from_world = Mat3::from_mat4(transform.world_from_object).inverse();
                let key = format!("sphere {world_center:?} {world_radius:?} {object_from_world:?}");
                Ok((
                    ObjectShape::Sphere {
                        center: world_center,
                        radius: world_radius,
                        object_from_world,
                    },
                    key,
                    None,
                ))
            }
            ObjectKind::Mesh => {
                forbid(o.center.is_some(), "center", "mesh")?;
                forbid(o.radius.is_some(), "radius", "mesh")?;
                let pf = format!("{field}.path");
                let rel = o
                    .path
                    .as_deref()
                    .ok_or_else(|| src.err(&pf, "a mesh needs a `path` to an OBJ or glTF file"))?;
                if rel.trim().is_empty() {
                    return Err(src.err(&pf, "the mesh path is empty"));
                }
                let path = src.base_dir.join(rel);
                let weighting = o.normal_weighting.unwrap_or(NormalWeighting::Angle);
                if is_gltf_path(&path) {
                    let model = self.load_gltf(&path, src, &pf)?;
                    for w in &model.warnings {
                        warnings.push(format!("{}: {w}", path.display()));
                    }
                    for m in &model.meshes {
                        for w in &m.warnings {
                            warnings.push(format!("{}: {w}", path.display()));
                        }
                    }
                    let parts = model
                        .instances
                        .iter()
                        .map(|inst| {
                            // A root mesh keeps the object's transform bit for bit (a product
                            // with the identity could turn -0 into +0).
                            let t = if inst.world_from_mesh == glam::DMat4::IDENTITY {
                                transform
                            } else {
                                Transform::placed_within(scale, rotate, translate, origin, inst.world_from_mesh)
                            };
                            (model.meshes[inst.mesh].clone(), t)
                        })
                        .collect();
                    let mtime = std::fs::metadata(&path).and_then(|m| m.modified()).ok();
                    let key = format!(
                        "gltf {} {mtime:?} {weighting:?} {:?}",
                        path.display(),
                        transform.world_from_object
                    );
                    let shape = ObjectShape::MeshGroup {
                        parts,
                        materials: model.materials.len(),
                        weighting,
                    };
                    return Ok((shape, key, Some(MeshSource::Gltf(model))));
                }
                let mesh = self.load_mesh(&path, src, &pf)?;
                let transform = Transform::placed(scale, rotate, translate, origin, mesh.origin);
                for w in &mesh.warnings {
                    warnings.push(format!("{}: {w}", path.display()));
                }
                let mtime = std::fs::metadata(&path).and_then(|m| m.modified()).ok();
                let key = format!(
                    "mesh {} {mtime:?} {weighting:?} {:?}",
                    path.display(),
                    transform.world_from_object
                );
                Ok((
                    ObjectShape::Mesh {
                        mesh: mesh.clone(),
                        transform,
                        weighting,
                    },
                    key,
                    Some(MeshSource::Obj(mesh)),
                ))
            }
        }
    }

    /// The diffuse texture a material asks for, resolved against `dir`; None (with a warning
    /// naming `label` and the file) when it cannot be read, so the material keeps its albedo.
    /// Loads a material's textures (`albedo_texture`, `metallic_roughness_texture`,
    /// `emission_texture`, and the albedo texture's alpha for `alpha_cutoff`) into `m`, paths
    /// relative to `dir`. A file that cannot be read is a warning naming it, and the
    /// material's constant value stands in.
    fn load_material_textures(
        &mut self,
        m: &mut Material,
        d: &crate::scene_desc::MaterialDesc,
        dir: &Path,
        label: &str,
        warnings: &mut Vec<String>,
    ) {
        let lookup = |texture| TextureMap {
            texture,
            wrap: [d.texture_wrap.unwrap_or_default(); 2],
            scale: Vec2::from(d.texture_scale.unwrap_or([1.0, 1.0])),
            offset: Vec2::from(d.texture_offset.unwrap_or([0.0, 0.0])),
        };
        let mut load = |key: &str, rel: &Option<String>, kind: TextureRead, instead: &str| {
            let path = dir.join(rel.as_deref()?);
            match self.texture(&path, kind) {
                Ok(t) => t,
                Err(why) => {
                    warnings.push(format!("{label}: {key} {}: {why}; {instead}", path.display()));
                    None
                }
            }
        };
        m.albedo_map = load(
            "albedo_texture",
            &d.albedo_texture,
            TextureRead::Colour,
            "the albedo colour is used instead",
        )
        .map(lookup);
        if let Some(cutoff) = d.alpha_cutoff {
            // A texture that failed to load has been warned about already.
            let alpha = if m.albedo_map.is_some() {
                load(
                    "albedo_texture",
                    &d.albedo_texture,
                    TextureRead::Alpha,
                    "the surface is opaque",
                )
            } else {
                None
            };
            m.cutout = Some(Cutout {
                cutoff,
                alpha: 1.0,
                map: alpha.map(lookup),
            });
        }
        if let Some(t) = load(
            "metallic_roughness_texture",
            &d.metallic_roughness_texture,
            TextureRead::Data,
            "the material's roughness and metallic are used",
        ) {
            // Green scales roughness and blue metallic, as in glTF.
            let factor = Vec3::new(1.0, d.roughness, m.metallic.max(0.0));
            m.set_surface_map(lookup(Arc::new(t.scaled(factor))));
        }
        if let Some(t) = load(
            "emission_texture",
            &d.emission_texture,
            TextureRead::Colour,
            "the emission colour is used",
        ) {
            let e = m.emission;
            m.set_emission_map(lookup(Arc::new(t.scaled(e))));
        }
    }

    /// A decoded texture file of the given kind, cached by path and modification time; Ok(None)
    /// for an alpha channel the image does not have.
    fn texture(&mut self, path: &Path, kind: TextureRead) -> Result<Option<Arc<Texture>>, String> {
        let mtime = std::fs::metadata(path).and_then(|m| m.modified()).ok();
        let key = (path.to_path_buf(), kind);
        if let Some((t, r)) = self.textures.get(&key)
            && *t == mtime
            && mtime.is_some()
        {
            return r.clone();
        }
        let r = Texture::load_for(path, kind);
        self.textures.insert(key, (mtime, r.clone()));
        r
    }

    /// The scene's `[environment]`, validated; a map that cannot be read is a warning (naming
    /// the file) and the environment is black, as a missing texture leaves the albedo.
    fn environment(
        &mut self,
        desc: &SceneDesc,
        src: &SceneSource,
        warnings: &mut Vec<String>,
    ) -> Result<Option<Arc<Environment>>, SceneError> {
        let Some(e) = &desc.environment else {
            return Ok(None);
        };
        let intensity = in_range(e.intensity, 0.0, 1e9, "environment.intensity", src)?;
        if !e.rotate_deg.is_finite() || e.rotate_deg.abs() > 1e6 {
            return Err(src.err(
                "environment.rotate_deg",
                format!("must be a finite angle within +-1e6 degrees, got {}", e.rotate_deg),
            ));
        }
        match (&e.color, &e.map) {
            (Some(_), Some(_)) => Err(src.err(
                "environment.map",
                "give either `color` (a constant sky) or `map` (an image), not both",
            )),
            (None, None) => Err(src.err(
                "environment",
                "an [environment] needs `color = [r, g, b]` or `map = \"sky.exr\"`",
            )),
            (Some(c), None) => {
                let c = color(*c, 1e9, "environment.color", src)?;
                Ok(Some(Arc::new(Environment::constant(c * intensity))))
            }
            (None, Some(rel)) => {
                if rel.trim().is_empty() {
                    return Err(src.err("environment.map", "the map path is empty"));
                }
                let path = src.base_dir.join(rel);
                let mtime = std::fs::metadata(&path).and_then(|m| m.modified()).ok();
                let key = (mtime, intensity.to_bits(), e.rotate_deg.to_bits());
                let cached = self
                    .environments
                    .get(&path)
                    .filter(|(t, i, r, _)| (*t, *i, *r) == key && mtime.is_some());
                let built = match cached {
                    Some((_, _, _, r)) => r.clone(),
                    None => {
                        let r = load_environment_map(&path, intensity, e.rotate_deg, warnings).map(Arc::new);
                        self.environments.insert(path.clone(), (key.0, key.1, key.2, r.clone()));
                        r
                    }
                };
                match built {
                    Ok(env) => Ok(Some(env)),
                    Err(why) => {
                        warnings.push(format!(
                            "environment.map {}: {why}; the environment is black",
                            path.display()
                        ));
                        Ok(Some(Arc::new(Environment::constant(Vec3::ZERO))))
                    }
                }
            }
        }
    }

    /// A glTF file, from the cache while its modification time is unchanged.
    fn load_gltf(&mut self, path: &Path, src: &SceneSource, field: &str) -> Result<Arc<GltfModel>, SceneError> {
        let mtime = std::fs::metadata(path).and_then(|m| m.modified()).ok();
        if let Some((t, m)) = self.gltf_models.get(path)
            && *t == mtime
            && mtime.is_some()
        {
            return Ok(m.clone());
        }
        let model = load_gltf_file(path).map_err(|e| {
            let message = if path.exists() {
                e.to_string()
            } else {
                "file not found".into()
            };
            src.mesh_err(field, path, None, message)
        })?;
        let model = Arc::new(model);
        self.gltf_models.insert(path.to_path_buf(), (mtime, model.clone()));
        Ok(model)
    }

    fn load_mesh(&mut self, path: &Path, src: &SceneSource, field: &str) -> Result<Arc<ObjMesh>, SceneError> {
        let mtime = std::fs::metadata(path).and_then(|m| m.modified()).ok();
        if let Some((t, m)) = self.meshes.get(path)
            && *t == mtime
        {
            return Ok(m.clone());
        }
        let mesh_err = |line, message| src.mesh_err(field, path, line, message);
        let loaded = if path.exists() {
            let progress = |f: f64| {
                if let Some(cb) = &self.load_progress {
                    cb(path, f);
                }
            };
            load_obj_file_with(path, &ObjLimits::default(), &progress)
        } else if let Some(bytes) = super::assets::embedded_asset(path) {
            load_obj_bytes(bytes, &|_| None)
        } else {
            return Err(mesh_err(None, "file not found".into()));
        };
        let mesh = Arc::new(loaded.map_err(|e| mesh_err(e.line, e.message))?);
        self.meshes.insert(path.to_path_buf(), (mtime, mesh.clone()));
        Ok(mesh)
    }
}

/// Reads a lat-long radiance map; texels that are negative or not finite read as black (with
/// a warning counting them).
fn load_environment_map(
    path: &Path,
    intensity: f32,
    rotate_deg: f32,
    warnings: &mut Vec<String>,
) -> Result<Environment, String> {
    let (w, h, mut texels) = load_radiance_image(path)?;
    if h < 2 {
        return Err(format!(
            "{w}x{h} texels: a latitude-longitude map needs at least 2 rows"
        ));
    }
    let mut bad = 0usize;
    for t in &mut texels {
        if !t.is_finite() || t.min_element() < 0.0 {
            *t = Vec3::ZERO;
            bad += 1;
        }
    }
    if bad > 0 {
        warnings.push(format!(
            "environment.map {}: {bad} texels were negative or not finite and read as black",
            path.display()
        ));
    }
    Ok(Environment::map(w as usize, h as usize, texels, intensity, rotate_deg))
}

/// Depth beyond which an unpruned ray tree (2^depth branches) is worth a warning.
const UNPRUNED_DEPTH_WARNING: u32 = 12;

/// Largest `render.adaptive_radius`: a (2r+1)^2 neighbourhood is read for every stopped pixel
/// of every sample pass.
pub const MAX_ADAPTIVE_RADIUS: u32 = 8;

/// A dielectric splits every hit into a reflected and a refracted branch; with no
/// contribution cutoff, both are traced to `max_depth`, so a sample can cost 2^max_depth rays.
/// Valid, but slow enough to look like a hang, so the user is told.
fn branching_warning(settings: &RenderSettings, materials: &[Material]) -> Option<String> {
    let splits = materials.iter().any(|m| m.transparency > 0.0);
    (splits && settings.min_contribution == 0.0 && settings.max_depth > UNPRUNED_DEPTH_WARNING).then(|| {
        format!(
            "render.min_contribution = 0 with max_depth = {} and a transparent material: every reflected and \
             refracted branch is traced, up to 2^{} rays a sample; if the render is too slow, set \
             min_contribution (default 1e-4) or lower max_depth",
            settings.max_depth, settings.max_depth
        )
    })
}

fn list_names(desc: &SceneDesc) -> String {
    if desc.materials.is_empty() {
        return "none defined".into();
    }
    desc.materials
        .iter()
        .map(|m| m.name.as_str())
        .collect::<Vec<_>>()
        .join(", ")
}

/// A position of the file (f64), finite and within [`MAX_COORDINATE`].
fn point(v: Point, field: &str, src: &SceneSource) -> Result<DVec3, SceneError> {
    all_finite(v, f64::is_finite, field, src)?;
    if let Some(k) = v.iter().position(|c| c.abs() > MAX_COORDINATE) {
        return Err(src.err(
            field,
            format!(
                "component {k} is {:e}; coordinates must be within +-{MAX_COORDINATE:e}",
                v[k]
            ),
        ));
    }
    Ok(DVec3::from(v))
}

/// `p` relative to the scene's local origin, in the tracer's f32.
fn relative(p: DVec3, origin: DVec3, field: &str, src: &SceneSource) -> Result<Vec3, SceneError> {
    let r = (p - origin).as_vec3();
    if !r.is_finite() {
        return Err(src.err(field, "too far from the camera for the tracer's f32 coordinates"));
    }
    Ok(r)
}

/// An error naming the first component of `v` that is not finite, if one is not.
fn all_finite<T: Copy + std::fmt::Display>(
    v: [T; 3],
    finite: fn(T) -> bool,
    field: &str,
    src: &SceneSource,
) -> Result<(), SceneError> {
    match v.iter().position(|&c| !finite(c)) {
        Some(k) => Err(src.err(field, format!("component {k} is {}; every number must be finite", v[k]))),
        None => Ok(()),
    }
}

fn finite3(v: [f32; 3], field: &str, src: &SceneSource) -> Result<Vec3, SceneError> {
    all_finite(v, f32::is_finite, field, src)?;
    Ok(Vec3::from(v))
}

fn in_range(v: f32, lo: f32, hi: f32, field: &str, src: &SceneSource) -> Result<f32, SceneError> {
    if !v.is_finite() || v < lo || v > hi {
        return Err(src.err(field, format!("must be a number in [{lo}, {hi}], got {v}")));
    }
    Ok(v)
}

fn color(v: [f32; 3], max: f32, field: &str, src: &SceneSource) -> Result<Vec3, SceneError> {
    let c = finite3(v, field, src)?;
    if c.min_element() < 0.0 || c.max_element() > max {
        return Err(src.err(field, format!("each component must be in [0, {max}], got {v:?}")));
    }
    Ok(c)
}

fn validate_render(desc: &SceneDesc, src: &SceneSource) -> Result<RenderSettings, SceneError> {
    let r = &desc.render;
    if let Err(message) = check_resolution(r.width, r.height) {
        let side_ok = |v: u32| (1..=MAX_IMAGE_SIDE).contains(&v);
        let field = if side_ok(r.width) && !side_ok(r.height) {
            "render.height"
        } else {
            "render.width"
        };
        return Err(src.err(field, message));
    }
    if r.spp == 0 || r.spp > 1 << 20 {
        return Err(src.err("render.spp", format!("must be 1..={}, got {}", 1 << 20, r.spp)));
    }
    if r.max_depth > 64 {
        return Err(src.err("render.max_depth", format!("must be 0..=64, got {}", r.max_depth)));
    }
    if r.adaptive_min_spp == 0 {
        return Err(src.err("render.adaptive_min_spp", "must be at least 1"));
    }
    if r.adaptive_radius > MAX_ADAPTIVE_RADIUS {
        return Err(src.err(
            "render.adaptive_radius",
            format!("must be 0..={MAX_ADAPTIVE_RADIUS}, got {}", r.adaptive_radius),
        ));
    }
    Ok(RenderSettings {
        width: r.width,
        height: r.height,
        spp: r.spp,
        max_depth: r.max_depth,
        background: color(r.background, 1e6, "render.background", src)?,
        shading: r.shading,
        seed: r.seed,
        min_contribution: in_range(r.min_contribution, 0.0, 1.0, "render.min_contribution", src)?,
        adaptive_threshold: in_range(r.adaptive_threshold, 0.0, 1e3, "render.adaptive_threshold", src)?,
        adaptive_min_spp: r.adaptive_min_spp,
        adaptive_radius: r.adaptive_radius,
        exposure_ev: in_range(r.exposure_ev, -40.0, 40.0, "render.exposure_ev", src)?,
        view: r.view,
        integrator: r.integrator,
        rr_depth: r.rr_depth,
    })
}

/// The camera, relative to the scene's local origin, and that origin (see
/// [`local_origin`]).
fn validate_camera(
    desc: &SceneDesc,
    src: &SceneSource,
    width: u32,
    height: u32,
    local: bool,
) -> Result<(Camera, DVec3), SceneError> {
    let c = &desc.camera;
    let position = point(c.position, "camera.position", src)?;
    let look_at = point(c.look_at, "camera.look_at", src)?;
    let origin = if local {
        local_origin(position, look_at)
    } else {
        DVec3::ZERO
    };
    let position = relative(position, origin, "camera.position", src)?;
    let look_at = relative(look_at, origin, "camera.look_at", src)?;
    let up = finite3(c.up, "camera.up", src)?;
    let forward = look_at - position;
    if forward.length_squared() == 0.0 || !forward.normalize_or_zero().is_normalized() {
        return Err(src.err("camera.look_at", "look_at must differ from position"));
    }
    if up.length_squared() == 0.0 {
        return Err(src.err("camera.up", "up must be a non-zero vector"));
    }
    if forward.normalize().cross(up.normalize()).length() < 1e-4 {
        return Err(src.err("camera.up", "up is parallel to the view direction (look_at - position)"));
    }
    let vfov = c.vfov_deg;
    if !vfov.is_finite() || vfov <= 0.0 || vfov >= 180.0 || !(0.01..=179.0).contains(&vfov) {
        return Err(src.err("camera.vfov_deg", format!("must be in [0.01, 179] degrees, got {vfov}")));
    }
    let mut cam = Camera::new(position, look_at, up, vfov, width, height);
    cam.aperture_radius = in_range(c.aperture_radius, 0.0, 1e9, "camera.aperture_radius", src)?;
    if let Some(f) = c.focus_distance {
        if !f.is_finite() || f <= 0.0 {
            return Err(src.err(
                "camera.focus_distance",
                format!("must be a finite distance > 0, got {f}"),
            ));
        }
        cam.focus_distance = f;
    }
    Ok((cam, origin))
}

fn validate_materials(desc: &SceneDesc, src: &SceneSource) -> Result<Vec<Material>, SceneError> {
    let mut seen = HashSet::new();
    let mut out = Vec::with_capacity(desc.materials.len());
    for (i, m) in desc.materials.iter().enumerate() {
        let f = |k: &str| format!("materials[{i}].{k}");
        if m.name.trim().is_empty() {
            return Err(src.err(&f("name"), "a material needs a non-empty name"));
        }
        if !seen.insert(m.name.as_str()) {
            return Err(src.err(&f("name"), format!("duplicate material name \"{}\"", m.name)));
        }
        color(m.albedo, 1.0, &f("albedo"), src)?;
        color(m.specular, 1.0, &f("specular"), src)?;
        in_range(m.shininess, 0.0, 1e6, &f("shininess"), src)?;
        let r = in_range(m.reflectivity, 0.0, 1.0, &f("reflectivity"), src)?;
        let t = in_range(m.transparency, 0.0, 1.0, &f("transparency"), src)?;
        if r + t > 1.0 + 1e-6 {
            return Err(src.err(
                &f("transparency"),
                format!("reflectivity + transparency must be <= 1, got {r} + {t}"),
            ));
        }
        if !m.ior.is_finite() || m.ior <= 0.0 || m.ior > 100.0 {
            return Err(src.err(&f("ior"), format!("must be a number in (0, 100], got {}", m.ior)));
        }
        in_range(m.roughness, 0.0, 1.0, &f("roughness"), src)?;
        if m.kind == MaterialKind::Plastic && (m.ior - 1.0).abs() < 1e-4 {
            return Err(src.err(
                &f("ior"),
                "a plastic's coat needs an ior different from 1 (an ior of 1 is no coat: use lambert)",
            ));
        }
        if let Some(e) = m.emission {
            color(e, 1e9, &f("emission"), src)?;
        }
        for (key, path) in [
            ("albedo_texture", &m.albedo_texture),
            ("metallic_roughness_texture", &m.metallic_roughness_texture),
            ("emission_texture", &m.emission_texture),
        ] {
            if path.as_deref().is_some_and(|t| t.trim().is_empty()) {
                return Err(src.err(&f(key), "the texture path is empty"));
            }
        }
        if let Some(v) = m.metallic {
            in_range(v, 0.0, 1.0, &f("metallic"), src)?;
            if m.kind != MaterialKind::Metal {
                return Err(src.err(
                    &f("metallic"),
                    "`metallic` blends a metal with a plastic: it needs kind = \"metal\"",
                ));
            }
        }
        if m.metallic_roughness_texture.is_some() && !matches!(m.kind, MaterialKind::Metal | MaterialKind::Plastic) {
            return Err(src.err(
                &f("metallic_roughness_texture"),
                "only a metal or a plastic has a roughness for the texture to vary",
            ));
        }
        if let Some(v) = m.alpha_cutoff {
            in_range(v, 0.0, 1.0, &f("alpha_cutoff"), src)?;
        }
        for (key, v) in [("texture_scale", m.texture_scale), ("texture_offset", m.texture_offset)] {
            if let Some(v) = v
                && let Some(k) = v.iter().position(|c| !c.is_finite() || c.abs() > 1e6)
            {
                return Err(src.err(
                    &f(key),
                    format!("component {k} is {}; it must be a finite number within +-1e6", v[k]),
                ));
            }
        }
        out.push(Material::from_desc(m));
    }
    Ok(out)
}

/// The lights, positioned relative to the scene's local `origin`.
fn validate_lights(desc: &SceneDesc, src: &SceneSource, origin: DVec3) -> Result<Vec<Light>, SceneError> {
    let mut out = Vec::with_capacity(desc.lights.len());
    for (i, l) in desc.lights.iter().enumerate() {
        let f = |k: &str| format!("lights[{i}].{k}");
        let tint = color(l.color, 1e6, &f("color"), src)?;
        let intensity = in_range(l.intensity, 0.0, 1e12, &f("intensity"), src)?;
        let forbid = |present: bool, key: &str| -> Result<(), SceneError> {
            if present {
                Err(src.err(
                    &f(key),
                    format!("`{key}` is not used by a {:?} light; remove it", l.kind).to_lowercase(),
                ))
            } else {
                Ok(())
            }
        };
        if !matches!(l.kind, LightKind::Sphere) {
            forbid(l.radius.is_some(), "radius")?;
        }
        if !matches!(l.kind, LightKind::Quad) {
            forbid(l.edge_u.is_some(), "edge_u")?;
            forbid(l.edge_v.is_some(), "edge_v")?;
        }
        out.push(match l.kind {
            LightKind::Sphere | LightKind::Quad => {
                forbid(l.direction.is_some(), "direction")?;
                let p = l
                    .position
                    .ok_or_else(|| src.err(&f("position"), "an area light needs a `position` (its centre)"))?;
                let center = relative(point(p, &f("position"), src)?, origin, &f("position"), src)?;
                if l.kind == LightKind::Sphere {
                    let radius = l.radius.unwrap_or(0.0);
                    if !radius.is_finite() || radius < 0.0 {
                        return Err(src.err(&f("radius"), format!("must be a finite radius >= 0, got {radius}")));
                    }
                    Light::Sphere {
                        center,
                        radius,
                        intensity: tint * intensity,
                    }
                } else {
                    let edge = |k: &str, v: Option<[f32; 3]>| -> Result<Vec3, SceneError> {
                        let v = v.ok_or_else(|| src.err(&f(k), format!("a quad light needs `{k}`")))?;
                        finite3(v, &f(k), src)
                    };
                    let (edge_u, edge_v) = (edge("edge_u", l.edge_u)?, edge("edge_v", l.edge_v)?);
                    if edge_u.cross(edge_v).length_squared() <= 0.0 || !edge_u.cross(edge_v).is_finite() {
                        return Err(src.err(
                            &f("edge_v"),
                            "edge_u and edge_v must span a non-zero area (not parallel, not zero)",
                        ));
                    }
                    Light::Quad(QuadLight::new(center, edge_u, edge_v, tint * intensity))
                }
            }
            LightKind::Point => {
                if l.direction.is_some() {
                    return Err(src.err(&f("direction"), "a point light has a `position`, not a `direction`"));
                }
                let p = l
                    .position
                    .ok_or_else(|| src.err(&f("position"), "a point light needs a `position`"))?;
                Light::Point {
                    position: relative(point(p, &f("position"), src)?, origin, &f("position"), src)?,
                    intensity: tint * intensity,
                }
            }
            LightKind::Directional => {
                if l.position.is_some() {
                    return Err(src.err(
                        &f("position"),
                        "a directional light has a `direction`, not a `position`",
                    ));
                }
                let d = l
                    .direction
                    .ok_or_else(|| src.err(&f("direction"), "a directional light needs a `direction`"))?;
                let d = finite3(d, &f("direction"), src)?;
                // Divide by the largest component first so tiny (1e-30) or huge vectors,
                // whose squared length under- or overflows, still normalise.
                let n = (d / d.abs().max_element().max(f32::MIN_POSITIVE)).normalize_or_zero();
                if n == Vec3::ZERO {
                    return Err(src.err(&f("direction"), "the direction must be a non-zero vector"));
                }
                Light::Directional {
                    direction: n,
                    irradiance: tint * intensity,
                }
            }
        });
    }
    Ok(out)
}

fn check_unique_names(desc: &SceneDesc, src: &SceneSource) -> Result<(), SceneError> {
    let mut seen = HashSet::new();
    for (i, o) in desc.objects.iter().enumerate() {
        if let Some(n) = &o.name
            && !seen.insert(n.as_str())
        {
            return Err(src.err(&format!("objects[{i}].name"), format!("duplicate object name \"{n}\"")));
        }
    }
    let mut seen = HashSet::new();
    for (i, l) in desc.lights.iter().enumerate() {
        if let Some(n) = &l.name
            && !seen.insert(n.as_str())
        {
            return Err(src.err(&format!("lights[{i}].name"), format!("duplicate light name \"{n}\"")));
        }
    }
    Ok(())
}
