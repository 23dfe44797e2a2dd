//! OBJ/MTL loading: a streaming, line-by-line reader that triangulates faces (fans), merges
//! every group into one object-space mesh, and maps MTL materials onto ours. Every error
//! names the line; memory is bounded by [`ObjLimits`] (checked as the file is read, so a huge
//! file is refused at the line that crosses the limit, not after it filled memory).
//!
//! Texture coordinates (`vt u [v [w]]`, `w` ignored) are kept per corner like normals; a face
//! without them on every corner has none. Deliberately not supported: free-form geometry, smoothing groups (`s` is ignored; computed normals are smooth across
//! each group), line continuation with `\`.
//!
//! Vertices are numbered per group, as tinyobjloader and tobj do: a new `o`/`g` or a
//! `usemtl` change after faces starts a group, and a vertex used by two groups is
//! duplicated, so computed smooth normals do not blend across group or material boundaries.
//!
//! MTL colour convention: `Kd` and `Ks` are reflectances and are taken as linear RGB, as
//! tinyobjloader, pbrt-v4's and Mitsuba 3's OBJ importers do (the Cornell box's published
//! `Kd` values are measured linear reflectances). Mapping: `Kd` -> albedo, `Ks` -> specular
//! (non-zero `Ks` makes the material Blinn-Phong), `Ns` -> shininess, `Ni` -> ior, `d` (or
//! `1 - Tr`) -> `transparency = 1 - d`, `map_Kd` -> `albedo_texture` (a path relative to the
//! OBJ file's folder once read here; see the `mtl` module).

mod mtl;

pub use mtl::parse_mtl;

use crate::scene_desc::MaterialDesc;
use glam::{DVec3, Vec2, Vec3};
use std::collections::HashMap;
use std::io::BufRead;
use std::path::Path;

/// Meshes larger than this are refused with a clear message instead of exhausting memory
/// (about 36 bytes a triangle in the mesh, plus the scene's world-space copy and BVH).
pub const MAX_TRIANGLES: usize = 20_000_000;
/// Vertex (`v`) lines allowed in one file (about 44 bytes each while loading).
pub const MAX_VERTICES: usize = 30_000_000;
/// OBJ files larger than this are refused before reading.
pub const MAX_OBJ_BYTES: u64 = 4 << 30;
/// MTL files larger than this are ignored with a warning.
pub const MAX_MTL_BYTES: u64 = 64 << 20;
/// A line longer than this is not OBJ text (binary data, or a file with no line breaks).
pub const MAX_LINE_BYTES: usize = 1 << 20;

/// Size limits of one OBJ load; [`Default`] gives the constants above. Tests lower them to
/// exercise the limit paths cheaply.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ObjLimits {
    pub max_triangles: usize,
    pub max_vertices: usize,
    pub max_line_bytes: usize,
}

impl Default for ObjLimits {
    fn default() -> Self {
        Self {
            max_triangles: MAX_TRIANGLES,
            max_vertices: MAX_VERTICES,
            max_line_bytes: MAX_LINE_BYTES,
        }
    }
}

/// A mesh farther from the origin than this many times its own size (a scanned or surveyed
/// model in world coordinates) is stored relative to its centre, [`ObjMesh::origin`]: read
/// directly into f32 its vertices would be quantised to a small fraction of their detail.
const ANCHOR_DISTANCE_IN_SIZES: f64 = 1024.0;

/// An OBJ mesh in object space.
#[derive(Clone, Debug, Default)]
pub struct ObjMesh {
    /// Vertex positions relative to [`ObjMesh::origin`].
    pub positions: Vec<Vec3>,
    /// Where the positions are measured from, in the file's coordinates (read in f64): zero
    /// unless the mesh lies far from the origin for its size (`ANCHOR_DISTANCE_IN_SIZES`);
    /// the scene builder adds it back in f64 when it places the mesh.
    pub origin: DVec3,
    pub triangles: Vec<[u32; 3]>,
    /// Normals given by the file (may be empty).
    pub normals: Vec<Vec3>,
    /// Per-triangle normal indices into `normals`, or None where the face has none.
    pub normal_indices: Vec<Option<[u32; 3]>>,
    /// Texture coordinates given by the file (may be empty).
    pub texcoords: Vec<Vec2>,
    /// Per-triangle indices into `texcoords`, or None where the face has none (or a
    /// coordinate is not finite).
    pub texcoord_indices: Vec<Option<[u32; 3]>>,
    /// Vertex colours (glTF `COLOR_0`, linear RGB), multiplying the material's albedo; empty
    /// when the mesh has none.
    pub colors: Vec<Vec3>,
    /// Per-triangle indices into `colors` (empty when the mesh has none; None where a
    /// triangle has none).
    pub color_indices: Vec<Option<[u32; 3]>>,
    /// Per-triangle index into `materials`, or None.
    pub triangle_material: Vec<Option<u32>>,
    pub materials: Vec<MaterialDesc>,
    /// Things worth telling the user that did not stop the load.
    pub warnings: Vec<String>,
}

