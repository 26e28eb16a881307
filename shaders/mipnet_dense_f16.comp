#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#extension GL_EXT_shader_16bit_storage : require
// A dense MIPNet layer block, 16-bit float weights and activations, f32
// arithmetic (see mipnet_dense.glsl); needs storageBuffer16BitAccess.
#define ACT float16_t
#define WEIGHT f16vec4
#include "mipnet_dense.glsl"
