#version 330 core
// The shadow pass: each caster's depth in one light view (render/shadow.rs), nothing else;
// its pipeline has no fragment stage.
layout(location = 0) in vec3 aPos;
// Object -> the light view's clip space, folded on the CPU in f64.
layout(push_constant) uniform Caster {
    mat4 toLightClip;
};

void main()
{
    gl_Position = toLightClip * vec4(aPos, 1.0);
}
