#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
// A dense MIPNet layer block, f32 weights and activations (see mipnet_dense.glsl).
#define ACT float
#define WEIGHT vec4
#include "mipnet_dense.glsl"
