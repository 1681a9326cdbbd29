// Shared by every shader: the per-draw uniform block, the specialization constants and the
// lighting equations of the lecture. The mesh shaders' varyings are in mesh-varyings.glsl.
//
// Variants: what changes the *interface* of a stage (which vertex attributes and varyings
// exist, whether a sampler is bound) is chosen by build.rs with a macro: where lighting is
// evaluated (FACE_DATA per face, VERTEX_COLOR per vertex, neither per pixel), FACE_POINT,
// TEXCOORDS, VERTEX_ALBEDO (a colour per vertex multiplying c_r, glTF's COLOR_0), NORMAL_MAP
// (a tangent per vertex and a normal map, lit per pixel), MATERIAL_MAPS (glTF's
// metallic-roughness, occlusion and emissive textures, lit per pixel; fragment stage only). An attribute or descriptor in the SPIR-V must be provided by the pipeline, and a
// varying the fragments never read still costs the rasteriser its setup per triangle. What
// changes only the *computation* (which model, how many lights) is a specialization constant,
// so one SPIR-V serves many modes and each mode gets its own VkPipeline. A mode is never a
// uniform: lavapipe recompiles a shader per distinct value of a uniform that controls a branch.

// Which lighting model.
const int MODEL_LAMBERT = 0;     // c = c_r (c_a + c_l max(0, n.l))
const int MODEL_PHONG = 1;       // + c_l max(0, e.r)^p,  r = -l + 2 (l.n) n
const int MODEL_BLINN_PHONG = 2; // + c_l (h.n)^p,        h = (e + l) / |e + l|
const int MODEL_GOOCH = 3;       // cool-to-warm blend by t = (1 + n.l) / 2, + highlight
const int MODEL_LECTURE = 4;     // the lecture's example fragment shader (slides 19-20)
const int MODEL_UNLIT = 5;       // c = c_r: the colour alone (KHR_materials_unlit)

// (constant_id 0 chose the interpolation before it became a variant; it is not reused.)
layout(constant_id = 1) const int MODEL = MODEL_LAMBERT;
// A float attachment receives c unclamped, so tests can see any NaN or Inf the shading makes.
layout(constant_id = 2) const bool RAW_OUTPUT = false;
// How many of the MAX_LIGHTS entries are lights: part of the pipeline, never a uniform.
layout(constant_id = 3) const int LIGHT_COUNT = 1;
// Normals arrive octahedral-encoded in two 16-bit SNORM components (the attribute's third
// component then reads 0) instead of three floats: a vertex format, part of the pipeline.
layout(constant_id = 4) const bool NORMAL_OCT = false;
// Textured fragments whose alpha is below albedo.w are discarded (glTF's alphaMode MASK).
layout(constant_id = 5) const bool ALPHA_MASK = false;
// Some light is a point or a spot light: c_l is attenuated by distance and cone. Off, every
// light is distant and its c_l reaches every point unchanged (the lecture's lights).
layout(constant_id = 6) const bool ATTENUATED = true;
// The eye is a perspective one at the origin: toward it is -pos (eyeVec is (0, 0, 0, 1)).
// Off, eyeVec says (an orthographic view's direction); the silhouette edges never set it.
layout(constant_id = 7) const bool PERSPECTIVE_EYE = false;
// glTF's alphaMode BLEND: the colour leaves premultiplied by its alpha, albedo.w (times the
// texture's alpha where textured), for a pipeline that blends it over what lies behind.
layout(constant_id = 8) const bool BLEND = false;
#define MAX_LIGHTS 8