/// A failed OBJ load: the message and the line it concerns when known.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ObjError {
    pub line: Option<usize>,
    pub message: String,
}

impl ObjError {
    fn new(line: Option<usize>, message: impl Into<String>) -> Self {
        Self {
            line,
            message: message.into(),
        }
    }
}

impl std::fmt::Display for ObjError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.line {
            Some(l) => write!(f, "line {l}: {}", self.message),
            None => write!(f, "{}", self.message),
        }
    }
}

impl std::error::Error for ObjError {}

/// Reads the OBJ at `path` (MTL files relative to it).
pub fn load_obj_file(path: &Path) -> Result<ObjMesh, ObjError> {
    load_obj_file_with(path, &ObjLimits::default(), &|_| {})
}

/// Like [`load_obj_file`], with explicit limits and a progress callback that receives the
/// fraction of the file read so far (in [0, 1], called about every 1%).
pub fn load_obj_file_with(path: &Path, limits: &ObjLimits, progress: &dyn Fn(f64)) -> Result<ObjMesh, ObjError> {
    let meta = std::fs::metadata(path).map_err(|e| ObjError::new(None, format!("cannot open: {e}")))?;
    if meta.is_dir() {
        return Err(ObjError::new(None, "is a directory, not an OBJ file"));
    }
    if !meta.is_file() {
        // A FIFO or device would block or never end.
        return Err(ObjError::new(None, "is not a regular file"));
    }
    if meta.len() > MAX_OBJ_BYTES {
        return Err(ObjError::new(
            None,
            format!("file is {} bytes, above the {MAX_OBJ_BYTES} byte limit", meta.len()),
        ));
    }
    let file = std::fs::File::open(path).map_err(|e| ObjError::new(None, format!("cannot open: {e}")))?;
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let read_mtl = |name: &Path| read_mtl_file(&dir.join(name));
    let mut reader = std::io::BufReader::with_capacity(1 << 16, file);
    parse_obj(&mut reader, meta.len(), &read_mtl, limits, progress)
}

/// Parses OBJ bytes; `read_mtl` returns the bytes of a referenced MTL file, if it exists.
pub fn load_obj_bytes(bytes: &[u8], read_mtl: &dyn Fn(&Path) -> Option<Vec<u8>>) -> Result<ObjMesh, ObjError> {
    load_obj_bytes_with(bytes, read_mtl, &ObjLimits::default())
}

/// Like [`load_obj_bytes`], with explicit limits.
pub fn load_obj_bytes_with(
    bytes: &[u8],
    read_mtl: &dyn Fn(&Path) -> Option<Vec<u8>>,
    limits: &ObjLimits,
) -> Result<ObjMesh, ObjError> {
    let read = |p: &Path| read_mtl(p).ok_or_else(|| "not found".to_string());
    let mut reader = bytes;
    parse_obj(&mut reader, bytes.len() as u64, &read, limits, &|_| {})
}

fn read_mtl_file(path: &Path) -> Result<Vec<u8>, String> {
    let meta = std::fs::metadata(path).map_err(|_| "not found".to_string())?;
    if !meta.is_file() {
        return Err("not a regular file".into());
    }
    if meta.len() > MAX_MTL_BYTES {
        return Err(format!("{} bytes, above the {MAX_MTL_BYTES} byte limit", meta.len()));
    }
    std::fs::read(path).map_err(|e| format!("cannot read: {e}"))
}

/// One face corner: 0-based indices of the position and (when given) the texture
/// coordinate and the normal.
#[derive(Clone, Copy)]
struct Corner {
    v: u32,
    vt: Option<u32>,
    vn: Option<u32>,
}

