#version 450
#extension GL_GOOGLE_include_directive : require
// MIPNet network inputs, f32 scratch (see mipnet_inputs.glsl).
#define ACT float
#include "mipnet_inputs.glsl"