// Everything one draw needs. Positions are camera-relative world coordinates: the eye sits at
// the origin (viewPos = 0), which keeps f32 precise when the scene is far from the origin.
layout(std140, binding = 0) uniform Draw {
    mat4 model;        // object -> camera-relative world
    mat4 viewProj;     // camera-relative world -> clip (reversed-Z)
    mat4 normalMatrix; // inverse-transpose of model's upper 3x3 (in a mat4 for std140)
    vec4 lightVec[MAX_LIGHTS];   // w = 0: xyz is the unit direction toward a distant light
                                 // w = 1: xyz is the light position (camera-relative)
    vec4 lightColor[MAX_LIGHTS]; // rgb: c_l of each light; w < 0: no falloff, else c_l / d^2
                                 // windowed by 1 - d^4 w (w = 1 / range^4, 0: no range)
    vec4 lightCone[MAX_LIGHTS];  // a spot's cone: clamp(dot(xyz, -l) + w, 0, 1)^2; (0, 1): none
    vec4 ambient;      // rgb: c_a; w: glTF's roughnessFactor (with MATERIAL_MAPS)
    vec4 albedo;       // rgb: c_r; w: the alpha cutoff with ALPHA_MASK, the alpha with BLEND
    vec4 specular;     // rgb: specular colour (multiplies c_l), w: Phong exponent p
    vec4 gooch;        // b, y, alpha, beta
    vec4 edgeColor;    // silhouette colour (rgb)
    vec4 eyeVec;       // toward the eye is xyz - w pos: (0, 0, 0, 1) for a perspective eye at
                       // the origin, (back, 0) for an orthographic view
    vec4 metalTint;    // rgb: the share of specular.rgb the vertex colour scales (a glTF metal);
                       // w: glTF's metallicFactor (with MATERIAL_MAPS)
    vec4 emissive;     // rgb: light the surface gives off, added before the clamp;
                       // w: the normal map's scale (with NORMAL_MAP)
    uvec4 objectIds;   // x: the object's index in the scene (the id pass)
};

#ifdef SHADOWS
// Shadow maps (render/shadow.rs): each light's visibility at the point being lit, 0 to 1.
// shade() takes a light's direct terms times it and leaves its ambient share whole.
float lightVis[MAX_LIGHTS];
#define DIRECT(c) ((c) * lightVis[i])
// n.l as the Gooch blend sees it: a shadow moves a lit point's t to the terminator's.
#define LIT_NL(x) ((x) > 0.0 ? (x) * lightVis[i] : (x))
#else
#define DIRECT(c) (c)
#define LIT_NL(x) (x)
#endif
#if defined(SHADOWS) && !defined(VERTEX_STAGE)
// PCF taps along a side of the shadow filter.
layout(constant_id = 9) const int SHADOW_TAPS = 3;
#define MAX_SHADOW_VIEWS 48
// Every casting light's views, tiles of one depth atlas (standard Z, cleared to 1).
layout(set = 1, binding = 0) uniform sampler2DShadow ShadowAtlas;
layout(std140, set = 1, binding = 1) uniform ShadowViews {
    mat4 shadowMatrix[MAX_SHADOW_VIEWS]; // camera-relative world -> the view's clip space
    vec4 shadowTile[MAX_SHADOW_VIEWS];   // the view's tile in the atlas: xy origin, zw size
    ivec4 shadowViews[MAX_LIGHTS];       // x: the light's first view; y: its views (0, 1, 6)
    vec4 shadowTexel;                    // xy: one atlas texel, in texture coordinates;
                                         // z: the receiver's slope bias, in its slopes (1)
};

