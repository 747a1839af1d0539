//! What the device does to f32 arithmetic and 16-bit stores, measured on the device itself: the
//! facts brume's GPU error model (`brume::real`, `brume budget`'s device parameters) has to cover.

use super::harness::{groups, Bind, Gpu};

/// How a 16-bit float store rounds an f32 that is not representable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Rounding {
    NearestEven,
    TowardZero,
    Other,
}

/// The measured facts (printed by the test binary; the smoke port reads the store rounding).
#[allow(dead_code)]
#[derive(Clone, Debug)]
pub struct Facts {
    /// WGSL `fma(a, b, c)` rounds once.
    pub fma_fused: bool,
    /// `a * b + c` written as two operations is contracted into one rounding.
    pub mul_add_contracted: bool,
    /// `(x + w) − x` returns `w` where IEEE f32 would not (the compiler reassociates).
    pub reassociates: bool,
    /// Largest ulp error of `exp(x)` against the correctly rounded value, |x| ≤ 1 and 1 < |x| ≤ 80.
    pub exp_ulps_small: u64,
    pub exp_ulps_large: u64,
    /// `textureStore` to an r16float storage texture.
    pub store16_texture: Rounding,
}

fn ulps(a: f32, b: f32) -> u64 {
    let key = |x: f32| {
        let i = x.to_bits() as i32;
        if i < 0 {
            i64::from(i32::MIN) - i64::from(i)
        } else {
            i64::from(i)
        }
    };
    (key(a) - key(b)).unsigned_abs()
}

/// Measures [`Facts`] with one dispatch of `probe.wgsl`.
pub fn facts(gpu: &Gpu) -> Facts {
    // rows: fused-product probes, exp arguments, store-rounding probes
    let e = f32::EPSILON;
    let mut rows: Vec<[f32; 4]> = vec![[1.0 + e, 1.0 - e, -1.0, 0.0]];
    // (x + w) − x with w below half an ulp of x: IEEE gives 0, reassociation gives w
    rows.push([1.0e8, 1.0 + 2f32.powi(-11), 0.0, 1.0]);
    let exp_args: Vec<f32> = (0..=400)
        .map(|i| -80.0 + i as f32 * 0.4)
        .chain((0..=200).map(|i| -1.0 + i as f32 * 0.01))
        .collect();
    for &x in &exp_args {
        rows.push([x, 1.0 + 2f32.powi(-11), 0.0, 0.0]);
    }
    // 16-bit store probes: values just above 1 (not halfway) and their negatives
    let store_probe = [
        1.0 + 3.0 * 2f32.powi(-12), // nearest: 1 + 2^-10; toward zero: 1
        -(1.0 + 3.0 * 2f32.powi(-12)),
    ];
    let first_store = rows.len();
    for &v in &store_probe {
        rows.push([0.5, v, 0.0, 0.0]);
    }
    let n = rows.len();
    let inp = gpu.storage("probe in", &rows);
    let out = gpu.storage_zeroed::<[f32; 4]>("probe out", n);
    let tex = gpu.texture(
        "probe r16float",
        wgpu::TextureDimension::D1,
        wgpu::Extent3d {
            width: n as u32,
            height: 1,
            depth_or_array_layers: 1,
        },
        wgpu::TextureFormat::R16Float,
        2,
        true,
        None,
    );
    let view = tex.create_view(&Default::default());
    let p = gpu.pipeline("probe", include_str!("probe.wgsl"), "main");
    let g = gpu.bind(
        &p,
        &[Bind::Buffer(&inp), Bind::Buffer(&out), Bind::Texture(&view)],
    );
    gpu.dispatch(&p, &g, [groups(n, 64), 1, 1]);
    let r: Vec<[f32; 4]> = gpu.read(&out);
    let stored: Vec<half::f16> = bytemuck::cast_slice::<u8, u16>(&gpu.read_texture(&tex, 2))
        .iter()
        .map(|&b| half::f16::from_bits(b))
        .collect();
    let fused = (((1.0 + e) as f64) * ((1.0 - e) as f64) - 1.0) as f32;
    let (mut small, mut large) = (0u64, 0u64);
    for (k, &x) in exp_args.iter().enumerate() {
        let want = libm::exp(x as f64) as f32;
        if want == 0.0 || !want.is_normal() {
            continue;
        }
        let u = ulps(r[2 + k][2], want);
        if x.abs() <= 1.0 {
            small = small.max(u);
        } else {
            large = large.max(u);
        }
    }
    let classify = |i: usize| {
        let v = store_probe[i];
        let s = stored[first_store + i].to_f32();
        if s == half::f16::from_f32(v).to_f32() {
            Rounding::NearestEven
        } else if s.abs() == 1.0 {
            Rounding::TowardZero
        } else {
            Rounding::Other
        }
    };
    let store16_texture = match (classify(0), classify(1)) {
        (a, b) if a == b => a,
        _ => Rounding::Other,
    };
    Facts {
        fma_fused: r[0][0] == fused,
        mul_add_contracted: r[0][1] == fused,
        reassociates: r[1][3] != 0.0,
        exp_ulps_small: small,
        exp_ulps_large: large,
        store16_texture,
    }
}
