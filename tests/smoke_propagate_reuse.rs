//! Occlusion volumes computed in buffers reused from light to light (`Propagator::run_into`,
//! `Propagator::volumes_each`, `brume smoke propagate`) against volumes computed from scratch
//! by independent code: the light's extinction (12.3.5.2's offset) and the OPV resampling
//! written out here, then Algorithm 11's ping-pong passes. Bit for bit, at 1, 2 and 8 threads,
//! for lights whose empty (skipped) regions differ, so a value left over from an earlier light
//! would show.

mod support;
use brume::grid::Grid3;
use brume::smoke::propagate::{
    propagate_pingpong, OccupiedCells, Propagation, Propagator, Schedule,
};
use brume::smoke::{extinction_volume, ExtinctionVolume, Layout, Scene, SceneLights};
use glam::DVec3;
use std::path::Path;
use std::sync::Mutex;
use support::in_pool;

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// A medium confined to a sub-box (zero elsewhere, so the sweep skips the empty regions
/// around each light), with a ramp so no two cells are alike.
fn patchy_medium(dims: [usize; 3], min: DVec3, max: DVec3) -> Grid3<f64> {
    let mut g = Grid3::filled(dims, min, max, 0.0);
    let [nx, ny, nz] = dims;
    for i in nx / 3..nx {
        for j in ny / 4..(3 * ny) / 4 + 1 {
            for k in 0..(2 * nz) / 3 {
                let f = g.index(i, j, k);
                g.data[f] = 0.5 + 0.01 * (f % 97) as f64;
            }
        }
    }
    g
}

/// `Propagator::run_into` into a buffer that first holds NaN, then the previous light's (or
/// a larger grid's) volume, equals the fresh sweep and the ping-pong passes, cell for cell,
/// bit for bit.
#[test]
fn sweep_into_a_reused_buffer_equals_the_fresh_sweep_and_the_pingpong() {
    let grids = [
        patchy_medium([14, 11, 9], DVec3::splat(-1.0), DVec3::new(1.0, 1.2, 0.8)),
        patchy_medium(
            [7, 9, 12],
            DVec3::new(-0.5, -1.0, 0.0),
            DVec3::new(1.5, 1.0, 2.0),
        ),
    ];
    let mut buf = vec![f64::NAN; 14 * 11 * 9 + 5];
    let mut stale_would_show = false;
    for k in &grids {
        let occ = OccupiedCells::of(k).unwrap();
        let h = k.cell_size();
        let [nx, ny, nz] = k.dims;
        let lights = [
            k.cell_center(0, 0, 0),
            k.cell_center(nx - 1, ny - 1, nz - 1) + DVec3::new(0.2, -0.3, 0.1) * h,
            k.cell_center(nx / 2, 0, nz - 1),
            k.cell_center(1, ny - 2, 2) + DVec3::new(-0.4, 0.1, 0.3) * h,
        ];
        for m in [
            Propagation::StatedLiteral,
            Propagation::Stated,
            Propagation::Corrected,
        ] {
            for &l in &lights {
                let before = buf.clone();
                let skipped = Propagator::new(m)
                    .run_into(k, l, Some(&occ), &mut buf)
                    .unwrap();
                let fresh = Propagator::new(m).run_counted(k, l).unwrap();
                let (ping, _) = propagate_pingpong(k, l, m).unwrap();
                assert_eq!(skipped, fresh.skipped, "{m:?} {l}");
                assert_eq!(buf.len(), k.data.len());
                assert_eq!(
                    bits(&buf),
                    bits(&fresh.tau.data),
                    "{m:?} {l}: reused vs fresh"
                );
                assert_eq!(
                    bits(&buf),
                    bits(&ping.data),
                    "{m:?} {l}: reused vs ping-pong"
                );
                // some skipped cell (+0 now) held a non-zero value before: a sweep that left
                // skipped cells alone would have failed above
                stale_would_show |= skipped > 0
                    && buf
                        .iter()
                        .zip(&before)
                        .any(|(&now, &was)| now.to_bits() == 0 && was.to_bits() != 0);
            }
        }
    }
    assert!(stale_would_show);
}

const TETRA: &str = "v -0.5 -0.6 -0.4\nv 0.6 -0.6 -0.3\nv 0.0 -0.6 0.6\nv 0.05 0.3 0.0\n\
                     f 1 2 3\nf 1 4 2\nf 2 4 3\nf 3 4 1\n";

