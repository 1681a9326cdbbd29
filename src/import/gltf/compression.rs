//! `EXT_meshopt_compression`: buffer views stored compressed by meshoptimizer's codecs,
//! decoded with the `meshopt` crate before any accessor reads them. A view's extension names
//! the compressed bytes (buffer, offset, length), the element count and stride, the codec
//! (`ATTRIBUTES`, `TRIANGLES`, `INDICES`) and a filter (`OCTAHEDRAL`, `QUATERNION`,
//! `EXPONENTIAL`) applied after decoding. Buffers marked `fallback` may carry no data.

use std::path::Path;

use gltf::json::Value;

use super::located;
use crate::Result;

const NAME: &str = "EXT_meshopt_compression";

/// A decoded view is refused above this many bytes, before anything is allocated.
const MAX_DECODED: usize = 1 << 30;

/// Whether buffer `b` is a fallback the extension lets carry no bytes of its own.
pub(super) fn is_fallback(b: &gltf::Buffer) -> bool {
    b.extension_value(NAME)
        .and_then(|e| e.get("fallback"))
        .and_then(Value::as_bool)
        .unwrap_or(false)
}

/// Each view's decoded bytes, where the view is compressed; `None` elsewhere.
pub(super) fn decode_views(path: &Path, doc: &gltf::Document, buffers: &[Vec<u8>]) -> Result<Vec<Option<Vec<u8>>>> {
    doc.views()
        .map(|v| match v.extension_value(NAME) {
            None => Ok(None),
            Some(e) => {
                let at = format!("bufferViews[{}].extensions.{NAME}", v.index());
                decode(e, buffers).map(Some).map_err(|what| located(path, &at, what))
            }
        })
        .collect()
}

fn decode(e: &Value, buffers: &[Vec<u8>]) -> std::result::Result<Vec<u8>, String> {
    let int = |key: &str, default: Option<u64>| -> std::result::Result<usize, String> {
        match e.get(key).map(Value::as_u64) {
            Some(Some(n)) => Ok(n as usize),
            Some(None) => Err(format!("{key} is not a non-negative integer")),
            None => default.map(|n| n as usize).ok_or_else(|| format!("{key} is missing")),
        }
    };
    let text = |key: &str, default: &'static str| e.get(key).and_then(Value::as_str).unwrap_or(default).to_string();
    let (buffer, offset, length) = (
        int("buffer", None)?,
        int("byteOffset", Some(0))?,
        int("byteLength", None)?,
    );
    let (stride, count) = (int("byteStride", None)?, int("count", None)?);
    let data = buffers
        .get(buffer)
        .and_then(|b| b.get(offset..offset.checked_add(length)?))
        .ok_or_else(|| format!("bytes {offset}..+{length} of buffer {buffer} do not exist"))?;
    if count.checked_mul(stride).is_none_or(|n| n > MAX_DECODED) {
        return Err(format!(
            "{count} elements of {stride} bytes: more than {MAX_DECODED} bytes"
        ));
    }
    let bad = |e: meshopt::Error| format!("the compressed data does not decode ({e})");
    let (mode, filter) = (text("mode", "ATTRIBUTES"), text("filter", "NONE"));
    match (mode.as_str(), filter.as_str(), stride) {
        ("TRIANGLES", "NONE", 2) => Ok(le(meshopt::decode_index_buffer::<u16>(data, count).map_err(bad)?)),
        ("TRIANGLES", "NONE", 4) => Ok(le(meshopt::decode_index_buffer::<u32>(data, count).map_err(bad)?)),
        ("INDICES", "NONE", 2) => Ok(le(meshopt::decode_index_sequence::<u16>(data, count).map_err(bad)?)),
        ("INDICES", "NONE", 4) => Ok(le(meshopt::decode_index_sequence::<u32>(data, count).map_err(bad)?)),
        ("ATTRIBUTES", "OCTAHEDRAL", 4) => {
            let mut v = meshopt::decode_vertex_buffer::<[i8; 4]>(data, count).map_err(bad)?;
            meshopt::decode_filter_oct(&mut v);
            Ok(v.iter().flatten().map(|&c| c as u8).collect())
        }
        ("ATTRIBUTES", "OCTAHEDRAL" | "QUATERNION", 8) => {
            let mut v = meshopt::decode_vertex_buffer::<[i16; 4]>(data, count).map_err(bad)?;
            if filter == "OCTAHEDRAL" {
                meshopt::decode_filter_oct(&mut v);
            } else {
                meshopt::decode_filter_quat(&mut v);
            }
            Ok(v.iter().flatten().flat_map(|c| c.to_le_bytes()).collect())
        }
        ("ATTRIBUTES", "NONE" | "EXPONENTIAL", s) if s % 4 == 0 && (4..=256).contains(&s) => {
            words(s / 4, data, count, filter == "EXPONENTIAL").map_err(bad)
        }
        _ => Err(format!(
            "mode {mode} with filter {filter} and byteStride {stride} is not one the extension defines"
        )),
    }
}

/// The exponential filter on one word: a signed 8-bit exponent over a signed 24-bit
/// mantissa, m · 2^e, as an f32's bits.
fn exponential(w: u32) -> u32 {
    let (e, m) = ((w as i32) >> 24, ((w << 8) as i32) >> 8);
    (m as f32 * 2f32.powi(e)).to_bits()
}

/// Indices as little-endian bytes.
fn le<T: Into<u32> + Copy>(v: Vec<T>) -> Vec<u8> {
    let size = std::mem::size_of::<T>();
    v.iter()
        .flat_map(|&i| i.into().to_le_bytes().into_iter().take(size))
        .collect()
}

/// `count` vertices of `k` 32-bit words, decoded (and with `exp`, through the exponential
/// filter), as little-endian bytes. The codec needs the vertex size as a type: one of 64.
fn words(k: usize, data: &[u8], count: usize, exp: bool) -> meshopt::Result<Vec<u8>> {
    /// A vertex of K words (arrays above 32 have no `Default`).
    #[derive(Clone, Copy)]
    #[repr(transparent)]
    struct Words<const K: usize>([u32; K]);
    impl<const K: usize> Default for Words<K> {
        fn default() -> Self {
            Words([0; K])
        }
    }
    fn of<const K: usize>(data: &[u8], count: usize, exp: bool) -> meshopt::Result<Vec<u8>> {
        let v = meshopt::decode_vertex_buffer::<Words<K>>(data, count)?;
        Ok(v.iter()
            .flat_map(|w| w.0)
            .map(|w| if exp { exponential(w) } else { w })
            .flat_map(u32::to_le_bytes)
            .collect())
    }
    macro_rules! sizes {
        ($($n:literal)*) => {
            match k {
                $($n => of::<$n>(data, count, exp),)*
                _ => Err(meshopt::Error::Memory(format!("a vertex of {k} words").into())),
            }
        };
    }
    sizes!(1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32
           33 34 35 36 37 38 39 40 41 42 43 44 45 46 47 48 49 50 51 52 53 54 55 56 57 58 59 60 61 62 63 64)
}
