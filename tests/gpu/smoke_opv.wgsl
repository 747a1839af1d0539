// One pass of Algorithm 11's ping-pong, flag-aware as stated (12.3.4, eq. 12.8-12.9): every
// cell not yet visited that has a positive-weight visited face neighbour takes
//   tau(X) = K(X)·h + sum_i W_i tau(N_i) / sum_i W_i,   W_i = max(<x - S, d_i>, 0),
// over the visited neighbours N_i = X - d_i (d_i = ±e_a); visited cells are copied; the light's
// cell starts at K(L)·h. Cell centres x = min + (i + 1/2)·h, S the light's position. Storage
// of tau (read and written every pass) and of the EV's medium is spliced in at STORE.
// bug (dims.w): 2 = S taken at the light cell's centre, 3 = K without the cell length h,
// 4 = Algorithm 12 read literally (unvisited neighbours read 0 and keep their weight).
struct P {
    dims: vec4<i32>,
    light_cell: vec4<i32>,
    minp: vec4<f32>,
    h: vec4<f32>,     // cell lengths; w: the light cell's length (the mean of the three)
    s: vec4<f32>,
}
@group(0) @binding(0) var<uniform> u: P;
@group(0) @binding(1) var<storage, read> flag_in: array<u32>;
@group(0) @binding(2) var<storage, read_write> flag_out: array<u32>;
// the light's share of the geometry (brume's self-occlusion offset, an input), C-order
@group(0) @binding(6) var<storage, read> moved: array<f32>;

fn idx(c: vec3<i32>) -> u32 {
    return (u32(c.x) * u32(u.dims.y) + u32(c.y)) * u32(u.dims.z) + u32(c.z);
}

//STORE

fn ext(c: vec3<i32>) -> f32 {
    return load_medium(c) + moved[idx(c)];
}

fn centre(c: vec3<i32>) -> vec3<f32> {
    return u.minp.xyz + (vec3<f32>(c) + vec3<f32>(0.5)) * u.h.xyz;
}

@compute @workgroup_size(4, 4, 4)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let c = vec3<i32>(gid);
    if (any(c >= u.dims.xyz)) { return; }
    let bug = u.dims.w;
    let i = idx(c);
    if (flag_in[i] != 0u) {
        store_tau(c, load_tau(c));
        flag_out[i] = 1u;
        return;
    }
    let lc = u.light_cell.xyz;
    if (all(c == lc)) {
        var hl = u.h.w;
        if (bug == 3) { hl = 1.0; }
        store_tau(c, ext(c) * hl);
        flag_out[i] = 1u;
        return;
    }
    var s = u.s.xyz;
    if (bug == 2) { s = centre(lc); }
    var sx = centre(c) - s;
    var h = u.h.xyz;
    var wsum = 0.0;
    var tsum = 0.0;
    var hsum = 0.0;
    var reached = false;
    for (var a = 0; a < 3; a = a + 1) {
        for (var k = 0; k < 2; k = k + 1) {
            let sign = 1 - 2 * k;
            let w = f32(sign) * sx[a];
            if (!(w > 0.0)) { continue; }
            var n = c;
            n[a] = c[a] - sign;
            let inside = n[a] >= 0 && n[a] < u.dims[a];
            var seen = false;
            if (inside) { seen = flag_in[idx(n)] != 0u; }
            if (seen) { reached = true; }
            if (!seen && bug != 4) { continue; }
            wsum = wsum + w;
            if (seen) { tsum = tsum + w * load_tau(n); }
            hsum = hsum + w * h[a];
        }
    }
    if (!reached) {
        store_tau(c, 0.0);
        flag_out[i] = 0u;
        return;
    }
    var step = hsum / wsum;
    if (h.x == h.y && h.y == h.z) { step = h.x; }
    if (bug == 3) { step = 1.0; }
    store_tau(c, ext(c) * step + tsum / wsum);
    flag_out[i] = 1u;
}
