//! glTF materials mapped onto Glint's: the metallic-roughness model becomes a `metal` whose
//! `metallic` weight blends it with a plastic (a dielectric coat over the base colour, as the
//! spec's Appendix B mixes the two), or a `plastic` where metallic is 0; transmission becomes
//! the smooth dielectric, emission (with `KHR_materials_emissive_strength`) the emission;
//! alphaMode MASK an alpha-tested cut-out, `doubleSided = false` back-face culling. Textures
//! are decoded here through [`Texture`] (base colour and emissive as sRGB, metallic-roughness
//! as linear data) with their factors folded in, since a Glint texture replaces the value it
//! stands for rather than multiplying it.
//!
//! Deliberately not mapped (a warning names them once per file): normal and occlusion
//! textures, alphaMode BLEND (rendered opaque), texture coordinate sets other than 0.

use super::data::{read_uri, view_bytes};
use crate::scene::Material;
use crate::scene::material::Cutout;
use crate::scene::texture::{Texture, TextureMap, TextureRead};
use crate::scene_desc::{MaterialDesc, MaterialKind, TextureWrap};
use glam::{Vec2, Vec3};
use std::collections::BTreeSet;
use std::path::Path;
use std::sync::Arc;

/// A converted material: its description (validated values) and its decoded textures, those
/// that could be read.
#[derive(Clone, Debug)]
pub struct GltfMaterial {
    pub desc: MaterialDesc,
    pub albedo_map: Option<TextureMap>,
    /// Roughness (green) and metallic (blue), the factors folded in.
    pub surface_map: Option<TextureMap>,
    /// Emission, the emissive factor and strength folded in.
    pub emission_map: Option<TextureMap>,
    /// alphaMode MASK's test.
    pub cutout: Option<Cutout>,
}

impl GltfMaterial {
    /// The render-ready material.
    pub fn material(&self) -> Material {
        let mut m = Material::from_desc(&self.desc);
        m.albedo_map = self.albedo_map.clone();
        if let Some(map) = &self.surface_map {
            m.set_surface_map(map.clone());
        }
        if let Some(map) = &self.emission_map {
            m.set_emission_map(map.clone());
        }
        m.cutout = self.cutout.clone();
        m
    }
}

/// A reflectance component from the file, brought into [0, 1] (JSON can spell numbers that
/// overflow to infinity).
fn unit(v: f32) -> f32 {
    if v.is_finite() { v.clamp(0.0, 1.0) } else { 0.0 }
}

/// Decodes images on first use, each at most once.
pub struct Images<'a> {
    pub doc: &'a gltf::Document,
    pub buffers: &'a [Vec<u8>],
    pub dir: &'a Path,
    pub label: &'a str,
    /// Per image: as sRGB colour, as linear data, its alpha (None: no alpha channel).
    decoded: Vec<[Option<Decoded>; 3]>,
}

/// A decoded image (None: an alpha channel the image lacks), or why it cannot be used.
type Decoded = Result<Option<Arc<Texture>>, String>;

impl<'a> Images<'a> {
    pub fn new(doc: &'a gltf::Document, buffers: &'a [Vec<u8>], dir: &'a Path, label: &'a str) -> Self {
        Self {
            doc,
            buffers,
            dir,
            label,
            decoded: vec![[None, None, None]; doc.images().count()],
        }
    }

