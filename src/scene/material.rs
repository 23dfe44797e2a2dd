//! Render-ready materials: the description's values, validated and converted to vectors.

use super::texture::TextureMap;
use crate::scene_desc::{MaterialDesc, MaterialKind};
use glam::{Vec2, Vec3};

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
    /// The diffuse texture, loaded by the scene builder (None: `albedo` everywhere).
    pub albedo_map: Option<TextureMap>,
}

impl Material {
    pub fn from_desc(d: &MaterialDesc) -> Self {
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
            albedo_map: None,
        }
    }

    /// The diffuse reflectance at a surface point with texture coordinates `uv`: the texture
    /// where there is one and the surface has coordinates, else `albedo`.
    #[inline]
    pub fn albedo_at(&self, uv: Option<Vec2>) -> Vec3 {
        match (&self.albedo_map, uv) {
            (Some(map), Some(uv)) => map.sample(uv),
            _ => self.albedo,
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