/// Per-group renumbering of file indices (see the module docs): `slot[i]` is (group, index
/// in the mesh) of file element `i`, valid when the group matches the current one.
#[derive(Default)]
struct Renumber {
    slot: Vec<(u32, u32)>,
}

impl Renumber {
    fn push(&mut self) {
        self.slot.push((u32::MAX, 0));
    }
    fn get<T: Copy>(&mut self, i: u32, group: u32, source: &[T], out: &mut Vec<T>) -> u32 {
        let s = &mut self.slot[i as usize];
        if s.0 != group {
            *s = (group, out.len() as u32);
            out.push(source[i as usize]);
        }
        s.1
    }
}

/// The parser's state while reading.
#[derive(Default)]
struct ObjReader {
    /// Read in f64 (see [`ObjMesh::origin`]); converted once the mesh's extent is known.
    file_positions: Vec<DVec3>,
    positions: Vec<DVec3>,
    file_normals: Vec<Vec3>,
    file_texcoords: Vec<Vec2>,
    pos_renumber: Renumber,
    normal_renumber: Renumber,
    texcoord_renumber: Renumber,
    group: u32,
    group_has_faces: bool,
    material: Option<u32>,
    material_names: HashMap<String, u32>,
    mesh: ObjMesh,
    corners: Vec<Corner>,
    short_faces: usize,
    nonfinite_triangles: usize,
    nonfinite_texcoords: usize,
    lines_and_points: usize,
    unknown_materials: Vec<String>,
}

fn parse_obj(
    reader: &mut dyn BufRead,
    total_bytes: u64,
    read_mtl: &dyn Fn(&Path) -> Result<Vec<u8>, String>,
    limits: &ObjLimits,
    progress: &dyn Fn(f64),
) -> Result<ObjMesh, ObjError> {
    let mut st = ObjReader::default();
    let mut buf = Vec::new();
    let mut line_no = 0usize;
    let mut bytes_read = 0u64;
    let step = (total_bytes / 100).max(1 << 20);
    let mut next_report = step;
    loop {
        buf.clear();
        let n = read_line(reader, &mut buf, limits.max_line_bytes).map_err(|e| ObjError::new(Some(line_no + 1), e))?;
        if n == 0 {
            break;
        }
        line_no += 1;
        bytes_read += n as u64;
        if bytes_read >= next_report {
            next_report = bytes_read + step;
            progress((bytes_read as f64 / total_bytes.max(1) as f64).min(1.0));
        }
        if buf.contains(&0) {
            return Err(ObjError::new(
                Some(line_no),
                "binary data (a NUL byte): this is not an OBJ text file",
            ));
        }
        let text = String::from_utf8_lossy(&buf);
        st.line(&text, read_mtl, limits)
            .map_err(|m| ObjError::new(Some(line_no), m))?;
    }
    progress(1.0);
    st.finish()
}

/// Reads one line (up to and including `\n`) into `buf`; returns the bytes consumed, 0 at
/// the end. Refuses lines longer than `max` without buffering them.
fn read_line(reader: &mut dyn BufRead, buf: &mut Vec<u8>, max: usize) -> Result<usize, String> {
    let mut total = 0;
    loop {
        let chunk = match reader.fill_buf() {
            Ok(c) => c,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(format!("cannot read: {e}")),
        };
        if chunk.is_empty() {
            return Ok(total);
        }
        let (take, done) = match chunk.iter().position(|&b| b == b'\n') {
            Some(i) => (i + 1, true),
            None => (chunk.len(), false),
        };
        if buf.len() + take > max {
            return Err(format!(
                "a line longer than {max} bytes: this is not an OBJ text file (binary data or no line breaks)"
            ));
        }
        buf.extend_from_slice(&chunk[..take]);
        reader.consume(take);
        total += take;
        if done {
            return Ok(total);
        }
    }
}

/// `vt u [v [w]]`: v defaults to 0 and w (3D textures) is ignored, as the OBJ spec allows.
fn parse_texcoord(words: &mut std::str::SplitWhitespace<'_>) -> Result<Vec2, String> {
    let mut uv = [0.0f32; 2];
    for (k, c) in uv.iter_mut().enumerate() {
        match words.next() {
            Some(w) => *c = w.parse().map_err(|_| format!("`vt`: '{w}' is not a number"))?,
            None if k == 0 => return Err("`vt` needs at least one number".into()),
            None => break,
        }
    }
    Ok(Vec2::from(uv))
}

