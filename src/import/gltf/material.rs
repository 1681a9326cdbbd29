//! A glTF metallic-roughness material as the lecture's models see it (docs/gltf.md gives the
//! reasoning):
//! - untextured: Blinn-Phong with c_r = baseColor·(1 − metallic), the highlight's colour
//!   F0 = mix(0.04, baseColor, metallic) and p = 2/α² − 2 with α = roughness², the usual
//!   match of a Blinn-Phong lobe to a microfacet one (p kept within 1..=10⁴);
//! - with a `baseColorTexture`: the lecture's textured shader, the texture decoded from sRGB
//!   by the sampler and multiplied by `baseColorFactor` on the CPU;
//! - with a metallic-roughness, occlusion or emissive texture: Blinn-Phong with that mapping
//!   per pixel (`MaterialMaps`), over the base colour texture as above (or a white texel);
//! - a `normalTexture` perturbs the normal where the object is lit per pixel, read through
//!   the same texture coordinates as the base colour (a map on another set is named and left
//!   out);
//! - `doubleSided` draws both sides;
//! - `KHR_materials_unlit`: the colour alone.

use std::sync::Arc;

use super::{located, uri_bytes, Source};
use crate::mesh::Mesh;
use crate::scene::{Material, MaterialMaps, NormalMap, Sampling, Texture, Wrap};
use crate::shading::{Interpolation, Model, Preset, Shading};
use crate::Result;

/// The exponent range the mapping keeps p in.
const SHININESS: (f32, f32) = (1.0, 1.0e4);

/// Blinn-Phong's p for a GGX roughness: α = roughness², p = 2/α² − 2.
pub(super) fn shininess(roughness: f32) -> f32 {
    let alpha = (roughness.clamp(0.0, 1.0) * roughness.clamp(0.0, 1.0)).max(1e-4);
    (2.0 / (alpha * alpha) - 2.0).clamp(SHININESS.0, SHININESS.1)
}

/// `m` for a primitive whose mesh is `mesh`: the material, the shading it is drawn with, and
/// whether it is double-sided. `alphaMode` MASK over a texture: its alpha (times the
/// factor's) against `alphaCutoff`, per fragment; without one, see [`masked_away`]. `KHR_materials_unlit`: the colour alone, c = baseColor (and
/// its texture), per pixel.
/// A normal texture that cannot be applied is left out with a line in `notes`.
pub(super) fn map(
    src: &Source,
    m: &gltf::Material,
    mesh: &Mesh,
    notes: &mut Vec<String>,
) -> Result<(Material, Shading, bool)> {
    let pbr = m.pbr_metallic_roughness();
    let [r, g, b, a] = pbr.base_color_factor();
    let metallic = pbr.metallic_factor().clamp(0.0, 1.0);
    let base = [r, g, b].map(|c| c.clamp(0.0, 1.0));
    let mut material = Material {
        color: base.map(|c| c * (1.0 - metallic)),
        specular: base.map(|c| 0.04 + (c - 0.04) * metallic),
        // F0 = mix(0.04, baseColor · COLOR_0, metallic): COLOR_0 scales the metal's share.
        metal_tint: base.map(|c| c * metallic),
        shininess: shininess(pbr.roughness_factor()),
        emissive: m.emissive_factor().map(|e| e * m.emissive_strength().unwrap_or(1.0)),
        ..Material::default()
    };
    let (mut preset, mut shading_textured) = (Preset::BlinnPhong, false);
    let index = m.index().unwrap_or(0);
    let mut base_texture = None;
    if let (Some(info), Some(_)) = (pbr.base_color_texture(), mesh.texcoords.as_ref()) {
        let at = format!("materials[{index}].pbrMetallicRoughness.baseColorTexture");
        let mut t = texture_of(src, &info.texture(), true, &at)?;
        if m.alpha_mode() == gltf::material::AlphaMode::Mask {
            // The factor's alpha multiplies the texture's, linear, as colour's does.
            if a < 1.0 {
                for px in t.rgba.chunks_exact_mut(4) {
                    px[3] = (px[3] as f32 * a.clamp(0.0, 1.0)).round() as u8;
                }
            }
            material.alpha_cutoff = Some(m.alpha_cutoff().unwrap_or(0.5).clamp(0.0, 1.0));
        }
        base_texture = Some(t);
    }
    let at = format!("materials[{index}]");
    let maps = material_maps(src, m, mesh, &at, notes)?;
    // The factor in the texture, in linear light (as sRGB, half a step of rounding).
    let has_texture = base_texture.is_some();
    if let Some(mut t) = base_texture {
        if base != [1.0; 3] {
            scale_srgb(&mut t, base);
        }
        material.texture = Some(Arc::new(t));
        preset = Preset::Textured;
    }
    if let Some(mut maps) = maps {
        // Blinn-Phong with c_r, F0 and p per pixel (see MaterialMaps), from the base colour
        // texture, or a white texel times the factor where the file has none. `color` stays
        // the factors' c_r, for the modes that draw without the maps.
        maps.base = if has_texture { [1.0; 3] } else { base };
        material.texture.get_or_insert_with(|| Texture::white(true));
        material.maps = Some(maps);
        (preset, shading_textured) = (Preset::BlinnPhong, true);
    }
    if m.alpha_mode() == gltf::material::AlphaMode::Blend {
        material.blend = Some(a.clamp(0.0, 1.0));
    }
    let mut shading = preset.shading();
    shading.textured |= shading_textured;
    match normal_map(src, m, mesh, &at)? {
        Some(Ok(map)) => material.normal_map = Some(map),
        Some(Err(line)) => notes.push(line),
        None => {}
    }
    if m.unlit() {
        // A texture from the file already carries baseColorFactor (multiplied in above).
        material.color = if has_texture { [1.0; 3] } else { base };
        shading.model = Model::Unlit;
        shading.interpolation = Interpolation::Pixel;
    }
    Ok((material, shading, m.double_sided()))
}

