//! glTF materials mapped onto Glint's: the metallic-roughness model becomes a `metal`
//! (metallic at least 0.5) or a `plastic` (a dielectric coat over the base colour), transmission becomes the
//! smooth dielectric, emission (with `KHR_materials_emissive_strength`) the emission; the base
//! colour texture is decoded here (sRGB, through [`Texture`]) with the base colour factor
//! folded in, since a Glint texture replaces the albedo rather than multiplying it.
//!
//! Deliberately not mapped (a warning names them once per file): metallic-roughness, normal,
//! occlusion and emissive textures, alpha modes, texture coordinate sets other than 0.

use super::data::{read_uri, view_bytes};
use crate::scene::texture::{Texture, TextureMap};
use crate::scene_desc::{MaterialDesc, MaterialKind, TextureWrap};
use glam::{Vec2, Vec3};
use std::collections::BTreeSet;
use std::path::Path;
use std::sync::Arc;

/// A converted material: its description (validated values) and its decoded base colour
/// texture, if it has one that could be read.
#[derive(Clone, Debug)]
pub struct GltfMaterial {
    pub desc: MaterialDesc,
    pub albedo_map: Option<TextureMap>,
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
    decoded: Vec<Option<Result<Arc<Texture>, String>>>,
}

impl<'a> Images<'a> {
    pub fn new(doc: &'a gltf::Document, buffers: &'a [Vec<u8>], dir: &'a Path, label: &'a str) -> Self {
        Self {
            doc,
            buffers,
            dir,
            label,
            decoded: vec![None; doc.images().count()],
        }
    }

    /// The decoded image `index`, or why it cannot be used.
    fn get(&mut self, i: usize) -> Result<Arc<Texture>, String> {
        if let Some(Some(r)) = self.decoded.get(i) {
            return r.clone();
        }
        let label = format!("{} images[{i}]", self.label);
        // Read from the JSON, not `Image::source`, which panics on an image with a buffer
        // view but no mimeType, or with neither a buffer view nor a URI.
        let json = self.doc.as_json().images.get(i);
        let view = json
            .and_then(|j| j.buffer_view)
            .and_then(|v| self.doc.views().nth(v.value()));
        let r = match (view, json.and_then(|j| j.uri.as_deref())) {
            (Some(view), _) => view_bytes(&view, self.buffers)
                .map_err(|e| e.to_string())
                .and_then(|b| Texture::from_encoded(b, &label)),
            (None, Some(uri)) => match super::data::data_uri(uri) {
                Some(bytes) => bytes.and_then(|b| Texture::from_encoded(&b, &label)),
                None => read_uri(uri, self.dir, crate::scene::texture::MAX_TEXTURE_BYTES)
                    .and_then(|b| Texture::from_encoded(&b, &label)),
            },
            (None, None) => Err("has neither a bufferView nor a uri".into()),
        }
        .map(Arc::new);
        if let Some(slot) = self.decoded.get_mut(i) {
            *slot = Some(r.clone());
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
    // A coat of ior 1 reflects nothing: such a plastic is a Lambert surface.
    let kind = if metallic >= 0.5 {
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
    desc.emission = emission.iter().any(|&e| e > 0.0).then_some(emission);
    let albedo_map = pbr.base_color_texture().and_then(|info| {
        if info.tex_coord() != 0 {
            ignored.insert("texture coordinate sets other than TEXCOORD_0");
        }
        let tex = info.texture();
        match images.get(tex.source().index()) {
            Ok(t) => {
                let factor = Vec3::from(albedo);
                let texture = if factor == Vec3::ONE {
                    t
                } else {
                    Arc::new(t.scaled(factor))
                };
                let sampler = tex.sampler();
                let wrap = |w| match w {
                    gltf::texture::WrappingMode::ClampToEdge => TextureWrap::Clamp,
                    _ => TextureWrap::Repeat,
                };
                if sampler.wrap_s() != sampler.wrap_t() {
                    ignored.insert("different wrapping in s and t (s is used)");
                }
                if matches!(sampler.wrap_s(), gltf::texture::WrappingMode::MirroredRepeat) {
                    ignored.insert("mirrored repeat (repeat is used)");
                }
                let (scale, offset) = uv_transform(info.texture_transform(), ignored);
                Some(TextureMap {
                    texture,
                    wrap: wrap(sampler.wrap_s()),
                    scale,
                    offset,
                })
            }
            Err(why) => {
                warnings.push(format!(
                    "{path}.pbrMetallicRoughness.baseColorTexture: images[{}]: {why}; the base colour is used",
                    tex.source().index()
                ));
                None
            }
        }
    });
    if pbr.metallic_roughness_texture().is_some() {
        ignored.insert("metallicRoughnessTexture");
    }
    if m.normal_texture().is_some() {
        ignored.insert("normalTexture");
    }
    if m.occlusion_texture().is_some() {
        ignored.insert("occlusionTexture");
    }
    if m.emissive_texture().is_some() {
        ignored.insert("emissiveTexture");
    }
    if m.alpha_mode() != gltf::material::AlphaMode::Opaque {
        ignored.insert("alphaMode MASK and BLEND (surfaces are opaque)");
    }
    GltfMaterial { desc, albedo_map }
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
