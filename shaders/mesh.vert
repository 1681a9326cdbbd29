#version 330 core
// One vertex shader for every mode. FACE_DATA: the mesh is de-indexed, aNormal is the face
// normal and aFacePoint the face faceCentre (flat shading evaluates lighting there, once per
// face). TEXCOORDS: the mesh carries texture coordinates.
#extension GL_GOOGLE_include_directive : require
#extension GL_ARB_shading_language_420pack : require // layout(binding = N) in 330
#define VERTEX_STAGE
#include "common.glsl"
#include "mesh-varyings.glsl"

layout(location = 0) in vec3 aPos;
layout(location = 1) in vec3 aNormal;
#ifdef FACE_DATA
layout(location = 2) in vec3 aFacePoint;
#endif
#ifdef TEXCOORDS
layout(location = 3) in vec2 aTexCoord;
#endif

void main()
{
    vec4 world = model * vec4(aPos, 1.0);
    // Normals by the inverse-transpose (non-uniform scale); the CPU refused singular ones.
    vec3 n = safeNormalize(mat3(normalMatrix) * aNormal, vec3(0.0, 0.0, 1.0));
    FragPos = world.xyz;
    Normal = n;
#ifdef TEXCOORDS
    TexCoord = aTexCoord;
#endif
    vecColor = vec3(0.0);
    if (INTERP == INTERP_FACE) {
#ifdef FACE_DATA
        vec3 faceCentre = (model * vec4(aFacePoint, 1.0)).xyz;
#else
        vec3 faceCentre = world.xyz;
#endif
        vecColor = shade(n, faceCentre);
    } else if (INTERP == INTERP_VERTEX) {
        vecColor = shade(n, world.xyz);
    }
    gl_Position = viewProj * world;
}
