// The gate and residual of a chunk texel, shared by mipnet_inputs.glsl and
// mipnet_finish.glsl, which declare `base` (5 rows per base filter),
// `delta` (the network's outputs) and `pc.stride`, `pc.bases` before
// including it. CPU twin: `residual` in sdk/src/mipnet/mod.rs.

// project(gate(bases) + delta) of chunk texel t: the bases' (nx, ny, a, b, c)
// (base rows 5j..5j+4) weighted by the softmax of the gate logits (delta rows
// 5..5+K; a single base is taken as it is), plus the deltas (rows 0..4).
void gated_residual(uint t, out vec2 n, out vec3 s) {
    float top = 0.0;
    if (pc.bases > 1u) {
        top = float(delta[5u * pc.stride + t]);
        for (uint j = 1u; j < pc.bases; ++j) {
            top = max(top, float(delta[(5u + j) * pc.stride + t]));
        }
    }
    float total = 0.0;
    n = vec2(0.0);
    s = vec3(0.0);
    for (uint j = 0u; j < pc.bases; ++j) {
        float w = pc.bases > 1u ? exp(float(delta[(5u + j) * pc.stride + t]) - top) : 1.0;
        uint row = 5u * j;
        total += w;
        n += w * vec2(base[row * pc.stride + t], base[(row + 1u) * pc.stride + t]);
        s += w * vec3(base[(row + 2u) * pc.stride + t], base[(row + 3u) * pc.stride + t],
                      base[(row + 4u) * pc.stride + t]);
    }
    n = n / total + vec2(float(delta[t]), float(delta[pc.stride + t]));
    s = s / total + vec3(float(delta[2u * pc.stride + t]), float(delta[3u * pc.stride + t]),
                         float(delta[4u * pc.stride + t]));
    project(n, s);
}
