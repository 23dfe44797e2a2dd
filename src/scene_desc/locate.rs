//! Finds the line and column of a field path (`objects[3].radius`) in a TOML text, so errors
//! found after parsing (validation) still point at the right line.

use super::error::FileLocation;
use toml::de::{DeTable, DeValue};

/// Byte offset to 1-based (line, column).
pub fn location_of_offset(text: &str, offset: usize) -> FileLocation {
    let offset = offset.min(text.len());
    let before = &text.as_bytes()[..offset];
    let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
    let line_start = before.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
    let column = String::from_utf8_lossy(&before[line_start..]).chars().count() + 1;
    FileLocation {
        line: u32::try_from(line).unwrap_or(u32::MAX),
        column: u32::try_from(column).unwrap_or(u32::MAX),
    }
}

/// The location of the deepest existing prefix of `field` in `text`, e.g. the line of
/// `radius` in the fourth `[[objects]]` table for `objects[3].radius` (or of the table itself
/// when the key is absent).
pub fn locate_field(text: &str, field: &str) -> Option<FileLocation> {
    let table = DeTable::parse(text).ok()?;
    let root_span = table.span();
    let root = toml::Spanned::new(root_span, DeValue::Table(table.into_inner()));
    let mut span = None;
    let mut current = &root;
    for segment in split_path(field) {
        let next = match segment {
            Segment::Key(k) => current.get_ref().get(k),
            Segment::Index(i) => current.get_ref().get(i),
        };
        match next {
            Some(v) => {
                span = Some(v.span());
                current = v;
            }
            None => break,
        }
    }
    span.map(|s| location_of_offset(text, s.start))
}

enum Segment<'a> {
    Key(&'a str),
    Index(usize),
}

fn split_path(field: &str) -> Vec<Segment<'_>> {
    let mut out = Vec::new();
    for part in field.split('.') {
        let (key, mut rest) = match part.find('[') {
            Some(i) => (&part[..i], &part[i..]),
            None => (part, ""),
        };
        if !key.is_empty() {
            out.push(Segment::Key(key));
        }
        while let Some(end) = rest.find(']') {
            if let Ok(i) = rest[1..end].parse() {
                out.push(Segment::Index(i));
            }
            rest = &rest[end + 1..];
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_nested_array_fields() {
        let text = "[camera]\nposition = [0,0,0]\n\n[[objects]]\nkind = \"sphere\"\n\n[[objects]]\nkind = \"sphere\"\nradius = -1.0\n";
        let at = locate_field(text, "objects[1].radius").expect("found");
        assert_eq!((at.line, at.column), (9, 10));
        let at = locate_field(text, "camera.position").expect("found");
        assert_eq!(at.line, 2);
        // A missing key points at its table's header.
        let at = locate_field(text, "objects[0].radius").expect("found");
        assert_eq!(at.line, 4);
    }
}
