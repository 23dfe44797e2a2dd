//! Raw byte mutations of a valid file, shared by the fuzz tests: 1-4 edits, each overwriting
//! a byte, inserting a short run of one byte, or deleting a range of up to `max_len` bytes.

use proptest::prelude::*;

pub fn mutations(base: &'static str, byte: BoxedStrategy<u8>, max_len: usize) -> impl Strategy<Value = Vec<u8>> {
    let edit = (0usize..base.len() + 1, byte, 0u8..3, 1usize..max_len);
    proptest::collection::vec(edit, 1..5).prop_map(move |edits| {
        let mut b = base.as_bytes().to_vec();
        for (at, byte, op, len) in edits {
            let at = at.min(b.len());
            match op {
                0 if at < b.len() => b[at] = byte,
                1 => b.splice(at..at, std::iter::repeat_n(byte, len % 3 + 1)).for_each(drop),
                _ => {
                    let end = (at + len).min(b.len());
                    b.drain(at..end);
                }
            }
        }
        b
    })
}
