// Body of mipnet_dense.comp (f32) and mipnet_dense_f16.comp (weights and
// activations stored as 16-bit floats, arithmetic in f32); ACT and WEIGHT
// are the stored types.
//
// One block of outputs of a dense MIPNet layer for a chunk of texels:
// y = LeakyReLU(x W + bias) (slope 1 = no activation). One invocation per
// texel computes GROUPS x 4 outputs; the loop over the IN inputs is
// unrolled (IN and GROUPS are specialisation constants), so every weight
// address is uniform and straight-line: lavapipe then loads each weight
// once for 8 lanes instead of gathering it per lane.
//
// Weights of the block (packed by sdk/src/mipnet/gpu.rs): for each input,
// GROUPS vec4 (outputs 0-3, 4-7, ...); then GROUPS vec4 of biases.

layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;

layout(constant_id = 0) const uint IN = 64;     // inputs, a multiple of 4
layout(constant_id = 1) const uint GROUPS = 4;  // vec4 of outputs per invocation
// The accumulators' array has a fixed size (an array sized by a
// specialisation constant is not valid for every SPIR-V consumer); GROUPS
// may be at most this. Once specialised, the unrolled loops index it with
// constants, so the unused entries cost nothing.
const uint MAX_GROUPS = 16u;

layout(std430, set = 0, binding = 0) readonly buffer Weights { WEIGHT w[]; };
layout(std430, set = 0, binding = 1) readonly buffer X { ACT x[]; };
layout(std430, set = 0, binding = 2) writeonly buffer Y { ACT y[]; };

layout(push_constant) uniform Push {
    uint weights;  // vec4 index of the block's weights
    uint bias;     // vec4 index of its biases (weights + GROUPS IN)
    uint block;    // output rows block * 4 GROUPS .. (block + 1) * 4 GROUPS - 1
    uint count;    // texels in the chunk
    uint stride;   // scratch row length
    float slope;   // LeakyReLU slope; 1 for the output layer
} pc;

void main() {
    uint gid = gl_GlobalInvocationID.x;
    // No early return: past the end the last texel is recomputed and not
    // stored, so the unrolled loop stays outside divergent control flow.
    uint t = min(gid, pc.count - 1u);
    vec4 acc[MAX_GROUPS];
    [[unroll]] for (uint g = 0u; g < GROUPS; ++g) {
        acc[g] = vec4(w[pc.bias + g]);
    }
    [[unroll]] for (uint i = 0u; i < IN; ++i) {
        vec4 v = vec4(float(x[i * pc.stride + t]));
        uint r = pc.weights + GROUPS * i;
        [[unroll]] for (uint g = 0u; g < GROUPS; ++g) {
            acc[g] = fma(v, vec4(w[r + g]), acc[g]);
        }
    }
    if (gid < pc.count) {
        uint row = pc.block * 4u * GROUPS;
        [[unroll]] for (uint g = 0u; g < GROUPS; ++g) {
            vec4 a = max(acc[g], acc[g] * pc.slope);
            for (uint j = 0u; j < 4u; ++j) {
                y[(row + 4u * g + j) * pc.stride + t] = ACT(a[j]);
            }
        }
    }
}
