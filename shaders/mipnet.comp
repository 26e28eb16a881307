#version 450
#extension GL_GOOGLE_include_directive : require
// One MIPNet level (sdk/src/mipnet): level k = project(box(level k-1) + delta),
// delta = H_A(2x2 block of level k-1) at level 1, and past it
// H_B(4x4 block of level k-2, 2x2 block of level k-1, H_A's estimate).
// Runs after `downsample` has written the box level k; rewrites its normal
// (keeping the height) and its tensor. One invocation per output texel,
// whole MLPs fused in registers; the CPU twin is sdk/src/mipnet/cpu.rs.
//
// Weights (one vec4 buffer, packed by sdk/src/mipnet/gpu.rs) per layer, in
// the order A0 A1 A2 B0 B1 B2 B3: inputs padded to a multiple of 4, outputs
// to a multiple of 8; for each block of 8 outputs, for each input, two vec4
// of weights (outputs 0-3, 4-7); then the biases as vec4.
#include "texel.glsl"

layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;

layout(constant_id = 0) const uint WA = 64;   // H_A hidden width (multiple of 8)
layout(constant_id = 1) const uint WB = 128;  // H_B hidden width (multiple of 8)

layout(std430, set = 0, binding = 0) readonly buffer Weights { vec4 w[]; };
layout(std430, set = 0, binding = 1) readonly buffer K2Normal { vec4 k2_normal[]; };
layout(std430, set = 0, binding = 2) readonly buffer K2Tensor { vec4 k2_tensor[]; };
layout(std430, set = 0, binding = 3) readonly buffer K1Normal { vec4 k1_normal[]; };
layout(std430, set = 0, binding = 4) readonly buffer K1Tensor { vec4 k1_tensor[]; };
layout(std430, set = 0, binding = 5) buffer DstNormal { vec4 dst_normal[]; };
layout(std430, set = 0, binding = 6) writeonly buffer DstTensor { vec4 dst_tensor[]; };

layout(push_constant) uniform Push {
    uint k2_width;
    uint k2_height;
    uint k1_width;
    uint k1_height;
    uint width;
    uint height;
    uint has_b;  // 0 at level 1 (H_A only)
} pc;

const float EPS = 0.002025;  // 0.045^2
const float DISK = 0.999;
const uint CHANNELS = 6u;
const uint A_IN4 = 6u;    // 24 inputs
const uint B_IN4 = 32u;   // 126 inputs padded to 128
const uint WA8 = WA / 8u;
const uint WB8 = WB / 8u;
const uint MAX4 = (WB > WA ? (WB > 128u ? WB : 128u) : (WA > 128u ? WA : 128u)) / 4u;

// Layer offsets in vec4: weights in4 * out8 * 8, then out8 * 2 of biases.
const uint A0 = 0u;
const uint A1 = A0 + A_IN4 * WA8 * 8u + WA8 * 2u;
const uint A2 = A1 + (WA / 4u) * WA8 * 8u + WA8 * 2u;
const uint B0 = A2 + (WA / 4u) * 8u + 2u;
const uint B1 = B0 + B_IN4 * WB8 * 8u + WB8 * 2u;
const uint B2 = B1 + (WB / 4u) * WB8 * 8u + WB8 * 2u;
const uint B3 = B2 + (WB / 4u) * WB8 * 8u + WB8 * 2u;

// Activations, ping-pong: layer inputs in act[src], outputs in act[1 - src].
vec4 act[2][MAX4];

// One dense layer at `offset`: in4 * 4 inputs, out8 * 8 outputs, LeakyReLU 0.01 if `leaky`.
void dense(uint offset, uint in4, uint out8, bool leaky, uint src) {
    uint bias = offset + in4 * out8 * 8u;
    for (uint o8 = 0u; o8 < out8; ++o8) {
        vec4 lo = w[bias + 2u * o8];
        vec4 hi = w[bias + 2u * o8 + 1u];
        uint row = offset + o8 * in4 * 8u;
        for (uint i4 = 0u; i4 < in4; ++i4, row += 8u) {
            vec4 x = act[src][i4];
            lo = fma(vec4(x.x), w[row], lo);
            hi = fma(vec4(x.x), w[row + 1u], hi);
            lo = fma(vec4(x.y), w[row + 2u], lo);
            hi = fma(vec4(x.y), w[row + 3u], hi);
            lo = fma(vec4(x.z), w[row + 4u], lo);
            hi = fma(vec4(x.z), w[row + 5u], hi);
            lo = fma(vec4(x.w), w[row + 6u], lo);
            hi = fma(vec4(x.w), w[row + 7u], hi);
        }
        if (leaky) {
            lo = max(lo, 0.01 * lo);
            hi = max(hi, 0.01 * hi);
        }
        act[1u - src][2u * o8] = lo;
        act[1u - src][2u * o8 + 1u] = hi;
    }
}

// Fixed-index access goes through these: glslang sizes a specialisation-
// constant array as 1 when it checks constant indices.
vec4 load_act(uint s, uint i) {
    return act[s][i];
}

void store_act(uint s, uint i, vec4 v) {
    act[s][i] = v;
}

// Network inputs are written as floats into act[0].
void put(uint i, float v) {
    act[0][i >> 2u][i & 3u] = v;
}

