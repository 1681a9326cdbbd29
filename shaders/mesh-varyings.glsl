// The varyings of mesh.vert -> mesh.frag, declared once so both stages number them alike.
#ifdef VERTEX_STAGE
#define VARYING out
#else
#define VARYING in
#endif
VARYING vec3 vecColor; // colour lit per face or per vertex
VARYING vec3 Normal;   // interpolated normal (pixel lighting)
VARYING vec3 FragPos;  // camera-relative world position
#ifdef TEXCOORDS
VARYING vec2 TexCoord;
#endif
