#version 450
#extension GL_GOOGLE_include_directive : require
// MIPNet residual and projection, f32 scratch (see mipnet_finish.glsl).
#define ACT float
#include "mipnet_finish.glsl"