/// The origin a mesh's vertices are stored relative to, axis by axis: the centre of their box
/// on an axis where it lies more than [`ANCHOR_DISTANCE_IN_SIZES`] of the mesh's size from
/// zero, else zero. Stored relative to it, every coordinate is at least as precise as read
/// directly into f32 (and converts back to the same f32).
fn anchor(positions: &[DVec3]) -> DVec3 {
    let Some(&first) = positions.first() else {
        return DVec3::ZERO;
    };
    let (lo, hi) = positions
        .iter()
        .fold((first, first), |(lo, hi), &p| (lo.min(p), hi.max(p)));
    let size = (hi - lo).max_element();
    let far = lo
        .abs()
        .max(hi.abs())
        .cmpgt(DVec3::splat(ANCHOR_DISTANCE_IN_SIZES * size));
    DVec3::select(far, (lo + hi) * 0.5, DVec3::ZERO)
}

/// The first three numbers of a `what` line (`v` in f64, see [`ObjMesh::origin`]; `vn` in
/// f32); more (a `v` weight, vertex colours) are ignored.
fn parse_triple<T: std::str::FromStr + Default + Copy>(
    words: &mut std::str::SplitWhitespace<'_>,
    what: &str,
) -> Result<[T; 3], String> {
    let mut v = [T::default(); 3];
    for (k, c) in v.iter_mut().enumerate() {
        let w = words
            .next()
            .ok_or_else(|| format!("`{what}` needs three numbers, found {k}"))?;
        *c = w.parse().map_err(|_| format!("`{what}`: '{w}' is not a number"))?;
    }
    Ok(v)
}

const VERTEX: (&str, &str) = ("vertex", "vertices");
const TEXCOORD: (&str, &str) = ("texture coordinate", "texture coordinates");
const NORMAL: (&str, &str) = ("normal", "normals");

/// Resolves a 1-based (or negative, relative) OBJ index against `count` elements so far.
fn resolve(word: &str, count: usize, (what, whats): (&str, &str)) -> Result<u32, String> {
    let i: i64 = word
        .parse()
        .map_err(|_| format!("face: '{word}' is not a {what} index"))?;
    let resolved = if i > 0 {
        i - 1
    } else if i < 0 {
        count as i64 + i
    } else {
        return Err(format!("face: {what} index 0 is invalid (OBJ indices start at 1)"));
    };
    if resolved < 0 || resolved >= count as i64 {
        return Err(format!(
            "face: {what} index {i} is out of range (the file has {count} {whats} before this line)"
        ));
    }
    Ok(resolved as u32)
}

impl ObjReader {
    fn line(
        &mut self,
        text: &str,
        read_mtl: &dyn Fn(&Path) -> Result<Vec<u8>, String>,
        limits: &ObjLimits,
    ) -> Result<(), String> {
        let line = text.split('#').next().unwrap_or("").trim();
        let mut words = line.split_whitespace();
        let Some(key) = words.next() else { return Ok(()) };
        let rest = line[key.len()..].trim();
        match key {
            "v" => {
                if self.file_positions.len() >= limits.max_vertices {
                    return Err(format!(
                        "more than {} vertices; Glint's limit per mesh (about {} MiB while loading)",
                        limits.max_vertices,
                        (limits.max_vertices as u64 * 44) >> 20
                    ));
                }
                let p = DVec3::from(parse_triple::<f64>(&mut words, "v")?);
                self.file_positions.push(p);
                self.pos_renumber.push();
            }
            "vn" => {
                let n = Vec3::from(parse_triple::<f32>(&mut words, "vn")?);
                self.file_normals.push(n);
                self.normal_renumber.push();
            }
            "vt" => {
                let uv = parse_texcoord(&mut words)?;
                self.file_texcoords.push(uv);
                self.texcoord_renumber.push();
            }
            "f" => self.face(words, limits)?,
            "l" | "p" => self.lines_and_points += 1,
            "o" | "g" => self.new_group(),
            "usemtl" => {
                let m = self.material_names.get(rest).copied();
                if m.is_none() && !rest.is_empty() && !self.unknown_materials.iter().any(|n| n == rest) {
                    self.unknown_materials.push(rest.to_string());
                }
                if m != self.material {
                    self.new_group();
                }
                self.material = m;
            }
            "mtllib" => self.material_library(rest, read_mtl),
            _ => {}
        }
        Ok(())
    }