    /// Image `i` read as `how` says (Ok(None): an alpha channel it lacks), or why it cannot
    /// be used.
    fn get(&mut self, i: usize, how: TextureRead) -> Decoded {
        if let Some(Some(r)) = self.decoded.get(i).map(|d| &d[how as usize]) {
            return r.clone();
        }
        let label = format!("{} images[{i}]", self.label);
        let decode = |b: &[u8]| Texture::from_encoded_for(b, &label, how);
        // Read from the JSON, not `Image::source`, which panics on an image with a buffer
        // view but no mimeType, or with neither a buffer view nor a URI.
        let json = self.doc.as_json().images.get(i);
        let view = json
            .and_then(|j| j.buffer_view)
            .and_then(|v| self.doc.views().nth(v.value()));
        let r = match (view, json.and_then(|j| j.uri.as_deref())) {
            (Some(view), _) => view_bytes(&view, self.buffers)
                .map_err(|e| e.to_string())
                .and_then(decode),
            (None, Some(uri)) => match super::data::data_uri(uri) {
                Some(bytes) => bytes.and_then(|b| decode(&b)),
                None => read_uri(uri, self.dir, crate::scene::texture::MAX_TEXTURE_BYTES).and_then(|b| decode(&b)),
            },
            (None, None) => Err("has neither a bufferView nor a uri".into()),
        };
        if let Some(slot) = self.decoded.get_mut(i) {
            slot[how as usize] = Some(r.clone());
        }
        r
    }
}

/// Converts every material of the document, in file order; what Glint does not use goes
/// into `ignored` (reported once per file).
pub fn convert_materials(
    images: &mut Images,
    ignored: &mut BTreeSet<&'static str>,
    warnings: &mut Vec<String>,
) -> Vec<GltfMaterial> {
    let doc = images.doc;
    doc.materials()
        .map(|m| convert(&m, images, ignored, warnings))
        .collect()
}

fn convert(
    m: &gltf::Material,
    images: &mut Images,
    ignored: &mut BTreeSet<&'static str>,
    warnings: &mut Vec<String>,
) -> GltfMaterial {
    let index = m.index().unwrap_or(0);
    let path = format!("materials[{index}]");
    let pbr = m.pbr_metallic_roughness();
    let base = pbr.base_color_factor();
    let albedo = [unit(base[0]), unit(base[1]), unit(base[2])];
    let metallic = unit(pbr.metallic_factor());
    let roughness = unit(pbr.roughness_factor());
    let ior = m
        .ior()
        .filter(|v| v.is_finite() && *v >= 1.0 && *v <= 100.0)
        .unwrap_or(1.5);
    let transmission = m.transmission().map_or(0.0, |t| unit(t.transmission_factor()));
    let strength = m
        .emissive_strength()
        .filter(|s| s.is_finite() && *s >= 0.0)
        .unwrap_or(1.0);
    let emission = m.emissive_factor().map(|e| (unit(e) * strength).min(1e9));
    // Metallic 0 is a plastic; a coat of ior 1 reflects nothing: such a plastic is Lambert.
    let kind = if metallic > 0.0 {
        MaterialKind::Metal
    } else if (ior - 1.0).abs() < 1e-4 {
        MaterialKind::Lambert
    } else {
        MaterialKind::Plastic
    };
    let name = m
        .name()
        .filter(|n| !n.trim().is_empty())
        .map_or_else(|| format!("material {index}"), str::to_string);
    let mut desc = MaterialDesc::lambert(&name, albedo);
    desc.kind = kind;
    desc.roughness = roughness;
    desc.ior = ior;
    desc.transparency = transmission;
    desc.metallic = (kind == MaterialKind::Metal && metallic < 1.0).then_some(metallic);
    desc.emission = emission.iter().any(|&e| e > 0.0).then_some(emission);
    desc.double_sided = (!m.double_sided()).then_some(false);

    let mut texture = |info: Option<gltf::texture::Info>, key: &str, how: TextureRead, scale: Vec3| {
        let info = info?;
        let tex = info.texture();
        let image = tex.source().index();
        match images.get(image, how) {
            Ok(t) => {
                let t = t?;
                let texture = if scale == Vec3::ONE {
                    t
                } else {
                    Arc::new(t.scaled(scale))
                };
                Some(lookup(texture, &info, ignored))
            }
            Err(why) => {
                warnings.push(format!("{path}.{key}: images[{image}]: {why}; the factor is used"));
                None
            }
        }
    };
    let albedo_map = texture(
        pbr.base_color_texture(),
        "pbrMetallicRoughness.baseColorTexture",
        TextureRead::Colour,
        Vec3::from(albedo),
    );
    let cutout = match m.alpha_mode() {
        gltf::material::AlphaMode::Mask => Some(Cutout {
            cutoff: m.alpha_cutoff().filter(|c| c.is_finite()).unwrap_or(0.5),
            alpha: unit(base[3]),
            // The alpha of the image the colour came from (decoding failed: warned already).
            map: if albedo_map.is_some() {
                texture(
                    pbr.base_color_texture(),
                    "pbrMetallicRoughness.baseColorTexture",
                    TextureRead::Alpha,
                    Vec3::ONE,
                )
            } else {
                None
            },
        }),
        gltf::material::AlphaMode::Blend | gltf::material::AlphaMode::Opaque => None,
    };
    let surface_map = if matches!(kind, MaterialKind::Metal | MaterialKind::Plastic) {
        texture(
            pbr.metallic_roughness_texture(),
            "pbrMetallicRoughness.metallicRoughnessTexture",
            TextureRead::Data,
            Vec3::new(1.0, roughness, metallic),
        )
    } else {
        None
    };
    let emission_map = match desc.emission {
        Some(e) => texture(
            m.emissive_texture(),
            "emissiveTexture",
            TextureRead::Colour,
            Vec3::from(e),
        ),
        None => None,
    };
    if m.alpha_mode() == gltf::material::AlphaMode::Blend {
        ignored.insert("alphaMode BLEND (rendered opaque)");
    }
    if m.normal_texture().is_some() {
        ignored.insert("normalTexture");
    }
    if m.occlusion_texture().is_some() {
        ignored.insert("occlusionTexture");
    }
    GltfMaterial {
        desc,
        albedo_map,
        surface_map,
        emission_map,
        cutout,
    }
}

