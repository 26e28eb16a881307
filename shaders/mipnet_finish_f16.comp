#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_shader_16bit_storage : require
// MIPNet residual and projection, 16-bit float scratch (see mipnet_finish.glsl).
#define ACT float16_t
#include "mipnet_finish.glsl"