    fn new_group(&mut self) {
        if self.group_has_faces {
            self.group += 1;
            self.group_has_faces = false;
        }
    }

    fn face(&mut self, words: std::str::SplitWhitespace<'_>, limits: &ObjLimits) -> Result<(), String> {
        self.corners.clear();
        for w in words {
            if w.matches('/').count() > 2 {
                return Err(format!("face: corner '{w}' has more than three indices"));
            }
            let mut parts = w.split('/');
            let v = resolve(parts.next().unwrap_or(""), self.file_positions.len(), VERTEX)?;
            let vt = match parts.next().filter(|t| !t.is_empty()) {
                Some(t) => Some(resolve(t, self.file_texcoords.len(), TEXCOORD)?),
                None => None,
            };
            let vn = match parts.next().filter(|t| !t.is_empty()) {
                Some(n) => Some(resolve(n, self.file_normals.len(), NORMAL)?),
                None => None,
            };
            self.corners.push(Corner { v, vt, vn });
        }
        if self.corners.len() < 3 {
            self.short_faces += 1;
            return Ok(());
        }
        let new_triangles = self.corners.len() - 2;
        if self.mesh.triangles.len() + new_triangles > limits.max_triangles {
            return Err(format!(
                "more than {} triangles; Glint's limit per mesh (split the file or decimate it)",
                limits.max_triangles
            ));
        }
        self.group_has_faces = true;
        let corners = std::mem::take(&mut self.corners);
        for k in 1..corners.len() - 1 {
            let tri = [corners[0], corners[k], corners[k + 1]];
            // Finite as f32 (the tracer's type), as a direct f32 parse would be.
            if tri
                .iter()
                .any(|c| !self.file_positions[c.v as usize].as_vec3().is_finite())
            {
                self.nonfinite_triangles += 1;
                continue;
            }
            let g = self.group;
            let idx = tri.map(|c| self.pos_renumber.get(c.v, g, &self.file_positions, &mut self.positions));
            let nidx = match (tri[0].vn, tri[1].vn, tri[2].vn) {
                (Some(a), Some(b), Some(c)) => Some([a, b, c].map(|n| {
                    self.normal_renumber
                        .get(n, g, &self.file_normals, &mut self.mesh.normals)
                })),
                _ => None,
            };
            let tidx = match (tri[0].vt, tri[1].vt, tri[2].vt) {
                (Some(a), Some(b), Some(c)) => {
                    let corners = [a, b, c];
                    if corners.iter().all(|&t| self.file_texcoords[t as usize].is_finite()) {
                        Some(corners.map(|t| {
                            self.texcoord_renumber
                                .get(t, g, &self.file_texcoords, &mut self.mesh.texcoords)
                        }))
                    } else {
                        self.nonfinite_texcoords += 1;
                        None
                    }
                }
                _ => None,
            };
            self.mesh.triangles.push(idx);
            self.mesh.normal_indices.push(nidx);
            self.mesh.texcoord_indices.push(tidx);
            self.mesh.triangle_material.push(self.material);
        }
        self.corners = corners;
        Ok(())
    }

    fn material_library(&mut self, rest: &str, read_mtl: &dyn Fn(&Path) -> Result<Vec<u8>, String>) {
        // The name may contain spaces; several libraries may also be listed on one line.
        let names: Vec<&str> = match read_mtl(Path::new(rest)) {
            Ok(bytes) => {
                self.add_materials(&bytes, rest);
                return;
            }
            Err(_) if rest.contains(char::is_whitespace) => rest.split_whitespace().collect(),
            Err(e) => {
                self.warn_mtl(rest, &e);
                return;
            }
        };
        for name in names {
            match read_mtl(Path::new(name)) {
                Ok(bytes) => self.add_materials(&bytes, name),
                Err(e) => self.warn_mtl(name, &e),
            }
        }
    }

    fn warn_mtl(&mut self, name: &str, why: &str) {
        self.mesh.warnings.push(format!(
            "material library {name}: {why}; its materials fall back to the default"
        ));
    }

