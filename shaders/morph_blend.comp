#version 450
// Morph pass 1 (sdk/src/morph/pass_cpu.rs morph_cpu): per output texel q,
// invert f_S by fixed-point iterations, fetch both materials, blend color
// (histogram-aware), metallic, height, roughness tensor and details.
// Writes color + metallic, detail + height, tensor + the texel's ratio.
// Runs in bands of output rows: each input plane is bound as a window of
// the rows the band can reach (the planes carry wrapped copies of their rows
// above and below), the outputs as the band's rows; the detail output has
// one padding row above (see morph_normal.comp).

#extension GL_GOOGLE_include_directive : require
#include "morph.glsl"
#include "reflectance.glsl"

layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;

layout(std430, set = 0, binding = 0) readonly buffer ASurface { vec4 a_surface[]; };
layout(std430, set = 0, binding = 1) readonly buffer ADetail { vec4 a_detail[]; };
layout(std430, set = 0, binding = 2) readonly buffer ATensor { vec4 a_tensor[]; };
layout(std430, set = 0, binding = 3) readonly buffer BSurface { vec4 b_surface[]; };
layout(std430, set = 0, binding = 4) readonly buffer BDetail { vec4 b_detail[]; };
layout(std430, set = 0, binding = 5) readonly buffer BTensor { vec4 b_tensor[]; };
// Per material, per histogram channel: the gaussianisation LUT, then the inverse.
layout(std430, set = 0, binding = 6) readonly buffer Luts { float luts[]; };
layout(std430, set = 0, binding = 7) readonly buffer Nodes { vec2 nodes[]; };
layout(std430, set = 0, binding = 8) readonly buffer AlphaMap { float alpha_map[]; };
layout(std430, set = 0, binding = 9) writeonly buffer OutSurface { vec4 out_surface[]; };
layout(std430, set = 0, binding = 10) writeonly buffer OutDetail { vec4 out_detail[]; };
layout(std430, set = 0, binding = 11) writeonly buffer OutTensor { vec4 out_tensor[]; };

layout(push_constant) uniform Push {
    uint out_w, out_h;
    uint a_w, a_h;
    uint b_w, b_h;
    uint grid_n;
    uint alpha_w, alpha_h; // 0 x 0: uniform ratio
    uint ycbcr;            // 0: RGB through the histograms, 1: only Y
    uint first;            // first output texel of this dispatch
    float alpha;
    float reach;           // the grid's largest node displacement
    int a_origin; uint a_base, a_rows;
    int b_origin; uint b_base, b_rows;
    uint out_first;        // output texel at element out_base of the output windows
    uint out_base;
} pc;

// sdk/src/morph/mod.rs INVERSE_ITERATIONS and INVERSE_STEP.
const uint INVERSE_ITERATIONS = 12u;
const float INVERSE_STEP = 1e-6;

vec2 grid_eval(vec2 p) {
    uint n = pc.grid_n;
    vec2 u = clamp(p, vec2(0.0), vec2(1.0)) * float(n - 1u);
    uint k = min(uint(u.x), n - 2u), l = min(uint(u.y), n - 2u);
    vec2 t = u - vec2(float(k), float(l));
    uint i = k + l * n;
    vec2 top = nodes[i] + t.x * (nodes[i + 1u] - nodes[i]);
    vec2 bottom = nodes[i + n] + t.x * (nodes[i + n + 1u] - nodes[i + n]);
    return top + t.y * (bottom - top);
}

// f(p) and its Jacobian columns in p's cell (zero outside [0, 1]^2).
vec2 grid_eval_jacobian(vec2 p, out vec2 dx, out vec2 dy) {
    uint n = pc.grid_n;
    vec2 u = clamp(p, vec2(0.0), vec2(1.0)) * float(n - 1u);
    uint k = min(uint(u.x), n - 2u), l = min(uint(u.y), n - 2u);
    vec2 t = u - vec2(float(k), float(l));
    uint i = k + l * n;
    vec2 n00 = nodes[i], n10 = nodes[i + 1u], n01 = nodes[i + n], n11 = nodes[i + n + 1u];
    vec2 top = n00 + t.x * (n10 - n00);
    vec2 bottom = n01 + t.x * (n11 - n01);
    float scale = float(n - 1u);
    dx = ((n10 - n00) * (1.0 - t.y) + (n11 - n01) * t.y) * (p.x >= 0.0 && p.x <= 1.0 ? scale : 0.0);
    dy = ((n01 - n00) * (1.0 - t.x) + (n11 - n10) * t.x) * (p.y >= 0.0 && p.y <= 1.0 ? scale : 0.0);
    return top + t.y * (bottom - top);
}

float alpha_at(vec2 p) {
    if (pc.alpha_w == 0u) {
        return pc.alpha;
    }
    Taps k = taps_wrap(pc.alpha_w, pc.alpha_h, p);
    float top = alpha_map[k.i00] + k.t.x * (alpha_map[k.i10] - alpha_map[k.i00]);
    float bottom = alpha_map[k.i01] + k.t.x * (alpha_map[k.i11] - alpha_map[k.i01]);
    return clamp(top + k.t.y * (bottom - top), 0.0, 1.0);
}

float lookup(uint lut, float x) {
    float u = clamp(x, 0.0, 1.0) * float(LUT_SIZE - 1u);
    uint i = min(uint(u), LUT_SIZE - 2u);
    float t = u - float(i);
    uint j = lut * LUT_SIZE + i;
    return luts[j] + t * (luts[j + 1u] - luts[j]);
}

