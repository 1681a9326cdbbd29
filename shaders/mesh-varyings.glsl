// The varyings of mesh.vert -> mesh.frag, declared once so both stages number them alike.
#ifdef VERTEX_STAGE
#define VARYING out
#else
#define VARYING in
#endif
#ifdef FACE_DATA
// Lit once per face: the provoking vertex (a triangle's first) carries its face's values, and
// the fragment takes its colour unchanged (the mesh stays indexed; see render/pack.rs).
flat VARYING vec3 vecColor;
#else
VARYING vec3 vecColor; // colour lit per vertex (or per face, without FACE_DATA)
#endif
#ifndef FACE_DATA
// Face shading needs neither: its fragments take the provoking vertex's colour.
VARYING vec3 Normal;   // interpolated normal (pixel lighting)
VARYING vec3 FragPos;  // camera-relative world position
#endif
#ifdef TEXCOORDS
VARYING vec2 TexCoord;
#endif
