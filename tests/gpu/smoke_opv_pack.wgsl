// tau as 16-bit floats in the low half of a u32 (pack2x16float: round to nearest even),
// C-order; the EV as (medium, density) 16-bit pairs
@group(0) @binding(3) var<storage, read> tau_in: array<u32>;
@group(0) @binding(4) var<storage, read_write> tau_out: array<u32>;
@group(0) @binding(5) var<storage, read> ev: array<u32>;
fn load_tau(c: vec3<i32>) -> f32 { return unpack2x16float(tau_in[idx(c)]).x; }
fn store_tau(c: vec3<i32>, v: f32) { tau_out[idx(c)] = pack2x16float(vec2<f32>(v, 0.0)); }
fn load_medium(c: vec3<i32>) -> f32 { return unpack2x16float(ev[idx(c)]).x; }