/// A scene in [−1, 1]³ with two RBFs off centre, seven lights spread over the box, an
/// optional tetrahedron (so each light moves the geometry's extinction differently), and the
/// given resolutions.
fn scene(dir: &Path, ev: [usize; 3], opv: [usize; 3], mesh: bool) -> Scene {
    std::fs::write(dir.join("tetra.obj"), TETRA).unwrap();
    let mut text = format!(
        "[volume]\nmin = [-1.0, -1.0, -1.0]\nmax = [1.0, 1.0, 1.0]\n\
         extinction_resolution = {ev:?}\nocclusion_resolution = {opv:?}\n\
         [[rbf]]\ncenter = [0.3, 0.2, -0.1]\ndensity = 4.0\ninverse_width = 5.0\n\
         [[rbf]]\ncenter = [0.1, -0.3, 0.25]\ndensity = 2.5\ninverse_width = 6.0\n"
    );
    for p in [
        [-0.9, -0.9, -0.9],
        [0.9, 0.9, 0.9],
        [0.85, -0.8, 0.1],
        [-0.7, 0.75, 0.6],
        [0.02, 0.81, -0.88],
        [0.3, 0.2, -0.1],
        [-0.95, 0.1, 0.95],
    ] {
        text += &format!("[[light]]\nposition = {p:?}\nintensity = 1.0\n");
    }
    if mesh {
        text += "[[mesh]]\nobj = \"tetra.obj\"\nextinction = 50.0\n";
    }
    let path = dir.join("s.toml");
    std::fs::write(&path, &text).unwrap();
    Scene::load(&path).unwrap()
}

/// 12.3.5.2's offset, written out: a geometry voxel whose normal faces the light moves its
/// extinction to the cell containing x − n⊙h (the largest of several kept), others stay; the
/// medium is added after.
fn light_extinction_reference(ev: &ExtinctionVolume, s: DVec3) -> Grid3<f64> {
    let g = &ev.geometry;
    let h = g.cell_size();
    let mut moved = vec![0.0f64; g.data.len()];
    let [nx, ny, nz] = g.dims;
    for i in 0..nx {
        for j in 0..ny {
            for l in 0..nz {
                let f = g.index(i, j, l);
                if g.data[f] == 0.0 {
                    continue;
                }
                let x = g.cell_center(i, j, l);
                let n = DVec3::from_array(ev.normal.data[f]);
                let t = if n != DVec3::ZERO && n.dot(s - x) > 0.0 {
                    g.cell_of(x - n * h).map(|[a, b, c]| g.index(a, b, c))
                } else {
                    Some(f)
                };
                if let Some(t) = t {
                    moved[t] = moved[t].max(g.data[f]);
                }
            }
        }
    }
    let mut out = ev.medium.clone();
    for (o, m) in out.data.iter_mut().zip(&moved) {
        *o += m;
    }
    out
}

/// The nearest-texel fetch of the EV at each OPV cell centre.
fn resample_reference(ev: &Grid3<f64>, dims: [usize; 3]) -> Grid3<f64> {
    let mut g = Grid3::filled(dims, ev.min, ev.max, 0.0);
    for i in 0..dims[0] {
        for j in 0..dims[1] {
            for k in 0..dims[2] {
                let f = g.index(i, j, k);
                if let Some([a, b, c]) = ev.cell_of(g.cell_center(i, j, k)) {
                    g.data[f] = ev.data[ev.index(a, b, c)];
                }
            }
        }
    }
    g
}

/// Every path to the per-light volumes — collected, handed out one at a time with buffers
/// reused per worker, sweep or ping-pong — at 1, 2 and 8 threads, equals the from-scratch
/// reference, for scenes whose lights share one extinction (no mesh; same or other OPV
/// resolution) and scenes where each light has its own (a mesh).
#[test]
fn occlusion_volumes_each_with_reused_buffers_equals_the_fresh_reference() {
    let d = tempfile::tempdir().unwrap();
    let cases = [
        ([16, 16, 16], [16, 16, 16], false),
        ([12, 10, 8], [9, 11, 7], false),
        ([16, 16, 16], [16, 16, 16], true),
        ([16, 14, 12], [12, 16, 10], true),
    ];
    for (ev_dims, opv_dims, mesh) in cases {
        let sc = scene(d.path(), ev_dims, opv_dims, mesh);
        let ev = extinction_volume(&sc, Layout::Xyz).unwrap();
        assert_eq!(ev.geometry.data.iter().any(|&g| g > 0.0), mesh);
        let what = format!("ev {ev_dims:?} opv {opv_dims:?} mesh {mesh}");
        for m in [Propagation::Stated, Propagation::Corrected] {
            let want: Vec<Vec<u64>> = sc
                .lights
                .iter()
                .map(|l| {
                    let k =
                        resample_reference(&light_extinction_reference(&ev, l.position), opv_dims);
                    bits(&propagate_pingpong(&k, l.position, m).unwrap().0.data)
                })
                .collect();
            // stale data would show: a cell is +0 for one light and not for another
            let n = want[0].len();
            assert!((0..n).any(|c| want.iter().any(|w| w[c] == 0)
                && want
                    .iter()
                    .any(|w| w[c] != 0 && !f64::from_bits(w[c]).is_nan())));
            for threads in [1, 2, 8] {
                for pingpong in [false, true] {
                    let tag = format!("{what} {m:?} threads {threads} pingpong {pingpong}");
                    let all = in_pool(threads, || {
                        Propagator::new(m)
                            .schedule(Schedule::pingpong(pingpong))
                            .volumes(&SceneLights::new(&sc, &ev).unwrap(), None)
                            .unwrap()
                    });
                    for (i, v) in all.iter().enumerate() {
                        assert_eq!(v.dims, opv_dims, "{tag}");
                        assert_eq!(bits(&v.data), want[i], "{tag}: collected, light {i}");
                    }
                    let got: Mutex<Vec<Option<Vec<u64>>>> = Mutex::new(vec![None; want.len()]);
                    in_pool(threads, || {
                        Propagator::new(m)
                            .schedule(Schedule::pingpong(pingpong))
                            .volumes_each(&SceneLights::new(&sc, &ev).unwrap(), None, |i, v| {
                                assert_eq!(v.dims, opv_dims);
                                let old = got.lock().unwrap()[i].replace(bits(&v.data));
                                assert!(old.is_none(), "light {i} handed out twice");
                                Ok::<(), brume::Error>(())
                            })
                            .unwrap()
                    });
                    for (i, g) in got.into_inner().unwrap().into_iter().enumerate() {
                        assert_eq!(
                            g.as_ref(),
                            Some(&want[i]),
                            "{tag}: one at a time, light {i}"
                        );
                    }
                }
            }
        }
    }
}

