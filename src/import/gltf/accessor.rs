//! Reading glTF accessors, every range checked before a byte is read: float and integer
//! components, normalised or not (`KHR_mesh_quantization`), strided views, and sparse
//! substitutions over a view or over zeros.

use gltf::accessor::{DataType, Dimensions};

use super::{located, Source};
use crate::Result;

/// More elements than this in one accessor are refused before anything is allocated.
const MAX_ELEMENTS: usize = 1 << 28;

/// An accessor without a view holds no bytes to bound its count, so its zeros are capped
/// apart: as many as the largest meshes' vertices, not a file's worth of allocation.
const MAX_ZEROS: usize = 1 << 22;

/// The bytes of buffer view `view` (checked against its buffer), decoded if compressed.
pub(super) fn view_bytes<'a>(src: &'a Source, view: &gltf::buffer::View, at: &str) -> Result<&'a [u8]> {
    let buffer = match &src.decoded[view.index()] {
        Some(d) => {
            return d.get(..view.length()).ok_or_else(|| {
                let at_view = format!("bufferViews[{}]", view.index());
                located(
                    src.path,
                    &at_view,
                    format!("{} bytes declared, {} decoded", view.length(), d.len()),
                )
            })
        }
        None => &src.buffers[view.buffer().index()],
    };
    let end = view.offset().checked_add(view.length());
    end.and_then(|end| buffer.get(view.offset()..end)).ok_or_else(|| {
        located(
            src.path,
            &format!("bufferViews[{}]", view.index()),
            format!(
                "bytes {}..+{} lie outside buffer {} ({} bytes), read for {at}",
                view.offset(),
                view.length(),
                view.buffer().index(),
                buffer.len()
            ),
        )
    })
}

/// The size in bytes of one component of `t`.
fn size_of(t: DataType) -> usize {
    match t {
        DataType::I8 | DataType::U8 => 1,
        DataType::I16 | DataType::U16 => 2,
        DataType::U32 | DataType::F32 => 4,
    }
}

/// Component `k` of the element at `bytes` as f64, normalised as the specification says for
/// a normalised integer accessor.
fn component(bytes: &[u8], t: DataType, normalized: bool) -> f64 {
    let le = |n: usize| {
        let mut b = [0u8; 4];
        b[..n].copy_from_slice(&bytes[..n]);
        b
    };
    match (t, normalized) {
        (DataType::F32, _) => f32::from_le_bytes(le(4)) as f64,
        (DataType::U32, _) => u32::from_le_bytes(le(4)) as f64,
        (DataType::U8, false) => bytes[0] as f64,
        (DataType::U8, true) => bytes[0] as f64 / 255.0,
        (DataType::I8, false) => bytes[0] as i8 as f64,
        (DataType::I8, true) => (bytes[0] as i8 as f64 / 127.0).max(-1.0),
        (DataType::U16, false) => u16::from_le_bytes([bytes[0], bytes[1]]) as f64,
        (DataType::U16, true) => u16::from_le_bytes([bytes[0], bytes[1]]) as f64 / 65535.0,
        (DataType::I16, false) => i16::from_le_bytes([bytes[0], bytes[1]]) as f64,
        (DataType::I16, true) => (i16::from_le_bytes([bytes[0], bytes[1]]) as f64 / 32767.0).max(-1.0),
    }
}

/// `count` elements of `width` components of type `t` from `bytes` at `offset` with
/// `stride`, each range checked.
fn strided(
    src: &Source,
    at: &str,
    bytes: &[u8],
    (offset, stride, count): (usize, usize, usize),
    (t, width, normalized): (DataType, usize, bool),
) -> Result<Vec<f64>> {
    let element = size_of(t) * width;
    if stride < element {
        return Err(located(
            src.path,
            at,
            format!("a byte stride of {stride} for elements of {element} bytes"),
        ));
    }
    let last = count
        .checked_sub(1)
        .and_then(|n| n.checked_mul(stride))
        .and_then(|n| n.checked_add(offset))
        .and_then(|n| n.checked_add(element));
    match last {
        Some(end) if end <= bytes.len() => {}
        _ => {
            return Err(located(
                src.path,
                at,
                format!(
                    "{count} elements of {element} bytes every {stride} from byte {offset} overrun its {} bytes",
                    bytes.len()
                ),
            ))
        }
    }
    let mut out = Vec::with_capacity(count * width);
    for e in 0..count {
        let start = offset + e * stride;
        for k in 0..width {
            out.push(component(&bytes[start + k * size_of(t)..], t, normalized));
        }
    }
    Ok(out)
}

