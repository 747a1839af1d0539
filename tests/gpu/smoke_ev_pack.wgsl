// (medium, density) as two 16-bit halves of one u32: pack2x16float rounds to nearest even
@group(0) @binding(3) var<storage, read_write> ev_out: array<u32>;
fn store_ev(c: vec3<i32>, m: f32, d: f32) {
    let i = (u32(c.x) * u.dims.y + u32(c.y)) * u.dims.z + u32(c.z);
    ev_out[i] = pack2x16float(vec2<f32>(m, d));
}
