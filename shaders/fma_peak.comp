#version 450
// FMA throughput micro-benchmark (sdk/src/gpu/peak.rs): every invocation
// runs 12 independent FMA chains (three vec4) for `iterations` steps and
// writes their sum, so the compiler can neither drop nor merge the work.
// FLOPs = invocations * iterations * 12 * 2.

layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;

layout(std430, set = 0, binding = 0) writeonly buffer Out { float sums[]; };

layout(push_constant) uniform Push {
    uint iterations;
    float scale;   // multiplier of every step (e.g. 0.999)
    float offset;  // addend of every step
} pc;

void main() {
    uint id = gl_GlobalInvocationID.x;
    float start = float(id % 1024u) * (1.0 / 1024.0);
    vec4 a = vec4(start) + vec4(0.0, 0.1, 0.2, 0.3);
    vec4 b = a + vec4(0.4);
    vec4 c = a + vec4(0.8);
    vec4 s = vec4(pc.scale);
    vec4 o = vec4(pc.offset);
    for (uint i = 0u; i < pc.iterations; ++i) {
        a = fma(a, s, o);
        b = fma(b, s, o);
        c = fma(c, s, o);
    }
    vec4 t = a + b + c;
    sums[id] = (t.x + t.y) + (t.z + t.w);
}
