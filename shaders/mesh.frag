#version 330 core
// One fragment shader for every mode, compiled per interpolation (see mesh-varyings.glsl):
// per-face and per-vertex modes pass their colour through; per-pixel modes renormalise the
// interpolated normal and light here.
#extension GL_GOOGLE_include_directive : require
#extension GL_ARB_shading_language_420pack : require // layout(binding = N) in 330
#include "common.glsl"
#include "mesh-varyings.glsl"

#ifdef TEXCOORDS
layout(binding = 1) uniform sampler2D Texture0;
#endif
#ifdef NORMAL_MAP
// A tangent-space normal map (linear RGB; render/program.rs binds it at 2).
layout(binding = 2) uniform sampler2D NormalMap;

// Unit normal `n` turned by the map's texel `rgb`: m = 2 rgb - 1, its x and y scaled by
// emissive.w (glTF's normalTexture.scale), in the frame of the tangent made perpendicular
// to n (Gram-Schmidt), the bitangent B = w (n x T) and n. A tangent along n (no frame) leaves
// n as it is.
vec3 perturbed(vec3 n, vec4 tangent, vec3 rgb) {
    vec3 t = tangent.xyz - n * dot(n, tangent.xyz);
    float len2 = dot(t, t);
    if (len2 <= 1e-30) {
        return n;
    }
    t *= inversesqrt(len2);
    vec3 b = cross(n, t) * (tangent.w < 0.0 ? -1.0 : 1.0);
    vec3 m = rgb * 2.0 - 1.0;
    m.xy *= emissive.w;
    return safeNormalize(t * m.x + b * m.y + n * m.z, n);
}
#endif

#ifdef MATERIAL_MAPS
// glTF's metallic-roughness (G, B), occlusion (R, its strength applied on load) and emissive
// (sRGB) textures, at bindings 3 to 5 (a white texel where the file has none).
layout(binding = 3) uniform sampler2D MetalRoughness;
layout(binding = 4) uniform sampler2D Occlusion;
layout(binding = 5) uniform sampler2D Emission;

// The lecture's models for a glTF material at this pixel, its base colour `base` (factor,
// texture and vertex colour): metallic = metalTint.w B, roughness = ambient.w G,
// c_r = base (1 - metallic), F0 = mix(0.04, base, metallic), p = 2/a^2 - 2 with a = roughness^2
// (within 1..1e4, as render/program.rs's factors map), c_a times the occlusion.
vec3 shadeMapped(vec3 n, vec3 pos, vec3 base) {
    vec3 mr = texture(MetalRoughness, TexCoord).rgb;
    float metal = clamp(metalTint.w * mr.b, 0.0, 1.0);
    float rough = clamp(ambient.w * mr.g, 0.0, 1.0);
    float a = max(rough * rough, 1e-4);
    mapCr = base * (1.0 - metal);
    mapCs = mix(vec3(0.04), base, metal);
    mapP = clamp(2.0 / (a * a) - 2.0, 1.0, 1e4);
    mapAo = texture(Occlusion, TexCoord).r;
    return shade(n, pos, vec3(1.0));
}
#endif

layout(location = 0) out vec4 color;
#ifdef OUTPUT_PASSES
// The output passes (render/program.rs, Outputs): the shading normal in world space, the
// object's index; a pass not drawn leaves its location unused.
layout(location = 1) out vec4 outNormal;
layout(location = 2) out uint outId;
// A multisampled frame's depth pass: the fragment's depth bits, resolved as an integer (one
// sample's value, not an average of the surface's and the background's).
layout(location = 3) out uint outDepth;
#endif

