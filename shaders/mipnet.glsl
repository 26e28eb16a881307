// Shared by the MIPNet kernels (sdk/src/mipnet/gpu.rs; CPU twin
// sdk/src/mipnet/cpu.rs). A level is computed in chunks of texels; network
// activations live in scratch buffers laid out feature-major,
// x[feature * stride + texel of the chunk], so neighbouring invocations
// touch neighbouring words.
#include "texel.glsl"
#include "tensor.glsl"
#include "ids.glsl"

const float DISK = 0.999;
const uint CHANNELS = 6u;

// (nx, ny) onto the disk of radius DISK, and nz = sqrt(max(1 - |d|^2, 1e-3)).
vec3 disk_normal(vec2 n) {
    float r = sqrt(dot(n, n) + 1e-12);
    vec2 d = n * (DISK / max(r, DISK));
    return vec3(d, sqrt(max(1.0 - dot(d, d), 1e-3)));
}

// The spec's projection, in its order: the tensor onto its valid set, then the normal onto the disk.
void project(inout vec2 n, inout vec3 t) {
    t = project_tensor(t);
    n = disk_normal(n).xy;
}

// Texel index of child d (0..3, row-major) of p in a level of size (w, h), clamped.
uint child(uvec2 p, uint d, uint w, uint h) {
    uint cx = min(2u * p.x + (d & 1u), w - 1u);
    uint cy = min(2u * p.y + (d >> 1u), h - 1u);
    return cy * w + cx;
}

// Coordinate x + d (d in -1..1) of a level `side` texels long, `level`
// levels below level 0, kept in x's aligned NEIGHBOUR_TILE tile of level 0
// and in the level (CPU twin: neighbour_coord in sdk/src/mipnet/mod.rs).
const uint NEIGHBOUR_TILE = 32u;
uint neighbour_coord(uint x, int d, uint side, uint level) {
    uint tile = max(NEIGHBOUR_TILE >> min(level, 31u), 1u);
    uint first = x / tile * tile;
    uint last = min(first + tile, side) - 1u;
    return uint(clamp(int(x) + d, int(first), int(last)));
}

uvec2 coords(uint i, uint w) {
    return uvec2(i % w, i / w);
}