float soft_clip(float g, float w) {
    float u = g > 0.5 ? 1.0 - g : g;
    float r;
    if (u >= 0.5 - 0.25 * w) {
        r = (u - 0.5) / w + 0.5;
    } else if (w >= 2.0 / 3.0) {
        float v = u / (2.0 - w);
        r = 8.0 * (1.0 / w - 1.0) * v * v + (3.0 - 2.0 / w) * v;
    } else if (u >= 0.5 - 0.75 * w) {
        float v = (u - (0.5 - 0.75 * w)) / w;
        r = v * v;
    } else {
        r = 0.0;
    }
    return g > 0.5 ? 1.0 - r : r;
}

// Histogram blend of channel c (LUTs of A first, then of B).
float blend_channel(uint c, uint channels, float x1, float x2, float t) {
    // The ends are the inputs themselves (see color.rs blend).
    if (t <= 0.0) {
        return x1;
    }
    if (t >= 1.0) {
        return x2;
    }
    uint a = 2u * c, b = 2u * (channels + c);
    float g = (1.0 - t) * lookup(a, x1) + t * lookup(b, x2);
    float w = sqrt((1.0 - t) * (1.0 - t) + t * t);
    g = soft_clip(g, w);
    return (1.0 - t) * lookup(a + 1u, g) + t * lookup(b + 1u, g);
}

// Y'CbCr as sdk/src/morph/color.rs: B - Y and R - Y over 2 (1 - weight).
const float CB_SCALE = 2.0 * (1.0 - LUMA_B);
const float CR_SCALE = 2.0 * (1.0 - LUMA_R);

vec3 to_ycbcr(vec3 c) {
    float y = luminance(c);
    return vec3(y, (c.b - y) / CB_SCALE + 0.5, (c.r - y) / CR_SCALE + 0.5);
}

vec3 from_ycbcr(vec3 v) {
    float y = v.x, cb = v.y - 0.5, cr = v.z - 0.5;
    float r = y + CR_SCALE * cr;
    float b = y + CB_SCALE * cb;
    return vec3(r, (y - LUMA_R * r - LUMA_B * b) / LUMA_G, b);
}

vec3 slerp(vec3 a, vec3 b, float t) {
    float c = clamp(dot(a, b), -1.0, 1.0);
    if (c > 0.9995) {
        return normalize_or_z(a + t * (b - a));
    }
    float angle = acos(c);
    float s = sin(angle);
    return normalize_or_z(a * (sin((1.0 - t) * angle) / s) + b * (sin(t * angle) / s));
}

void main() {
    uint i = pc.first + gl_GlobalInvocationID.x;
    if (i >= pc.out_w * pc.out_h) {
        return;
    }
    vec2 q = vec2((float(i % pc.out_w) + 0.5) / float(pc.out_w), (float(i / pc.out_w) + 0.5) / float(pc.out_h));
    // Newton steps on f_S(p) = q (sdk/src/morph/pass_cpu.rs inverse_warp).
    vec2 p = q;
    for (uint it = 0u; it < INVERSE_ITERATIONS; ++it) {
        float a = alpha_at(p);
        vec2 dx, dy;
        vec2 f = grid_eval_jacobian(p, dx, dy);
        vec2 residual = p + a * (f - p) - q;
        vec2 jx = (1.0 - a) * vec2(1.0, 0.0) + a * dx;
        vec2 jy = (1.0 - a) * vec2(0.0, 1.0) + a * dy;
        float det = jx.x * jy.y - jy.x * jx.y;
        vec2 step = abs(det) > 1e-6 ? vec2(jy.y * residual.x - jy.x * residual.y, jx.x * residual.y - jx.y * residual.x) / det : residual;
        p = clamp(p - step, q - vec2(pc.reach), q + vec2(pc.reach));
        if (length(step) < INVERSE_STEP) {
            break;
        }
    }
    float t = alpha_at(p);
    Taps ka = taps(pc.a_w, Window(pc.a_origin, pc.a_base, pc.a_rows), p, pc.a_h);
    Taps kb = taps(pc.b_w, Window(pc.b_origin, pc.b_base, pc.b_rows), grid_eval(p), pc.b_h);
    vec4 sa = SAMPLE(a_surface, ka), sb = SAMPLE(b_surface, kb);
    vec4 da = SAMPLE(a_detail, ka), db = SAMPLE(b_detail, kb);
    vec4 ta = SAMPLE(a_tensor, ka), tb = SAMPLE(b_tensor, kb);
    vec3 color;
    if (pc.ycbcr == 0u) {
        color = vec3(blend_channel(0u, 3u, sa.r, sb.r, t), blend_channel(1u, 3u, sa.g, sb.g, t), blend_channel(2u, 3u, sa.b, sb.b, t));
    } else {
        vec3 y1 = to_ycbcr(sa.rgb), y2 = to_ycbcr(sb.rgb);
        color = from_ycbcr(vec3(blend_channel(0u, 1u, y1.x, y2.x, t), y1.yz + t * (y2.yz - y1.yz)));
    }
    vec3 detail = slerp(normalize_or_z(da.xyz), normalize_or_z(db.xyz), t);
    uint o = pc.out_base + (i - pc.out_first);
    out_surface[o] = vec4(max(color, vec3(0.0)), sa.a + t * (sb.a - sa.a));
    out_detail[o + pc.out_w] = vec4(detail, da.w + t * (db.w - da.w));
    out_tensor[o] = vec4(ta.xyz + t * (tb.xyz - ta.xyz), t);
}
