//! The bytes behind a glTF document: the binary container (`.glb`), buffers (the GLB `BIN`
//! chunk, base64 `data:` URIs, external files next to the glTF) and accessors read out of
//! them. Every offset and length is checked before it is used, so a hostile file ends in a
//! [`GltfError`] naming the JSON path, never in a panic or an allocation its data cannot back.
//!
//! Deliberately not done here: images (the materials module decodes them) and any network
//! URI (only `data:` and relative or absolute file paths are read).

use super::GltfError;
use ::gltf::accessor::{DataType, Dimensions};
use std::path::Path;

/// The GLB header's magic, `glTF`.
const GLB_MAGIC: &[u8; 4] = b"glTF";
/// GLB chunk types (little-endian `JSON` and `BIN\0`).
const CHUNK_JSON: u32 = 0x4E4F_534A;
const CHUNK_BIN: u32 = 0x004E_4942;

/// A file's JSON text and, for a GLB with a `BIN` chunk, that chunk.
pub struct Container<'a> {
    pub json: &'a [u8],
    pub bin: Option<&'a [u8]>,
}

/// Whether `bytes` start like a binary glTF.
pub fn is_glb(bytes: &[u8]) -> bool {
    bytes.starts_with(GLB_MAGIC)
}

fn le_u32(bytes: &[u8], at: usize) -> Option<u32> {
    let b = bytes.get(at..at.checked_add(4)?)?;
    Some(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
}

/// Splits a file into its JSON and binary parts: a `.glb` (12-byte header, a JSON chunk, an
/// optional BIN chunk, chunks of unknown type skipped) or plain JSON text.
pub fn split_container(bytes: &[u8]) -> Result<Container<'_>, GltfError> {
    if !is_glb(bytes) {
        return Ok(Container { json: bytes, bin: None });
    }
    let glb = |m: String| GltfError::new("", format!("binary glTF: {m}"));
    let header = |at| le_u32(bytes, at).ok_or_else(|| glb(format!("truncated header: {} bytes of 12", bytes.len())));
    let version = header(4)?;
    if version != 2 {
        return Err(glb(format!("version {version}; only glTF 2.0 is supported")));
    }
    let length = header(8)? as usize;
    if length > bytes.len() {
        return Err(glb(format!(
            "truncated: the header says {length} bytes, the file has {}",
            bytes.len()
        )));
    }
    let bytes = &bytes[..length];
    let mut at = 12usize;
    let mut json = None;
    let mut bin = None;
    let mut index = 0;
    while at < bytes.len() {
        let (Some(len), Some(kind)) = (le_u32(bytes, at), le_u32(bytes, at + 4)) else {
            return Err(glb(format!("chunk {index}: truncated chunk header at byte {at}")));
        };
        let start = at + 8;
        let end = start
            .checked_add(len as usize)
            .filter(|&e| e <= bytes.len())
            .ok_or_else(|| {
                glb(format!(
                    "chunk {index}: {len} bytes from byte {start} run past the end of the file ({} bytes)",
                    bytes.len()
                ))
            })?;
        let data = &bytes[start..end];
        match (index, kind) {
            (0, CHUNK_JSON) => json = Some(data),
            (0, _) => return Err(glb(format!("the first chunk is of type {kind:#010x}, not JSON"))),
            (_, CHUNK_BIN) if bin.is_none() => bin = Some(data),
            (_, CHUNK_BIN) => return Err(glb("more than one BIN chunk".into())),
            (_, CHUNK_JSON) => return Err(glb("more than one JSON chunk".into())),
            _ => {}
        }
        // Chunks are 4-byte aligned; a writer that did not pad is tolerated at the end.
        at = end.next_multiple_of(4);
        index += 1;
    }
    let json = json.ok_or_else(|| glb("no JSON chunk".into()))?;
    Ok(Container { json, bin })
}

/// Decodes standard base64 (RFC 4648, `+` and `/`, padding optional).
pub fn decode_base64(text: &str) -> Result<Vec<u8>, String> {
    let body = text.trim_end_matches('=');
    if text.len() - body.len() > 2 {
        return Err("more than two '=' of padding".into());
    }
    let mut out = Vec::with_capacity(body.len() / 4 * 3 + 3);
    let mut acc = 0u32;
    let mut bits = 0;
    for (i, c) in body.bytes().enumerate() {
        let v = match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' => 62,
            b'/' => 63,
            _ => {
                return Err(format!("bad base64: character {:?} at offset {i}", char::from(c)));
            }
        };
        acc = (acc << 6) | v as u32;
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
        }
    }
    if bits >= 6 {
        return Err("bad base64: the text ends in the middle of a byte".into());
    }
    Ok(out)
}

