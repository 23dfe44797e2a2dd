//! Render-ready materials: the description's values, validated and converted to vectors.

use super::texture::TextureMap;
use crate::math::microfacet::PlasticTables;
use crate::scene_desc::{MaterialDesc, MaterialKind};
use glam::{Vec2, Vec3};
use std::sync::{Arc, OnceLock};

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
    /// Metal: the metal lobe's weight, the rest a plastic coat of the same albedo, roughness
    /// and ior (glTF's metallic); 1 for a plain metal, 0 for every other kind.
    pub metallic: f32,
    /// Metal and plastic: roughness (green) and metallic (blue) over the surface, the
    /// material's own values folded in (None: `alpha` and `metallic` everywhere).
    pub surface_map: Option<TextureMap>,
    /// The coat tables a textured roughness interpolates (present with `surface_map` on a
    /// material with a plastic part).
    pub coat_levels: Option<Arc<CoatLevels>>,
    /// Emission over the surface, `emission` folded in. `emission` is then the map's mean,
    /// which picks emissive primitives for light sampling.
    pub emission_map: Option<TextureMap>,
    /// Alpha-tested cut-outs (None: opaque).
    pub cutout: Option<Cutout>,
    /// Whether the surface is seen from behind (false: back faces are culled, meshes only).
    pub double_sided: bool,
}

/// An alpha test: the surface exists where `alpha * map(uv) >= cutoff`.
#[derive(Clone, Debug, PartialEq)]
pub struct Cutout {
    pub cutoff: f32,
    /// The constant alpha (glTF's base colour factor's fourth component).
    pub alpha: f32,
    /// The alpha channel of the base colour texture, looked up as it is.
    pub map: Option<TextureMap>,
}

impl Cutout {
    /// Whether the surface is present at `uv` (surfaces without coordinates use the constant).
    #[inline]
    pub fn keeps(&self, uv: Option<Vec2>) -> bool {
        let a = match (&self.map, uv) {
            (Some(map), Some(uv)) => self.alpha * map.sample(uv).x,
            _ => self.alpha,
        };
        a >= self.cutoff
    }
}

/// What the BSDF needs at one surface point: the material's values, or its textures' there.
#[derive(Clone, Copy, Debug)]
pub struct SurfacePoint<'a> {
    /// The diffuse reflectance (a metal's F0), textures and vertex colour applied.
    pub albedo: Vec3,
    /// GGX alpha (0: smooth).
    pub alpha: f32,
    /// The metal lobe's weight (metal only).
    pub metallic: f32,
    /// The rough coat's energy tables (None for a smooth coat or a material without one).
    pub coat: Option<Coat<'a>>,
}

/// A rough coat's tables: one pair of (alpha, ior), or two neighbouring roughness levels
/// blended linearly for a textured roughness.
#[derive(Clone, Copy, Debug)]
pub enum Coat<'a> {
    Exact(&'a PlasticTables),
    Blend(&'a PlasticTables, &'a PlasticTables, f32),
}

impl Coat<'_> {
    /// The coat's external transmittance at `cos_theta`.
    #[inline]
    pub fn transmittance(&self, cos_theta: f32) -> f32 {
        match self {
            Coat::Exact(t) => t.transmittance(cos_theta),
            Coat::Blend(a, b, w) => (1.0 - w) * a.transmittance(cos_theta) + w * b.transmittance(cos_theta),
        }
    }

    /// The coat's internal diffuse reflectance.
    #[inline]
    pub fn internal_reflectance(&self) -> f32 {
        match self {
            Coat::Exact(t) => t.internal_reflectance,
            Coat::Blend(a, b, w) => (1.0 - w) * a.internal_reflectance + w * b.internal_reflectance,
        }
    }
}

/// Roughness levels of [`CoatLevels`]: tables at roughness `k / (COAT_LEVELS - 1)`.
pub const COAT_LEVELS: usize = 17;

/// Coat tables at [`COAT_LEVELS`] roughness levels for one ior, each computed on first use
/// (a table takes tens of milliseconds, and a texture rarely spans every level). Level 0
/// stands for the roughest surface still treated as rough ([`MIN_ALPHA`]).
#[derive(Debug)]
pub struct CoatLevels {
    ior: f32,
    levels: [OnceLock<Arc<PlasticTables>>; COAT_LEVELS],
}

impl PartialEq for CoatLevels {
    fn eq(&self, other: &Self) -> bool {
        self.ior == other.ior
    }
}

impl CoatLevels {
    pub fn new(ior: f32) -> Self {
        Self {
            ior,
            levels: std::array::from_fn(|_| OnceLock::new()),
        }
    }

