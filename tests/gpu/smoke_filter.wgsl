// The texture unit's linear filter weights: a 2×1×1 texture holding 0 and 1, sampled at
// u = (1/2 + f)/2 (between the two texel centres); exact weights return f.
@group(0) @binding(0) var t: texture_3d<f32>;
@group(0) @binding(1) var samp: sampler;
@group(0) @binding(2) var<storage, read> fr: array<f32>;
@group(0) @binding(3) var<storage, read_write> outp: array<f32>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if (i >= arrayLength(&fr)) { return; }
    let u = (0.5 + fr[i]) / 2.0;
    outp[i] = textureSampleLevel(t, samp, vec3<f32>(u, 0.5, 0.5), 0.0).x;
}
