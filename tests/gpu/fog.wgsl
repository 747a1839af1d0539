// Algorithm 9 (thesis 8.3.3) as a compute shader: one invocation per ray, the optical depth
// ∫ρ dt of ray i written to tau[i]. Per pyramid level: the ray's 2D entry and exit on the
// level's grid, a cell-by-cell walk (2D DDA, half-open cells [i·h, (i+1)·h)), in each cell the
// eq. 8.18 sum over the dx × dy overlapping basis functions of every layer of the level
// (coefficient × sampled patch integral from the patch table, nearest sample, no filtering),
// times the level's cell size / segment scale, times the mean of ρ^Y over the segment (eq. 8.11
// in its dimensionally fixed form); levels l ≥ 1 only up to d_ref·μ^l from the camera (8.19).
// Everything in f32.
//
// Inputs (brume's contracts):
// - rays: K × 8 f32 (origin xyz, direction xyz (unit), t_max (≥ 3e38 for "no surface"), pad);
// - the patch table: an r32float or r16float texture of side (s1 + s2)·n², texel
//   (col, row) = (bx·n² + a·n + b, by·n² + c·n + d) holding the arc-length integral (cell units)
//   of patch block (bx, by) from sample (a, b) to sample (c, d), samples at u = k/(n − 1);
// - the coefficients: one r32float / r16float atlas, layer k's C[i][j] (i along z, j along x)
//   at texel (j, row0_k + i).

struct Fog {
    origin: vec2<f32>,   // fog origin (world x, z)
    fog_y: f32,
    lambda: f32,         // −ln γ
    bbox: vec4<f32>,     // world x min, x max, z min, z max of the fog's support
    slab: f32,           // slab half-height (≥ 3e38: none)
    n: u32,              // samples per cell axis of the patch table
    s1: u32,             // φ's support (block offset of ψ)
    level_count: u32,
    culling: u32,        // 1: eq. 8.19 culling on levels ≥ 1
    bug: u32,            // seeded bug (0: the faithful port)
    ray_count: u32,
    _pad: u32,
}

struct Level {
    h: f32,
    d_max: f32,          // eq. 8.19 d_ref·μ^l (ignored for level 0)
    min: vec2<f32>,      // grid min corner, fog-local (first·h)
    first: vec2<i32>,    // index of the grid's first cell, in level cells
    dims: vec2<i32>,
    layer_start: u32,
    layer_count: u32,
    level: u32,
    _pad: u32,
}

struct Layer {
    rows: i32,
    cols: i32,
    off: vec2<i32>,      // zero mode: index of the first function's support start, level cells
    support: vec2<i32>,  // dx, dy (support of the x and z factors, in cells)
    psi: vec2<u32>,      // 1 where the factor is ψ
    periodic: u32,
    row0: u32,           // first row of this layer in the coefficient atlas
    _pad: vec2<u32>,
}

@group(0) @binding(0) var<uniform> fog: Fog;
@group(0) @binding(1) var<storage, read> levels: array<Level>;
@group(0) @binding(2) var<storage, read> layers: array<Layer>;
@group(0) @binding(3) var<storage, read> rays: array<f32>;
@group(0) @binding(4) var table: texture_2d<f32>;
@group(0) @binding(5) var coefs: texture_2d<f32>;
@group(0) @binding(6) var<storage, read_write> tau: array<f32>;

// Seeded bugs.
const BUG_DDA_EARLY: u32 = 1u;       // the walk leaves the level one cell early
const BUG_TRANSPOSED: u32 = 2u;      // the patch table read with (row, col) swapped
const BUG_CULL_FROM_ENTRY: u32 = 3u; // culling distance measured from the fog entry point
const BUG_STATED_811: u32 = 4u;      // eq. 8.11 as printed: ∫ρ^XZ · ∫ρ^Y
// A port variant (not a bug): the vertical mean's closed form from c = −1/8 on.
const VARIANT_MEAN_EIGHTH: u32 = 100u;

// ∫_0^1 e^{cσ} dσ for c ≤ 0: the Taylor series Σ c^k/(k + 1)! for |c| ≤ 1 (where the closed
// form's 1 − e^c cancels: its relative error is e^c/(1 − e^c) times exp's), the closed form
// (1 − e^c)/(−c) beyond. Variant VARIANT_MEAN_EIGHTH switches to the closed form already below
// c = −1/8 (a cheaper shader; its cancellation costs up to ~7.5× exp's error).
fn mean_exp(c: f32) -> f32 {
    var lim = -1.0;
    if (fog.bug == VARIANT_MEAN_EIGHTH) { lim = -0.125; }
    if (c >= lim) {
        // truncation after c^10/11!: < 1/12! < 2.1e-9 for |c| ≤ 1
        var s = 1.0 / 39916800.0;
        s = 1.0 / 3628800.0 + c * s;
        s = 1.0 / 362880.0 + c * s;
        s = 1.0 / 40320.0 + c * s;
        s = 1.0 / 5040.0 + c * s;
        s = 1.0 / 720.0 + c * s;
        s = 1.0 / 120.0 + c * s;
        s = 1.0 / 24.0 + c * s;
        s = 1.0 / 6.0 + c * s;
        s = 0.5 + c * s;
        return 1.0 + c * s;
    }
    return (1.0 - exp(c)) / (-c);
}

