//! Render-ready materials: the description's values, validated and converted to vectors.

use super::texture::TextureMap;
use crate::math::microfacet::PlasticTables;
use crate::scene_desc::{MaterialDesc, MaterialKind};
use glam::{Vec2, Vec3};
use std::sync::Arc;

/// A validated material. Weights satisfy `reflectivity + transparency <= 1`.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    pub name: String,
    pub kind: MaterialKind,
    /// Diffuse reflectance (linear RGB).
    pub albedo: Vec3,
    /// Blinn-Phong specular colour (linear RGB).
    pub specular: Vec3,
    /// Blinn-Phong exponent.
    pub shininess: f32,
    pub reflectivity: f32,
    pub transparency: f32,
    pub ior: f32,
    pub fresnel: bool,
    /// Metal and plastic: GGX alpha (roughness squared, at least [`MIN_ALPHA`] when rough; 0
    /// for a perfectly smooth surface).
    pub alpha: f32,
    /// Radiance emitted from the front side (zero for non-emitters).
    pub emission: Vec3,
    /// A rough plastic's coat tables (None for every other material).
    pub plastic: Option<Arc<PlasticTables>>,
    /// The diffuse texture, loaded by the scene builder (None: `albedo` everywhere).
    pub albedo_map: Option<TextureMap>,
}

/// The smallest GGX alpha of a rough surface: below it the lobe is narrower than f32 can
/// sample reliably, and the surface is treated as smooth (Mitsuba clamps to 1e-4 likewise).
pub const MIN_ALPHA: f32 = 1e-4;

/// GGX alpha for a `roughness` in [0, 1]: `roughness^2`; 0 (perfectly smooth) below
/// [`MIN_ALPHA`].
pub fn alpha_from_roughness(roughness: f32) -> f32 {
    let a = roughness * roughness;
    if a < MIN_ALPHA { 0.0 } else { a }
}

impl Material {
    pub fn from_desc(d: &MaterialDesc) -> Self {
        let alpha = alpha_from_roughness(d.roughness);
        let plastic =
            (d.kind == MaterialKind::Plastic && alpha > 0.0).then(|| PlasticTables::for_material(alpha, d.ior));
        Self {
            name: d.name.clone(),
            kind: d.kind,
            albedo: Vec3::from(d.albedo),
            specular: Vec3::from(d.specular),
            shininess: d.shininess,
            reflectivity: d.reflectivity,
            transparency: d.transparency,
            ior: d.ior,
            fresnel: d.fresnel,
            alpha,
            plastic,
            emission: Vec3::from(d.emission.unwrap_or([0.0; 3])),
            albedo_map: None,
        }
    }

    /// Whether surfaces with this material emit light.
    #[inline]
    pub fn is_emissive(&self) -> bool {
        self.emission.max_element() > 0.0
    }

    /// The diffuse reflectance at a surface point with texture coordinates `uv` and vertex
    /// colour `color`: the texture where there is one and the surface has coordinates, else
    /// `albedo`, times the vertex colour where the mesh has one (glTF's `COLOR_0`).
    #[inline]
    pub fn albedo_at(&self, uv: Option<Vec2>, color: Option<Vec3>) -> Vec3 {
        let base = match (&self.albedo_map, uv) {
            (Some(map), Some(uv)) => map.sample(uv),
            _ => self.albedo,
        };
        match color {
            Some(c) => base * c,
            None => base,
        }
    }

    /// Weight of the local (Lambert / Blinn-Phong) term.
    pub fn local_weight(&self) -> f32 {
        (1.0 - self.reflectivity - self.transparency).max(0.0)
    }

    /// The material used where a mesh has neither a scene material nor an MTL one.
    pub fn default_grey() -> Self {
        Self::from_desc(&MaterialDesc::lambert("default", [0.8; 3]))
    }
}
