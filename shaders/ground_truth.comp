#version 450
// Ground truth of a level: the mean of level-0 radiance over each texel's
// composed footprint (CPU reference: sdk/src/eval/render_cpu.rs).

layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;

layout(std430, set = 0, binding = 0) readonly buffer Radiance0 { vec4 radiance0[]; };
layout(std430, set = 0, binding = 1) readonly buffer Ranges { uvec2 ranges[]; };  // [first, end) per column, then per row
layout(std430, set = 0, binding = 2) writeonly buffer Truth { vec4 truth[]; };

layout(push_constant) uniform Push {
    uint width0;    // level-0 width
    uint width;     // this level's width
    uint height;    // this level's height
    uint row0;      // first output row of this band
    uint rows;      // output rows in this band
    uint src_row0;  // first level-0 row bound at src_base
    uint src_base;
    uint dst_base;
} pc;

void main() {
    uint x = gl_GlobalInvocationID.x;
    uint r = gl_GlobalInvocationID.y;
    if (x >= pc.width || r >= pc.rows) {
        return;
    }
    uvec2 fx = ranges[x];
    uvec2 fy = ranges[pc.width + pc.row0 + r];
    vec3 sum = vec3(0.0);
    for (uint sy = fy.x; sy < fy.y; ++sy) {
        uint row = pc.src_base + (sy - pc.src_row0) * pc.width0;
        for (uint sx = fx.x; sx < fx.y; ++sx) {
            sum += radiance0[row + sx].rgb;
        }
    }
    truth[pc.dst_base + r * pc.width + x] = vec4(sum / float((fx.y - fx.x) * (fy.y - fy.x)), 1.0);
}