void main()
{
#if defined(FACE_DATA) || defined(VERTEX_COLOR)
    vec3 c = vecColor;
#ifdef SHADOWS
    vec3 shadowDx = dFdx(ShadowPos);
    vec3 shadowDy = dFdy(ShadowPos);
    for (int i = 0; i < LIGHT_COUNT; ++i) {
        c += visibility(i, ShadowPos, shadowDx, shadowDy) * LightPart[i];
    }
#endif
#else
    // n = a n0 + b n1 + g n2, renormalised; a cancelled sum falls back to the geometric
    // normal turned toward the eye (the side being seen), and where the screen-space
    // derivatives vanish too (a triangle seen edge-on), to the eye. The derivatives are taken
    // here, in uniform control flow; the rest of the fallback only where a normal has
    // cancelled. (cross(dFdx, dFdy) alone faces away: framebuffer y runs down.)
    vec3 geometric = cross(dFdx(FragPos), dFdy(FragPos));
#ifdef SHADOWS
    vec3 fragDx = dFdx(FragPos);
    vec3 fragDy = dFdy(FragPos);
#endif
#ifdef NORMAL_MAP
    vec3 mapped = texture(NormalMap, TexCoord).rgb; // sampled in uniform control flow too
#endif
    float len2 = dot(Normal, Normal);
    vec3 n;
    if (len2 > 1e-30) {
        n = Normal * inversesqrt(len2);
    } else {
        vec3 e = toEye(FragPos, vec3(0.0, 0.0, 1.0));
        n = safeNormalize(dot(geometric, e) < 0.0 ? -geometric : geometric, e);
    }
#ifdef NORMAL_MAP
    n = perturbed(n, Tangent, mapped);
#endif
#ifdef SHADOWS
    for (int i = 0; i < LIGHT_COUNT; ++i) {
        lightVis[i] = visibility(i, FragPos, fragDx, fragDy);
    }
#endif
#if defined(MATERIAL_MAPS)
    vec4 texel = texture(Texture0, TexCoord);
#ifdef VERTEX_ALBEDO
    vec3 c = shadeMapped(n, FragPos, albedo.rgb * texel.rgb * Albedo);
#else
    vec3 c = shadeMapped(n, FragPos, albedo.rgb * texel.rgb);
#endif
#elif defined(VERTEX_ALBEDO)
    vec3 c = shade(n, FragPos, Albedo);
#else
    vec3 c = shade(n, FragPos, vec3(1.0));
#endif
#endif
#if defined(OUTPUT_PASSES) && (defined(FACE_DATA) || defined(VERTEX_COLOR))
    vec3 n = safeNormalize(PassNormal, vec3(0.0, 0.0, 1.0));
#endif
#if defined(TEXCOORDS) && !defined(MATERIAL_MAPS)
    vec4 texel = texture(Texture0, TexCoord);
#endif
#ifdef TEXCOORDS
    if (ALPHA_MASK && texel.a < albedo.w) {
        discard;
    }
#endif
#ifdef MATERIAL_MAPS
    c += emissive.rgb * texture(Emission, TexCoord).rgb;
#else
#ifdef TEXCOORDS
    c *= texel.rgb;
#endif
#if !defined(FACE_DATA) || defined(TEXCOORDS)
    // Added after the texture, as glTF adds it (an untextured face's was added per face).
    c += emissive.rgb;
#endif
#endif
    // The documented clamp: c above 1 (c_a + c_l > 1) saturates; UNORM stores [0, 1]. An
    // untextured face's colour arrives clamped (mesh.vert).
#if defined(FACE_DATA) && !defined(TEXCOORDS) && !defined(SHADOWS)
    vec3 rgb = c;
#else
    vec3 rgb = RAW_OUTPUT ? c : clamp(c, 0.0, 1.0);
#endif
#ifdef TEXCOORDS
    float alpha = BLEND ? albedo.w * texel.a : 1.0;
#else
    float alpha = BLEND ? albedo.w : 1.0;
#endif
    color = vec4(rgb * alpha, alpha);
#ifdef OUTPUT_PASSES
    outNormal = vec4(n, 0.0);
    outId = objectIds.x;
    outDepth = floatBitsToUint(gl_FragCoord.z);
#endif
}
