//! OBJ/MTL loading with tobj: faces triangulated, every model merged into one object-space
//! mesh, and MTL materials mapped onto ours.
//!
//! MTL colour convention: `Kd` and `Ks` are reflectances and are taken as linear RGB, as
//! tinyobjloader, pbrt-v4's and Mitsuba 3's OBJ importers do (the Cornell box's published
//! `Kd` values are measured linear reflectances). Texture images, by contrast, are sRGB
//! encoded and decoded on load. Mapping: `Kd` -> albedo, `Ks` -> specular (non-zero `Ks`
//! makes the material Blinn-Phong), `Ns` -> shininess, `Ni` -> ior, `d` (or `1 - Tr`) ->
//! `transparency = 1 - d`.

use crate::scene_desc::{MaterialDesc, MaterialKind};
use glam::Vec3;
use std::io::{BufRead, Read};
use std::path::{Path, PathBuf};

/// Meshes larger than this are refused with a clear message instead of exhausting memory.
pub const MAX_TRIANGLES: usize = 20_000_000;
/// OBJ files larger than this are refused before reading.
pub const MAX_OBJ_BYTES: u64 = 4 << 30;

/// An OBJ mesh in object space.
#[derive(Clone, Debug, Default)]
pub struct ObjMesh {
    pub positions: Vec<Vec3>,
    pub triangles: Vec<[u32; 3]>,
    /// Normals given by the file (may be empty).
    pub normals: Vec<Vec3>,
    /// Per-triangle normal indices into `normals`, or None where the face has none.
    pub normal_indices: Vec<Option<[u32; 3]>>,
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

/// Reads the OBJ at `path` (MTL files relative to it).
pub fn load_obj_file(path: &Path) -> Result<ObjMesh, ObjError> {
    let meta = std::fs::metadata(path).map_err(|e| ObjError::new(None, format!("cannot open: {e}")))?;
    if meta.is_dir() {
        return Err(ObjError::new(None, "is a directory, not an OBJ file"));
    }
    if meta.len() > MAX_OBJ_BYTES {
        return Err(ObjError::new(
            None,
            format!("file is {} bytes, above the {} byte limit", meta.len(), MAX_OBJ_BYTES),
        ));
    }
    let bytes = std::fs::read(path).map_err(|e| ObjError::new(None, format!("cannot read: {e}")))?;
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    load_obj_bytes(&bytes, &|name: &Path| std::fs::read(dir.join(name)).ok())
}

/// Parses OBJ bytes; `read_mtl` returns the bytes of a referenced MTL file, if it exists.
pub fn load_obj_bytes(bytes: &[u8], read_mtl: &dyn Fn(&Path) -> Option<Vec<u8>>) -> Result<ObjMesh, ObjError> {
    let options = tobj::LoadOptions {
        triangulate: true,
        single_index: false,
        ignore_points: true,
        ignore_lines: true,
        ..Default::default()
    };
    let missing_mtl = std::cell::RefCell::new(Vec::<PathBuf>::new());
    let mtl_loader = |p: &Path| -> tobj::MTLLoadResult {
        match read_mtl(p) {
            Some(b) => tobj::load_mtl_buf(&mut std::io::Cursor::new(b)),
            None => {
                missing_mtl.borrow_mut().push(p.to_path_buf());
                Err(tobj::LoadError::OpenFileFailed)
            }
        }
    };
    let mut reader = LineCounter::new(bytes);
    // tobj is third-party code on untrusted input: a panic inside it must become an error.
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        tobj::load_obj_buf(&mut reader, &options, mtl_loader)
    }));
    let lines_read = reader.lines;
    let (models, materials) = match result {
        Err(_) => return Err(ObjError::new(Some(lines_read), "the OBJ parser failed on this line")),
        Ok(Err(e)) => return Err(describe_load_error(bytes, e, lines_read)),
        Ok(Ok(v)) => v,
    };
    let mut mesh = ObjMesh::default();
    for p in missing_mtl.into_inner() {
        mesh.warnings.push(format!(
            "material library {} not found; using the default material",
            p.display()
        ));
    }
    match materials {
        Ok(mats) => mesh.materials = mats.iter().map(map_mtl_material).collect(),
        Err(e) if mesh.warnings.is_empty() => mesh
            .warnings
            .push(format!("material library unreadable ({e}); using the default material")),
        Err(_) => {}
    }
    let mut dropped_nonfinite = 0usize;
    for model in &models {
        let m = &model.mesh;
        let base = mesh.positions.len() as u32;
        let nbase = mesh.normals.len() as u32;
        mesh.positions
            .extend(m.positions.chunks_exact(3).map(|c| Vec3::new(c[0], c[1], c[2])));
        mesh.normals
            .extend(m.normals.chunks_exact(3).map(|c| Vec3::new(c[0], c[1], c[2])));
        let has_normals = m.normal_indices.len() == m.indices.len() && !m.normals.is_empty();
        let material = m
            .material_id
            .filter(|&id| id < mesh.materials.len())
            .map(|id| id as u32);
        for (f, tri) in m.indices.chunks_exact(3).enumerate() {
            let t = [tri[0] + base, tri[1] + base, tri[2] + base];
            if t.iter().any(|&i| !mesh.positions[i as usize].is_finite()) {
                dropped_nonfinite += 1;
                continue;
            }
            mesh.triangles.push(t);
            mesh.normal_indices.push(has_normals.then(|| {
                let n = &m.normal_indices[3 * f..3 * f + 3];
                [n[0] + nbase, n[1] + nbase, n[2] + nbase]
            }));
            mesh.triangle_material.push(material);
        }
        if mesh.triangles.len() > MAX_TRIANGLES {
            return Err(ObjError::new(
                None,
                format!("more than {MAX_TRIANGLES} triangles; Glint's limit per mesh"),
            ));
        }
    }
    if dropped_nonfinite > 0 {
        mesh.warnings.push(format!(
            "{dropped_nonfinite} faces with NaN or infinite coordinates were skipped"
        ));
    }
    if mesh.triangles.is_empty() {
        let what = if mesh.positions.is_empty() {
            "no vertices"
        } else {
            "no faces with three or more vertices (only points or lines)"
        };
        return Err(ObjError::new(None, format!("nothing to render: the file has {what}")));
    }
    Ok(mesh)
}

