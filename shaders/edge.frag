#version 330 core
#extension GL_GOOGLE_include_directive : require
#extension GL_ARB_shading_language_420pack : require // layout(binding = N) in 330
#include "common.glsl"

out vec4 color;

void main()
{
    color = vec4(clamp(edgeColor.rgb, 0.0, 1.0), 1.0);
}