/// Every element of accessor `a` as `width` f64 components (sparse substitutions applied).
fn read(src: &Source, a: &gltf::Accessor, at: &str, width: usize) -> Result<Vec<f64>> {
    let found = a.dimensions().multiplicity();
    if found != width {
        return Err(located(
            src.path,
            at,
            format!("{:?} elements where {width} components were expected", a.dimensions()),
        ));
    }
    let (count, t) = (a.count(), a.data_type());
    if count == 0 || count > MAX_ELEMENTS {
        return Err(located(
            src.path,
            at,
            format!("a count of {count} (1 to {MAX_ELEMENTS} read)"),
        ));
    }
    let mut values = match a.view() {
        Some(view) => {
            let bytes = view_bytes(src, &view, at)?;
            let stride = view.stride().unwrap_or(size_of(t) * width);
            strided(src, at, bytes, (a.offset(), stride, count), (t, width, a.normalized()))?
        }
        None if count > MAX_ZEROS => {
            return Err(located(
                src.path,
                &format!("accessors[{}].count", a.index()),
                format!("{count} elements without a bufferView (at most {MAX_ZEROS} zeros are read)"),
            ))
        }
        None => vec![0.0; count * width],
    };
    if let Some(sparse) = a.sparse() {
        let n = sparse.count();
        let (ix, vals) = (sparse.indices(), sparse.values());
        let ix_type = match ix.index_type() {
            gltf::accessor::sparse::IndexType::U8 => DataType::U8,
            gltf::accessor::sparse::IndexType::U16 => DataType::U16,
            gltf::accessor::sparse::IndexType::U32 => DataType::U32,
        };
        let ix_at = format!("{at}.sparse.indices");
        let ix_bytes = view_bytes(src, &ix.view(), &ix_at)?;
        let indices = strided(
            src,
            &ix_at,
            ix_bytes,
            (ix.offset(), size_of(ix_type), n),
            (ix_type, 1, false),
        )?;
        let v_at = format!("{at}.sparse.values");
        let v_bytes = view_bytes(src, &vals.view(), &v_at)?;
        let element = size_of(t) * width;
        let subs = strided(
            src,
            &v_at,
            v_bytes,
            (vals.offset(), element, n),
            (t, width, a.normalized()),
        )?;
        for (k, &i) in indices.iter().enumerate() {
            let i = i as usize;
            if i >= count {
                return Err(located(
                    src.path,
                    &ix_at,
                    format!("index {i} is past the accessor's {count} elements"),
                ));
            }
            values[i * width..(i + 1) * width].copy_from_slice(&subs[k * width..(k + 1) * width]);
        }
    }
    Ok(values)
}

/// Accessor `a` as f32 vectors of `N` components, every one finite.
pub(super) fn read_floats<const N: usize>(src: &Source, a: &gltf::Accessor, at: &str) -> Result<Vec<[f32; N]>> {
    let v = read(src, a, at, N)?;
    let out: Vec<[f32; N]> = v
        .chunks_exact(N)
        .map(|c| std::array::from_fn(|k| c[k] as f32))
        .collect();
    if let Some(i) = out.iter().position(|e| e.iter().any(|c| !c.is_finite())) {
        return Err(located(
            src.path,
            at,
            format!("element {i} is not finite: {:?}", out[i]),
        ));
    }
    Ok(out)
}

/// Index accessor `a` (unsigned integer scalars), each below `vertices`.
pub(super) fn read_indices(src: &Source, a: &gltf::Accessor, at: &str, vertices: usize) -> Result<Vec<u32>> {
    if a.dimensions() != Dimensions::Scalar || !matches!(a.data_type(), DataType::U8 | DataType::U16 | DataType::U32) {
        return Err(located(src.path, at, "indices must be unsigned integer scalars"));
    }
    let v = read(src, a, at, 1)?;
    match v.iter().position(|&i| i as usize >= vertices) {
        Some(k) => Err(located(
            src.path,
            at,
            format!("index {} (element {k}) is past the {vertices} vertices", v[k]),
        )),
        None => Ok(v.into_iter().map(|i| i as u32).collect()),
    }
}

/// Accessor `a` as `width` f64 components an element (animation keys and values).
pub(super) fn read_floats_any(src: &Source, a: &gltf::Accessor, at: &str, width: usize) -> Result<Vec<Vec<f64>>> {
    let v = read(src, a, at, width)?;
    if let Some(i) = v.iter().position(|c| !c.is_finite()) {
        return Err(located(src.path, at, format!("element {} is not finite", i / width)));
    }
    Ok(v.chunks_exact(width).map(<[f64]>::to_vec).collect())
}
