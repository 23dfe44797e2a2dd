//! MTL parsing: the few statements Glint uses (`newmtl`, `Kd`, `Ks`, `Ns`, `Ni`, `d`, `Tr`,
//! `map_Kd` with its `-s`, `-o` and `-clamp` options), mapped onto [`MaterialDesc`]. A malformed statement is a warning, never a failure: a broken
//! material library must not stop a mesh from loading (the material falls back to defaults).
//!
//! Colour convention: `Kd` and `Ks` are reflectances, taken as linear RGB (see the parent
//! module's docs).

use crate::scene_desc::{MaterialDesc, MaterialKind, TextureWrap};

/// The statements of one `newmtl` block, before mapping.
#[derive(Default)]
struct RawMtl {
    name: String,
    kd: Option<[f32; 3]>,
    ks: Option<[f32; 3]>,
    ns: Option<f32>,
    ni: Option<f32>,
    d: Option<f32>,
    tr: Option<f32>,
    map_kd: Option<TextureStatement>,
}

/// A `map_Kd` statement: the file and the options Glint applies.
#[derive(Clone, Debug, Default, PartialEq)]
struct TextureStatement {
    file: String,
    scale: Option<[f32; 2]>,
    offset: Option<[f32; 2]>,
    clamp: bool,
}

/// Parses MTL text; `label` names the file in warnings. Returns the materials in file order
/// and the warnings.
pub fn parse_mtl(bytes: &[u8], label: &str) -> (Vec<MaterialDesc>, Vec<String>) {
    let text = String::from_utf8_lossy(bytes);
    let mut raws: Vec<RawMtl> = Vec::new();
    let mut warnings = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.split('#').next().unwrap_or("").trim();
        let mut words = line.split_whitespace();
        let Some(key) = words.next() else { continue };
        let rest: Vec<&str> = words.collect();
        if key == "newmtl" {
            let name = line["newmtl".len()..].trim();
            if name.is_empty() {
                warnings.push(format!("{label}:{}: `newmtl` without a name; ignored", i + 1));
                continue;
            }
            raws.push(RawMtl {
                name: name.to_string(),
                ..Default::default()
            });
            continue;
        }
        let Some(cur) = raws.last_mut() else { continue };
        let bad = |warnings: &mut Vec<String>| {
            warnings.push(format!(
                "{label}:{}: cannot read `{line}`; the default is used instead",
                i + 1
            ))
        };
        match key {
            "Kd" | "Ks" => match parse_color(&rest) {
                Some(c) if key == "Kd" => cur.kd = Some(c),
                Some(c) => cur.ks = Some(c),
                None => bad(&mut warnings),
            },
            "map_Kd" => match parse_texture_statement(&rest) {
                Ok(t) => cur.map_kd = Some(t),
                Err(why) => warnings.push(format!("{label}:{}: `{line}`: {why}; the texture is not used", i + 1)),
            },
            "Ns" | "Ni" | "d" | "Tr" => match parse_scalar(&rest) {
                Some(v) => match key {
                    "Ns" => cur.ns = Some(v),
                    "Ni" => cur.ni = Some(v),
                    "d" => cur.d = Some(v),
                    _ => cur.tr = Some(v),
                },
                None => bad(&mut warnings),
            },
            _ => {}
        }
    }
    (raws.iter().map(map_material).collect(), warnings)
}

/// `r g b`, or a single `r` meaning grey (the MTL spec makes g and b optional). Spectral and
/// CIEXYZ forms are not supported and read as `None`.
fn parse_color(words: &[&str]) -> Option<[f32; 3]> {
    let v: Vec<f32> = words.iter().map(|w| w.parse::<f32>()).collect::<Result<_, _>>().ok()?;
    match v.as_slice() {
        [r] => Some([*r; 3]),
        [r, g, b, ..] => Some([*r, *g, *b]),
        _ => None,
    }
}

/// Options of texture statements and how many values each takes (MTL spec, section
/// "Texture map statements"); only `-s`, `-o` and `-clamp` change what Glint does.
const TEXTURE_OPTIONS: &[(&str, usize)] = &[
    ("-blendu", 1),
    ("-blendv", 1),
    ("-boost", 1),
    ("-mm", 2),
    ("-o", 3),
    ("-s", 3),
    ("-t", 3),
    ("-texres", 1),
    ("-clamp", 1),
    ("-bm", 1),
    ("-imfchan", 1),
    ("-type", 1),
    ("-cc", 1),
];