    fn level(&self, k: usize) -> &PlasticTables {
        self.levels[k].get_or_init(|| {
            let r = k as f32 / (COAT_LEVELS - 1) as f32;
            PlasticTables::for_material(alpha_from_roughness(r).max(MIN_ALPHA), self.ior)
        })
    }

    /// The coat at `roughness` in [0, 1], between its two neighbouring levels.
    #[inline]
    pub fn at(&self, roughness: f32) -> Coat<'_> {
        let x = roughness.clamp(0.0, 1.0) * (COAT_LEVELS - 1) as f32;
        let k = (x as usize).min(COAT_LEVELS - 2);
        Coat::Blend(self.level(k), self.level(k + 1), x - k as f32)
    }
}

/// Whether a material of `kind` with metal weight `metallic` has a plastic coat.
fn has_coat(kind: MaterialKind, metallic: f32) -> bool {
    kind == MaterialKind::Plastic || (kind == MaterialKind::Metal && metallic < 1.0)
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
    /// Whether both read the same decoded images (by identity), the one part of a built
    /// material its description does not fix: a texture file rewritten on disk is read again.
    /// Images the builder derives anew at each build (a scaled emission or roughness-metallic
    /// map) never count as the same, as they never compare equal.
    pub fn same_images(&self, other: &Material) -> bool {
        let image = |m: &Material| {
            [
                m.albedo_map.as_ref(),
                m.surface_map.as_ref(),
                m.emission_map.as_ref(),
                m.cutout.as_ref().and_then(|c| c.map.as_ref()),
            ]
            .map(|t| t.map(|t| Arc::as_ptr(&t.texture)))
        };
        image(self) == image(other)
    }

    pub fn from_desc(d: &MaterialDesc) -> Self {
        let alpha = alpha_from_roughness(d.roughness);
        let metallic = match d.kind {
            MaterialKind::Metal => d.metallic.unwrap_or(1.0),
            _ => 0.0,
        };
        let plastic = (has_coat(d.kind, metallic) && alpha > 0.0).then(|| PlasticTables::for_material(alpha, d.ior));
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
            metallic,
            surface_map: None,
            coat_levels: None,
            emission_map: None,
            cutout: None,
            double_sided: d.double_sided.unwrap_or(true),
        }
    }

    /// Whether this material has a plastic coat (a plastic, or a metal blended with one).
    pub fn has_coat(&self) -> bool {
        has_coat(self.kind, self.metallic)
    }

    /// Sets the metallic-roughness map (its green and blue channels already scaled by the
    /// material's roughness and metallic), with the coat tables it needs.
    pub fn set_surface_map(&mut self, map: TextureMap) {
        // A metal's textured metallic can fall below 1 anywhere, so it has a coat too.
        self.coat_levels = matches!(self.kind, MaterialKind::Metal | MaterialKind::Plastic)
            .then(|| Arc::new(CoatLevels::new(self.ior)));
        self.surface_map = Some(map);
    }

    /// Sets the emission map (`emission` already folded in) and makes `emission` its mean.
    pub fn set_emission_map(&mut self, map: TextureMap) {
        self.emission = map.texture.mean();
        self.emission_map = Some(map);
    }

    /// The BSDF's inputs at a point with texture coordinates `uv` and vertex colour `color`.
    #[inline]
    pub fn surface_at(&self, uv: Option<Vec2>, color: Option<Vec3>) -> SurfacePoint<'_> {
        let albedo = self.albedo_at(uv, color);
        if let (Some(map), Some(uv)) = (&self.surface_map, uv) {
            let t = map.sample(uv);
            let alpha = alpha_from_roughness(t.y);
            let metallic = if self.kind == MaterialKind::Metal { t.z } else { 0.0 };
            let coat = match &self.coat_levels {
                Some(levels) if alpha > 0.0 => Some(levels.at(t.y)),
                _ => None,
            };
            return SurfacePoint {
                albedo,
                alpha,
                metallic,
                coat,
            };
        }
        SurfacePoint {
            albedo,
            alpha: self.alpha,
            metallic: self.metallic,
            coat: self.plastic.as_deref().map(Coat::Exact),
        }
    }

    /// The radiance emitted at a point with texture coordinates `uv`.
    #[inline]
    pub fn emission_at(&self, uv: Option<Vec2>) -> Vec3 {
        match (&self.emission_map, uv) {
            (Some(map), Some(uv)) => map.sample(uv),
            _ => self.emission,
        }
    }

    /// Whether shading a hit with this material reads its texture coordinates.
    #[inline]
    pub fn reads_uv(&self) -> bool {
        self.albedo_map.is_some() || self.surface_map.is_some() || self.emission_map.is_some()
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