/// The bytes of a `data:` URI (base64 only), or None when `uri` is not one.
pub fn data_uri(uri: &str) -> Option<Result<Vec<u8>, String>> {
    let rest = uri.strip_prefix("data:")?;
    let Some((header, payload)) = rest.split_once(',') else {
        return Some(Err("a data URI without a ','".into()));
    };
    if !header.ends_with(";base64") {
        return Some(Err("only base64 data URIs are supported".into()));
    }
    Some(decode_base64(payload))
}

/// `%XX` escapes of a relative URI decoded (glTF URIs are RFC 3986 references).
fn percent_decode(uri: &str) -> Result<String, String> {
    let b = uri.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hex = b
                .get(i + 1..i + 3)
                .and_then(|h| std::str::from_utf8(h).ok())
                .and_then(|h| u8::from_str_radix(h, 16).ok())
                .ok_or_else(|| format!("bad %-escape at offset {i}"))?;
            out.push(hex);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8(out).map_err(|_| "the decoded path is not UTF-8".into())
}

/// Reads the bytes a URI names: a `data:` URI, or a file relative to `dir`, at most
/// `max_bytes` long.
pub fn read_uri(uri: &str, dir: &Path, max_bytes: u64) -> Result<Vec<u8>, String> {
    if let Some(data) = data_uri(uri) {
        return data;
    }
    if uri.contains("://") {
        return Err(format!("\"{uri}\": only data: URIs and files are supported"));
    }
    let path = dir.join(percent_decode(uri)?);
    let meta = std::fs::metadata(&path).map_err(|e| format!("{}: cannot open: {e}", path.display()))?;
    if !meta.is_file() {
        return Err(format!("{}: not a regular file", path.display()));
    }
    if meta.len() > max_bytes {
        return Err(format!(
            "{}: {} bytes, above the limit of {max_bytes}",
            path.display(),
            meta.len()
        ));
    }
    std::fs::read(&path).map_err(|e| format!("{}: cannot read: {e}", path.display()))
}

/// Every buffer's bytes, cut to its declared `byteLength` (a BIN chunk may carry padding);
/// a buffer shorter than it says is an error.
pub fn load_buffers(
    doc: &gltf::Document,
    bin: Option<&[u8]>,
    dir: &Path,
    max_bytes: u64,
) -> Result<Vec<Vec<u8>>, GltfError> {
    let mut out = Vec::new();
    for b in doc.buffers() {
        let path = format!("buffers[{}]", b.index());
        let mut data = match b.source() {
            gltf::buffer::Source::Bin => bin
                .ok_or_else(|| GltfError::new(&path, "refers to the GLB's BIN chunk, but the file has none"))?
                .to_vec(),
            gltf::buffer::Source::Uri(uri) => {
                read_uri(uri, dir, max_bytes).map_err(|m| GltfError::new(&format!("{path}.uri"), m))?
            }
        };
        let want = b.length();
        if data.len() < want {
            return Err(GltfError::new(
                &format!("{path}.byteLength"),
                format!("is {want}, but the buffer holds only {} bytes", data.len()),
            ));
        }
        data.truncate(want);
        out.push(data);
    }
    Ok(out)
}

/// The bytes of a buffer view, checked against its buffer.
pub fn view_bytes<'b>(view: &gltf::buffer::View, buffers: &'b [Vec<u8>]) -> Result<&'b [u8], GltfError> {
    let path = format!("bufferViews[{}]", view.index());
    let data = buffers
        .get(view.buffer().index())
        .ok_or_else(|| GltfError::new(&path, "refers to a buffer that was not loaded"))?;
    let start = view.offset();
    start
        .checked_add(view.length())
        .and_then(|end| data.get(start..end))
        .ok_or_else(|| {
            GltfError::new(
                &path,
                format!(
                    "bytes {start}..{} lie past the end of buffers[{}] ({} bytes)",
                    start as u64 + view.length() as u64,
                    view.buffer().index(),
                    data.len()
                ),
            )
        })
}

fn component_size(t: DataType) -> usize {
    match t {
        DataType::I8 | DataType::U8 => 1,
        DataType::I16 | DataType::U16 => 2,
        DataType::U32 | DataType::F32 => 4,
    }
}

fn component_count(d: Dimensions) -> usize {
    match d {
        Dimensions::Scalar => 1,
        Dimensions::Vec2 => 2,
        Dimensions::Vec3 => 3,
        Dimensions::Vec4 | Dimensions::Mat2 => 4,
        Dimensions::Mat3 => 9,
        Dimensions::Mat4 => 16,
    }
}

