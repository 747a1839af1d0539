// Algorithm 10's result on the device: the extinction volume (EV) point-sampled at the cell
// centres x = min + (i + 1/2)·h, each RBF c·exp(−a²|x − b|²) drawn inside its bounding box of
// half-side r = √(ln(c/tol))/a (its cut-off radius), additive blending in RBF order; the
// voxelised geometry (brume's voxelisation, an input) added for the density.
// The storage of the two outputs (medium, medium + geometry) is spliced in at STORE (one of
// smoke_ev_tex.wgsl / smoke_ev_pack.wgsl).
struct Ev {
    dims: vec4<u32>,   // nx, ny, nz, number of RBFs
    minp: vec4<f32>,
    h: vec4<f32>,
}
@group(0) @binding(0) var<uniform> u: Ev;
// per RBF: (bx, by, bz, c), (a, r, 0, 0)
@group(0) @binding(1) var<storage, read> rbfs: array<vec4<f32>>;
// C-order [x][y][z] (z fastest), brume's grid layout
@group(0) @binding(2) var<storage, read> geometry: array<f32>;

//STORE

@compute @workgroup_size(4, 4, 4)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    if (any(id >= u.dims.xyz)) { return; }
    let x = u.minp.xyz + (vec3<f32>(id) + vec3<f32>(0.5)) * u.h.xyz;
    var m = 0.0;
    for (var i = 0u; i < u.dims.w; i = i + 1u) {
        let p = rbfs[2u * i];
        let q = rbfs[2u * i + 1u];
        let d = x - p.xyz;
        if (all(abs(d) <= vec3<f32>(q.y))) {
            m = m + p.w * exp(-(q.x * q.x) * dot(d, d));
        }
    }
    let g = geometry[(id.x * u.dims.y + id.y) * u.dims.z + id.z];
    store_ev(vec3<i32>(id), m, m + g);
}
