//! `brume patch`: exact segment integrals of the 2D basis functions and the thesis' sampled
//! patch tables (8.3.2.2). The table layout is the contract in `brume::patch`'s docs.

use super::global::Global;
use anyhow::{bail, Context};
use brume::bspline::BSpline;
use brume::io::{check_finite, read_npy, write_json, write_npy, Dtype};
use brume::patch::{segment_integral, table_error_at, PatchTable, Product};
use glam::DVec2;
use rayon::prelude::*;
use std::path::PathBuf;

#[derive(clap::Subcommand, Debug)]
pub enum Command {
    /// Exact arc-length integrals of one basis function along K segments.
    ///
    /// S is a K×4 .npy array of rows (x0, y0, x1, y1) in the function's own units: x is the
    /// first factor's variable, the support starts at the origin (φ on [0, m], ψ on
    /// [0, 2m − 1]). V holds the K integrals. Knot intervals are half-open: a segment on a knot
    /// line takes the value of the + side.
    Integrate {
        /// haar, linear, quadratic or bspline:M.
        #[arg(long)]
        basis: String,
        /// phi_phi, phi_psi, psi_phi or psi_psi.
        #[arg(long)]
        function: String,
        /// K×4 .npy of segments (x0, y0, x1, y1).
        #[arg(long)]
        segments: PathBuf,
        /// Output .npy of K values.
        #[arg(long)]
        out: PathBuf,
        /// Restrict to the unit cell [I, I+1) × [J, J+1) of the support, given as I,J.
        #[arg(long, allow_hyphen_values = true)]
        cell: Option<String>,
        /// Storage precision of V: f64 (default), f32 or f16.
        #[arg(long, default_value = "f64")]
        precision: String,
    },
    /// The sampled patch table of 8.3.2.2 as one f32 EXR texture of [(s1 + s2)·n²]² texels.
    Table {
        /// haar, linear, quadratic or bspline:M.
        #[arg(long)]
        basis: String,
        /// Samples per cell axis (n ≥ 2), at a/(n − 1).
        #[arg(long)]
        n: usize,
        /// Output EXR (single f32 channel R).
        #[arg(long)]
        out: PathBuf,
        /// Also write the same texels as a [side, side] f32 .npy (row 0 = EXR line 0).
        #[arg(long)]
        npy: Option<PathBuf>,
        /// Also write the layout as JSON (basis, m, n, s1, s2, side, sample positions, formulas).
        #[arg(long)]
        meta: Option<PathBuf>,
        /// f32 (default) or f16: texels rounded to half precision (as an R16F texture holds
        /// them), still written as f32.
        #[arg(long, default_value = "f32")]
        precision: String,
    },
    /// Measures the table's error against the exact integral for several n.
    TableError {
        /// haar, linear, quadratic or bspline:M.
        #[arg(long)]
        basis: String,
        /// Comma-separated sample counts, e.g. 2,4,8,16.
        #[arg(long, default_value = "2,4,8,16,32")]
        n: String,
        /// Random segments per (n, case).
        #[arg(long, default_value_t = 20000)]
        segments: usize,
        /// Seed of the segment generator.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Also write the figures as JSON.
        #[arg(long)]
        json: Option<PathBuf>,
        /// Table precision: f32 (default) or f16.
        #[arg(long, default_value = "f32")]
        precision: String,
    },
}

fn parse_cell(s: &str) -> anyhow::Result<(i64, i64)> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 2 {
        bail!("--cell: expected two integers I,J, got `{s}`");
    }
    let p = |v: &str| {
        v.parse::<i64>()
            .with_context(|| format!("--cell: `{v}` is not an integer (expected I,J)"))
    };
    Ok((p(parts[0])?, p(parts[1])?))
}

fn table_precision(s: &str) -> anyhow::Result<Dtype> {
    match s {
        "f32" => Ok(Dtype::F32),
        "f16" => Ok(Dtype::F16),
        _ => bail!("--precision: expected f32 or f16, got `{s}`"),
    }
}