    fn add_materials(&mut self, bytes: &[u8], name: &str) {
        let (materials, warnings) = parse_mtl(bytes, name);
        self.mesh.warnings.extend(warnings);
        // map_Kd paths are relative to the MTL file; make them relative to the OBJ's folder,
        // which the scene builder resolves against (an absolute path stays as it is).
        let mtl_dir = Path::new(name).parent().unwrap_or(Path::new(""));
        for mut m in materials {
            if let Some(t) = m.albedo_texture.as_mut() {
                *t = mtl_dir.join(&*t).to_string_lossy().into_owned();
            }
            let index = self.mesh.materials.len() as u32;
            self.material_names.insert(m.name.clone(), index);
            self.mesh.materials.push(m);
        }
    }

    fn finish(mut self) -> Result<ObjMesh, ObjError> {
        let origin = anchor(&self.positions);
        self.mesh.origin = origin;
        self.mesh.positions = self.positions.iter().map(|&p| (p - origin).as_vec3()).collect();
        self.positions = Vec::new();
        // Degenerate but harmless input still deserves a word: zero-area triangles can never be
        // hit and contribute nothing to computed normals; unusable file normals fall back to
        // computed (or face) normals.
        let m = &self.mesh;
        let zero_area = m
            .triangles
            .iter()
            .filter(|t| {
                let p = t.map(|i| m.positions[i as usize]);
                (p[1] - p[0]).cross(p[2] - p[0]).length_squared() == 0.0
            })
            .count();
        let bad_normals = m
            .normal_indices
            .iter()
            .flatten()
            .flatten()
            .filter(|&&i| {
                let n = m.normals[i as usize];
                !n.is_finite() || n.length_squared() == 0.0
            })
            .count();
        let w = &mut self.mesh.warnings;
        if !self.unknown_materials.is_empty() {
            w.push(format!(
                "usemtl names with no MTL material ({}); those faces use the default material",
                self.unknown_materials.join(", ")
            ));
        }
        if self.short_faces > 0 {
            w.push(format!(
                "{} with fewer than three vertices skipped",
                count(self.short_faces, "face", "faces")
            ));
        }
        if self.nonfinite_triangles > 0 {
            w.push(format!(
                "{} with NaN or infinite coordinates skipped",
                count(self.nonfinite_triangles, "triangle", "triangles")
            ));
        }
        if self.nonfinite_texcoords > 0 {
            w.push(format!(
                "{} NaN or infinite texture coordinates (untextured there)",
                count(self.nonfinite_texcoords, "triangle has", "triangles have")
            ));
        }
        if zero_area > 0 {
            w.push(format!(
                "{} of zero area (they cannot be hit and do not shade)",
                count(zero_area, "triangle", "triangles")
            ));
        }
        if bad_normals > 0 {
            w.push(format!(
                "{} zero-length or NaN (computed normals are used there)",
                count(bad_normals, "face-corner normal is", "face-corner normals are")
            ));
        }
        if self.mesh.triangles.is_empty() {
            let what = if self.file_positions.is_empty() {
                "no vertices".to_string()
            } else if self.nonfinite_triangles > 0 {
                "only faces with NaN or infinite coordinates".to_string()
            } else if self.lines_and_points > 0 || self.short_faces > 0 {
                format!(
                    "only lines and points ({} statements), no faces with three or more vertices",
                    self.lines_and_points + self.short_faces
                )
            } else {
                "vertices but no faces".to_string()
            };
            return Err(ObjError::new(None, format!("nothing to render: the file has {what}")));
        }
        Ok(self.mesh)
    }
}