// ∫_a^b exp(−λ·|y0r + dy·t|) dt on a piece that does not cross fog_y.
fn int_y_piece(a: f32, b: f32, y0r: f32, dy: f32) -> f32 {
    let ea = -fog.lambda * abs(y0r + dy * a);
    let eb = -fog.lambda * abs(y0r + dy * b);
    let hi = max(ea, eb);
    let lo = min(ea, eb);
    return (b - a) * exp(hi) * mean_exp(lo - hi);
}

// ∫_a^b ρ^Y dt, split where the ray crosses fog_y.
fn int_y(a: f32, b: f32, y0r: f32, dy: f32) -> f32 {
    if (dy != 0.0) {
        let ts = -y0r / dy;
        if (ts > a && ts < b) {
            return int_y_piece(a, ts, y0r, dy) + int_y_piece(ts, b, y0r, dy);
        }
    }
    return int_y_piece(a, b, y0r, dy);
}

// Coefficient index along one axis of the function whose support starts at level cell
// `start`, or −1 outside the layer.
fn coef_index(start: i32, n: i32, off: i32, periodic: u32) -> i32 {
    if (periodic == 1u) {
        return ((start % n) + n) % n;
    }
    let j = start - off;
    if (j >= 0 && j < n) {
        return j;
    }
    return -1;
}

fn snap(u: f32) -> i32 {
    let nm1 = i32(fog.n) - 1;
    return clamp(i32(floor(u * f32(nm1) + 0.5)), 0, nm1);
}