pub fn run(c: Command, g: Global) -> anyhow::Result<u8> {
    match c {
        Command::Integrate {
            basis,
            function,
            segments,
            out,
            cell,
            precision,
        } => {
            let bs = BSpline::parse(&basis)?;
            let f = Product::parse(&function)?;
            let dtype = Dtype::parse(&precision)?;
            let cell = cell.as_deref().map(parse_cell).transpose()?;
            if let Some((i, j)) = cell {
                let (sx, sy) = f.support(&bs);
                if i < 0 || j < 0 || i >= sx as i64 || j >= sy as i64 {
                    bail!(
                        "--cell {i},{j}: outside the support of {f} for {} (cells 0 ≤ I < {sx}, \
                         0 ≤ J < {sy})",
                        bs.name()
                    );
                }
            }
            let s = read_npy(&segments)?;
            let what = segments.display().to_string();
            if s.ndim() != 2 || s.shape[1] != 4 {
                return Err(brume::Error::Shape {
                    what: format!("{what}: segments"),
                    got: s.shape.clone(),
                    expected: "K×4 rows (x0, y0, x1, y1)".into(),
                }
                .into());
            }
            check_finite(&format!("{what}: segments"), &s.shape, &s.data)?;
            let values: Vec<f64> = s
                .data
                .par_chunks(4)
                .enumerate()
                .map(|(k, r)| {
                    segment_integral(&bs, f, DVec2::new(r[0], r[1]), DVec2::new(r[2], r[3]), cell)
                        .with_context(|| format!("{what}: segment {k}"))
                })
                .collect::<anyhow::Result<_>>()?;
            write_npy(&out, &[values.len()], &values, dtype)?;
            if !g.quiet {
                eprintln!(
                    "wrote {} integrals of {f} ({}) to {}",
                    values.len(),
                    bs.name(),
                    out.display()
                );
            }
            Ok(0)
        }
        Command::Table {
            basis,
            n,
            out,
            npy,
            meta,
            precision,
        } => {
            let bs = BSpline::parse(&basis)?;
            let dtype = table_precision(&precision)?;
            let t = PatchTable::build(&bs, n)?.rounded(dtype);
            if let Some(p) = meta {
                let (s1, s2) = (bs.phi_support(), bs.psi_support());
                let samples: Vec<f64> = (0..n)
                    .map(|a| brume::patch::sample_position(n, a))
                    .collect();
                write_json(
                    &p,
                    &serde_json::json!({
                        "basis": bs.name(),
                        "order": bs.order(),
                        "n": n,
                        "s1": s1,
                        "s2": s2,
                        "side": t.side(),
                        "channel": "R",
                        "precision": precision,
                        "samples": samples,
                        "snap": "clamp(floor(u*(n-1) + 0.5), 0, n-1) per axis, u cell-local",
                        "block": "bx = i (x factor phi) or s1 + i (psi); by = j (y factor phi) or s1 + j (psi)",
                        "texel": "col = bx*n*n + a*n + b, row = by*n*n + c*n + d; start (a, b), end (c, d); a, c along x",
                        "rows": "EXR line r = texture row r; upload in file order, no flip; texelFetch(ivec2(col, row)); nearest filtering",
                        "units": "arc length in cell units, unit coefficient: multiply by the coefficient and the level's cell size",
                        "edges": "closed cell: on the upper/right edges the limit from inside the cell",
                        "schema_version": 1,
                        "layout": {
                            "snap": {"scale": n - 1, "offset": 0.5, "rounding": "floor", "clamp": [0, n - 1], "coordinate": "cell-local u in [0, 1]"},
                            "blocks": {"phi": {"first": 0, "count": s1}, "psi": {"first": s1, "count": s2}},
                            "texel": {
                                "col": {"block": "bx", "block_stride": n * n, "a_stride": n, "b_stride": 1},
                                "row": {"block": "by", "block_stride": n * n, "c_stride": n, "d_stride": 1},
                                "start": ["a", "b"], "end": ["c", "d"], "x_indices": ["a", "c"],
                            },
                            "rows": {"exr_line_is_row": true, "flip": false, "filter": "nearest"},
                            "units": {"length": "cell", "coefficient": 1.0},
                            "edges": "closed",
                        },
                        "provenance": brume::io::provenance::Provenance::new::<&str>(&[]),
                    }),
                )?;
            }
            t.write_exr(&out)?;
            if let Some(p) = npy {
                let v: Vec<f64> = t.texels().iter().map(|&x| x as f64).collect();
                write_npy(&p, &[t.side(), t.side()], &v, Dtype::F32)?;
            }
            if !g.quiet {
                let (s1, s2) = (bs.phi_support(), bs.psi_support());
                eprintln!(
                    "wrote {}: {side}x{side} f32 texels (channel R) = ({s1} + {s2})² blocks \
                     of {n}²×{n}², {} basis; texel (bx·n² + a·n + b, by·n² + c·n + d), nearest \
                     filtering, no flip",
                    out.display(),
                    bs.name(),
                    side = t.side(),
                );
            }
            Ok(0)
        }
        Command::TableError {
            basis,
            n,
            segments,
            seed,
            json,
            precision,
        } => {
            let bs = BSpline::parse(&basis)?;
            let dtype = table_precision(&precision)?;
            let ns: Vec<usize> = n
                .split(',')
                .map(|v| {
                    v.trim()
                        .parse::<usize>()
                        .with_context(|| format!("--n: `{v}` is not a sample count"))
                })
                .collect::<anyhow::Result<_>>()?;
            if segments == 0 {
                bail!("--segments: expected at least 1");
            }
            let mut rows = Vec::new();
            println!("basis      n  case      rel_rms    max_abs    rel_rms(length-corrected)");
            let pb = super::progress::bar(g, 2 * ns.len() as u64, "table error");
            for &n in &ns {
                for interior in [false, true] {
                    pb.set_message(format!("table error, n = {n}"));
                    let e = table_error_at(&bs, n, segments, interior, seed, dtype)?;
                    pb.inc(1);
                    super::progress::println(
                        &pb,
                        &format!(
                            "{:<9} {:>3}  {:<8}  {:.3e}  {:.3e}  {:.3e}",
                            e.basis, e.n, e.case, e.rel_rms, e.max_abs, e.rel_rms_length_corrected
                        ),
                    );
                    if !g.quiet {
                        let w = &e.worst;
                        pb.suspend(|| {
                            eprintln!(
                                "    worst: {} patch ({}, {}) entry {:?} exit {:?}: exact {:.6} table {:.6}",
                                w.0, w.1, w.2, w.3, w.4, w.5, w.6
                            )
                        });
                    }
                    rows.push(e);
                }
            }
            pb.finish_and_clear();
            if let Some(p) = json {
                write_json(&p, &rows)?;
            }
            Ok(0)
        }
    }
}