fn count(n: usize, one: &str, many: &str) -> String {
    format!("{n} {}", if n == 1 { one } else { many })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn load(text: &str) -> Result<ObjMesh, ObjError> {
        load_obj_bytes(text.as_bytes(), &|_| None)
    }

    #[test]
    fn a_mesh_far_from_the_origin_keeps_its_detail_relative_to_its_centre() {
        // A 1 mm triangle at survey coordinates on x and z; f32 alone resolves 1.6 cm there.
        let m =
            load("v 148376.0001 0.5 -223423.0\nv 148376.0011 0.5 -223423.0\nv 148376.0001 0.501 -223423.0\nf 1 2 3\n")
                .expect("loads");
        assert_eq!(m.origin, DVec3::new(148376.0006, 0.0, -223423.0));
        let edge = m.positions[1] - m.positions[0];
        assert!((edge - Vec3::new(0.001, 0.0, 0.0)).length() < 1e-9, "{edge}");
        assert!(m.warnings.is_empty(), "no longer of zero area: {:?}", m.warnings);
        // Near the origin nothing moves.
        let m = load("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").expect("loads");
        assert_eq!(m.origin, DVec3::ZERO);
        assert_eq!(m.positions[1], Vec3::X);
    }

    #[test]
    fn degenerate_triangles_and_bad_normals_are_reported() {
        let m = load(
            "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 2 0 0\nvn 0 0 0\nvn nan 0 1\nvn 0 0 1\nf 1//3 2//3 3//3\nf 1//1 2//2 4//3\n",
        )
        .expect("loads");
        assert_eq!(m.triangles.len(), 2);
        assert!(
            m.warnings.iter().any(|w| w.contains("1 triangle of zero area")),
            "{:?}",
            m.warnings
        );
        assert!(
            m.warnings.iter().any(|w| w.contains("2 face-corner normals are")),
            "{:?}",
            m.warnings
        );
    }

    #[test]
    fn quads_are_triangulated_and_negative_indices_work() {
        let m = load("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf -4 -3 -2 -1\n").expect("loads");
        assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3]]);
    }

    #[test]
    fn relative_indices_count_from_the_current_line() {
        // The second face's -3..-1 are vertices 4..6, defined after the first face.
        let m = load("v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\nv 5 0 0\nv 6 0 0\nv 5 1 0\nf -3 -2 -1\n").expect("loads");
        assert_eq!(m.triangles.len(), 2);
        let second = m.triangles[1].map(|i| m.positions[i as usize].x);
        assert_eq!(second, [5.0, 6.0, 5.0]);
    }

    #[test]
    fn mixed_quads_and_ngons_fan_triangulate() {
        let m =
            load("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv -1 0.5 0\nf 1 2 3\nf 1 2 3 4\nf 1 2 3 4 5\n").expect("loads");
        assert_eq!(m.triangles.len(), 1 + 2 + 3);
    }

    #[test]
    fn out_of_range_index_names_its_line() {
        let e = load("v 0 0 0\nv 1 0 0\nv 1 1 0\n\nf 1 2 7\n").expect_err("bad index");
        assert_eq!(e.line, Some(5), "{e:?}");
        assert!(e.message.contains("out of range"), "{e}");
        let e = load("v 0 0 0\nv 1 0 0\nv 1 1 0\nf 0 1 2\n").expect_err("zero");
        assert_eq!(e.line, Some(4));
        assert!(e.message.contains("index 0"), "{e}");
        let e = load("v 0 0 0\nv 1 0 0\nv 1 1 0\nf -4 1 2\n").expect_err("relative too far");
        assert_eq!(e.line, Some(4));
        let e = load("v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1//2 2//1 3//1\n").expect_err("normal");
        assert!(e.message.contains("normal index"), "{e}");
    }

    #[test]
    fn lines_only_is_nothing_to_render() {
        let e = load("v 0 0 0\nv 1 0 0\nl 1 2\np 1\nf 1 2\n").expect_err("nothing");
        assert!(e.message.contains("nothing to render"), "{e:?}");
        assert!(e.message.contains("lines and points"), "{e:?}");
    }

    #[test]
    fn nan_vertices_are_skipped_with_a_warning() {
        let m = load("v 0 0 0\nv 1 0 0\nv 1 1 0\nv nan 0 0\nf 1 2 3\nf 1 2 4\n").expect("loads");
        assert_eq!(m.triangles.len(), 1);
        assert!(m.warnings.iter().any(|w| w.contains("NaN")));
    }

    #[test]
    fn missing_mtl_warns() {
        let m = load("mtllib nope.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nusemtl x\nf 1 2 3\n").expect("loads");
        assert!(m.warnings.iter().any(|w| w.contains("nope.mtl")), "{:?}", m.warnings);
        assert_eq!(m.triangle_material, vec![None]);
    }

    #[test]
    fn mtl_materials_attach_to_faces() {
        let mtl = b"newmtl red\nKd 1 0 0\n".to_vec();
        let m = load_obj_bytes(
            b"mtllib a.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\nusemtl red\nf 1 2 3\n",
            &|p| (p == Path::new("a.mtl")).then(|| mtl.clone()),
        )
        .expect("loads");
        assert_eq!(m.triangle_material, vec![None, Some(0)]);
        // The material change starts a group: its vertices are numbered anew.
        assert_eq!(m.positions.len(), 6);
        assert!(m.warnings.is_empty(), "{:?}", m.warnings);
    }

    #[test]
    fn normals_only_where_every_corner_has_one() {
        let m = load("v 0 0 0\nv 1 0 0\nv 1 1 0\nvn 0 0 1\nf 1//1 2//1 3//1\nf 1 2 3\nf 1/ 2 3//1\n").expect("loads");
        assert_eq!(m.normal_indices, vec![Some([0, 0, 0]), None, None]);
    }

    #[test]
    fn texcoords_attach_per_corner_and_follow_groups() {
        let m = load(
            "v 0 0 0\nv 1 0 0\nv 1 1 0\nvt 0 0\nvt 1 0 0.5\nvt 1\nvt nan 1\n\
             f 1/1 2/2 3/3\nf 1 2 3\nf 1/1/ 2/2 3/4\ng b\nf 1/3 2/2 3/1\n",
        )
        .expect("loads");
        assert_eq!(m.texcoord_indices[1], None);
        // A NaN coordinate drops the face's coordinates, with a warning.
        assert_eq!(m.texcoord_indices[2], None);
        assert!(
            m.warnings.iter().any(|w| w.contains("texture coordinates")),
            "{:?}",
            m.warnings
        );
        let uv = |t: usize| m.texcoord_indices[t].expect("has uv").map(|i| m.texcoords[i as usize]);
        assert_eq!(uv(0), [Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.0), Vec2::new(1.0, 0.0)]);
        assert_eq!(uv(3), [Vec2::new(1.0, 0.0), Vec2::new(1.0, 0.0), Vec2::new(0.0, 0.0)]);
        let e = load("v 0 0 0\nvt x 0\n").expect_err("bad vt");
        assert_eq!(e.line, Some(2));
        assert!(e.message.contains("'x'"), "{e}");
        let e = load("v 0 0 0\nv 1 0 0\nv 1 1 0\nvt 0 0\nf 1/2 2/1 3/1\n").expect_err("vt range");
        assert!(e.message.contains("texture coordinate index 2 is out of range"), "{e}");
    }

    #[test]
    fn map_kd_paths_become_relative_to_the_obj() {
        let mtl = b"newmtl t\nmap_Kd -s 2 2 1 tex/wood grain.png\n".to_vec();
        let m = load_obj_bytes(b"mtllib mats/a.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\n", &|p| {
            (p == Path::new("mats/a.mtl")).then(|| mtl.clone())
        })
        .expect("loads");
        let want = Path::new("mats").join("tex/wood grain.png");
        assert_eq!(m.materials[0].albedo_texture.as_deref(), want.to_str());
    }

    #[test]
    fn triangle_and_line_limits_are_reported() {
        let limits = ObjLimits {
            max_triangles: 3,
            ..Default::default()
        };
        let text = "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\nf 1 2 3\nf 1 2 3\nf 1 2 3\n";
        let e = load_obj_bytes_with(text.as_bytes(), &|_| None, &limits).expect_err("limit");
        assert_eq!(e.line, Some(7));
        assert!(e.message.contains("more than 3 triangles"), "{e}");
        let limits = ObjLimits {
            max_line_bytes: 64,
            ..Default::default()
        };
        let long = format!("v 0 0 0 {}\n", "1 ".repeat(100));
        let e = load_obj_bytes_with(long.as_bytes(), &|_| None, &limits).expect_err("long line");
        assert!(e.message.contains("longer than 64 bytes"), "{e}");
    }

    #[test]
    fn binary_and_malformed_lines_name_the_line() {
        let e = load("v 0 0 0\n\0\x01\x02\n").expect_err("binary");
        assert_eq!(e.line, Some(2));
        let e = load("v 0 0\n").expect_err("short v");
        assert!(e.message.contains("three numbers"), "{e}");
        let e = load("v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 x\n").expect_err("bad face");
        assert!(e.message.contains("'x'"), "{e}");
    }
}
