// The varyings of mesh.vert -> mesh.frag, declared once so both stages number them alike.
// Texture coordinates reach the fragments for a texture, a normal map, or both.
#if defined(TEXCOORDS) || defined(NORMAL_MAP)
#define UV_COORDS
#endif
#ifdef VERTEX_STAGE
#define VARYING out
#elif defined(PER_SAMPLE)
// Shaded per sample (Scene::sample_shading): each invocation reads its inputs at its own
// sample's position, not the pixel's centre (where the driver may otherwise leave them).
#define VARYING sample in
#else
#define VARYING in
#endif
// Each interpolation passes only what its fragments read (build.rs compiles one variant each):
#if defined(FACE_DATA)
// lit once per face: the provoking vertex (a triangle's first) carries its face's values, and
// the fragment takes its colour unchanged (the mesh stays indexed; see render/pack.rs);
flat VARYING vec3 vecColor;
#elif defined(VERTEX_COLOR)
// lit per vertex, the colour interpolated (Gouraud);
VARYING vec3 vecColor;
#else
// lit per pixel, from the interpolated normal at the interpolated point.
VARYING vec3 Normal;   // interpolated normal
VARYING vec3 FragPos;  // camera-relative world position
#ifdef VERTEX_ALBEDO
VARYING vec3 Albedo;   // the vertex colour, interpolated (shade()'s tint)
#endif
#ifdef NORMAL_MAP
VARYING vec4 Tangent;  // xyz: the tangent, camera-relative world; w: the bitangent's sign
#endif
#endif
#ifdef UV_COORDS
VARYING vec2 TexCoord;
#endif
#if defined(OUTPUT_PASSES) && defined(FACE_DATA)
// The normal pass of a mode lit per face or per vertex: the normal it was lit with.
flat VARYING vec3 PassNormal;
#elif defined(OUTPUT_PASSES) && defined(VERTEX_COLOR)
VARYING vec3 PassNormal;
#endif
#if defined(SHADOWS) && (defined(FACE_DATA) || defined(VERTEX_COLOR))
// Lit per face or per vertex under shadow maps: vecColor holds what no shadow takes (ambient,
// emission), LightPart each light's direct share, which the fragment multiplies by that
// light's visibility at its own point, ShadowPos (camera-relative).
#ifdef FACE_DATA
flat VARYING vec3 LightPart[MAX_LIGHTS];
#else
VARYING vec3 LightPart[MAX_LIGHTS];
#endif
VARYING vec3 ShadowPos;
#endif