/// The first error in light order is the one returned, and every light is still handed out.
#[test]
fn occlusion_volumes_each_reports_the_first_failure_in_light_order() {
    let d = tempfile::tempdir().unwrap();
    let sc = scene(d.path(), [8, 8, 8], [8, 8, 8], false);
    let ev = extinction_volume(&sc, Layout::Xyz).unwrap();
    for threads in [1, 2, 8] {
        let seen = Mutex::new(Vec::new());
        let r = in_pool(threads, || {
            Propagator::new(Propagation::Stated).volumes_each(
                &SceneLights::new(&sc, &ev).unwrap(),
                None,
                |i, _| {
                    seen.lock().unwrap().push(i);
                    if i == 2 || i == 5 {
                        Err(brume::Error::Unsupported(format!("sink failed at {i}")))
                    } else {
                        Ok(())
                    }
                },
            )
        });
        assert_eq!(
            r.unwrap_err().to_string(),
            brume::Error::Unsupported("sink failed at 2".into()).to_string()
        );
        let mut s = seen.into_inner().unwrap();
        s.sort();
        assert_eq!(s, (0..sc.lights.len()).collect::<Vec<_>>());
    }
}

/// `brume smoke propagate` writes the same bytes at 1, 2 and 8 threads, through the
/// one-at-a-time path (default) and the collected one (`--gpu-layout`), with and without a
/// mesh; the f64 values are the from-scratch reference's.
#[test]
fn propagate_command_files_are_identical_at_every_thread_count_and_path() {
    let d = tempfile::tempdir().unwrap();
    for mesh in [false, true] {
        let sc = scene(d.path(), [16, 14, 12], [12, 16, 10], mesh);
        let ev = extinction_volume(&sc, Layout::Xyz).unwrap();
        let mut first: Option<Vec<Vec<u8>>> = None;
        for threads in ["1", "2", "8"] {
            for gpu in [false, true] {
                let out = d.path().join(format!("o{mesh}{threads}{gpu}"));
                let mut args = vec![
                    "smoke".to_string(),
                    "propagate".into(),
                    sc.path.display().to_string(),
                    "--out".into(),
                    out.display().to_string(),
                    "--threads".into(),
                    threads.into(),
                    "--quiet".into(),
                    "--precision".into(),
                    "f64".into(),
                ];
                if gpu {
                    args.push("--gpu-layout".into());
                }
                let o = support::brume().args(&args).output().unwrap();
                assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
                let files: Vec<Vec<u8>> = (0..sc.lights.len())
                    .map(|i| std::fs::read(out.join(format!("occlusion_{i}.npy"))).unwrap())
                    .collect();
                match &first {
                    None => {
                        for (i, l) in sc.lights.iter().enumerate() {
                            let k = resample_reference(
                                &light_extinction_reference(&ev, l.position),
                                [12, 16, 10],
                            );
                            let want = propagate_pingpong(&k, l.position, Propagation::Stated)
                                .unwrap()
                                .0;
                            let got = brume::io::read_npy(&out.join(format!("occlusion_{i}.npy")))
                                .unwrap();
                            assert_eq!(bits(&got.data), bits(&want.data), "mesh {mesh} light {i}");
                        }
                        first = Some(files)
                    }
                    Some(f) => assert!(f == &files, "mesh {mesh} threads {threads} gpu {gpu}"),
                }
            }
        }
    }
}
