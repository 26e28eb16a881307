#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_shader_16bit_storage : require
// MIPNet network inputs, 16-bit float scratch (see mipnet_inputs.glsl).
#define ACT float16_t
#include "mipnet_inputs.glsl"