/// `m`'s metallic-roughness, occlusion and emissive textures for `mesh` (at JSON path `at`),
/// where it has any on the mesh's coordinate set; one on another set is left out with a note.
fn material_maps(
    src: &Source,
    m: &gltf::Material,
    mesh: &Mesh,
    at: &str,
    notes: &mut Vec<String>,
) -> Result<Option<MaterialMaps>> {
    let set = texcoord_set(m);
    let mut read: [Option<Arc<Texture>>; 3] = [None, None, None];
    // Metallic-roughness and occlusion are linear, emission sRGB.
    let [.., mr, occlusion, emissive] = textures(m);
    for (k, ((path, found), srgb)) in [mr, occlusion, emissive]
        .into_iter()
        .zip([false, false, true])
        .enumerate()
    {
        let Some((t, own_set)) = found else { continue };
        let at = format!("{at}.{path}");
        if mesh.texcoords.is_none() || own_set != set {
            notes.push(format!(
                "a material texture on other texture coordinates than the mesh's is not applied at {at}"
            ));
            continue;
        }
        let mut image = texture_of(src, &t, srgb, &at)?;
        if k == 1 {
            // 1 + strength (ao − 1), in the map's R, so the shaders read the factor as is.
            let strength = m.occlusion_texture().map_or(1.0, |o| o.strength()).clamp(0.0, 1.0);
            for px in image.rgba.chunks_exact_mut(4) {
                let ao = px[0] as f32 / 255.0;
                px[0] = ((1.0 + strength * (ao - 1.0)) * 255.0).round() as u8;
            }
        }
        read[k] = Some(Arc::new(image));
    }
    if read.iter().all(Option::is_none) {
        return Ok(None);
    }
    let [mr, occlusion, emissive] = read;
    let pbr = m.pbr_metallic_roughness();
    Ok(Some(MaterialMaps {
        base: [1.0; 3],
        metal_roughness: mr.unwrap_or_else(|| Texture::white(false)),
        metallic: pbr.metallic_factor().clamp(0.0, 1.0),
        roughness: pbr.roughness_factor().clamp(0.0, 1.0),
        occlusion: occlusion.unwrap_or_else(|| Texture::white(false)),
        emissive: emissive.unwrap_or_else(|| Texture::white(true)),
        material: material_name(src, m),
    }))
}

/// `m` as messages name it: the file, its index and its name.
fn material_name(src: &Source, m: &gltf::Material) -> String {
    let name = m.name().map_or(String::new(), |name| format!(" {name:?}"));
    format!("{} materials[{}]{name}", src.path.display(), m.index().unwrap_or(0))
}

/// Texture `t` (at JSON path `at`) decoded, marked sRGB or linear, with its sampler.
fn texture_of(src: &Source, t: &gltf::Texture, srgb: bool, at: &str) -> Result<Texture> {
    let mut image = texture(src, image_of(src, t)?, at)?;
    image.srgb = srgb;
    image.sampling = sampling(&t.sampler());
    Ok(image)
}