// How much of light i reaches camera-relative point `pos`, whose screen derivatives are `dx`
// and `dy`: SHADOW_TAPS^2 depth comparisons one texel apart, each the hardware's 2x2 filtered
// one, kept within the view's tile. Each tap compares the depth of the receiver's own plane
// at the tap (its depth gradient per texel, g, from the derivatives), less |g.x| + |g.y|,
// which covers the 2x2 filter's texels one away (docs/shadows.md): a plane never shadows
// itself. A point outside every view (no caster there) or nearer the light than its near
// plane is lit, as is a surface edge-on to the light. A point light's view is the cube face its direction falls in (+x, -x, +y, -y,
// +z, -z, as scene/shadows.rs orders them).
float visibility(int i, vec3 pos, vec3 dx, vec3 dy) {
    int view = shadowViews[i].x;
    int views = shadowViews[i].y;
    if (views == 0) {
        return 1.0;
    }
    if (views == 6) {
        vec3 d = pos - lightVec[i].xyz;
        vec3 a = abs(d);
        view += a.x >= a.y && a.x >= a.z ? (d.x >= 0.0 ? 0 : 1) : a.y >= a.z ? (d.y >= 0.0 ? 2 : 3) : (d.z >= 0.0 ? 4 : 5);
    }
    mat4 m = shadowMatrix[view];
    vec4 clip = m * vec4(pos, 1.0);
    if (clip.w <= 0.0) {
        return 1.0;
    }
    vec3 ndc = clip.xyz / clip.w;
    // Beyond a view's far plane a receiver still compares (its depth clamped to the far
    // plane's, below): a blended floor below every caster is shadowed by them.
    if (abs(ndc.x) > 1.0 || abs(ndc.y) > 1.0 || ndc.z < 0.0) {
        return 1.0;
    }
    // The receiver's plane in the map: texels and depth per pixel along x and y.
    vec4 tile = shadowTile[view];
    vec2 texels = 0.5 * tile.zw / shadowTexel.xy;
    vec4 cx = m * vec4(dx, 0.0);
    vec4 cy = m * vec4(dy, 0.0);
    vec3 nx = (cx.xyz - ndc * cx.w) / clip.w;
    vec3 ny = (cy.xyz - ndc * cy.w) / clip.w;
    vec2 ux = nx.xy * texels;
    vec2 uy = ny.xy * texels;
    float det = ux.x * uy.y - ux.y * uy.x;
    if (abs(det) < 1e-12) {
        return 1.0;
    }
    vec2 g = vec2(nx.z * uy.y - ux.y * ny.z, ux.x * ny.z - nx.z * uy.x) / det;
    // And the f32 rounding of the point's own depth: 8 ulps of the terms of its dot products
    // (large where the view's depth range is small beside the point's distance from the eye).
    vec4 ap = vec4(abs(pos), 1.0);
    vec4 zRow = vec4(m[0].z, m[1].z, m[2].z, m[3].z);
    vec4 wRow = vec4(m[0].w, m[1].w, m[2].w, m[3].w);
    float rounding = 4.8e-7 * (dot(abs(zRow), ap) + abs(ndc.z) * dot(abs(wRow), ap)) / clip.w;
    float below = (abs(g.x) + abs(g.y) + rounding) * shadowTexel.z;
    vec2 uv = tile.xy + (ndc.xy * 0.5 + 0.5) * tile.zw;
    vec2 lo = tile.xy + 0.5 * shadowTexel.xy;
    vec2 hi = tile.xy + tile.zw - 0.5 * shadowTexel.xy;
    float sum = 0.0;
    int r = SHADOW_TAPS / 2;
    for (int y = -r; y <= r; ++y) {
        for (int x = -r; x <= r; ++x) {
            vec2 at = clamp(uv + vec2(x, y) * shadowTexel.xy, lo, hi);
            // At most the far plane, which a texel no caster covers holds.
            float depth = min(ndc.z + dot(g, vec2(x, y)) * shadowTexel.z - below, 1.0);
            sum += textureLod(ShadowAtlas, vec3(at, depth), 0.0);
        }
    }
    return sum / float(SHADOW_TAPS * SHADOW_TAPS);
}
#endif

// normalize() of a zero vector is undefined (x * inversesqrt(0)); fall back to `fallback`.
vec3 safeNormalize(vec3 v, vec3 fallback) {
    float len2 = dot(v, v);
    return len2 > 1e-30 ? v * inversesqrt(len2) : fallback;
}

// max(x, 0)^p without ever evaluating pow(0, p <= 0) or pow of a negative number.
float specPow(float x, float p) {
    return x > 0.0 ? pow(x, p) : 0.0;
}

// Toward the eye from camera-relative `pos`, unit; `fallback` where that has no direction.
vec3 toEye(vec3 pos, vec3 fallback) {
    return safeNormalize(PERSPECTIVE_EYE ? -pos : eyeVec.xyz - eyeVec.w * pos, fallback);
}

// What c_l of light i is multiplied by at the end of `toLight` (unnormalised, from the
// surface): the spot cone times the distance falloff; exactly 1 for the lecture's lights.
float attenuation(int i, vec3 toLight, vec3 l) {
    float cone = clamp(dot(lightCone[i].xyz, -l) + lightCone[i].w, 0.0, 1.0);
    float w = lightColor[i].w;
    float d2 = max(dot(toLight, toLight), 1e-8);
    float window = w > 0.0 ? clamp(1.0 - d2 * d2 * w, 0.0, 1.0) : 1.0;
    float falloff = w < 0.0 ? 1.0 : window / d2;
    return cone * cone * falloff;
}

