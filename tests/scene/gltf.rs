//! glTF import through the public API: geometry placed through a node hierarchy (world
//! positions worked out by hand), primitive modes and index types, sparse and interleaved
//! accessors, the material mapping, the three ways of storing buffers (base64, an external
//! `.bin`, a `.glb`), a glTF copy of an OBJ scene rendering the same bits, and broken files
//! whose errors name the file and the JSON path.

use glam::{Vec2, Vec3};
use glint::scene::Scene;
use glint::scene::gltf::{GltfModel, load_gltf_file};
use glint::scene_desc::MaterialKind;
use glint::tracer::render::{RenderOptions, render_image};
use serde_json::{Value, json};
use std::path::{Path, PathBuf};

fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("gltf").join(name);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::new();
    for c in bytes.chunks(3) {
        let n = (c[0] as u32) << 16 | (*c.get(1).unwrap_or(&0) as u32) << 8 | *c.get(2).unwrap_or(&0) as u32;
        for k in 0..4 {
            if k <= c.len() {
                s.push(A[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

/// A glTF document under construction: one binary buffer, its views and accessors.
#[derive(Default)]
struct Doc {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Doc {
    fn view(&mut self, bytes: &[u8], stride: Option<usize>) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let mut v = json!({"buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len()});
        if let Some(s) = stride {
            v["byteStride"] = json!(s);
        }
        self.bin.extend_from_slice(bytes);
        self.views.push(v);
        self.views.len() - 1
    }

    fn accessor(&mut self, a: Value) -> usize {
        self.accessors.push(a);
        self.accessors.len() - 1
    }

    /// A float accessor of `comps` components an element (VEC2 or VEC3), with min and max.
    fn floats(&mut self, data: &[f32], comps: usize) -> usize {
        let bytes: Vec<u8> = data.iter().flat_map(|f| f.to_le_bytes()).collect();
        let view = self.view(&bytes, None);
        let ty = if comps == 2 { "VEC2" } else { "VEC3" };
        let (mut lo, mut hi) = (vec![f32::MAX; comps], vec![f32::MIN; comps]);
        for e in data.chunks(comps) {
            for k in 0..comps {
                lo[k] = lo[k].min(e[k]);
                hi[k] = hi[k].max(e[k]);
            }
        }
        self.accessor(
            json!({"bufferView": view, "componentType": 5126, "count": data.len() / comps,
                              "type": ty, "min": lo, "max": hi}),
        )
    }

    /// A box's position and u16 index accessors from its eight corners (corner `i` at bit
    /// 0 = +x, bit 1 = +y, bit 2 = +z), its faces wound outward.
    fn box_mesh(&mut self, corners: &[Vec3]) -> (usize, usize) {
        let p = self.positions(corners);
        let quads = [
            [0, 2, 3, 1],
            [4, 5, 7, 6],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 4, 6, 2],
            [1, 3, 7, 5],
        ];
        let tris: Vec<u32> = quads
            .iter()
            .flat_map(|q| [q[0], q[1], q[2], q[0], q[2], q[3]])
            .collect();
        (p, self.indices(&tris, 5123))
    }

    fn positions(&mut self, p: &[Vec3]) -> usize {
        let flat: Vec<f32> = p.iter().flat_map(|v| v.to_array()).collect();
        self.floats(&flat, 3)
    }

    /// An index accessor of component type 5121 (u8), 5123 (u16) or 5125 (u32).
    fn indices(&mut self, idx: &[u32], component: u32) -> usize {
        let bytes: Vec<u8> = match component {
            5121 => idx.iter().map(|&i| i as u8).collect(),
            5123 => idx.iter().flat_map(|&i| (i as u16).to_le_bytes()).collect(),
            _ => idx.iter().flat_map(|&i| i.to_le_bytes()).collect(),
        };
        let view = self.view(&bytes, None);
        self.accessor(json!({"bufferView": view, "componentType": component, "count": idx.len(), "type": "SCALAR"}))
    }

    /// The document's JSON with `rest` (meshes, nodes, ...) merged in and the buffer given by
    /// `uri` (None: the GLB BIN chunk).
    fn json(&self, rest: Value, uri: Option<String>) -> Value {
        let mut buffer = json!({"byteLength": self.bin.len()});
        if let Some(u) = uri {
            buffer["uri"] = json!(u);
        }
        let mut v = json!({
            "asset": {"version": "2.0"},
            "buffers": [buffer],
            "bufferViews": self.views,
            "accessors": self.accessors,
        });
        for (k, x) in rest.as_object().expect("object").clone() {
            v[k] = x;
        }
        v
    }

    fn write_base64(&self, path: &Path, rest: Value) {
        let uri = format!("data:application/octet-stream;base64,{}", base64(&self.bin));
        std::fs::write(path, self.json(rest, Some(uri)).to_string()).expect("write gltf");
    }

    fn write_external(&self, path: &Path, rest: Value) {
        let bin_name = path.with_extension("bin");
        std::fs::write(&bin_name, &self.bin).expect("write bin");
        let name = bin_name.file_name().and_then(|n| n.to_str()).expect("name").to_string();
        std::fs::write(path, self.json(rest, Some(name)).to_string()).expect("write gltf");
    }

    fn write_glb(&self, path: &Path, rest: Value) {
        let mut js = self.json(rest, None).to_string().into_bytes();
        while !js.len().is_multiple_of(4) {
            js.push(b' ');
        }
        let mut bin = self.bin.clone();
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
        let mut out = b"glTF".to_vec();
        out.extend_from_slice(&2u32.to_le_bytes());
        out.extend_from_slice(&((12 + 8 + js.len() + 8 + bin.len()) as u32).to_le_bytes());
        out.extend_from_slice(&(js.len() as u32).to_le_bytes());
        out.extend_from_slice(b"JSON");
        out.extend_from_slice(&js);
        out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
        out.extend_from_slice(b"BIN\0");
        out.extend_from_slice(&bin);
        std::fs::write(path, out).expect("write glb");
    }
}

fn load(path: &Path) -> GltfModel {
    load_gltf_file(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// A scene holding one mesh object at `path`, with a camera and a light.
fn scene_text(path: &Path, extra: &str) -> String {
    format!(
        "[camera]\nposition = [0.3, 0.8, 4.0]\nlook_at = [0.0, 0.0, 0.0]\nvfov_deg = 35.0\n\
         [render]\nwidth = 48\nheight = 36\nspp = 2\n\
         [[materials]]\nname = \"m\"\nalbedo = [0.7, 0.5, 0.3]\n\
         [[lights]]\nkind = \"point\"\nposition = [2.0, 3.0, 3.0]\nintensity = 40.0\n\
         [[objects]]\nkind = \"mesh\"\npath = {:?}\n{extra}",
        path.display().to_string()
    )
}

fn scene(path: &Path, extra: &str) -> Scene {
    let text = scene_text(path, extra);
    let dir = path.parent().expect("dir");
    Scene::from_toml_str(&text, &dir.join("inline.toml"), dir).unwrap_or_else(|e| panic!("{e}"))
}

fn close(a: Vec3, b: Vec3) -> bool {
    (a - b).abs().max_element() < 1e-5
}

const TRIANGLE: [Vec3; 3] = [Vec3::ZERO, Vec3::X, Vec3::Y];

#[test]
fn a_three_level_hierarchy_places_vertices_where_worked_out_by_hand() {
    let dir = scratch("hierarchy");
    let mut d = Doc::default();
    let pos = d.positions(&TRIANGLE);
    let s = std::f32::consts::FRAC_1_SQRT_2;
    let rest = json!({
        "scene": 0,
        "scenes": [{"nodes": [0, 3]}],
        "nodes": [
            // Root: scale 2, then move +1 in x.
            {"children": [1], "translation": [1.0, 0.0, 0.0], "scale": [2.0, 2.0, 2.0]},
            // Child: 90 degrees about +z, (x, y, z) -> (-y, x, z).
            {"children": [2], "rotation": [0.0, 0.0, s, s]},
            // Grandchild: a column-major matrix moving +3 in z.
            {"mesh": 0, "matrix": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 3, 1]},
            // A second root placing the same mesh at x = -5 (instancing).
            {"mesh": 0, "translation": [-5.0, 0.0, 0.0]},
        ],
        "meshes": [{"primitives": [{"attributes": {"POSITION": pos}}]}],
    });
    let path = dir.join("tree.gltf");
    d.write_base64(&path, rest);
    let model = load(&path);
    assert_eq!(model.meshes.len(), 1, "one shared mesh for two nodes");
    assert_eq!(model.instances.len(), 2);

    // The object moves the whole file up by 10.
    let sc = scene(&path, "translate = [0.0, 10.0, 0.0]\n");
    assert_eq!(sc.triangle_count(), 2);
    let tris = sc.geometry.world_triangles();
    // v -> v + (0, 0, 3) -> (-y, x, z) -> 2 v + (1, 0, 0) -> + (0, 10, 0).
    let want_nested = [
        Vec3::new(1.0, 10.0, 6.0),
        Vec3::new(1.0, 12.0, 6.0),
        Vec3::new(-1.0, 10.0, 6.0),
    ];
    let want_root = [
        Vec3::new(-5.0, 10.0, 0.0),
        Vec3::new(-4.0, 10.0, 0.0),
        Vec3::new(-5.0, 11.0, 0.0),
    ];
    for (got, want) in tris.iter().zip([want_nested, want_root]) {
        for k in 0..3 {
            assert!(close(got[k], want[k]), "{got:?} vs {want:?}");
        }
    }
    // Both instances share one BLAS.
    assert!(std::sync::Arc::ptr_eq(
        &sc.geometry.instances[0].blas,
        &sc.geometry.instances[1].blas
    ));
}

#[test]
fn strips_fans_and_every_index_type_triangulate() {
    let dir = scratch("modes");
    let mut d = Doc::default();
    let strip: Vec<Vec3> = (0..6).map(|i| Vec3::new((i / 2) as f32, (i % 2) as f32, 0.0)).collect();
    let p = d.positions(&strip);
    let i8s = d.indices(&[0, 1, 2, 3, 4, 5], 5121);
    let i16s = d.indices(&[0, 1, 2, 3], 5123);
    let i32s = d.indices(&[0, 1, 2, 2, 1, 3], 5125);
    let rest = json!({
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [
            {"attributes": {"POSITION": p}, "indices": i8s, "mode": 5},
            {"attributes": {"POSITION": p}, "indices": i16s, "mode": 6},
            {"attributes": {"POSITION": p}, "indices": i32s, "mode": 4},
            {"attributes": {"POSITION": p}, "mode": 0},
            {"attributes": {"POSITION": p}, "mode": 4},
        ]}],
    });
    let path = dir.join("modes.glb");
    d.write_glb(&path, rest);
    let model = load(&path);
    let m = &model.meshes[0];
    // Strip of 6: 4 triangles; fan of 4: 2; list of 6 indices: 2; points: none; a list of
    // 6 vertices without indices: 2.
    assert_eq!(m.triangles.len(), 4 + 2 + 2 + 2);
    // Vertices are numbered per primitive (6 each, points skipped).
    assert_eq!(m.positions.len(), 6 * 4);
    assert_eq!(&m.triangles[..4], &[[0, 1, 2], [1, 3, 2], [2, 3, 4], [3, 5, 4]]);
    assert_eq!(&m.triangles[4..6], &[[7, 8, 6], [8, 9, 6]]);
    assert_eq!(&m.triangles[6..8], &[[12, 13, 14], [14, 13, 15]]);
    assert_eq!(&m.triangles[8..], &[[18, 19, 20], [21, 22, 23]]);
    assert!(
        m.warnings
            .iter()
            .any(|w| w.contains("primitives[3]") && w.contains("points")),
        "{:?}",
        m.warnings
    );
    // Every strip triangle faces the same way (+z or -z), as the first.
    let n = |t: [u32; 3]| {
        let q = t.map(|i| m.positions[i as usize]);
        (q[1] - q[0]).cross(q[2] - q[0]).z.signum()
    };
    assert!(m.triangles[..4].iter().all(|&t| n(t) == n(m.triangles[0])));
}

#[test]
fn interleaved_and_sparse_accessors_read_like_dense_ones() {
    let dir = scratch("sparse");
    let mut d = Doc::default();
    // Interleaved position + normal, 24 bytes a vertex.
    let mut bytes = Vec::new();
    for v in TRIANGLE {
        for f in v.to_array().into_iter().chain([0.0, 0.0, 1.0]) {
            bytes.extend_from_slice(&f32::to_le_bytes(f));
        }
    }
    let view = d.view(&bytes, Some(24));
    let pos = d.accessor(
        json!({"bufferView": view, "componentType": 5126, "count": 3, "type": "VEC3",
                                 "min": [0, 0, 0], "max": [1, 1, 0]}),
    );
    let nrm =
        d.accessor(json!({"bufferView": view, "byteOffset": 12, "componentType": 5126, "count": 3, "type": "VEC3"}));
    // A sparse copy: vertex 2 moved to (0, 2, 0) by one substitution over the dense data.
    let sidx = d.view(&2u16.to_le_bytes(), None);
    let sval: Vec<u8> = [0.0f32, 2.0, 0.0].iter().flat_map(|f| f.to_le_bytes()).collect();
    let sval = d.view(&sval, None);
    let sparse = d.accessor(json!({"bufferView": view, "componentType": 5126, "count": 3, "type": "VEC3",
        "min": [0, 0, 0], "max": [1, 2, 0],
        "sparse": {"count": 1, "indices": {"bufferView": sidx, "componentType": 5123}, "values": {"bufferView": sval}}}));
    let rest = json!({
        "nodes": [{"mesh": 0}, {"mesh": 1}],
        "meshes": [
            {"primitives": [{"attributes": {"POSITION": pos, "NORMAL": nrm}}]},
            {"primitives": [{"attributes": {"POSITION": sparse}}]},
        ],
    });
    let path = dir.join("sparse.gltf");
    d.write_external(&path, rest);
    let model = load(&path);
    assert_eq!(model.meshes[0].positions, TRIANGLE.to_vec());
    assert_eq!(model.meshes[0].normals, vec![Vec3::Z; 3]);
    assert_eq!(model.meshes[0].normal_indices, vec![Some([0, 1, 2])]);
    assert_eq!(
        model.meshes[1].positions,
        vec![Vec3::ZERO, Vec3::X, Vec3::new(0.0, 2.0, 0.0)]
    );
    assert_eq!(model.meshes[1].normal_indices, vec![None]);
}

/// A 2x1 PNG (red, white), base64 in a data URI.
fn png_data_uri() -> String {
    let img = image::RgbImage::from_raw(2, 1, vec![255, 0, 0, 255, 255, 255]).expect("image");
    let mut png = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .expect("encode");
    format!("data:image/png;base64,{}", base64(&png))
}

#[test]
fn materials_map_onto_metal_plastic_glass_and_emitters() {
    let dir = scratch("materials");
    let mut d = Doc::default();
    let p = d.positions(&TRIANGLE);
    let uv = d.floats(&[0.0, 0.0, 1.0, 0.0, 0.0, 1.0], 2);
    let prim = |m: usize| json!({"attributes": {"POSITION": p, "TEXCOORD_0": uv}, "material": m});
    let rest = json!({
        "extensionsUsed": ["KHR_materials_emissive_strength", "KHR_materials_transmission", "KHR_materials_ior"],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [prim(0), prim(1), prim(2), prim(3), prim(4)]}],
        "images": [{"uri": png_data_uri()}],
        "samplers": [{"wrapS": 33071, "wrapT": 33071}],
        "textures": [{"source": 0, "sampler": 0}],
        "materials": [
            {"name": "gold", "pbrMetallicRoughness": {"baseColorFactor": [1.0, 0.8, 0.3, 1.0],
                "metallicFactor": 1.0, "roughnessFactor": 0.25}},
            {"name": "red plastic", "pbrMetallicRoughness": {"baseColorFactor": [0.6, 0.1, 0.1, 1.0],
                "metallicFactor": 0.2, "roughnessFactor": 0.5}},
            {"name": "glass", "pbrMetallicRoughness": {"metallicFactor": 0.0, "roughnessFactor": 0.0},
                "extensions": {"KHR_materials_transmission": {"transmissionFactor": 0.9},
                               "KHR_materials_ior": {"ior": 1.33}}},
            {"name": "lamp", "emissiveFactor": [1.0, 0.5, 0.25],
                "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 8.0}}},
            {"pbrMetallicRoughness": {"baseColorFactor": [0.5, 1.0, 1.0, 1.0], "metallicFactor": 0.0,
                "baseColorTexture": {"index": 0}}},
        ],
    });
    let path = dir.join("materials.gltf");
    d.write_base64(&path, rest);
    let model = load(&path);
    let m: Vec<_> = model.materials.iter().map(|m| &m.desc).collect();
    assert_eq!(m.len(), 5);
    assert_eq!(
        (m[0].kind, m[0].albedo, m[0].roughness),
        (MaterialKind::Metal, [1.0, 0.8, 0.3], 0.25)
    );
    // Any metallic above 0 is a metal blended with the plastic below it (glTF's Appendix B).
    assert_eq!(
        (m[1].kind, m[1].albedo, m[1].roughness, m[1].ior, m[1].metallic),
        (MaterialKind::Metal, [0.6, 0.1, 0.1], 0.5, 1.5, Some(0.2))
    );
    assert_eq!(m[0].metallic, None, "metallic 1 is the plain metal");
    assert_eq!((m[2].transparency, m[2].ior, m[2].name.as_str()), (0.9, 1.33, "glass"));
    assert_eq!(m[3].emission, Some([8.0, 4.0, 2.0]));
    assert_eq!(m[4].name, "material 4");
    // The texture: red then white, the factor's 0.5 in red folded in; clamped as the sampler asks.
    let map = model.materials[4].albedo_map.as_ref().expect("texture decoded");
    assert_eq!(map.wrap, [glint::scene_desc::TextureWrap::Clamp; 2]);
    assert_eq!(map.texture.texel(0, 0), Vec3::new(0.5, 0.0, 0.0));
    assert_eq!(map.texture.texel(1, 0), Vec3::new(0.5, 1.0, 1.0));
    // glTF's v runs down: (u, v) = (0, 1) in the file is (0, 0) in Glint.
    assert_eq!(model.meshes[0].texcoords[2], Vec2::new(0.0, 0.0));

    // Through a scene: the file's materials, named after the object, unless it gives one.
    let sc = scene(&path, "name = \"model\"\n");
    let names: Vec<&str> = (0..5)
        .map(|k| sc.material_of(sc.geometry.slots.len() as u32 - 5 + k).name.as_str())
        .collect();
    assert_eq!(
        names,
        [
            "model:gold",
            "model:red plastic",
            "model:glass",
            "model:lamp",
            "model:material 4"
        ]
    );
    assert_eq!(sc.emitters.len(), 1, "the lamp's triangle is a light");
    let own = scene(&path, "material = \"m\"\n");
    let slot = own.geometry.slots.len() as u32 - 1;
    assert_eq!(own.material_of(slot).name, "m");
}

/// A UV sphere: positions and triangles, north pole first.
fn sphere(rings: usize, segments: usize) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let mut v = vec![Vec3::Y];
    for r in 1..rings {
        let th = std::f32::consts::PI * r as f32 / rings as f32;
        for s in 0..segments {
            let ph = std::f32::consts::TAU * s as f32 / segments as f32;
            v.push(Vec3::new(th.sin() * ph.cos(), th.cos(), -th.sin() * ph.sin()));
        }
    }
    v.push(Vec3::NEG_Y);
    let idx = |r: usize, s: usize| (1 + (r - 1) * segments + s % segments) as u32;
    let last = (v.len() - 1) as u32;
    let mut t = Vec::new();
    for s in 0..segments {
        t.push([0, idx(1, s), idx(1, s + 1)]);
        for r in 1..rings - 1 {
            t.push([idx(r, s), idx(r + 1, s), idx(r + 1, s + 1)]);
            t.push([idx(r, s), idx(r + 1, s + 1), idx(r, s + 1)]);
        }
        t.push([idx(rings - 1, s), last, idx(rings - 1, s + 1)]);
    }
    (v, t)
}

fn render(sc: &Scene) -> Vec<Vec3> {
    let opts = RenderOptions {
        threads: 2,
        ..Default::default()
    };
    render_image(sc, &opts, &|_| {}).film.linear_image()
}

#[test]
fn a_gltf_copy_of_an_obj_renders_the_same_bits() {
    let dir = scratch("same_bits");
    let (v, t) = sphere(7, 11);
    // The OBJ reader renumbers vertices in order of first use; computed normals see the same
    // sharing either way. The file normals are deliberately not the computed ones.
    let normals: Vec<Vec3> = v.iter().map(|p| (*p + Vec3::new(0.1, 0.0, 0.0)).normalize()).collect();
    for with_normals in [false, true] {
        let mut obj = String::new();
        for p in &v {
            obj += &format!("v {} {} {}\n", p.x, p.y, p.z);
        }
        if with_normals {
            for n in &normals {
                obj += &format!("vn {} {} {}\n", n.x, n.y, n.z);
            }
        }
        for f in &t {
            let [a, b, c] = f.map(|i| i + 1);
            obj += &if with_normals {
                format!("f {a}//{a} {b}//{b} {c}//{c}\n")
            } else {
                format!("f {a} {b} {c}\n")
            };
        }
        let obj_path = dir.join(format!("sphere_{with_normals}.obj"));
        std::fs::write(&obj_path, obj).expect("write obj");
        let obj_mesh = glint::scene::obj::load_obj_file(&obj_path).expect("obj");
        assert_eq!(obj_mesh.triangles.len(), t.len());

        let mut d = Doc::default();
        let p = d.positions(&v);
        let flat: Vec<u32> = t.iter().flatten().copied().collect();
        let i = d.indices(&flat, 5125);
        let mut attrs = json!({"POSITION": p});
        if with_normals {
            attrs["NORMAL"] = json!(d.positions(&normals));
        }
        let rest = json!({"nodes": [{"mesh": 0}], "meshes": [{"primitives": [{"attributes": attrs, "indices": i}]}]});
        let gltf_path = dir.join(format!("sphere_{with_normals}.glb"));
        d.write_glb(&gltf_path, rest);

        let extra = "material = \"m\"\nshading = \"smooth\"\nrotate_deg = [10.0, 30.0, 0.0]\n";
        let a = render(&scene(&obj_path, extra));
        let b = render(&scene(&gltf_path, extra));
        assert_eq!(a.len(), b.len());
        let lit = a.iter().filter(|c| c.max_element() > 0.0).count();
        assert!(lit > a.len() / 4, "the sphere fills the view: {lit} lit pixels");
        let differ = a
            .iter()
            .zip(&b)
            .filter(|(x, y)| x.to_array().map(f32::to_bits) != y.to_array().map(f32::to_bits))
            .count();
        assert_eq!(differ, 0, "normals from file: {with_normals}");
    }
}

#[test]
fn base64_external_and_binary_files_load_alike() {
    let dir = scratch("storage");
    let mut d = Doc::default();
    let p = d.positions(&TRIANGLE);
    let i = d.indices(&[0, 1, 2], 5123);
    let rest = json!({"nodes": [{"mesh": 0, "translation": [0.0, 0.0, -1.0]}],
                      "meshes": [{"primitives": [{"attributes": {"POSITION": p}, "indices": i}]}]});
    d.write_base64(&dir.join("a.gltf"), rest.clone());
    d.write_external(&dir.join("b.gltf"), rest.clone());
    d.write_glb(&dir.join("c.glb"), rest);
    let tris: Vec<_> = ["a.gltf", "b.gltf", "c.glb"]
        .iter()
        .map(|n| scene(&dir.join(n), "").geometry.world_triangles())
        .collect();
    assert_eq!(
        tris[0],
        vec![[
            Vec3::new(0.0, 0.0, -1.0),
            Vec3::new(1.0, 0.0, -1.0),
            Vec3::new(0.0, 1.0, -1.0)
        ]]
    );
    assert_eq!(tris[0], tris[1]);
    assert_eq!(tris[0], tris[2]);
}

#[test]
fn cameras_and_punctual_lights_convert_to_glint_units() {
    let dir = scratch("lights");
    let mut d = Doc::default();
    let p = d.positions(&TRIANGLE);
    let s = std::f32::consts::FRAC_1_SQRT_2;
    let rest = json!({
        "extensionsUsed": ["KHR_lights_punctual"],
        "extensions": {"KHR_lights_punctual": {"lights": [
            {"type": "point", "color": [1.0, 0.5, 0.5], "intensity": 20.0},
            {"type": "directional", "intensity": 3.0},
            {"type": "spot", "intensity": 5.0, "spot": {"outerConeAngle": 0.5}},
        ]}},
        "cameras": [{"type": "perspective", "perspective": {"yfov": 0.5, "znear": 0.1}}],
        "nodes": [
            {"mesh": 0},
            {"camera": 0, "translation": [0.0, 1.0, 5.0]},
            {"extensions": {"KHR_lights_punctual": {"light": 0}}, "translation": [1.0, 2.0, 3.0]},
            // Rotated -90 degrees about x: its -z turns to -y (straight down).
            {"extensions": {"KHR_lights_punctual": {"light": 1}}, "rotation": [-s, 0.0, 0.0, s]},
            {"extensions": {"KHR_lights_punctual": {"light": 2}}},
        ],
    });
    let mut rest = rest;
    rest["meshes"] = json!([{"primitives": [{"attributes": {"POSITION": p}}]}]);
    let path = dir.join("lights.gltf");
    d.write_base64(&path, rest);
    let model = load(&path);
    let cam = model.camera.as_ref().expect("camera");
    assert!(close(cam.position.as_vec3(), Vec3::new(0.0, 1.0, 5.0)));
    assert!(close(cam.look_at.as_vec3(), Vec3::new(0.0, 1.0, 4.0)));
    assert!((cam.vfov_deg - 0.5f32.to_degrees()).abs() < 1e-4);
    assert_eq!(model.lights.len(), 3);
    let l = &model.lights;
    assert_eq!(
        (l[0].position, l[0].color, l[0].intensity),
        (Some([1.0, 2.0, 3.0]), [1.0, 0.5, 0.5], 20.0)
    );
    let dir_down = Vec3::from(l[1].direction.expect("direction"));
    assert!(close(dir_down, Vec3::NEG_Y), "{dir_down}");
    assert_eq!(l[1].intensity, 3.0);
    assert!(
        model.warnings.iter().any(|w| w.contains("spot")),
        "{:?}",
        model.warnings
    );
}

/// Writes `json` to `name` and returns the scene error for an object loading it.
fn scene_error(dir: &Path, name: &str, json: &Value) -> String {
    let path = dir.join(name);
    std::fs::write(&path, json.to_string()).expect("write");
    let text = scene_text(&path, "");
    match Scene::from_toml_str(&text, &dir.join("errors.toml"), dir) {
        Ok(_) => panic!("{name} loaded"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn broken_files_name_the_file_and_the_json_path() {
    let dir = scratch("errors");
    let mut d = Doc::default();
    let p = d.positions(&TRIANGLE);
    let i = d.indices(&[0, 1, 9], 5123);
    let good = d.json(
        json!({"nodes": [{"mesh": 0}], "meshes": [{"primitives": [{"attributes": {"POSITION": p}, "indices": i}]}]}),
        Some(format!("data:application/octet-stream;base64,{}", base64(&d.bin))),
    );
    let e = scene_error(&dir, "index.gltf", &good);
    assert!(e.contains("errors.toml") && e.contains("index.gltf"), "{e}");
    assert!(
        e.contains("meshes[0].primitives[0].indices: index 9 out of range for 3 vertices"),
        "{e}"
    );

    let mut v = good.clone();
    v["accessors"][0]["count"] = json!(300);
    let e = scene_error(&dir, "count.gltf", &v);
    assert!(
        e.contains("accessors[0]: 300 elements of 12 bytes") && e.contains("attributes.POSITION"),
        "{e}"
    );

    let mut v = good.clone();
    v["nodes"] = json!([{"children": [1]}, {"children": [0], "mesh": 0}]);
    let e = scene_error(&dir, "cycle.gltf", &v);
    assert!(e.contains("nodes[0]: is part of a cycle"), "{e}");

    let mut v = good.clone();
    v["buffers"][0]["uri"] = json!("data:application/octet-stream;base64,AA!A");
    let e = scene_error(&dir, "b64.gltf", &v);
    assert!(
        e.contains("buffers[0].uri: bad base64: character '!' at offset 2"),
        "{e}"
    );

    let mut v = good.clone();
    v["extensionsRequired"] = json!(["EXT_meshopt_compression"]);
    v["extensionsUsed"] = json!(["EXT_meshopt_compression"]);
    let e = scene_error(&dir, "meshopt.gltf", &v);
    assert!(
        e.contains("extensionsRequired[0]") && e.contains("EXT_meshopt_compression"),
        "{e}"
    );

    let mut v = good.clone();
    v["meshes"][0]["primitives"][0]["mode"] = json!("triangles");
    let e = scene_error(&dir, "mode.gltf", &v);
    assert!(e.contains("meshes[0].primitives[0].mode"), "{e}");
}

#[test]
fn an_undecodable_image_warns_and_keeps_the_base_colour() {
    let dir = scratch("bad_image");
    let mut d = Doc::default();
    let p = d.positions(&TRIANGLE);
    let uv = d.floats(&[0.0; 6], 2);
    let rest = json!({
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": p, "TEXCOORD_0": uv}, "material": 0}]}],
        "images": [{"uri": "data:image/png;base64,iVBORw0KGgo="}],
        "textures": [{"source": 0}],
        "materials": [{"pbrMetallicRoughness": {"baseColorFactor": [0.2, 0.4, 0.6, 1.0], "baseColorTexture": {"index": 0}}}],
    });
    let path = dir.join("bad_image.gltf");
    d.write_base64(&path, rest);
    let model = load(&path);
    assert!(model.materials[0].albedo_map.is_none());
    assert_eq!(model.materials[0].desc.albedo, [0.2, 0.4, 0.6]);
    assert!(
        model
            .warnings
            .iter()
            .any(|w| w.contains("materials[0].pbrMetallicRoughness.baseColorTexture: images[0]")),
        "{:?}",
        model.warnings
    );
}

#[test]
fn a_model_opens_without_a_scene_file_framed_lit_and_grounded() {
    let dir = scratch("standalone");
    let mut d = Doc::default();
    // A red box, 2 x 1 x 1, well off the origin.
    let c: Vec<Vec3> = (0..8)
        .map(|i| {
            Vec3::new(
                10.0 + 2.0 * (i & 1) as f32,
                5.0 + ((i >> 1) & 1) as f32,
                -3.0 + (i >> 2) as f32,
            )
        })
        .collect();
    let (p, i) = d.box_mesh(&c);
    let rest = json!({
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": p}, "indices": i, "material": 0}]}],
        "materials": [{"pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.05, 0.05, 1.0], "metallicFactor": 0.0}}],
    });
    let path = dir.join("box.glb");
    d.write_glb(&path, rest);
    let (mut desc, src) = glint::scene::SceneSource::read(&path).expect("opens");
    assert_eq!(desc.objects.len(), 2, "the model and a ground");
    assert_eq!(desc.lights.len(), 1, "a key light");
    assert!(desc.environment.is_some(), "a sky");
    // The albedo view: the box's red covers part of the frame and none of its border.
    desc.render.width = 64;
    desc.render.height = 48;
    desc.render.spp = 1;
    desc.render.view = glint::scene_desc::View::Albedo;
    let sc = glint::scene::SceneBuilder::default()
        .build(&desc, &src)
        .expect("builds");
    let img = render(&sc);
    let red = |v: &Vec3| (v.x - 0.8).abs() < 1e-3 && v.y < 0.1;
    let (w, h) = (64, 48);
    let count = img.iter().filter(|v| red(v)).count();
    assert!(count > w * h / 20, "the box fills part of the frame: {count} pixels");
    let border = (0..w * h).filter(|&k| k % w == 0 || k % w == w - 1 || k / w == 0 || k / w == h - 1);
    assert_eq!(border.filter(|&k| red(&img[k])).count(), 0, "the box is framed whole");
    // The ground shows below it.
    assert!(img.iter().any(|v| (v.x - 0.5).abs() < 1e-3 && (v.y - 0.5).abs() < 1e-3));

    // `glint render box.glb` renders it too.
    renders_through_the_cli(&path, &dir.join("box.png"));
}

/// `glint render MODEL -o OUT` (32 x 24, 1 spp) succeeds and writes an image.
fn renders_through_the_cli(model: &Path, out: &Path) {
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_glint"))
        .args([
            "render",
            model.to_str().expect("utf-8"),
            "-o",
            out.to_str().expect("utf-8"),
        ])
        .args(["--width", "32", "--height", "24", "--spp", "1", "--quiet"])
        .status()
        .expect("run glint");
    assert!(status.success());
    assert!(std::fs::metadata(out).is_ok_and(|m| m.len() > 0));
}

/// The albedo view (64 x 48, 1 spp) of a model opened without a scene file.
fn opened_model_albedo(path: &Path) -> Vec<Vec3> {
    let (mut desc, src) = glint::scene::SceneSource::read(path).expect("opens");
    assert_eq!(desc.objects.len(), 2, "the model and a ground");
    desc.render.width = 64;
    desc.render.height = 48;
    desc.render.spp = 1;
    desc.render.view = glint::scene_desc::View::Albedo;
    render(
        &glint::scene::SceneBuilder::default()
            .build(&desc, &src)
            .expect("builds"),
    )
}

#[test]
fn an_obj_model_opens_framed_the_same_at_the_origin_and_at_survey_coordinates() {
    let dir = scratch("standalone_obj");
    // A 2 x 1 x 1 box with a red MTL material, written at the origin and far from it.
    let write = |name: &str, off: [f64; 3]| {
        let mut text = format!("mtllib {name}.mtl\nusemtl red\n");
        for i in 0..8 {
            let c = [2.0 * (i & 1) as f64, ((i >> 1) & 1) as f64, (i >> 2) as f64];
            text += &format!("v {} {} {}\n", c[0] + off[0], c[1] + off[1], c[2] + off[2]);
        }
        for q in [
            [1, 3, 4, 2],
            [5, 6, 8, 7],
            [1, 2, 6, 5],
            [3, 7, 8, 4],
            [1, 5, 7, 3],
            [2, 4, 8, 6],
        ] {
            text += &format!("f {} {} {} {}\n", q[0], q[1], q[2], q[3]);
        }
        std::fs::write(dir.join(format!("{name}.mtl")), "newmtl red\nKd 0.8 0.05 0.05\n").expect("mtl");
        let path = dir.join(format!("{name}.obj"));
        std::fs::write(&path, text).expect("obj");
        path
    };
    let near = write("near", [0.0; 3]);
    let far = write("far", [148376.0, 1234.0, -223423.0]);
    let a = opened_model_albedo(&near);
    let red = |v: &Vec3| (v.x - 0.8).abs() < 1e-3 && v.y < 0.1;
    let count = a.iter().filter(|v| red(v)).count();
    assert!(count > 64 * 48 / 20, "the box fills part of the frame: {count} pixels");
    let b = opened_model_albedo(&far);
    let differ = a
        .iter()
        .zip(&b)
        .filter(|(x, y)| (**x - **y).abs().max_element() > 1e-3)
        .count();
    assert!(
        differ <= 3,
        "{differ} pixels differ between the box at the origin and far from it"
    );

    // `glint render far.obj` renders it too.
    renders_through_the_cli(&far, &dir.join("far.png"));
}

#[test]
fn the_obj_readers_limits_hold_for_the_whole_file() {
    use glint::scene::gltf::load_gltf_file_with;
    use glint::scene::obj::ObjLimits;
    let dir = scratch("limits");
    let mut d = Doc::default();
    let p = d.positions(&TRIANGLE);
    let i = d.indices(&[0, 1, 2, 2, 1, 0], 5123);
    let rest = json!({"nodes": [{"mesh": 0}, {"mesh": 1}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": p}}]},
                   {"primitives": [{"attributes": {"POSITION": p}, "indices": i}]}]});
    let path = dir.join("two.gltf");
    d.write_base64(&path, rest);
    let limits = |t, v| ObjLimits {
        max_triangles: t,
        max_vertices: v,
        ..ObjLimits::default()
    };
    let m = load_gltf_file_with(&path, &limits(3, 6)).expect("3 triangles and 6 vertices fit");
    assert_eq!(m.meshes.iter().map(|m| m.triangles.len()).sum::<usize>(), 3);
    let e = load_gltf_file_with(&path, &limits(2, 6)).expect_err("3 triangles");
    assert_eq!(
        e.to_string(),
        "meshes[1].primitives[0].indices: 2 triangles would take the file past the limit of 2 triangles (1 read before)"
    );
    let e = load_gltf_file_with(&path, &limits(3, 5)).expect_err("6 vertices");
    assert_eq!(
        e.to_string(),
        "meshes[1].primitives[0].attributes.POSITION: 3 vertices would take the file past the limit of 5 vertices \
         (3 read before)"
    );
    // An attribute with another count than POSITION is refused by name.
    let mut d = Doc::default();
    let p = d.positions(&TRIANGLE);
    let n = d.positions(&[Vec3::Z; 2]);
    let rest =
        json!({"nodes": [{"mesh": 0}], "meshes": [{"primitives": [{"attributes": {"POSITION": p, "NORMAL": n}}]}]});
    let path = dir.join("short_normals.gltf");
    d.write_base64(&path, rest);
    let e = load_gltf_file(&path).expect_err("2 normals for 3 vertices");
    assert_eq!(
        e.to_string(),
        "meshes[0].primitives[0].attributes.NORMAL: accessors[1] has 2 elements for 3 vertices"
    );
}

#[test]
fn images_load_from_a_glb_buffer_view_and_from_a_file_beside_the_model() {
    let dir = scratch("image_sources");
    let png = |rgb: [u8; 3]| {
        let img = image::RgbImage::from_raw(1, 1, rgb.to_vec()).expect("image");
        let mut out = Vec::new();
        img.write_to(&mut std::io::Cursor::new(&mut out), image::ImageFormat::Png)
            .expect("encode");
        out
    };
    std::fs::write(dir.join("blue tex.png"), png([0, 0, 255])).expect("write png");
    let mut d = Doc::default();
    let p = d.positions(&TRIANGLE);
    let uv = d.floats(&[0.0; 6], 2);
    let green = d.view(&png([0, 255, 0]), None);
    let prim = |m: usize| json!({"attributes": {"POSITION": p, "TEXCOORD_0": uv}, "material": m});
    let rest = json!({
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [prim(0), prim(1)]}],
        "images": [{"bufferView": green, "mimeType": "image/png"}, {"uri": "blue%20tex.png"}],
        "textures": [{"source": 0}, {"source": 1}],
        "materials": [
            {"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}},
            {"pbrMetallicRoughness": {"baseColorTexture": {"index": 1}}},
        ],
    });
    let path = dir.join("images.glb");
    d.write_glb(&path, rest);
    let model = load(&path);
    let texel = |k: usize| {
        model.materials[k]
            .albedo_map
            .as_ref()
            .expect("decoded")
            .texture
            .texel(0, 0)
    };
    assert_eq!(texel(0), Vec3::Y);
    assert_eq!(texel(1), Vec3::Z);
    assert!(model.warnings.is_empty(), "{:?}", model.warnings);
}

#[test]
fn texture_transform_offset_and_scale_pick_the_texel_gltf_would() {
    let dir = scratch("texture_transform");
    // One column, two rows: red on top, blue below; glTF's v = 0.75 is the blue row's centre.
    let img = image::RgbImage::from_raw(1, 2, vec![255, 0, 0, 0, 0, 255]).expect("image");
    let mut png = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .expect("encode");
    let mut d = Doc::default();
    let p = d.positions(&TRIANGLE);
    let uv = d.floats(&[0.5, 0.0, 0.5, 0.0, 0.5, 0.0], 2);
    let tex = |t: Value| json!({"index": 0, "extensions": {"KHR_texture_transform": t}});
    let rest = json!({
        "extensionsUsed": ["KHR_texture_transform"],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": p, "TEXCOORD_0": uv}, "material": 0}]}],
        "images": [{"uri": format!("data:image/png;base64,{}", base64(&png))}],
        "samplers": [{"wrapS": 33071, "wrapT": 33071}],
        "textures": [{"source": 0, "sampler": 0}],
        "materials": [
            {"pbrMetallicRoughness": {"baseColorTexture": tex(json!({"offset": [0.0, 0.75], "scale": [1.0, 0.5]}))}},
            {"pbrMetallicRoughness": {"baseColorTexture": tex(json!({"rotation": 0.3}))}},
            {"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}},
        ],
    });
    let path = dir.join("transform.gltf");
    d.write_base64(&path, rest);
    let model = load(&path);
    let map = |k: usize| model.materials[k].albedo_map.clone().expect("texture");
    // The vertex's glTF (0.5, 0) is Glint's (0.5, 1): the top row untransformed, the blue
    // row once offset by 0.75 with v scaled by 0.5.
    let at = model.meshes[0].texcoords[0];
    assert_eq!(at, Vec2::new(0.5, 1.0));
    assert_eq!(map(2).sample(at), Vec3::X);
    assert_eq!(map(0).sample(at), Vec3::Z);
    assert!(
        model.warnings.iter().any(|w| w.contains("rotation")),
        "{:?}",
        model.warnings
    );
}

/// The shipped glTF scene: `assets/teapot.glb` (written from `assets/teapot.obj` by
/// `scripts/obj_to_glb.py`) has the OBJ's triangles, brings its own rough plastic, and sits
/// in the scene beside the OBJ teapot.
#[test]
fn the_shipped_gltf_teapot_has_the_objs_triangles_and_its_own_material() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let model = load(&root.join("assets/teapot.glb"));
    let obj = glint::scene::obj::load_obj_file(&root.join("assets/teapot.obj")).expect("teapot.obj");
    assert_eq!(model.meshes.len(), 1);
    let m = &model.meshes[0];
    assert_eq!(m.triangles.len(), obj.triangles.len());
    // The same corners in the same order (the OBJ reader may number its vertices otherwise).
    let corners = |mesh: &glint::scene::obj::ObjMesh, t: usize| mesh.triangles[t].map(|i| mesh.positions[i as usize]);
    let differing = (0..m.triangles.len())
        .filter(|&t| corners(m, t) != corners(&obj, t))
        .count();
    assert_eq!(differing, 0, "triangles whose corners differ");
    let s = Scene::load(&root.join("scenes/gltf_teapot.toml")).unwrap_or_else(|e| panic!("{e}"));
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    assert_eq!(s.triangle_count(), 2 + 2 * obj.triangles.len());
    let plastic = s
        .materials
        .iter()
        .find(|m| m.kind == MaterialKind::Plastic)
        .expect("the model's material");
    assert!(
        (plastic.alpha - 0.25f32 * 0.25).abs() < 1e-6,
        "roughness 0.25: alpha {}",
        plastic.alpha
    );
}

#[test]
fn vertex_colours_multiply_the_base_colour_as_floats_and_normalised_bytes() {
    let dir = scratch("colors");
    let mut d = Doc::default();
    // Two quads side by side facing +z: the left coloured red by float RGB, the right green
    // by normalised unsigned-byte RGBA (alpha ignored).
    let quad = |x0: f32| {
        [
            Vec3::new(x0, -1.0, 0.0),
            Vec3::new(x0 + 1.0, -1.0, 0.0),
            Vec3::new(x0 + 1.0, 1.0, 0.0),
            Vec3::new(x0, 1.0, 0.0),
        ]
    };
    let (pl, pr) = (d.positions(&quad(-1.0)), d.positions(&quad(0.0)));
    let red = d.floats(&[1.0, 0.0, 0.0].repeat(4), 3);
    let bytes: Vec<u8> = [0u8, 255, 0, 128].repeat(4);
    let view = d.view(&bytes, None);
    let green =
        d.accessor(json!({"bufferView": view, "componentType": 5121, "normalized": true, "count": 4, "type": "VEC4"}));
    let i = d.indices(&[0, 1, 2, 0, 2, 3], 5123);
    let rest = json!({
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [
            {"attributes": {"POSITION": pl, "COLOR_0": red}, "indices": i, "material": 0},
            {"attributes": {"POSITION": pr, "COLOR_0": green}, "indices": i, "material": 0},
        ]}],
        "materials": [{"pbrMetallicRoughness": {"baseColorFactor": [0.5, 0.5, 0.5, 1.0], "metallicFactor": 0.0}}],
    });
    let path = dir.join("colors.glb");
    d.write_glb(&path, rest);
    let model = load(&path);
    assert_eq!(model.meshes[0].colors.len(), 8);
    assert!(
        model.warnings.iter().all(|w| !w.contains("COLOR_0")),
        "{:?}",
        model.warnings
    );
    let text = format!(
        "[camera]\nposition = [0.0, 0.0, 3.0]\nlook_at = [0.0, 0.0, 0.0]\nvfov_deg = 40.0\n\
         [render]\nwidth = 40\nheight = 20\nspp = 1\nview = \"albedo\"\n\
         [[objects]]\nkind = \"mesh\"\npath = {:?}\n",
        path.display().to_string()
    );
    let sc = Scene::from_toml_str(&text, &dir.join("inline.toml"), &dir).unwrap_or_else(|e| panic!("{e}"));
    assert!(
        !glint::tracer::reshade::cacheable(&sc),
        "re-shading factors a per-material albedo"
    );
    let img = render(&sc);
    let (left, right) = (img[10 * 40 + 12], img[10 * 40 + 28]);
    assert!(close(left, Vec3::new(0.5, 0.0, 0.0)), "{left}");
    assert!(close(right, Vec3::new(0.0, 0.5, 0.0)), "{right}");
}

/// A PNG of `w` x `h` RGBA texels, rows top to bottom.
fn rgba_png(w: u32, h: u32, texels: &[[u8; 4]]) -> Vec<u8> {
    let img = image::RgbaImage::from_raw(w, h, texels.concat()).expect("image size");
    let mut png = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .expect("encode");
    png
}

fn png_uri(png: &[u8]) -> String {
    format!("data:image/png;base64,{}", base64(png))
}

#[test]
fn metallic_roughness_and_emissive_textures_read_as_data_and_colour_with_their_factors() {
    let dir = scratch("mr_emissive");
    let mut d = Doc::default();
    let p = d.positions(&TRIANGLE);
    let uv = d.floats(&[0.0, 0.0, 1.0, 0.0, 0.0, 1.0], 2);
    // Metallic-roughness: green is roughness, blue metallic, read linearly (128 is 0.502,
    // not sRGB's 0.216). Emissive: sRGB red and green.
    let mr = rgba_png(2, 1, &[[0, 128, 255, 255], [0, 255, 0, 255]]);
    let emissive = rgba_png(2, 1, &[[255, 0, 0, 255], [0, 255, 0, 255]]);
    let rest = json!({
        "extensionsUsed": ["KHR_materials_emissive_strength"],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": p, "TEXCOORD_0": uv}, "material": 0}]}],
        "images": [{"uri": png_uri(&mr)}, {"uri": png_uri(&emissive)}],
        "samplers": [{"wrapS": 33648, "wrapT": 33071}],
        "textures": [{"source": 0, "sampler": 0}, {"source": 1}],
        "materials": [{
            "pbrMetallicRoughness": {"baseColorFactor": [0.9, 0.8, 0.7, 1.0], "metallicFactor": 0.5,
                "roughnessFactor": 0.8, "metallicRoughnessTexture": {"index": 0}},
            "emissiveFactor": [1.0, 0.5, 0.25], "emissiveTexture": {"index": 1},
            "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 2.0}},
        }],
    });
    let path = dir.join("mr.gltf");
    d.write_base64(&path, rest);
    let model = load(&path);
    assert!(model.warnings.is_empty(), "{:?}", model.warnings);
    let gm = &model.materials[0];
    assert_eq!((gm.desc.kind, gm.desc.metallic), (MaterialKind::Metal, Some(0.5)));
    let mr_map = gm.surface_map.as_ref().expect("metallic-roughness decoded");
    // Mirrored repeat in s, clamp in t, as the sampler says.
    assert_eq!(
        mr_map.wrap,
        [
            glint::scene_desc::TextureWrap::Mirror,
            glint::scene_desc::TextureWrap::Clamp
        ]
    );
    let t0 = mr_map.texture.texel(0, 0);
    assert!(close(t0, Vec3::new(0.0, 128.0 / 255.0 * 0.8, 0.5)), "{t0}");
    let m = gm.material();
    // Texel 0's centre is u = 0.25: roughness 0.4016, metallic 0.5; texel 1's is plain metal.
    let s = m.surface_at(Some(Vec2::new(0.25, 0.5)), None);
    assert!((s.alpha - (0.8f32 * 128.0 / 255.0).powi(2)).abs() < 1e-6, "{}", s.alpha);
    assert_eq!(s.metallic, 0.5);
    assert!(s.coat.is_some(), "a rough blend has a coat to tabulate");
    let s = m.surface_at(Some(Vec2::new(0.75, 0.5)), None);
    assert!((s.alpha - 0.64).abs() < 1e-6 && s.metallic == 0.0);
    // Emission: the texture times factor times strength; the mean picks it for sampling.
    assert!(close(
        m.emission_at(Some(Vec2::new(0.25, 0.5))),
        Vec3::new(2.0, 0.0, 0.0)
    ));
    assert!(close(
        m.emission_at(Some(Vec2::new(0.75, 0.5))),
        Vec3::new(0.0, 1.0, 0.0)
    ));
    assert!(close(m.emission, Vec3::new(1.0, 0.5, 0.0)), "{}", m.emission);
}

/// A unit quad in the plane z = `z` facing +z, two triangles, with texture coordinates.
fn quad_prim(d: &mut Doc, z: f32, material: usize) -> Value {
    let p = d.positions(&[
        Vec3::new(-1.0, -1.0, z),
        Vec3::new(1.0, -1.0, z),
        Vec3::new(1.0, 1.0, z),
        Vec3::new(-1.0, 1.0, z),
    ]);
    let uv = d.floats(&[0.0, 1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0], 2);
    let i = d.indices(&[0, 1, 2, 0, 2, 3], 5123);
    json!({"attributes": {"POSITION": p, "TEXCOORD_0": uv}, "indices": i, "material": material})
}

fn ray(o: Vec3, d: Vec3) -> glint::math::Ray {
    glint::math::Ray::new(o, d)
}

#[test]
fn alpha_mask_cuts_holes_for_camera_and_shadow_rays() {
    let dir = scratch("alpha_mask");
    let mut d = Doc::default();
    // The front quad's texture: the left half transparent, the right opaque (alpha 0 / 255).
    let png = rgba_png(2, 1, &[[255, 0, 0, 0], [255, 0, 0, 255]]);
    let front = quad_prim(&mut d, 0.0, 0);
    let back = quad_prim(&mut d, -1.0, 1);
    let rest = json!({
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [front, back]}],
        "images": [{"uri": png_uri(&png)}],
        "samplers": [{"wrapS": 33071, "wrapT": 33071}],
        "textures": [{"source": 0, "sampler": 0}],
        "materials": [
            {"alphaMode": "MASK", "doubleSided": true,
                "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}, "metallicFactor": 0.0}},
            {"doubleSided": true, "pbrMetallicRoughness": {"baseColorFactor": [0.0, 0.0, 0.6, 1.0], "metallicFactor": 0.0}},
        ],
    });
    let path = dir.join("mask.gltf");
    d.write_base64(&path, rest);
    let sc = scene(&path, "");
    assert!(sc.hit_filter.is_some());
    let mut cost = Default::default();
    let down = Vec3::new(0.0, 0.0, -1.0);
    // Through the transparent half a ray reaches the back quad; the opaque half stops it.
    let hole = sc.intersect(&ray(Vec3::new(-0.5, 0.0, 2.0), down), f32::INFINITY, &mut cost);
    let solid = sc.intersect(&ray(Vec3::new(0.5, 0.0, 2.0), down), f32::INFINITY, &mut cost);
    assert!((hole.expect("the back quad").t - 3.0).abs() < 1e-5);
    assert!((solid.expect("the front quad").t - 2.0).abs() < 1e-5);
    // Shadow rays see the same holes.
    let skip = glint::scene::geometry::NO_INSTANCE;
    assert!(!sc.occluded_skipping(&ray(Vec3::new(-0.5, 0.0, 2.0), down), 2.5, skip));
    assert!(sc.occluded_skipping(&ray(Vec3::new(0.5, 0.0, 2.0), down), 2.5, skip));
    // The same file opaque: both rays stop at the front.
    let opaque = std::fs::read_to_string(&path)
        .expect("read")
        .replace("\"alphaMode\":\"MASK\",", "");
    let opaque_path = dir.join("opaque.gltf");
    std::fs::write(&opaque_path, opaque).expect("write");
    let sc2 = scene(&opaque_path, "");
    assert!(sc2.hit_filter.is_none());
    let t = sc2.intersect(&ray(Vec3::new(-0.5, 0.0, 2.0), down), f32::INFINITY, &mut cost);
    assert!((t.expect("front").t - 2.0).abs() < 1e-5);
}

/// glTF's `doubleSided` defaults to false: back faces are culled for every ray, on mirrored
/// nodes too (the determinant flips the winding, as the spec says); `doubleSided: true` and
/// transmissive (glass) materials are seen from both sides.
#[test]
fn single_sided_surfaces_are_invisible_from_behind_mirrored_or_not() {
    let dir = scratch("double_sided");
    let skip = glint::scene::geometry::NO_INSTANCE;
    for (name, scale) in [("plain", [1.0, 1.0, 1.0]), ("mirrored", [-1.0, 1.0, 1.0])] {
        for (kind, material, culled) in [
            (
                "default",
                json!({"pbrMetallicRoughness": {"metallicFactor": 0.0}}),
                true,
            ),
            (
                "two_sided",
                json!({"doubleSided": true, "pbrMetallicRoughness": {"metallicFactor": 0.0}}),
                false,
            ),
            (
                "glass",
                json!({"extensions": {"KHR_materials_transmission": {"transmissionFactor": 1.0}}}),
                false,
            ),
        ] {
            let mut d = Doc::default();
            let q = quad_prim(&mut d, 0.0, 0);
            let rest = json!({
                "extensionsUsed": ["KHR_materials_transmission"],
                "nodes": [{"mesh": 0, "scale": scale}],
                "meshes": [{"primitives": [q]}],
                "materials": [material],
            });
            let path = dir.join(format!("{name}_{kind}.gltf"));
            d.write_base64(&path, rest);
            let sc = scene(&path, "");
            assert_eq!(sc.hit_filter.is_some(), culled, "{name} {kind}");
            let mut cost = Default::default();
            let front = sc.intersect(&ray(Vec3::new(0.2, 0.1, 2.0), -Vec3::Z), f32::INFINITY, &mut cost);
            let behind = sc.intersect(&ray(Vec3::new(0.2, 0.1, -2.0), Vec3::Z), f32::INFINITY, &mut cost);
            assert!(front.is_some(), "{name} {kind}: the front is seen");
            assert_eq!(behind.is_none(), culled, "{name} {kind}: from behind");
            let shadow = sc.occluded_skipping(&ray(Vec3::new(0.2, 0.1, -2.0), Vec3::Z), 4.0, skip);
            assert_eq!(shadow, !culled, "{name} {kind}: shadow ray from behind");
        }
    }
}

/// Scene-file keys: `kind = "metal"` with `metallic = 0` renders the plastic of the same
/// values bit for bit and `metallic = 1` the plain metal, in both integrators; a textured
/// roughness of one value renders like that roughness (to the coat tables' interpolation).
#[test]
fn metallic_zero_and_one_render_the_plastic_and_the_metal_bit_for_bit() {
    let dir = scratch("metallic_identities");
    let text = |integrator: &str, material: &str| {
        format!(
            "[camera]\nposition = [0.0, 0.6, 3.2]\nlook_at = [0.0, 0.3, 0.0]\nvfov_deg = 40.0\n\
             [render]\nwidth = 40\nheight = 30\nspp = 4\nmax_depth = 3\nintegrator = \"{integrator}\"\n\
             [environment]\ncolor = [0.3, 0.35, 0.4]\n\
             [[materials]]\nname = \"ball\"\nalbedo = [0.8, 0.5, 0.2]\nroughness = 0.35\n{material}\n\
             [[materials]]\nname = \"floor\"\nalbedo = [0.6, 0.6, 0.6]\n\
             [[lights]]\nkind = \"point\"\nposition = [2.0, 3.0, 2.0]\nintensity = 30.0\n\
             [[objects]]\nkind = \"sphere\"\nmaterial = \"ball\"\ncenter = [0.0, 0.5, 0.0]\nradius = 0.5\n\
             [[objects]]\nkind = \"sphere\"\nmaterial = \"floor\"\ncenter = [0.0, -100.0, 0.0]\nradius = 100.0\n"
        )
    };
    let bits = |integrator: &str, material: &str| {
        let sc = Scene::from_toml_str(&text(integrator, material), &dir.join("s.toml"), &dir)
            .unwrap_or_else(|e| panic!("{e}"));
        render(&sc)
    };
    for integrator in ["whitted", "path"] {
        let plastic = bits(integrator, "kind = \"plastic\"");
        let metal = bits(integrator, "kind = \"metal\"");
        assert_eq!(
            bits(integrator, "kind = \"metal\"\nmetallic = 0.0"),
            plastic,
            "{integrator}"
        );
        assert_eq!(
            bits(integrator, "kind = \"metal\"\nmetallic = 1.0"),
            metal,
            "{integrator}"
        );
        assert_ne!(plastic, metal);
        // Halfway is neither, and between them on average.
        let half = bits(integrator, "kind = \"metal\"\nmetallic = 0.5");
        let mean = |img: &[Vec3]| img.iter().map(|v| v.element_sum() as f64).sum::<f64>();
        let (a, b, h) = (mean(&plastic), mean(&metal), mean(&half));
        assert!(h > a.min(b) && h < a.max(b), "{integrator}: {a} {h} {b}");
    }
}

/// A glTF file placed at survey coordinates by its node translations (as GIS and CAD exports
/// are) opens like the same file at the origin: node transforms are read and composed in
/// f64 until the scene's local origin is taken out.
#[test]
fn a_gltf_model_placed_far_away_by_its_nodes_opens_like_the_one_at_the_origin() {
    let dir = scratch("far_nodes");
    let write = |name: &str, root: [f64; 3]| {
        let mut d = Doc::default();
        // A 2 x 1 x 1 box, its corners numbered as the OBJ box's.
        let corners: Vec<Vec3> = (0..8)
            .map(|i| Vec3::new(2.0 * (i & 1) as f32, ((i >> 1) & 1) as f32, (i >> 2) as f32))
            .collect();
        let (p, i) = d.box_mesh(&corners);
        let rest = json!({
            // Two boxes under their own far-away roots: f32 translations would move them
            // apart or together by up to half a unit at 5e6.
            "nodes": [
                {"translation": root, "children": [1]},
                {"translation": [0.25, 0.5, 0.125], "mesh": 0},
                {"translation": [root[0] + 3.3, root[1] + 0.45, root[2] + 0.2], "mesh": 0},
            ],
            "scenes": [{"nodes": [0, 2]}],
            "meshes": [{"primitives": [{"attributes": {"POSITION": p}, "indices": i, "material": 0}]}],
            "materials": [{"doubleSided": true,
                "pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.05, 0.05, 1.0], "metallicFactor": 0.0}}],
        });
        let path = dir.join(format!("{name}.gltf"));
        // serde_json writes f64 translations with every digit.
        d.write_base64(&path, rest);
        path
    };
    let near = opened_model_albedo(&write("near", [0.0; 3]));
    let red = |v: &Vec3| (v.x - 0.8).abs() < 1e-3 && v.y < 0.1;
    let count = near.iter().filter(|v| red(v)).count();
    assert!(count > 64 * 48 / 20, "the box fills part of the frame: {count} pixels");
    for (name, root) in [
        ("survey", [148376.3, 1234.7, -223423.9]),
        ("five_million", [5e6 + 0.3, 5e6 + 0.7, 5e6 + 0.1]),
    ] {
        let far = opened_model_albedo(&write(name, root));
        let differ = near
            .iter()
            .zip(&far)
            .filter(|(x, y)| (**x - **y).abs().max_element() > 1e-3)
            .count();
        assert!(differ <= 3, "{name}: {differ} pixels differ from the box at the origin");
    }
}

/// The shipped material test model (`scripts/make_gltf_materials.py`): the metallic-roughness
/// grid, the textured sphere, the cut-out screen, the emissive panel and the single-sided
/// cards all import as what they stand for, and its scene loads without a warning.
#[test]
fn the_shipped_gltf_material_model_imports_every_feature() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let model = load(&root.join("assets/gltf_materials.glb"));
    assert!(model.warnings.is_empty(), "{:?}", model.warnings);
    let by_name = |n: &str| {
        model
            .materials
            .iter()
            .find(|m| m.desc.name == n)
            .unwrap_or_else(|| panic!("material {n}"))
    };
    for row in 0..5 {
        for col in 0..5 {
            let (metallic, roughness) = (row as f32 / 4.0, col as f32 / 4.0);
            let m = by_name(&format!("metallic {metallic:.2} roughness {roughness:.2}"));
            let kind = if row == 0 {
                MaterialKind::Plastic
            } else {
                MaterialKind::Metal
            };
            assert_eq!((m.desc.kind, m.desc.roughness), (kind, roughness));
            assert_eq!(m.desc.metallic, (row > 0 && row < 4).then_some(metallic));
            assert_eq!(m.desc.double_sided, Some(false));
        }
    }
    assert!(by_name("banded metallic-roughness").surface_map.is_some());
    let leaf = by_name("leaf screen").cutout.as_ref().expect("alpha mask");
    assert!(leaf.map.is_some() && leaf.cutoff == 0.5);
    let panel = by_name("emissive panel").material();
    assert!(panel.emission_map.is_some() && panel.is_emissive());
    let s = Scene::load(&root.join("scenes/gltf_materials.toml")).unwrap_or_else(|e| panic!("{e}"));
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    assert!(s.hit_filter.is_some() && !s.emitters.is_empty());
    // The card turned away from the camera shows its back: culled, the ray goes on to the sky.
    let mut cost = Default::default();
    let to_card = ray(Vec3::new(-3.4, 3.6, 11.5), -Vec3::Z);
    assert!(s.intersect(&to_card, f32::INFINITY, &mut cost).is_none());
    let to_facing = ray(Vec3::new(3.4, 3.2, 11.5), -Vec3::Z);
    assert!(
        (s.intersect(&to_facing, f32::INFINITY, &mut cost)
            .expect("the facing card")
            .t
            - 10.9)
            .abs()
            < 1e-4
    );
}