/// Whether `m` is MASK with no texture and a factor alpha below its cutoff: nothing drawn.
pub(super) fn masked_away(m: &gltf::Material) -> bool {
    let textured = m.pbr_metallic_roughness().base_color_texture().is_some();
    m.alpha_mode() == gltf::material::AlphaMode::Mask
        && !textured
        && m.pbr_metallic_roughness().base_color_factor()[3] < m.alpha_cutoff().unwrap_or(0.5)
}

/// A texture's coordinate set and its `KHR_texture_transform` as the rows of a 2×3 matrix.
type TexSet = (u32, Option<[[f32; 3]; 2]>);

/// Every texture `m` names, as (JSON path under the material, the texture and its coordinate
/// set), in the order the mesh's one set is chosen by: base colour, normal, metallic-roughness,
/// occlusion, emissive.
fn textures<'a>(m: &gltf::Material<'a>) -> [(&'static str, Option<(gltf::Texture<'a>, TexSet)>); 5] {
    let pbr = m.pbr_metallic_roughness();
    let info = |i: gltf::texture::Info<'a>| {
        let set = match i.texture_transform() {
            Some(t) => (
                t.tex_coord().unwrap_or(i.tex_coord()),
                Some(transform_matrix(t.offset(), t.rotation(), t.scale())),
            ),
            None => (i.tex_coord(), None),
        };
        (i.texture(), set)
    };
    let transform = "KHR_texture_transform";
    [
        (
            "pbrMetallicRoughness.baseColorTexture",
            pbr.base_color_texture().map(info),
        ),
        (
            "normalTexture",
            (m.normal_texture()).map(|n| {
                (
                    n.texture(),
                    json_texcoord_set(n.tex_coord(), n.extension_value(transform)),
                )
            }),
        ),
        (
            "pbrMetallicRoughness.metallicRoughnessTexture",
            pbr.metallic_roughness_texture().map(info),
        ),
        (
            "occlusionTexture",
            (m.occlusion_texture()).map(|o| {
                (
                    o.texture(),
                    json_texcoord_set(o.tex_coord(), o.extension_value(transform)),
                )
            }),
        ),
        ("emissiveTexture", m.emissive_texture().map(info)),
    ]
}

/// The mesh's one set of texture coordinates: the first of [`textures`]'s sets (0, untransformed,
/// where `m` names no texture).
pub(super) fn texcoord_set(m: &gltf::Material) -> TexSet {
    textures(m)
        .into_iter()
        .find_map(|(_, t)| t.map(|t| t.1))
        .unwrap_or((0, None))
}

/// A texture's coordinate set and transform from its `texCoord` and its
/// `KHR_texture_transform` as JSON (where the gltf crate does not parse it).
fn json_texcoord_set(tex_coord: u32, ext: Option<&serde_json::Value>) -> TexSet {
    use gltf::json::extensions::texture::TextureTransform;
    match ext.and_then(|v| serde_json::from_value::<TextureTransform>(v.clone()).ok()) {
        Some(t) => (
            t.tex_coord.unwrap_or(tex_coord),
            Some(transform_matrix(t.offset.0, t.rotation.0, t.scale.0)),
        ),
        None => (tex_coord, None),
    }
}

/// `KHR_texture_transform`'s offset · rotation · scale as the rows of a 2×3 matrix.
fn transform_matrix([ox, oy]: [f32; 2], rotation: f32, [sx, sy]: [f32; 2]) -> [[f32; 3]; 2] {
    let (sin, cos) = rotation.sin_cos();
    [[cos * sx, sin * sy, ox], [-sin * sx, cos * sy, oy]]
}