/// One component as a float: floats as stored, integers normalised to [0, 1] or [-1, 1]
/// when the accessor says so (glTF 2.0 section 3.11), else converted as they are.
fn component(bytes: &[u8], t: DataType, normalized: bool) -> f32 {
    let b2 = || [bytes[0], bytes[1]];
    let b4 = || [bytes[0], bytes[1], bytes[2], bytes[3]];
    match (t, normalized) {
        (DataType::F32, _) => f32::from_le_bytes(b4()),
        (DataType::U8, true) => bytes[0] as f32 / 255.0,
        (DataType::I8, true) => (bytes[0] as i8 as f32 / 127.0).max(-1.0),
        (DataType::U16, true) => u16::from_le_bytes(b2()) as f32 / 65535.0,
        (DataType::I16, true) => (i16::from_le_bytes(b2()) as f32 / 32767.0).max(-1.0),
        (DataType::U32, true) => u32::from_le_bytes(b4()) as f32 / u32::MAX as f32,
        (DataType::U8, false) => bytes[0] as f32,
        (DataType::I8, false) => bytes[0] as i8 as f32,
        (DataType::U16, false) => u16::from_le_bytes(b2()) as f32,
        (DataType::I16, false) => i16::from_le_bytes(b2()) as f32,
        (DataType::U32, false) => u32::from_le_bytes(b4()) as f32,
    }
}

/// A strided run of `count` elements of `elem` bytes starting `offset` bytes into `bytes`,
/// checked to lie within it.
struct Run<'b> {
    bytes: &'b [u8],
    offset: usize,
    stride: usize,
}

impl<'b> Run<'b> {
    fn new(bytes: &'b [u8], offset: usize, stride: usize, elem: usize, count: usize) -> Result<Self, String> {
        if count > 0 {
            let end = (count - 1)
                .checked_mul(stride)
                .and_then(|v| v.checked_add(offset))
                .and_then(|v| v.checked_add(elem));
            match end {
                Some(end) if end <= bytes.len() => {}
                _ => {
                    return Err(format!(
                        "{count} elements of {elem} bytes, {stride} apart from byte {offset}, do not fit in \
                         its buffer view's {} bytes",
                        bytes.len()
                    ));
                }
            }
        }
        Ok(Self { bytes, offset, stride })
    }

    fn element(&self, i: usize) -> &'b [u8] {
        &self.bytes[self.offset + i * self.stride..]
    }
}

/// Reads accessor `acc` as floats, `comps` a element (its type must have one of these
/// counts), at most `max_count` elements: the dense data (or zeros without a buffer view)
/// with any sparse substitutions applied. `used_by` names the JSON path that reads it, for
/// messages. Returns the components, flat, and the count per element.
pub fn read_floats(
    acc: &gltf::Accessor,
    buffers: &[Vec<u8>],
    comps: &[usize],
    max_count: usize,
    used_by: &str,
) -> Result<(Vec<f32>, usize), GltfError> {
    let n = component_count(acc.dimensions());
    if !comps.contains(&n) {
        let want: Vec<String> = comps.iter().map(|c| c.to_string()).collect();
        return Err(GltfError::new(
            &format!("accessors[{}]", acc.index()),
            format!(
                "has {n} components an element, expected {} (read for {used_by})",
                want.join(" or ")
            ),
        ));
    }
    let (t, normalized) = (acc.data_type(), acc.normalized());
    let values = read_elements(acc, buffers, max_count, used_by, |b| component(b, t, normalized))?;
    Ok((values, n))
}

/// Reads an index accessor (unsigned 8, 16 or 32-bit scalars), at most `max_count` indices.
pub fn read_indices(
    acc: &gltf::Accessor,
    buffers: &[Vec<u8>],
    max_count: usize,
    used_by: &str,
) -> Result<Vec<u32>, GltfError> {
    let t = acc.data_type();
    if !matches!(t, DataType::U8 | DataType::U16 | DataType::U32)
        || acc.normalized()
        || acc.dimensions() != Dimensions::Scalar
    {
        return Err(GltfError::new(
            &format!("accessors[{}]", acc.index()),
            format!("indices must be unsigned 8, 16 or 32-bit scalars, not normalised (read for {used_by})"),
        ));
    }
    read_elements(acc, buffers, max_count, used_by, |b| match t {
        DataType::U8 => b[0] as u32,
        DataType::U16 => u16::from_le_bytes([b[0], b[1]]) as u32,
        _ => u32::from_le_bytes([b[0], b[1], b[2], b[3]]),
    })
}