void put_texel(uint at, vec4 normal, vec4 tensor) {
    put(at, normal.x);
    put(at + 1u, normal.y);
    put(at + 2u, tensor.x);
    put(at + 3u, tensor.y);
    put(at + 4u, tensor.z);
    put(at + 5u, 0.01 * (normal.w - 0.5));
}

// (nx, ny) onto the disk of radius DISK, and nz.
vec3 disk_normal(vec2 n) {
    float r = sqrt(dot(n, n) + 1e-12);
    vec2 d = n * (DISK / max(r, DISK));
    return vec3(d, sqrt(max(1.0 - dot(d, d), 1e-3)));
}

// The spec's projection: a, b into [eps, 1], then c, then the normal. v = (nx, ny), t = (a, b, c).
void project(inout vec2 n, inout vec3 t) {
    t.xy = clamp(t.xy, vec2(EPS), vec2(1.0));
    float c2max = max(min((1.0 - t.x) * (1.0 - t.y), (t.x - EPS) * (t.y - EPS)), 0.0);
    float cmax = sqrt(max(c2max, 1e-12));
    t.z = min(max(t.z, -cmax), cmax);
    n = disk_normal(n).xy;
}

// Texel index of child d (0..3, row-major) of (x, y) in a level of size (w, h), clamped.
uint child(uvec2 p, uint d, uint w, uint h) {
    uint cx = min(2u * p.x + (d & 1u), w - 1u);
    uint cy = min(2u * p.y + (d >> 1u), h - 1u);
    return cy * w + cx;
}

uvec2 coords(uint i, uint w) {
    return uvec2(i % w, i / w);
}

void main() {
    uint index = gl_GlobalInvocationID.x;
    if (index >= pc.width * pc.height) {
        return;
    }
    uvec2 p = coords(index, pc.width);

    // Box term over the footprint: disk normals averaged in 3D and renormalised, (a, b, c) averaged.
    uvec2 fx = footprint(p.x, pc.k1_width, pc.width);
    uvec2 fy = footprint(p.y, pc.k1_height, pc.height);
    vec3 n_sum = vec3(0.0);
    vec3 t_sum = vec3(0.0);
    for (uint sy = fy.x; sy < fy.y; ++sy) {
        for (uint sx = fx.x; sx < fx.y; ++sx) {
            uint i = sy * pc.k1_width + sx;
            n_sum += disk_normal(k1_normal[i].xy);
            t_sum += k1_tensor[i].xyz;
        }
    }
    float inv = 1.0 / float((fx.y - fx.x) * (fy.y - fy.x));
    vec3 n_mean = n_sum * inv;
    vec2 base_n = n_mean.xy / sqrt(max(dot(n_mean, n_mean), 1e-20));
    vec3 base_t = t_sum * inv;
    vec4 own = dst_normal[index];

    // H_A on the 2x2 block of level k-1 (kept in act[0] for H_B).
    for (uint d = 0u; d < 4u; ++d) {
        uint i = child(p, d, pc.k1_width, pc.k1_height);
        put_texel(d * CHANNELS, k1_normal[i], k1_tensor[i]);
    }
    vec4 block_a[A_IN4];
    for (uint i4 = 0u; i4 < A_IN4; ++i4) {
        block_a[i4] = act[0][i4];
    }
    dense(A0, A_IN4, WA8, true, 0u);
    dense(A1, WA / 4u, WA8, true, 1u);
    dense(A2, WA / 4u, 1u, false, 0u);
    vec4 d0 = load_act(1u, 0u);
    vec2 n = base_n + d0.xy;
    vec3 t = base_t + vec3(d0.zw, load_act(1u, 1u).x);
    project(n, t);

    if (pc.has_b != 0u) {
        // H_B: 4x4 block of level k-2 (through the 2x2 block of k-1), the 2x2 block, the estimate.
        for (uint d1 = 0u; d1 < 4u; ++d1) {
            uvec2 c1 = coords(child(p, d1, pc.k1_width, pc.k1_height), pc.k1_width);
            for (uint d2 = 0u; d2 < 4u; ++d2) {
                uint i = child(c1, d2, pc.k2_width, pc.k2_height);
                uint row = 2u * (d1 >> 1u) + (d2 >> 1u);
                uint col = 2u * (d1 & 1u) + (d2 & 1u);
                put_texel((row * 4u + col) * CHANNELS, k2_normal[i], k2_tensor[i]);
            }
        }
        for (uint i4 = 0u; i4 < A_IN4; ++i4) {
            act[0][24u + i4] = block_a[i4];
        }
        store_act(0u, 30u, vec4(n, t.xy));
        store_act(0u, 31u, vec4(t.z, 0.01 * (own.w - 0.5), 0.0, 0.0));
        dense(B0, B_IN4, WB8, true, 0u);
        dense(B1, WB / 4u, WB8, true, 1u);
        dense(B2, WB / 4u, WB8, true, 0u);
        dense(B3, WB / 4u, 1u, false, 1u);
        d0 = load_act(0u, 0u);
        n = base_n + d0.xy;
        t = base_t + vec3(d0.zw, load_act(0u, 1u).x);
        project(n, t);
    }

    float nz = sqrt(max(1.0 - dot(n, n), 1e-3));
    dst_normal[index] = vec4(normalize(vec3(n, nz)), own.w);
    dst_tensor[index] = vec4(t, 0.0);
}
