#version 330 core
// One vertex shader for every mode, compiled per interpolation (see mesh-varyings.glsl).
// Pixel shading (no macro) passes the normal and point on. VERTEX_COLOR: lit here, per vertex.
// FACE_DATA: on each triangle's provoking vertex aNormal is the face normal (flat shading
// lights once per face; the colour reaches the fragments as a flat varying). FACE_POINT: aFacePoint is the face centroid, where that lighting is evaluated
// when the point matters (a point light, a highlight); without it, Lambert under distant
// lights, the point is not used. TEXCOORDS: the mesh carries texture coordinates.
// VERTEX_ALBEDO: it carries a colour per vertex, which multiplies c_r (see shade()).
// NORMAL_MAP (lit per pixel only): texture coordinates and a tangent per vertex, for the map.
#extension GL_GOOGLE_include_directive : require
#extension GL_ARB_shading_language_420pack : require // layout(binding = N) in 330
#define VERTEX_STAGE
#include "common.glsl"
#include "mesh-varyings.glsl"

layout(location = 0) in vec3 aPos;
layout(location = 1) in vec3 aNormal;
#ifdef FACE_POINT
layout(location = 2) in vec3 aFacePoint;
#endif
#ifdef UV_COORDS
layout(location = 3) in vec2 aTexCoord;
#endif
#ifdef VERTEX_ALBEDO
// The vertex's colour; on a face's provoking vertex, the face's (the mean of its corners').
layout(location = 4) in vec3 aAlbedo;
#endif
#ifdef NORMAL_MAP
layout(location = 5) in vec4 aTangent;
#endif

// The unit vector an octahedral code e in [-1, 1]^2 stands for: the octahedron |x|+|y|+|z| = 1
// unfolded onto the square, its lower half folded over the corners (render/pack.rs encodes).
vec3 octDecode(vec2 e) {
    vec3 v = vec3(e, 1.0 - abs(e.x) - abs(e.y));
    if (v.z < 0.0) {
        v.xy = (1.0 - abs(v.yx)) * vec2(v.x >= 0.0 ? 1.0 : -1.0, v.y >= 0.0 ? 1.0 : -1.0);
    }
    return v; // normalised below, with the transform
}

void main()
{
    vec4 world = model * vec4(aPos, 1.0);
    vec3 objectNormal = NORMAL_OCT ? octDecode(aNormal.xy) : aNormal;
    // Normals by the inverse-transpose (non-uniform scale); the CPU refused singular ones.
    vec3 n = safeNormalize(mat3(normalMatrix) * objectNormal, vec3(0.0, 0.0, 1.0));
#ifdef UV_COORDS
    TexCoord = aTexCoord;
#endif
#ifdef VERTEX_ALBEDO
    vec3 tint = aAlbedo;
#else
    vec3 tint = vec3(1.0);
#endif
#if defined(FACE_DATA)
#ifdef FACE_POINT
    vec3 faceCentre = (model * vec4(aFacePoint, 1.0)).xyz;
#else
    vec3 faceCentre = world.xyz; // any point: Lambert under distant lights ignores it
#endif
    vecColor = shade(n, faceCentre, tint);
#ifndef TEXCOORDS
    vecColor += emissive.rgb;
    // One colour for the whole face: the documented clamp (see mesh.frag) once per face here
    // rather than once per fragment there. (Not where a texture multiplies it: clamp(c)·t is
    // not clamp(c·t); nor for Gouraud, whose colour is interpolated between clamps.)
    vecColor = RAW_OUTPUT ? vecColor : clamp(vecColor, 0.0, 1.0);
#endif
#elif defined(VERTEX_COLOR)
    vecColor = shade(n, world.xyz, tint);
#else
    FragPos = world.xyz;
    Normal = n;
#ifdef VERTEX_ALBEDO
    Albedo = aAlbedo;
#endif
#ifdef NORMAL_MAP
    // A tangent lies in the surface: the model matrix carries it (normals take its inverse
    // transpose). The fragments make it perpendicular to the normal again. A mirroring
    // transform turns n x T against the carried bitangent: w takes the determinant's sign.
    float mirrored = determinant(mat3(model)) < 0.0 ? -1.0 : 1.0;
    Tangent = vec4(mat3(model) * aTangent.xyz, aTangent.w * mirrored);
#endif
#endif
#if defined(OUTPUT_PASSES) && (defined(FACE_DATA) || defined(VERTEX_COLOR))
    PassNormal = n;
#endif
    gl_Position = viewProj * world;
}
