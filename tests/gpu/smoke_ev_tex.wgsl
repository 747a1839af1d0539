@group(0) @binding(3) var medium_out: texture_storage_3d<FORMAT, write>;
@group(0) @binding(4) var density_out: texture_storage_3d<FORMAT, write>;
fn store_ev(c: vec3<i32>, m: f32, d: f32) {
    textureStore(medium_out, c, vec4<f32>(m, 0.0, 0.0, 1.0));
    textureStore(density_out, c, vec4<f32>(d, 0.0, 0.0, 1.0));
}