// The colour at camera-relative point `pos` with unit normal `n`, before any texture, summed
// over the lights, with c_r = albedo.rgb times `tint`, the vertex colour (1 where the mesh has
// none), and a glTF metal's highlight colour scaled by it too (metalTint): c = c_r (c_a + sum c_l max(0, n.l)) + sum c_l spec. Gooch blends cool to
// warm by the first light and adds every light's highlight; the lecture's shader adds its
// ambient 0.1 c_l per light, as its one light does.
#ifdef MATERIAL_MAPS
// With MATERIAL_MAPS, c_r, the highlight colour, p and the ambient term's factor are the
// pixel's, which mesh.frag's maps set here before shade() (in place of the uniforms).
vec3 mapCr;
vec3 mapCs;
float mapP;
float mapAo;
#endif
vec3 shade(vec3 n, vec3 pos, vec3 tint) {
#ifdef MATERIAL_MAPS
    vec3 cr = mapCr;
    vec3 cs = mapCs;
#else
    vec3 cr = albedo.rgb * tint;
#ifdef VERTEX_ALBEDO
    vec3 cs = specular.rgb + metalTint.rgb * (tint - 1.0);
#else
    vec3 cs = specular.rgb;
#endif
#endif
    if (MODEL == MODEL_UNLIT) {
        return cr;
    }
    // Toward the eye; a point at the eye itself has no direction, and then takes the
    // normal's (normalize(0) is undefined).
    vec3 e = toEye(pos, n);
#ifdef MATERIAL_MAPS
    float p = mapP;
#else
    float p = specular.w;
#endif
    vec3 diffuse = vec3(0.0);
    vec3 highlight = vec3(0.0);
    vec3 lecture = vec3(0.0);
    float goochT = 0.5;
    for (int i = 0; i < LIGHT_COUNT; ++i) {
        // Toward the light; a point light at the surface point itself falls back likewise.
        vec3 toLight = lightVec[i].xyz - lightVec[i].w * pos;
        vec3 l = safeNormalize(toLight, n);
        vec3 cl = ATTENUATED ? lightColor[i].rgb * attenuation(i, toLight, l) : lightColor[i].rgb;
        float nl = dot(n, l);
        if (i == 0) {
            goochT = (1.0 + LIT_NL(nl)) * 0.5;
        }
        diffuse += DIRECT(cl) * max(nl, 0.0);
        // No highlight on the side facing away from the light (r and h mean nothing there).
        if (nl > 0.0) {
            vec3 r = -l + 2.0 * nl * n;
            if (MODEL == MODEL_BLINN_PHONG) {
                // e = -l (eye opposite the light) leaves h undefined: fall back to n.
                vec3 h = safeNormalize(e + l, n);
                highlight += DIRECT(cl) * specPow(dot(h, n), p);
            } else if (MODEL == MODEL_LECTURE) {
                lecture += 0.5 * specPow(dot(e, reflect(-l, n)), 32.0) * DIRECT(cl);
            } else {
                highlight += DIRECT(cl) * specPow(dot(e, r), p);
            }
        }
        if (MODEL == MODEL_LECTURE) {
            lecture += 0.1 * cl + max(nl, 0.0) * DIRECT(cl);
        }
    }
    if (MODEL == MODEL_LECTURE) {
        // No c_r here: the vertex colour multiplies the colour as the texture does.
        return lecture * tint;
    }
    if (MODEL == MODEL_GOOCH) {
        vec3 cool = vec3(0.0, 0.0, gooch.x) + gooch.z * cr;
        vec3 warm = vec3(gooch.y, gooch.y, 0.0) + gooch.w * cr;
        return mix(cool, warm, goochT) + cs * highlight;
    }
#ifdef MATERIAL_MAPS
    vec3 c = cr * (ambient.rgb * mapAo + diffuse);
#else
    vec3 c = cr * (ambient.rgb + diffuse);
#endif
    if (MODEL == MODEL_PHONG || MODEL == MODEL_BLINN_PHONG) {
        c += cs * highlight;
    }
    return c;
}
