// Device arithmetic facts (what brume's GPU error model has to cover), one invocation each.
// in[i] = (a, b, c, _); out[i] = results.
@group(0) @binding(0) var<storage, read> inp: array<vec4<f32>>;
@group(0) @binding(1) var<storage, read_write> outp: array<vec4<f32>>;
@group(0) @binding(2) var store16: texture_storage_1d<r16float, write>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if (i >= arrayLength(&inp)) { return; }
    let v = inp[i];
    // x, fma(a,b,c), a*b+c, exp(a)
    outp[i] = vec4<f32>(fma(v.x, v.y, v.z), v.x * v.y + v.z, exp(v.x), (v.x + v.w) - v.x);
    textureStore(store16, i32(i), vec4<f32>(v.y, 0.0, 0.0, 1.0));
}
