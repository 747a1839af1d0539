// Algorithm 13 as stated (12.3.5), one invocation per pixel: the camera ray through the pixel
// centre, samples x_k = o + (k·Δ)·d for k = 0 … ⌊D/Δ⌋ (D: the G-buffer depth, or the box exit
// without a hit), at each sample inside the box rho fetched from the EV and accumulated before
// the exponential, tau(X, S) fetched from the light's OPV, radiance += rho·J·|X − S|⁻²·e^{−Σrho − tau};
// at a hit the surface term e^{−Σrho − tau}·|X − S|⁻²·Phong with the last sample's tau and
// attenuation, and the ambient term k_a·e^{−Σrho}. EV and OPV are read through the hardware
// sampler (linear or nearest filtering, clamp to edge; 0 outside the box).
// bug (misc.z): 1 = camera rays through pixel corners instead of centres.
struct R {
    cam: vec4<f32>,
    fwd: vec4<f32>,
    right: vec4<f32>,
    up: vec4<f32>,
    view: vec4<f32>,   // tan_half x, tan_half y, width, height
    minp: vec4<f32>,
    maxp: vec4<f32>,
    misc: vec4<f32>,   // step Δ, number of lights, bug, 0
    lpos: array<vec4<f32>, 4>,
    lint: array<vec4<f32>, 4>,
}
@group(0) @binding(0) var<uniform> u: R;
@group(0) @binding(1) var ev: texture_3d<f32>;
@group(0) @binding(2) var samp: sampler;
@group(0) @binding(3) var opv0: texture_3d<f32>;
@group(0) @binding(4) var opv1: texture_3d<f32>;
@group(0) @binding(5) var opv2: texture_3d<f32>;
@group(0) @binding(6) var opv3: texture_3d<f32>;
// per pixel (row-major): (depth, mesh + 1 or 0, 0, 0), (viewer-facing normal, 0)
@group(0) @binding(7) var<storage, read> gbuf: array<vec4<f32>>;
// per mesh: (diffuse, shininess), (specular, 0), (ambient, 0)
@group(0) @binding(8) var<storage, read> mats: array<vec4<f32>>;
@group(0) @binding(9) var<storage, read_write> outp: array<vec4<f32>>;
// per pixel: the camera ray's direction as computed here (its error is a budget assumption)
@group(0) @binding(10) var<storage, read_write> dirs: array<vec4<f32>>;

fn inside(p: vec3<f32>) -> bool {
    return all(p >= u.minp.xyz) && all(p < u.maxp.xyz);
}

fn fetch(t: texture_3d<f32>, p: vec3<f32>) -> f32 {
    if (!inside(p)) { return 0.0; }
    let uvw = (p - u.minp.xyz) / (u.maxp.xyz - u.minp.xyz);
    return textureSampleLevel(t, samp, uvw, 0.0).x;
}

fn occ(l: u32, p: vec3<f32>) -> f32 {
    if (l == 0u) { return fetch(opv0, p); }
    if (l == 1u) { return fetch(opv1, p); }
    if (l == 2u) { return fetch(opv2, p); }
    return fetch(opv3, p);
}

fn phong(m: u32, p: vec3<f32>, n: vec3<f32>, v: vec3<f32>, l: u32) -> vec3<f32> {
    let kd = mats[3u * m];
    let ks = mats[3u * m + 1u].xyz;
    let ld0 = u.lpos[l].xyz - p;
    var ld = vec3<f32>(0.0);
    if (dot(ld0, ld0) > 0.0) { ld = normalize(ld0); }
    let ndl = dot(n, ld);
    if (!(ndl > 0.0)) { return vec3<f32>(0.0); }
    let r = 2.0 * ndl * n - ld;
    let rv = max(dot(r, v), 0.0);
    var spec = 1.0;
    if (kd.w != 0.0) {
        spec = 0.0;
        if (rv > 0.0) { spec = pow(rv, kd.w); }
    }
    return u.lint[l].xyz * (kd.xyz * ndl + ks * spec);
}

@compute @workgroup_size(8, 8, 1)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let w = u32(u.view.z);
    let hgt = u32(u.view.w);
    if (gid.x >= w || gid.y >= hgt) { return; }
    let pix = gid.y * w + gid.x;
    var off = 0.5;
    if (u.misc.z == 1.0) { off = 0.0; }
    let sx = (2.0 * (f32(gid.x) + off) / u.view.z - 1.0) * u.view.x;
    let sy = (1.0 - 2.0 * (f32(gid.y) + off) / u.view.w) * u.view.y;
    var d = normalize(u.fwd.xyz + sx * u.right.xyz + sy * u.up.xyz);
    let o = u.cam.xyz;
    let g0 = gbuf[2u * pix];
    let n = gbuf[2u * pix + 1u].xyz;
    if (u.misc.w == 1.0) { d = vec3<f32>(g0.z, g0.w, gbuf[2u * pix + 1u].w); }
    let depth = g0.x;
    let hit = g0.y > 0.5;
    let dt = u.misc.x;
    let nb = u32(floor(depth / dt));
    var px = vec3<f32>(0.0);
    let nl = u32(u.misc.y);
    for (var l = 0u; l < nl; l = l + 1u) {
        let lp = u.lpos[l].xyz;
        let j = u.lint[l].xyz;
        var dens = 0.0;
        var rad = vec3<f32>(0.0);
        for (var k = 0u; k <= nb; k = k + 1u) {
            let x = o + d * (f32(k) * dt);
            if (!inside(x)) { continue; }
            let rho = fetch(ev, x);
            dens = dens + rho;
            let tau = occ(l, x);
            let r = x - lp;
            let att = 1.0 / dot(r, r);
            let e = exp(-dens - tau);
            rad = rad + rho * j * att * e;
        }
        if (hit) {
            let last = o + d * (f32(nb) * dt);
            let tau = occ(l, last);
            let r = last - lp;
            let att = 1.0 / dot(r, r);
            let p = o + depth * d;
            let ph = phong(u32(g0.y) - 1u, p, n, -d, l);
            rad = rad + exp(-dens - tau) * att * ph;
        }
        px = px + rad;
    }
    if (hit) {
        var dens = 0.0;
        for (var k = 0u; k <= nb; k = k + 1u) {
            dens = dens + fetch(ev, o + d * (f32(k) * dt));
        }
        px = px + mats[3u * (u32(g0.y) - 1u) + 2u].xyz * exp(-dens);
    }
    outp[pix] = vec4<f32>(px, 0.0);
    dirs[pix] = vec4<f32>(d, 0.0);
}
