// Bindings and push constants of the per-texel filter kernels: the three
// planes of a band of texels, rewritten in place.
#include "tensor.glsl"
#include "ids.glsl"
#include "reflectance.glsl"

layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;

layout(std430, set = 0, binding = 0) buffer Surface { vec4 surface[]; };
layout(std430, set = 0, binding = 1) buffer Normal { vec4 normal[]; };
layout(std430, set = 0, binding = 2) buffer Tensor { vec4 tensor[]; };

layout(push_constant) uniform Push {
    uint filter_id;  // FILTER_* of ids.glsl
    uint variant;    // toksvig: TOKSVIG_*, sggx: SGGX_* of ids.glsl
    uint count;      // texels in this band
    uint base;       // element offset of the band's first texel in the bound ranges
} pc;