fn map_mtl_material(m: &tobj::Material) -> MaterialDesc {
    let clamp01 = |c: [f32; 3]| c.map(|v| if v.is_finite() { v.clamp(0.0, 1.0) } else { 0.0 });
    let mut d = MaterialDesc::lambert(&m.name, clamp01(m.diffuse.unwrap_or([0.8; 3])));
    let ks = clamp01(m.specular.unwrap_or([0.0; 3]));
    if ks.iter().any(|&v| v > 0.0) {
        d.kind = MaterialKind::BlinnPhong;
        d.specular = ks;
        d.shininess = m.shininess.filter(|s| s.is_finite()).unwrap_or(32.0).clamp(0.0, 1e6);
    }
    if let Some(ior) = m.optical_density.filter(|v| v.is_finite() && *v > 0.0) {
        d.ior = ior;
    }
    let dissolve = m
        .dissolve
        .or_else(|| {
            m.unknown_param
                .get("Tr")
                .and_then(|t| t.trim().parse::<f32>().ok())
                .map(|tr| 1.0 - tr)
        })
        .filter(|v| v.is_finite());
    if let Some(dv) = dissolve {
        d.transparency = (1.0 - dv).clamp(0.0, 1.0);
    }
    d
}

fn describe_load_error(bytes: &[u8], e: tobj::LoadError, lines_read: usize) -> ObjError {
    use tobj::LoadError as E;
    match e {
        E::FaceVertexOutOfBounds | E::FaceNormalOutOfBounds | E::FaceTexCoordOutOfBounds => {
            let line = first_bad_face_line(bytes);
            ObjError::new(
                line.or(Some(lines_read)),
                format!("{e}: a face refers to a vertex that does not exist"),
            )
        }
        E::ReadError => ObjError::new(Some(lines_read), "the file is not text (read error)"),
        _ => ObjError::new(Some(lines_read), e.to_string()),
    }
}

/// Finds the first face line with an index that is zero or out of range, counting `v`, `vt`
/// and `vn` lines seen so far (negative indices are relative, per the OBJ spec).
fn first_bad_face_line(bytes: &[u8]) -> Option<usize> {
    let text = String::from_utf8_lossy(bytes);
    let (mut nv, mut nt, mut nn) = (0i64, 0i64, 0i64);
    for (i, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        match words.next() {
            Some("v") => nv += 1,
            Some("vt") => nt += 1,
            Some("vn") => nn += 1,
            Some("f") => {
                for w in words {
                    for (k, part) in w.split('/').enumerate() {
                        if part.is_empty() {
                            continue;
                        }
                        let count = [nv, nt, nn][k.min(2)];
                        let ok = match part.parse::<i64>() {
                            Ok(idx) if idx > 0 => idx <= count,
                            Ok(idx) if idx < 0 => -idx <= count,
                            _ => false,
                        };
                        if !ok {
                            return Some(i + 1);
                        }
                    }
                }
            }
            _ => {}
        }
    }
    None
}

/// A reader that counts the lines tobj has consumed, so parse errors can name a line.
struct LineCounter<'a> {
    inner: std::io::BufReader<&'a [u8]>,
    lines: usize,
}

impl<'a> LineCounter<'a> {
    fn new(bytes: &'a [u8]) -> Self {
        Self {
            inner: std::io::BufReader::new(bytes),
            lines: 0,
        }
    }
}

impl Read for LineCounter<'_> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        self.lines += buf[..n].iter().filter(|&&b| b == b'\n').count();
        Ok(n)
    }
}

impl BufRead for LineCounter<'_> {
    fn fill_buf(&mut self) -> std::io::Result<&[u8]> {
        self.inner.fill_buf()
    }
    fn consume(&mut self, amt: usize) {
        if let Ok(buf) = self.inner.fill_buf() {
            let amt = amt.min(buf.len());
            self.lines += buf[..amt].iter().filter(|&&b| b == b'\n').count();
        }
        self.inner.consume(amt);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn load(text: &str) -> Result<ObjMesh, ObjError> {
        load_obj_bytes(text.as_bytes(), &|_| None)
    }

    #[test]
    fn quads_are_triangulated_and_negative_indices_work() {
        let m = load("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf -4 -3 -2 -1\n").expect("loads");
        assert_eq!(m.triangles.len(), 2);
    }

    #[test]
    fn out_of_range_index_names_its_line() {
        let e = load("v 0 0 0\nv 1 0 0\nv 1 1 0\n\nf 1 2 7\n").expect_err("bad index");
        assert_eq!(e.line, Some(5), "{e:?}");
    }

    #[test]
    fn lines_only_is_nothing_to_render() {
        let e = load("v 0 0 0\nv 1 0 0\nl 1 2\n").expect_err("nothing");
        assert!(e.message.contains("nothing to render"), "{e:?}");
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
    }
}