/// `m`'s normal texture as a [`NormalMap`] for `mesh`, or why it is left out (a note, "what
/// at path"): it needs the mesh's texture coordinates and tangents, on the set (and
/// transform) the mesh was read with.
fn normal_map(
    src: &Source,
    m: &gltf::Material,
    mesh: &Mesh,
    at: &str,
) -> Result<Option<std::result::Result<NormalMap, String>>> {
    let (Some(n), [_, (path, Some((texture, set))), ..]) = (m.normal_texture(), textures(m)) else {
        return Ok(None);
    };
    let at = format!("{at}.{path}");
    if mesh.texcoords.is_none() || mesh.tangents.is_none() {
        let line = format!(
            "a normal texture without its TEXCOORD_{} is not applied at {at}",
            n.tex_coord()
        );
        return Ok(Some(Err(line)));
    }
    if set != texcoord_set(m) {
        let line =
            format!("a normal texture on other texture coordinates than the base colour's is not applied at {at}");
        return Ok(Some(Err(line)));
    }
    Ok(Some(Ok(NormalMap {
        texture: Arc::new(texture_of(src, &texture, false, &at)?),
        scale: n.scale(),
        material: material_name(src, m),
    })))
}

/// A glTF sampler as ashade samples: its wrap modes and filters; a mipmapped minification
/// filter (or none given, which glTF leaves to the viewer: mipmapped trilinear here) builds
/// the mip chain.
fn sampling(s: &gltf::texture::Sampler) -> Sampling {
    use gltf::texture::{MagFilter, MinFilter, WrappingMode};
    let wrap = |w| match w {
        WrappingMode::Repeat => Wrap::Repeat,
        WrappingMode::ClampToEdge => Wrap::ClampToEdge,
        WrappingMode::MirroredRepeat => Wrap::MirroredRepeat,
    };
    let (nearest_min, mipmaps) = match s.min_filter() {
        Some(MinFilter::Nearest) => (true, None),
        Some(MinFilter::Linear) => (false, None),
        Some(MinFilter::NearestMipmapNearest) => (true, Some(false)),
        Some(MinFilter::LinearMipmapNearest) => (false, Some(false)),
        Some(MinFilter::NearestMipmapLinear) => (true, Some(true)),
        Some(MinFilter::LinearMipmapLinear) | None => (false, Some(true)),
    };
    Sampling {
        wrap: [wrap(s.wrap_s()), wrap(s.wrap_t())],
        nearest_mag: s.mag_filter() == Some(MagFilter::Nearest),
        nearest_min,
        mipmaps,
    }
}

/// The image texture `t` draws: its `EXT_texture_webp` source where it names one (decoded by
/// the `image` crate's WebP reader), else its own `source` (a `KHR_texture_basisu` texture's
/// fallback among them).
fn image_of(src: &Source, t: &gltf::Texture) -> Result<usize> {
    let at = format!("textures[{}]", t.index());
    let webp = t.extension_value("EXT_texture_webp").and_then(|e| e.get("source"));
    if let Some(v) = webp {
        return match v.as_u64() {
            Some(i) if (i as usize) < src.doc.images().len() => Ok(i as usize),
            _ => Err(located(
                src.path,
                &format!("{at}.extensions.EXT_texture_webp.source"),
                format!("{v} is not an image index"),
            )),
        };
    }
    t.source()
        .map(|i| i.index())
        .ok_or_else(|| located(src.path, &format!("{at}.source"), "no image to draw"))
}

/// Image `index`, decoded, marked sRGB.
fn texture(src: &Source, index: usize, at: &str) -> Result<Texture> {
    let json = &src.doc.as_json().images[index];
    let at_image = format!("images[{index}]");
    let bytes = match (&json.buffer_view, &json.uri) {
        (Some(v), _) => {
            let view = src
                .doc
                .views()
                .nth(v.value())
                .ok_or_else(|| located(src.path, &at_image, "no such bufferView"))?;
            super::accessor::view_bytes(src, &view, &at_image)?.to_vec()
        }
        (None, Some(uri)) => uri_bytes(src.path, src.policy, uri, &format!("{at_image}.uri"))?,
        (None, None) => return Err(located(src.path, &at_image, "neither a uri nor a bufferView")),
    };
    let mut t = Texture::decode(&bytes, &format!("{} {at}", src.path.display()))
        .map_err(|e| located(src.path, &at_image, e))?;
    t.srgb = true;
    Ok(t)
}

/// Multiplies an sRGB texture's colour by `factor` in linear light, re-encoded to sRGB.
fn scale_srgb(t: &mut Texture, factor: [f32; 3]) {
    let decode = |c: u8| crate::metrics::srgb_decode(c as f64 / 255.0);
    for px in t.rgba.chunks_exact_mut(4) {
        for k in 0..3 {
            let linear = decode(px[k]) * factor[k] as f64;
            px[k] = (crate::metrics::srgb_encode(linear) * 255.0).round().clamp(0.0, 255.0) as u8;
        }
    }
}
