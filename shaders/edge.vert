#version 330 core
// Silhouette edges as a line list. Every edge of the mesh is in the buffer; each vertex carries
// the edge's midpoint and the normals of its two faces, so both ends of a line reach the same
// verdict: a line is kept when (e.n0)(e.n1) <= 0, e running from the midpoint to the eye, and
// otherwise both its vertices are moved outside the clip volume so it is clipped away. A
// boundary edge has n1 = 0, so the product is 0 and it is always drawn.
#extension GL_GOOGLE_include_directive : require
#extension GL_ARB_shading_language_420pack : require // layout(binding = N) in 330
#include "common.glsl"

layout(location = 0) in vec3 aPos;
layout(location = 1) in vec3 aMid;
layout(location = 2) in vec3 aN0;
layout(location = 3) in vec3 aN1;

void main()
{
    vec3 world = (model * vec4(aPos, 1.0)).xyz;
    vec3 mid = (model * vec4(aMid, 1.0)).xyz;
    vec3 e = eyeVec.xyz - eyeVec.w * mid; // toward the eye (common.glsl)
    // The normal matrix may scale the normals but never flips them, so the sign is exact.
    float facing = dot(e, mat3(normalMatrix) * aN0) * dot(e, mat3(normalMatrix) * aN1);
    if (facing > 0.0) {
        gl_Position = vec4(2.0, 2.0, 0.5, 1.0); // x > w: outside, clipped
        return;
    }
    // Pull the line 1% of its depth toward the eye, so it wins the depth test against the
    // faces it borders — which near a contour rise steeply toward the viewer within a pixel —
    // but not against surfaces well in front of it. Along its ray to a perspective eye (the
    // origin), along the view axis of an orthographic one; either keeps its pixel.
    float depth = -dot(world, eyeVec.xyz);
    gl_Position = viewProj * vec4(world * (1.0 - 1e-2 * eyeVec.w) + eyeVec.xyz * (1e-2 * depth), 1.0);
}