/// A texture's lookup: its sampler's wrapping per axis and its `KHR_texture_transform`.
fn lookup(texture: Arc<Texture>, info: &gltf::texture::Info, ignored: &mut BTreeSet<&'static str>) -> TextureMap {
    if info.tex_coord() != 0 {
        ignored.insert("texture coordinate sets other than TEXCOORD_0");
    }
    let sampler = info.texture().sampler();
    let wrap = |w| match w {
        gltf::texture::WrappingMode::ClampToEdge => TextureWrap::Clamp,
        gltf::texture::WrappingMode::MirroredRepeat => TextureWrap::Mirror,
        gltf::texture::WrappingMode::Repeat => TextureWrap::Repeat,
    };
    let (scale, offset) = uv_transform(info.texture_transform(), ignored);
    TextureMap {
        texture,
        // glTF's t runs down the image and Glint's v up: the axis is the same, so is its wrap.
        wrap: [wrap(sampler.wrap_s()), wrap(sampler.wrap_t())],
        scale,
        offset,
    }
}

/// `KHR_texture_transform`'s offset and scale as a Glint lookup `uv * scale + offset`. glTF
/// applies them to its own coordinates, whose v runs down the image (`v_gltf = 1 - v`), so
/// the lookup's v is `1 - (o_v + s_v (1 - v)) = (1 - o_v - s_v) + s_v v`. Rotation is not
/// applied (noted in `ignored`); non-finite or absurd values leave the identity.
fn uv_transform(t: Option<gltf::texture::TextureTransform>, ignored: &mut BTreeSet<&'static str>) -> (Vec2, Vec2) {
    let Some(t) = t else {
        return (Vec2::ONE, Vec2::ZERO);
    };
    if t.rotation() != 0.0 {
        ignored.insert("KHR_texture_transform rotation (offset and scale are applied)");
    }
    if t.tex_coord().is_some_and(|c| c != 0) {
        ignored.insert("texture coordinate sets other than TEXCOORD_0");
    }
    let (s, o) = (Vec2::from(t.scale()), Vec2::from(t.offset()));
    if !(s.is_finite() && o.is_finite()) || s.abs().max_element() > 1e6 || o.abs().max_element() > 1e6 {
        return (Vec2::ONE, Vec2::ZERO);
    }
    (s, Vec2::new(o.x, 1.0 - o.y - s.y))
}
