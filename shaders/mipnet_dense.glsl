// Body of mipnet_dense.comp (f32) and mipnet_dense_f16.comp (weights and
// activations stored as 16-bit floats, arithmetic in f32); ACT and WEIGHT
// are the stored types.
//
// One block of 16 outputs of a dense MIPNet layer for a chunk of texels:
// y = LeakyReLU(x W + bias) (slope 1 = no activation). One invocation per
// texel; the loop over the IN inputs is unrolled (IN is a specialisation
// constant), so every weight address is uniform and straight-line: lavapipe
// then loads each weight once for 8 lanes instead of gathering it per lane.
//
// Weights of the block (packed by sdk/src/mipnet/gpu.rs): for each input,
// four vec4 (outputs 0-3, 4-7, 8-11, 12-15); then four vec4 of biases.

layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;

layout(constant_id = 0) const uint IN = 64;  // inputs, a multiple of 4

layout(std430, set = 0, binding = 0) readonly buffer Weights { WEIGHT w[]; };
layout(std430, set = 0, binding = 1) readonly buffer X { ACT x[]; };
layout(std430, set = 0, binding = 2) writeonly buffer Y { ACT y[]; };

layout(push_constant) uniform Push {
    uint weights;  // vec4 index of the block's weights
    uint bias;     // vec4 index of its biases (weights + 4 IN)
    uint block;    // output rows block * 16 .. block * 16 + 15
    uint count;    // texels in the chunk
    uint stride;   // scratch row length
    float slope;   // LeakyReLU slope; 1 for the output layer
} pc;

void main() {
    uint gid = gl_GlobalInvocationID.x;
    // No early return: past the end the last texel is recomputed and not
    // stored, so the unrolled loop stays outside divergent control flow.
    uint t = min(gid, pc.count - 1u);
    uint bias = pc.bias;
    vec4 a0 = vec4(w[bias]);
    vec4 a1 = vec4(w[bias + 1u]);
    vec4 a2 = vec4(w[bias + 2u]);
    vec4 a3 = vec4(w[bias + 3u]);
    [[unroll]] for (uint i = 0u; i < IN; ++i) {
        vec4 v = vec4(float(x[i * pc.stride + t]));
        uint r = pc.weights + 4u * i;
        a0 = fma(v, vec4(w[r]), a0);
        a1 = fma(v, vec4(w[r + 1u]), a1);
        a2 = fma(v, vec4(w[r + 2u]), a2);
        a3 = fma(v, vec4(w[r + 3u]), a3);
    }
    a0 = max(a0, a0 * pc.slope);
    a1 = max(a1, a1 * pc.slope);
    a2 = max(a2, a2 * pc.slope);
    a3 = max(a3, a3 * pc.slope);
    if (gid < pc.count) {
        uint row = pc.block * 16u;
        for (uint j = 0u; j < 4u; ++j) {
            y[(row + j) * pc.stride + t] = ACT(a0[j]);
            y[(row + 4u + j) * pc.stride + t] = ACT(a1[j]);
            y[(row + 8u + j) * pc.stride + t] = ACT(a2[j]);
            y[(row + 12u + j) * pc.stride + t] = ACT(a3[j]);
        }
    }
}
