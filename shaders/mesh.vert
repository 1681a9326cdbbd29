#version 330 core
// One vertex shader for every mode, compiled per interpolation (see mesh-varyings.glsl).
// Pixel shading (no macro) passes the normal and point on. VERTEX_COLOR: lit here, per vertex.
// FACE_DATA: on each triangle's provoking vertex aNormal is the face normal (flat shading
// lights once per face; the colour reaches the fragments as a flat varying). FACE_POINT: aFacePoint is the face centroid, where that lighting is evaluated
// when the point matters (a point light, a highlight); without it, Lambert under distant
// lights, the point is not used. TEXCOORDS: the mesh carries texture coordinates.
// VERTEX_ALBEDO: it carries a colour per vertex, which multiplies c_r (see shade()).
// NORMAL_MAP (lit per pixel only): texture coordinates and a tangent per vertex, for the map.
// SKIN: four joints and weights per vertex; the weighted sum of their matrices places it.
// MORPH: four morph targets' displacements per vertex, added by the frame's weights first.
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
#ifdef SKIN
layout(location = 6) in uvec4 aJoints;
layout(location = 7) in vec4 aWeights;
// Per joint: object -> camera-relative world in its current pose (the CPU folds the model
// matrix in). 256 mat4 are 16 KiB, the least maxUniformBufferRange Vulkan allows.
layout(std140, binding = 6) uniform Joints {
    mat4 joints[256];
};
#endif
#ifdef MORPH
layout(location = 8) in vec3 aMorphPos[4];     // each target's position displacement
layout(location = 12) in vec3 aMorphNormal[4]; // and its normal's
layout(std140, binding = 7) uniform Morph {
    vec4 morphWeights; // this frame's weight of each target
};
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

#if defined(SHADOWS) && (defined(FACE_DATA) || defined(VERTEX_COLOR))
// vecColor and LightPart (mesh-varyings.glsl) at point `pos`: shade() with every light
// shadowed, then each light's share as what lighting it alone adds (shade() is affine in
// each visibility).
void splitByLight(vec3 n, vec3 pos, vec3 tint) {
    for (int i = 0; i < MAX_LIGHTS; ++i) {
        lightVis[i] = 0.0;
    }
    vecColor = shade(n, pos, tint);
    for (int i = 0; i < MAX_LIGHTS; ++i) {
        LightPart[i] = vec3(0.0);
    }
    for (int i = 0; i < LIGHT_COUNT; ++i) {
        lightVis[i] = 1.0;
        LightPart[i] = shade(n, pos, tint) - vecColor;
        lightVis[i] = 0.0;
    }
}
#endif

void main()
{
#ifdef SKIN
    // Linear blend skinning: the vertex's own matrix, the weighted sum of its joints'.
    mat4 toWorld = aWeights.x * joints[aJoints.x] + aWeights.y * joints[aJoints.y]
                 + aWeights.z * joints[aJoints.z] + aWeights.w * joints[aJoints.w];
    // Its inverse transpose up to a positive scale (normalised below): the cofactor
    // matrix, whose columns are cross products of the other two, signed by the determinant.
    mat3 l = mat3(toWorld);
    mat3 toNormal = mat3(cross(l[1], l[2]), cross(l[2], l[0]), cross(l[0], l[1]))
                  * (determinant(l) < 0.0 ? -1.0 : 1.0);
#else
#define toWorld model
#define toNormal mat3(normalMatrix)
#endif
#ifdef MORPH
    vec3 objectPos = aPos;
    vec3 normalDelta = vec3(0.0);
    for (int k = 0; k < 4; ++k) {
        objectPos += morphWeights[k] * aMorphPos[k];
        normalDelta += morphWeights[k] * aMorphNormal[k];
    }
#else
#define objectPos aPos
#endif
    vec4 world = toWorld * vec4(objectPos, 1.0);
    vec3 objectNormal = NORMAL_OCT ? octDecode(aNormal.xy) : aNormal;
#ifdef MORPH
    // (Lit per face, aNormal is the face's normal and this its provoking vertex's change.)
    objectNormal += normalDelta;
#endif
    // Normals by the inverse-transpose (non-uniform scale); the CPU refused singular ones.
    vec3 n = safeNormalize(toNormal * objectNormal, vec3(0.0, 0.0, 1.0));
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
#ifdef MORPH
    vec3 faceCentre = (toWorld * vec4(aFacePoint + objectPos - aPos, 1.0)).xyz;
#else
    vec3 faceCentre = (toWorld * vec4(aFacePoint, 1.0)).xyz;
#endif
#else
    vec3 faceCentre = world.xyz; // any point: Lambert under distant lights ignores it
#endif
#ifdef SHADOWS
    splitByLight(n, faceCentre, tint);
#else
    vecColor = shade(n, faceCentre, tint);
#endif
#ifndef TEXCOORDS
    vecColor += emissive.rgb;
    // One colour for the whole face: the documented clamp (see mesh.frag) once per face here
    // rather than once per fragment there. (Not where a texture multiplies it: clamp(c)·t is
    // not clamp(c·t); nor for Gouraud, whose colour is interpolated between clamps.)
#ifndef SHADOWS
    vecColor = RAW_OUTPUT ? vecColor : clamp(vecColor, 0.0, 1.0);
#endif
#endif
#elif defined(VERTEX_COLOR)
#ifdef SHADOWS
    splitByLight(n, world.xyz, tint);
#else
    vecColor = shade(n, world.xyz, tint);
#endif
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
    float mirrored = determinant(mat3(toWorld)) < 0.0 ? -1.0 : 1.0;
    Tangent = vec4(mat3(toWorld) * aTangent.xyz, aTangent.w * mirrored);
#endif
#endif
#if defined(OUTPUT_PASSES) && (defined(FACE_DATA) || defined(VERTEX_COLOR))
    PassNormal = n;
#endif
#if defined(SHADOWS) && (defined(FACE_DATA) || defined(VERTEX_COLOR))
    ShadowPos = world.xyz;
#endif
    gl_Position = viewProj * world;
}