/// The accessor's components, each decoded by `decode` from its bytes: dense data (zeros
/// without a buffer view), then the sparse substitutions; every range checked first.
fn read_elements<T: Copy + Default>(
    acc: &gltf::Accessor,
    buffers: &[Vec<u8>],
    max_count: usize,
    used_by: &str,
    decode: impl Fn(&[u8]) -> T,
) -> Result<Vec<T>, GltfError> {
    let path = format!("accessors[{}]", acc.index());
    let err = |m: String| GltfError::new(&path, format!("{m} (read for {used_by})"));
    let count = acc.count();
    if count > max_count {
        return Err(err(format!("{count} elements, above the limit of {max_count}")));
    }
    let n = component_count(acc.dimensions());
    let cs = component_size(acc.data_type());
    let elem = n * cs;
    let decode_into = |out: &mut [T], e: &[u8]| {
        for (k, o) in out.iter_mut().enumerate() {
            *o = decode(&e[k * cs..]);
        }
    };
    let mut values = vec![T::default(); count * n];
    if let Some(view) = acc.view() {
        let bytes = view_bytes(&view, buffers)?;
        let stride = view.stride().unwrap_or(elem);
        if stride < elem {
            return Err(err(format!(
                "bufferViews[{}].byteStride {stride} is smaller than an element ({elem} bytes)",
                view.index()
            )));
        }
        let run = Run::new(bytes, acc.offset(), stride, elem, count).map_err(err)?;
        for (i, out) in values.chunks_exact_mut(n).enumerate() {
            decode_into(out, run.element(i));
        }
    }
    if let Some(sparse) = acc.sparse() {
        let sc = sparse.count();
        if sc > count {
            return Err(err(format!("{sc} sparse substitutions for {count} elements")));
        }
        let ind = sparse.indices();
        let is = match ind.index_type() {
            gltf::accessor::sparse::IndexType::U8 => 1,
            gltf::accessor::sparse::IndexType::U16 => 2,
            gltf::accessor::sparse::IndexType::U32 => 4,
        };
        let ibytes = view_bytes(&ind.view(), buffers)?;
        let indices = Run::new(ibytes, ind.offset(), is, is, sc).map_err(|m| err(format!("sparse indices: {m}")))?;
        let vals = sparse.values();
        let vbytes = view_bytes(&vals.view(), buffers)?;
        let subs = Run::new(vbytes, vals.offset(), elem, elem, sc).map_err(|m| err(format!("sparse values: {m}")))?;
        for k in 0..sc {
            let b = indices.element(k);
            let i = match is {
                1 => b[0] as usize,
                2 => u16::from_le_bytes([b[0], b[1]]) as usize,
                _ => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize,
            };
            if i >= count {
                return Err(err(format!("sparse index {i} out of range for {count} elements")));
            }
            decode_into(&mut values[i * n..(i + 1) * n], subs.element(k));
        }
    }
    Ok(values)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_round_trips_and_names_bad_characters() {
        assert_eq!(decode_base64("aGVsbG8=").expect("valid"), b"hello");
        assert_eq!(decode_base64("aGVsbG8").expect("unpadded"), b"hello");
        assert_eq!(decode_base64("").expect("empty"), b"");
        let e = decode_base64("aGV*bG8=").expect_err("bad");
        assert!(e.contains("'*'") && e.contains("offset 3"), "{e}");
        assert!(decode_base64("a").is_err());
    }

    #[test]
    fn glb_chunks_are_bounds_checked() {
        let mut glb = Vec::new();
        let json = b"{\"asset\":{\"version\":\"2.0\"}}";
        let total = 12 + 8 + json.len() as u32;
        glb.extend_from_slice(b"glTF");
        glb.extend_from_slice(&2u32.to_le_bytes());
        glb.extend_from_slice(&total.to_le_bytes());
        glb.extend_from_slice(&(json.len() as u32).to_le_bytes());
        glb.extend_from_slice(&CHUNK_JSON.to_le_bytes());
        glb.extend_from_slice(json);
        let c = split_container(&glb).expect("valid");
        assert_eq!(c.json, json);
        assert!(c.bin.is_none());
        // Three bytes are not even the magic: read as (broken) JSON later.
        assert!(split_container(&glb[..3]).is_ok_and(|c| c.bin.is_none()));
        for cut in [4, 11, 15, 25] {
            let e = split_container(&glb[..cut]).map(|_| ()).expect_err("truncated");
            assert!(e.to_string().contains("binary glTF"), "{e}");
        }
        // A chunk claiming more bytes than the file has.
        let mut long = glb.clone();
        long[12..16].copy_from_slice(&1000u32.to_le_bytes());
        let e = split_container(&long).map(|_| ()).expect_err("long chunk");
        assert!(e.to_string().contains("run past the end"), "{e}");
    }

    #[test]
    fn percent_escapes_decode() {
        assert_eq!(percent_decode("a%20b.bin").expect("valid"), "a b.bin");
        assert!(percent_decode("a%2").is_err());
    }
}
