// Body of mipnet_inputs.comp (f32 scratch) and mipnet_inputs_f16.comp (16-bit
// scratch); ACT is the scratch element type.
// MIPNet network inputs for a chunk of a level's texels (CPU twin:
// texel_step in sdk/src/mipnet/cpu.rs).
// Stage 0: each base filter's texel of level k, (nx, ny, a, b, c), into
// `base`, and H_A's input into `x`: the 2x2 block of level k-1 (24
// features), the K base texels (6 each), with neighbours the K base texels
// of each of the 8 texels around (3x3 row-major without the centre, kept in
// the texel's aligned 32x32 tile of level 0), zeros up to a_rows.
// Stage 1: H_A's estimate project(gate(bases) + delta) from `delta`, then
// H_B's input into `x`: the 4x4 block of level k-2 (96), the 2x2 block of
// k-1 (24), the estimate (6), the K base texels (6 each), with neighbours
// theirs of the 8 texels around as in stage 0, zeros up to b_rows.
#include "mipnet.glsl"

layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;

layout(std430, set = 0, binding = 0) readonly buffer K2Normal { vec4 k2_normal[]; };
layout(std430, set = 0, binding = 1) readonly buffer K2Tensor { vec4 k2_tensor[]; };
layout(std430, set = 0, binding = 2) readonly buffer K1Normal { vec4 k1_normal[]; };
layout(std430, set = 0, binding = 3) readonly buffer K1Tensor { vec4 k1_tensor[]; };
// Level k of each base filter, one after the other (width x height texels each).
layout(std430, set = 0, binding = 4) readonly buffer BaseNormal { vec4 base_normal[]; };
layout(std430, set = 0, binding = 5) readonly buffer BaseTensor { vec4 base_tensor[]; };
layout(std430, set = 0, binding = 6) buffer Base { float base[]; };   // 5 features per base
layout(std430, set = 0, binding = 7) readonly buffer Delta { ACT delta[]; };  // H_A's output
layout(std430, set = 0, binding = 8) writeonly buffer X { ACT x[]; };

layout(push_constant) uniform Push {
    uint k2_width;
    uint k2_height;
    uint k1_width;
    uint k1_height;
    uint width;
    uint height;
    uint first;   // first texel of the chunk in the level
    uint count;   // texels in the chunk
    uint stride;  // scratch row length
    uint stage;
    uint bases;   // base filters K
    uint a_rows;  // H_A's input rows (24 + 6K rounded up to 4)
    uint b_rows;  // H_B's input rows (126 + 6K rounded up to 4)
    uint level;   // k
    uint neighbours;  // bit 0: H_A takes the base texels around its texel, bit 1: H_B
} pc;

#include "mipnet_residual.glsl"

void put_texel(uint at, uint t, vec4 normal, vec4 tensor) {
    x[at * pc.stride + t] = ACT(normal.x);
    x[(at + 1u) * pc.stride + t] = ACT(normal.y);
    x[(at + 2u) * pc.stride + t] = ACT(tensor.x);
    x[(at + 3u) * pc.stride + t] = ACT(tensor.y);
    x[(at + 4u) * pc.stride + t] = ACT(tensor.z);
    x[(at + 5u) * pc.stride + t] = ACT(HEIGHT_SCALE * (normal.w - 0.5));
}

void put_block2(uint at, uint t, uvec2 p) {
    for (uint d = 0u; d < 4u; ++d) {
        uint i = child(p, d, pc.k1_width, pc.k1_height);
        put_texel(at + d * CHANNELS, t, k1_normal[i], k1_tensor[i]);
    }
}

void put_zeros(uint from, uint to, uint t) {
    for (uint r = from; r < to; ++r) {
        x[r * pc.stride + t] = ACT(0.0);
    }
}

// The K base texels into x from feature `at`, 6 features each.
void put_bases(uint at, uint t, uint index) {
    uint texels = pc.width * pc.height;
    for (uint j = 0u; j < pc.bases; ++j) {
        put_texel(at + j * CHANNELS, t, base_normal[j * texels + index], base_tensor[j * texels + index]);
    }
}

// The K base texels of the 8 texels around p into x from feature `at`.
void put_neighbours(uint at, uint t, uvec2 p) {
    uint texels = pc.width * pc.height;
    for (uint d = 0u; d < 9u; ++d) {
        if (d == 4u) {
            continue;
        }
        uint nx = neighbour_coord(p.x, int(d % 3u) - 1, pc.width, pc.level);
        uint ny = neighbour_coord(p.y, int(d / 3u) - 1, pc.height, pc.level);
        uint index = ny * pc.width + nx;
        for (uint j = 0u; j < pc.bases; ++j) {
            put_texel(at, t, base_normal[j * texels + index], base_tensor[j * texels + index]);
            at += CHANNELS;
        }
    }
}

void main() {
    uint t = gl_GlobalInvocationID.x;
    if (t >= pc.count) {
        return;
    }
    uint index = pc.first + t;
    uvec2 p = coords(index, pc.width);
    uint texels = pc.width * pc.height;
    if (pc.stage == 0u) {
        for (uint j = 0u; j < pc.bases; ++j) {
            vec4 bn = base_normal[j * texels + index];
            vec4 bt = base_tensor[j * texels + index];
            uint row = 5u * j;
            base[row * pc.stride + t] = bn.x;
            base[(row + 1u) * pc.stride + t] = bn.y;
            base[(row + 2u) * pc.stride + t] = bt.x;
            base[(row + 3u) * pc.stride + t] = bt.y;
            base[(row + 4u) * pc.stride + t] = bt.z;
        }
        put_block2(0u, t, p);
        put_bases(4u * CHANNELS, t, index);
        uint end = (4u + pc.bases) * CHANNELS;
        if ((pc.neighbours & 1u) != 0u) {
            put_neighbours(end, t, p);
            end += 8u * pc.bases * CHANNELS;
        }
        put_zeros(end, pc.a_rows, t);
        return;
    }
    vec2 n;
    vec3 s;
    gated_residual(t, n, s);
    for (uint d1 = 0u; d1 < 4u; ++d1) {
        uvec2 c1 = coords(child(p, d1, pc.k1_width, pc.k1_height), pc.k1_width);
        for (uint d2 = 0u; d2 < 4u; ++d2) {
            uint i = child(c1, d2, pc.k2_width, pc.k2_height);
            uint row = 2u * (d1 >> 1u) + (d2 >> 1u);
            uint col = 2u * (d1 & 1u) + (d2 & 1u);
            put_texel((row * 4u + col) * CHANNELS, t, k2_normal[i], k2_tensor[i]);
        }
    }
    put_block2(96u, t, p);
    put_texel(120u, t, vec4(n, 0.0, base_normal[index].w), vec4(s, 0.0));
    put_bases(126u, t, index);
    uint end = 126u + pc.bases * CHANNELS;
    if ((pc.neighbours & 2u) != 0u) {
        put_neighbours(end, t, p);
        end += 8u * pc.bases * CHANNELS;
    }
    put_zeros(end, pc.b_rows, t);
}
