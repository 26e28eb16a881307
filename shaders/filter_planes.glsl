// Bindings and push constants of the per-texel filter kernels: the three
// planes of a band of texels, rewritten in place.
#include "tensor.glsl"

layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;

layout(std430, set = 0, binding = 0) buffer Surface { vec4 surface[]; };
layout(std430, set = 0, binding = 1) buffer Normal { vec4 normal[]; };
layout(std430, set = 0, binding = 2) buffer Tensor { vec4 tensor[]; };

layout(push_constant) uniform Push {
    uint filter_id;  // 0 box, 1 toksvig, 2 lean, 3 sggx-linear
    uint variant;    // toksvig: 0 Filament, 1 Godot, 2 EA
    uint count;      // texels in this band
    uint base;       // element offset of the band's first texel in the bound ranges
} pc;

const uint FILTER_TOKSVIG = 1u;
const uint FILTER_LEAN = 2u;
const uint FILTER_SGGX = 3u;