// eq. 8.18: Σ over the level's layers and the dx × dy functions overlapping `cell` of
// coefficient × patch integral (cell units) between the snapped entry and exit samples.
fn cell_sum(lv: Level, cell: vec2<i32>, ua: vec2<f32>, ub: vec2<f32>) -> f32 {
    let n = i32(fog.n);
    let n2 = n * n;
    let sa = vec2<i32>(snap(ua.x), snap(ua.y));
    let sb = vec2<i32>(snap(ub.x), snap(ub.y));
    let col_in = sa.x * n + sa.y;
    let row_in = sb.x * n + sb.y;
    var s = 0.0;
    for (var k = 0u; k < lv.layer_count; k++) {
        let ly = layers[lv.layer_start + k];
        let bx0 = select(0, i32(fog.s1), ly.psi.x == 1u);
        let by0 = select(0, i32(fog.s1), ly.psi.y == 1u);
        for (var rz = 0; rz < ly.support.y; rz++) {
            let i = coef_index(cell.y - rz, ly.rows, ly.off.y, ly.periodic);
            if (i < 0) { continue; }
            for (var rx = 0; rx < ly.support.x; rx++) {
                let j = coef_index(cell.x - rx, ly.cols, ly.off.x, ly.periodic);
                if (j < 0) { continue; }
                let c = textureLoad(coefs, vec2<i32>(j, i32(ly.row0) + i), 0).r;
                if (c == 0.0) { continue; }
                var t = vec2<i32>((bx0 + rx) * n2 + col_in, (by0 + rz) * n2 + row_in);
                if (fog.bug == BUG_TRANSPOSED) { t = t.yx; }
                s = s + c * textureLoad(table, t, 0).r;
            }
        }
    }
    return s;
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let ri = gid.x;
    if (ri >= fog.ray_count) { return; }
    let o = vec3<f32>(rays[ri * 8u], rays[ri * 8u + 1u], rays[ri * 8u + 2u]);
    let d = vec3<f32>(rays[ri * 8u + 3u], rays[ri * 8u + 4u], rays[ri * 8u + 5u]);
    let t_max = rays[ri * 8u + 6u];

    // the ray's interval inside the fog's box (x, z) and slab (y)
    var t0 = 0.0;
    var t1 = t_max;
    let los = array<f32, 3>(fog.bbox.x, fog.bbox.z, fog.fog_y - fog.slab);
    let his = array<f32, 3>(fog.bbox.y, fog.bbox.w, fog.fog_y + fog.slab);
    let oo = array<f32, 3>(o.x, o.z, o.y);
    let dd = array<f32, 3>(d.x, d.z, d.y);
    for (var a = 0; a < 3; a++) {
        if (a == 2 && fog.slab >= 3.0e38) { continue; }
        if (dd[a] == 0.0) {
            if (!(oo[a] >= los[a] && oo[a] <= his[a])) { tau[ri] = 0.0; return; }
            continue;
        }
        let ta = (los[a] - oo[a]) / dd[a];
        let tb = (his[a] - oo[a]) / dd[a];
        t0 = max(t0, min(ta, tb));
        t1 = min(t1, max(ta, tb));
    }
    if (!(t0 < t1)) { tau[ri] = 0.0; return; }

    let p = vec2<f32>(o.x - fog.origin.x, o.z - fog.origin.y);
    let dxz = vec2<f32>(d.x, d.z);
    let y0r = o.y - fog.fog_y;
    var total = 0.0;

    for (var li = 0u; li < fog.level_count; li++) {
        let lv = levels[li];
        var tl = t1;
        if (fog.culling == 1u && lv.level >= 1u) {
            if (fog.bug == BUG_CULL_FROM_ENTRY) {
                tl = min(t1, t0 + lv.d_max);
            } else {
                tl = min(t1, lv.d_max);
            }
        }
        if (!(tl > t0)) { continue; }
        // entry and exit on the level's grid [min, min + dims·h)
        var lo = t0;
        var hi = tl;
        var lo_axis = -1;
        var miss = false;
        for (var a = 0; a < 2; a++) {
            let mn = lv.min[a];
            let mx = lv.min[a] + f32(lv.dims[a]) * lv.h;
            if (dxz[a] == 0.0) {
                if (!(p[a] >= mn && p[a] < mx)) { miss = true; }
                continue;
            }
            let ta = (mn - p[a]) / dxz[a];
            let tb = (mx - p[a]) / dxz[a];
            let near = select(tb, ta, dxz[a] > 0.0);
            let far = select(ta, tb, dxz[a] > 0.0);
            if (near > lo) { lo = near; lo_axis = a; }
            if (far < hi) { hi = far; }
        }
        if (miss || !(lo < hi)) { continue; }
        // the entry cell
        var cell = vec2<i32>(0, 0);
        for (var a = 0; a < 2; a++) {
            if (lo_axis == a) {
                cell[a] = select(lv.dims[a] - 1, 0, dxz[a] > 0.0);
            } else {
                let u = floor((p[a] + dxz[a] * lo - lv.min[a]) / lv.h);
                cell[a] = clamp(i32(u), 0, lv.dims[a] - 1);
            }
        }
        var t = lo;
        let steps = lv.dims.x + lv.dims.y + 1;
        for (var step = 0; step < steps; step++) {
            // exit times through each axis' far face, from the cell index
            var tc = vec2<f32>(3.4e38, 3.4e38);
            for (var a = 0; a < 2; a++) {
                if (dxz[a] > 0.0) {
                    tc[a] = (lv.min[a] + f32(cell[a] + 1) * lv.h - p[a]) / dxz[a];
                } else if (dxz[a] < 0.0) {
                    tc[a] = (lv.min[a] + f32(cell[a]) * lv.h - p[a]) / dxz[a];
                }
            }
            let t_next = min(tc.x, tc.y);
            let last = t_next >= hi;
            if (last && fog.bug == BUG_DDA_EARLY) { break; }
            let te = max(min(t_next, hi), t);
            if (te > t) {
                let gc = lv.first + cell;
                let ua = (p + dxz * t) / lv.h - vec2<f32>(gc);
                let ub = (p + dxz * te) / lv.h - vec2<f32>(gc);
                let e = ub - ua;
                let lu = sqrt(e.x * e.x + e.y * e.y);
                if (lu > 0.0) {
                    let s = cell_sum(lv, gc, clamp(ua, vec2<f32>(0.0), vec2<f32>(1.0)),
                                     clamp(ub, vec2<f32>(0.0), vec2<f32>(1.0)));
                    if (s != 0.0) {
                        // cell units → the ray's parameter: × (te − t)/lu
                        var v = s * ((te - t) / lu);
                        let iy = int_y(t, te, y0r, d.y);
                        if (fog.bug == BUG_STATED_811) {
                            v = v * iy;
                        } else {
                            v = v * (iy / (te - t));
                        }
                        total = total + v;
                    }
                }
            }
            if (last) { break; }
            var out = false;
            for (var a = 0; a < 2; a++) {
                if (tc[a] <= t_next) {
                    if (dxz[a] > 0.0) {
                        if (cell[a] + 1 >= lv.dims[a]) { out = true; } else { cell[a] += 1; }
                    } else {
                        if (cell[a] == 0) { out = true; } else { cell[a] -= 1; }
                    }
                }
            }
            if (out) { break; }
            t = te;
        }
    }
    tau[ri] = total;
}