/// `[options] file`: the file name is everything after the options (it may contain spaces;
/// Windows separators are turned into `/`). `-s` and `-o` take one to three numbers.
fn parse_texture_statement(words: &[&str]) -> Result<TextureStatement, String> {
    let mut t = TextureStatement::default();
    let mut i = 0;
    while i < words.len() && words[i].starts_with('-') {
        let opt = words[i];
        let Some(&(_, max_args)) = TEXTURE_OPTIONS.iter().find(|(o, _)| *o == opt) else {
            return Err(format!("unknown option {opt}"));
        };
        i += 1;
        let mut args = Vec::new();
        // -s/-o/-t take 1-3 numbers; stop at the first word that is not one.
        while args.len() < max_args && i < words.len() {
            let is_number = words[i].parse::<f32>().is_ok();
            if !is_number && matches!(opt, "-s" | "-o" | "-t" | "-mm" | "-boost" | "-bm" | "-texres") {
                break;
            }
            args.push(words[i]);
            i += 1;
        }
        if args.is_empty() {
            return Err(format!("{opt} needs a value"));
        }
        let uv = || -> Result<[f32; 2], String> {
            let v: Vec<f32> = args
                .iter()
                .map(|a| a.parse::<f32>())
                .collect::<Result<_, _>>()
                .map_err(|_| format!("{opt}: not a number"))?;
            let u = v[0];
            let w = v.get(1).copied().unwrap_or(if opt == "-s" { 1.0 } else { 0.0 });
            if !u.is_finite() || !w.is_finite() {
                return Err(format!("{opt}: values must be finite"));
            }
            Ok([u, w])
        };
        match opt {
            "-s" => t.scale = Some(uv()?),
            "-o" => t.offset = Some(uv()?),
            "-clamp" => t.clamp = args[0] == "on",
            _ => {}
        }
    }
    let file = words[i..].join(" ").replace('\\', "/");
    if file.is_empty() {
        return Err("no file name".into());
    }
    t.file = file;
    Ok(t)
}

fn parse_scalar(words: &[&str]) -> Option<f32> {
    // `d -halo 0.5` is legal MTL; the value is the last word.
    words.last()?.parse().ok()
}

fn map_material(m: &RawMtl) -> MaterialDesc {
    let clamp01 = |c: [f32; 3]| c.map(|v| if v.is_finite() { v.clamp(0.0, 1.0) } else { 0.0 });
    let mut d = MaterialDesc::lambert(&m.name, clamp01(m.kd.unwrap_or([0.8; 3])));
    let ks = clamp01(m.ks.unwrap_or([0.0; 3]));
    if ks.iter().any(|&v| v > 0.0) {
        d.kind = MaterialKind::BlinnPhong;
        d.specular = ks;
        d.shininess = m.ns.filter(|s| s.is_finite()).unwrap_or(32.0).clamp(0.0, 1e6);
    }
    if let Some(ior) = m.ni.filter(|v| v.is_finite() && *v > 0.0 && *v <= 100.0) {
        d.ior = ior;
    }
    let dissolve = m.d.or(m.tr.map(|tr| 1.0 - tr)).filter(|v| v.is_finite());
    if let Some(dv) = dissolve {
        d.transparency = (1.0 - dv).clamp(0.0, 1.0);
    }
    if let Some(t) = &m.map_kd {
        d.albedo_texture = Some(t.file.clone());
        d.texture_scale = t.scale;
        d.texture_offset = t.offset;
        d.texture_wrap = t.clamp.then_some(TextureWrap::Clamp);
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn maps_colours_and_dissolve() {
        let (m, w) = parse_mtl(
            b"# c\nnewmtl red\nKd 1 0 0\nnewmtl glass\nKd 0.5\nKs 1 1 1\nNs 100\nNi 1.33\nd 0.25\n",
            "t.mtl",
        );
        assert!(w.is_empty(), "{w:?}");
        assert_eq!(m[0].albedo, [1.0, 0.0, 0.0]);
        assert_eq!(m[0].kind, MaterialKind::Lambert);
        assert_eq!(m[1].albedo, [0.5; 3]);
        assert_eq!(m[1].kind, MaterialKind::BlinnPhong);
        assert_eq!((m[1].shininess, m[1].ior, m[1].transparency), (100.0, 1.33, 0.75));
    }

    #[test]
    fn map_kd_reads_options_and_file_names_with_spaces() {
        let (m, w) = parse_mtl(
            b"newmtl a\nmap_Kd -s 4 2 1 -o 0.5 -clamp on my tex.png\nnewmtl b\nmap_Kd dir\\wood.jpg\n\
              newmtl c\nmap_Kd -bogus 1 x.png\nnewmtl d\nmap_Kd -s 2\n",
            "t.mtl",
        );
        assert_eq!(m[0].albedo_texture.as_deref(), Some("my tex.png"));
        assert_eq!(m[0].texture_scale, Some([4.0, 2.0]));
        assert_eq!(m[0].texture_offset, Some([0.5, 0.0]));
        assert_eq!(m[0].texture_wrap, Some(TextureWrap::Clamp));
        assert_eq!(m[1].albedo_texture.as_deref(), Some("dir/wood.jpg"));
        assert_eq!(m[1].texture_wrap, None);
        // An unknown option or a missing file name is a warning naming the line.
        assert_eq!(
            (m[2].albedo_texture.as_deref(), m[3].albedo_texture.as_deref()),
            (None, None)
        );
        assert_eq!(w.len(), 2, "{w:?}");
        assert!(w[0].starts_with("t.mtl:6:") && w[0].contains("-bogus"), "{w:?}");
        assert!(w[1].contains("no file name"), "{w:?}");
    }

    #[test]
    fn malformed_statements_warn_and_keep_defaults() {
        let (m, w) = parse_mtl(b"newmtl a\nKd 1 x\nNs\nKd nan nan nan\nnewmtl\n", "t.mtl");
        assert_eq!(m.len(), 1);
        // NaN colours are clamped to 0 rather than poisoning shading.
        assert_eq!(m[0].albedo, [0.0; 3]);
        assert_eq!(w.len(), 3, "{w:?}");
        assert!(w[0].starts_with("t.mtl:2:"), "{w:?}");
    }
}
