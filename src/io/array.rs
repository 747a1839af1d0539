//! `.npy` arrays of f16, f32 or f64, held in memory as f64 (every value of the three formats is
//! exactly representable in f64, so reading is lossless).

use super::{atomic_write, MAX_ELEMENTS};
use crate::error::{Error, Result};
use crate::real::Dtype;
use npyz::WriterBuilder;
use std::io::Write;
use std::path::Path;

/// Bytes per element of `dtype` in a `.npy` file.
fn dtype_bytes(dtype: Dtype) -> u64 {
    match dtype {
        Dtype::F16 => 2,
        Dtype::F32 => 4,
        Dtype::F64 => 8,
    }
}

/// A dense C-order array of any rank, values held as f64, with the precision it was stored in.
#[derive(Clone, Debug, PartialEq)]
pub struct Array {
    pub shape: Vec<usize>,
    pub data: Vec<f64>,
    pub dtype: Dtype,
}

impl Array {
    /// A new f64 array; fails if `data.len()` is not the product of `shape`.
    ///
    /// # Errors
    /// [`Error::Shape`] when `data.len()` is not the product of `shape`.
    pub fn new(shape: Vec<usize>, data: Vec<f64>) -> Result<Self> {
        let n: usize = shape.iter().product();
        if n != data.len() {
            return Err(Error::Shape {
                what: "array".into(),
                got: shape,
                expected: format!("{} elements", data.len()),
            });
        }
        Ok(Array {
            shape,
            data,
            dtype: Dtype::F64,
        })
    }

    /// Number of dimensions.
    pub fn ndim(&self) -> usize {
        self.shape.len()
    }

    /// Fails unless the array has one of the ranks in `ranks`, naming `what`.
    ///
    /// # Errors
    /// [`Error::Shape`] naming `what` when the rank is not in `ranks`.
    pub fn expect_rank(&self, what: &str, ranks: &[usize]) -> Result<()> {
        if ranks.contains(&self.ndim()) {
            Ok(())
        } else {
            Err(Error::Shape {
                what: what.into(),
                got: self.shape.clone(),
                expected: format!("an array of rank {ranks:?}"),
            })
        }
    }
}

/// Reads a `.npy` file of little- or big-endian f16, f32 or f64, C or Fortran order, rank 0–8.
///
/// The header's length is checked against the file's length and [`super::MAX_NPY_HEADER`], its
/// nesting against [`super::MAX_NPY_HEADER_DEPTH`], before it is read and parsed; its shape
/// against the file's length and the memory budget ([`super::limits`]) before the data are
/// allocated, so a forged header cannot make brume allocate more than the file holds or parse
/// for long. Only a regular file is read. The file must not change while it is read.
///
/// # Errors
/// [`Error::Io`] when the file cannot be read; [`Error::Format`] for a file that is not a
/// regular one, a malformed, overlong or too deeply nested header, an unsupported dtype or rank, a file shorter than its header declares or one that changed while
/// it was read; [`Error::Unsupported`] when its values would exceed the memory budget.
pub fn read_npy(path: &Path) -> Result<Array> {
    let before = super::stamp(path)?;
    let file = super::open_regular(path)?;
    super::note_input(path);
    let file_len = file.metadata().map_err(|e| Error::io(path, e))?.len();
    let mut reader = std::io::BufReader::new(file);
    let (header, pos) = super::npy_header::read_header(path, &mut reader, file_len)?;
    let npy = npyz::NpyFile::with_header(header, &mut reader);
    let shape64 = npy.shape().to_vec();
    if shape64.len() > 8 {
        return Err(Error::format(
            path,
            format!("rank {} > 8 is not supported", shape64.len()),
        ));
    }
    let count = shape64
        .iter()
        .try_fold(1u64, |acc, &n| acc.checked_mul(n))
        .filter(|&n| n <= MAX_ELEMENTS)
        .ok_or_else(|| Error::format(path, format!("shape {shape64:?} is too large")))?;
    let descr = match npy.dtype() {
        npyz::DType::Plain(ts) => ts.to_string(),
        other => {
            return Err(Error::format(
                path,
                format!("dtype {other:?} is not a plain float; expected f2, f4 or f8"),
            ))
        }
    };
    let dtype = match &descr[1..] {
        "f2" => Dtype::F16,
        "f4" => Dtype::F32,
        "f8" => Dtype::F64,
        _ => {
            return Err(Error::format(
                path,
                format!("dtype {descr} is not supported; expected <f2, <f4 or <f8 (or big-endian)"),
            ))
        }
    };
    let need = count * dtype_bytes(dtype);
    if file_len.saturating_sub(pos) < need {
        return Err(Error::format(
            path,
            format!(
                "header declares shape {shape64:?} ({need} bytes of data) but the file holds only {}",
                file_len.saturating_sub(pos)
            ),
        ));
    }
    let fortran = npy.order() == npyz::Order::Fortran;
    // the file's values, their f64 copy and (Fortran order) the transposed copy
    let per_element = dtype_bytes(dtype) + if fortran { 16 } else { 8 };
    super::check_allocation(
        &format!("{}: reading shape {shape64:?}", path.display()),
        count.checked_mul(per_element),
    )?;
    let big_endian = descr.starts_with('>');
    drop(npy);
    let bad = |e: std::io::Error| Error::format(path, format!("cannot read data: {e}"));
    let data = read_values(&mut reader, count as usize, dtype, big_endian).map_err(bad)?;
    let shape: Vec<usize> = shape64.iter().map(|&n| n as usize).collect();
    let data = if fortran {
        fortran_to_c(&shape, data)
    } else {
        data
    };
    super::unchanged_since(path, before)?;
    Ok(Array { shape, data, dtype })
}

/// Reads `count` values of `dtype` (little- or big-endian) in blocks, widened to f64.
fn read_values(
    r: &mut impl std::io::Read,
    count: usize,
    dtype: Dtype,
    big_endian: bool,
) -> std::io::Result<Vec<f64>> {
    const BLOCK: usize = 8192;
    let size = dtype_bytes(dtype) as usize;
    let mut out = Vec::with_capacity(count);
    let mut buf = vec![0u8; BLOCK * size];
    let mut left = count;
    while left > 0 {
        let n = left.min(BLOCK);
        let bytes = &mut buf[..n * size];
        r.read_exact(bytes)?;
        match (dtype, big_endian) {
            (Dtype::F16, false) => out.extend(
                bytes
                    .chunks_exact(2)
                    .map(|b| half::f16::from_le_bytes([b[0], b[1]]).to_f64()),
            ),
            (Dtype::F16, true) => out.extend(
                bytes
                    .chunks_exact(2)
                    .map(|b| half::f16::from_be_bytes([b[0], b[1]]).to_f64()),
            ),
            (Dtype::F32, false) => out.extend(
                bytes
                    .chunks_exact(4)
                    .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64),
            ),
            (Dtype::F32, true) => out.extend(
                bytes
                    .chunks_exact(4)
                    .map(|b| f32::from_be_bytes([b[0], b[1], b[2], b[3]]) as f64),
            ),
            (Dtype::F64, false) => out.extend(
                bytes
                    .chunks_exact(8)
                    .map(|b| f64::from_le_bytes(b.try_into().expect("8 bytes"))),
            ),
            (Dtype::F64, true) => out.extend(
                bytes
                    .chunks_exact(8)
                    .map(|b| f64::from_be_bytes(b.try_into().expect("8 bytes"))),
            ),
        }
        left -= n;
    }
    Ok(out)
}

fn fortran_to_c(shape: &[usize], data: Vec<f64>) -> Vec<f64> {
    let n = data.len();
    let mut out = vec![0.0; n];
    for (flat_c, slot) in out.iter_mut().enumerate() {
        let idx = super::unravel(flat_c, shape);
        let mut flat_f = 0;
        for d in (0..shape.len()).rev() {
            flat_f = flat_f * shape[d] + idx[d];
        }
        *slot = data[flat_f];
    }
    out
}

/// Writes `data` (C-order, `shape`) as a little-endian `.npy` of the given precision,
/// atomically. Values are rounded to nearest-even when narrowed.
///
/// # Errors
/// [`Error::Shape`] when `data.len()` is not the product of `shape`; [`Error::Format`] for a
/// finite value beyond the precision's range (f16: 65504; f32: 3.4e38); [`Error::Io`] when the
/// file cannot be written (nothing is left at `path`).
pub fn write_npy(path: &Path, shape: &[usize], data: &[f64], dtype: Dtype) -> Result<()> {
    write_npy_map(path, shape, data, |v| v, dtype)
}

/// [`write_npy`] of `data` through `value` (an exact widening to f64, such as a wavelet
/// scalar's `to_f64`), without an f64 copy of the array: the same bytes as [`write_npy`] of
/// the widened values.
///
/// The header is npyz's (so the layout is exactly the one [`read_npy`] and NumPy read); the
/// values are converted and written in blocks.
///
/// # Errors
/// As [`write_npy`].
pub fn write_npy_map<T: Copy>(
    path: &Path,
    shape: &[usize],
    data: &[T],
    value: impl Fn(T) -> f64,
    dtype: Dtype,
) -> Result<()> {
    let n: usize = shape.iter().product();
    if n != data.len() {
        return Err(Error::Shape {
            what: path.display().to_string(),
            got: shape.to_vec(),
            expected: format!("{} elements", data.len()),
        });
    }
    let header = npy_header(shape, dtype).map_err(|e| Error::io(path, e))?;
    atomic_write(path, |w| {
        let io = |e: std::io::Error| Error::io(path, e);
        w.write_all(&header).map_err(io)?;
        const BLOCK: usize = 8192;
        let mut buf: Vec<u8> = Vec::with_capacity(BLOCK * 8);
        for (c, chunk) in data.chunks(BLOCK).enumerate() {
            // a finite value the narrower type cannot hold would be stored as ±inf: refuse (f64
            // stores every f64); checked block by block, just before the block is converted
            // (while it is in cache), so the first such element is the one named and the
            // temporary file is removed
            if dtype != Dtype::F64 {
                if let Some(i) = chunk.iter().position(|&v| {
                    let x = value(v);
                    x.is_finite() && !dtype.round(x).is_finite()
                }) {
                    let i = c * BLOCK + i;
                    return Err(Error::format(
                        path,
                        format!(
                            "element {:?} = {:e} exceeds the largest finite {dtype:?} value; refusing to store it as infinity",
                            super::unravel(i, shape),
                            value(data[i])
                        ),
                    ));
                }
            }
            // each value converted into its own fixed slot of the block (no per-value growth)
            let width = match dtype {
                Dtype::F16 => 2,
                Dtype::F32 => 4,
                Dtype::F64 => 8,
            };
            buf.resize(chunk.len() * width, 0);
            let slots = buf.chunks_exact_mut(width).zip(chunk);
            match dtype {
                Dtype::F16 => {
                    for (o, &v) in slots {
                        o.copy_from_slice(&half::f16::from_f64(value(v)).to_le_bytes());
                    }
                }
                Dtype::F32 => {
                    for (o, &v) in slots {
                        o.copy_from_slice(&(value(v) as f32).to_le_bytes());
                    }
                }
                Dtype::F64 => {
                    for (o, &v) in slots {
                        o.copy_from_slice(&value(v).to_le_bytes());
                    }
                }
            }
            w.write_all(&buf).map_err(io)?;
        }
        Ok(())
    })
}

/// The `.npy` header (magic, version, padded dictionary) npyz writes for a little-endian
/// C-order array of `shape` and `dtype`.
fn npy_header(shape: &[usize], dtype: Dtype) -> std::io::Result<Vec<u8>> {
    fn begin<T: npyz::AutoSerialize>(shape: &[u64], header: &mut Vec<u8>) -> std::io::Result<()> {
        // the writer is dropped unfinished: only the header it wrote on creation is kept
        drop(
            npyz::WriteOptions::<T>::new()
                .default_dtype()
                .shape(shape)
                .writer(header)
                .begin_nd()?,
        );
        Ok(())
    }
    let shape64: Vec<u64> = shape.iter().map(|&s| s as u64).collect();
    let mut header = Vec::new();
    match dtype {
        Dtype::F16 => begin::<half::f16>(&shape64, &mut header)?,
        Dtype::F32 => begin::<f32>(&shape64, &mut header)?,
        Dtype::F64 => begin::<f64>(&shape64, &mut header)?,
    }
    Ok(header)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reference: npyz's own element-by-element writer, the writer used before the block
    /// writer; the files must be the same bytes, header and data, in every precision.
    #[test]
    fn block_writer_matches_npyz_byte_for_byte() {
        let dir = tempfile::tempdir().unwrap();
        let mut g = crate::num::rng::Lcg(7);
        let mut data: Vec<f64> = (0..20_011).map(|_| g.range(-1e6, 1e6)).collect();
        data[..8].copy_from_slice(&[0.0, -0.0, 1e-310, -5e-324, 65504.0, 65520.0, 1e300, 3.0e-8]);
        for shape in [
            vec![20_011],
            vec![1, 20_011],
            vec![127, 1, 1, 1, 1, 1, 1, 1],
        ] {
            let n: usize = shape.iter().product();
            let d = &data[..n.min(data.len())];
            let shape64: Vec<u64> = shape.iter().map(|&s| s as u64).collect();
            for dt in [Dtype::F16, Dtype::F32, Dtype::F64] {
                // values the precision cannot hold are refused (not stored as infinity); the
                // bytes are compared on the data clamped to the precision's largest finite value
                let max = match dt {
                    Dtype::F16 => 65504.0,
                    Dtype::F32 => f32::MAX as f64,
                    Dtype::F64 => f64::MAX,
                };
                if dt != Dtype::F64 {
                    let e = write_npy(&dir.path().join("r.npy"), &shape, d, dt).unwrap_err();
                    assert!(e.to_string().contains("exceeds the largest finite"), "{e}");
                }
                let clamped: Vec<f64> = d.iter().map(|&v| v.clamp(-max, max)).collect();
                let d = &clamped[..];
                let mut want = Vec::new();
                match dt {
                    Dtype::F16 => {
                        let mut w = npyz::WriteOptions::<half::f16>::new()
                            .default_dtype()
                            .shape(&shape64)
                            .writer(&mut want)
                            .begin_nd()
                            .unwrap();
                        w.extend(d.iter().map(|&v| half::f16::from_f64(v))).unwrap();
                        w.finish().unwrap();
                    }
                    Dtype::F32 => {
                        let mut w = npyz::WriteOptions::<f32>::new()
                            .default_dtype()
                            .shape(&shape64)
                            .writer(&mut want)
                            .begin_nd()
                            .unwrap();
                        w.extend(d.iter().map(|&v| v as f32)).unwrap();
                        w.finish().unwrap();
                    }
                    Dtype::F64 => {
                        let mut w = npyz::WriteOptions::<f64>::new()
                            .default_dtype()
                            .shape(&shape64)
                            .writer(&mut want)
                            .begin_nd()
                            .unwrap();
                        w.extend(d.iter().copied()).unwrap();
                        w.finish().unwrap();
                    }
                }
                let p = dir.path().join("b.npy");
                write_npy(&p, &shape, d, dt).unwrap();
                assert_eq!(std::fs::read(&p).unwrap(), want, "{shape:?} {dt:?}");
                // through f32 storage widened on the fly: the bytes of the widened values
                let narrow: Vec<f32> = d.iter().map(|&v| v as f32).collect();
                let wide: Vec<f64> = narrow.iter().map(|&v| v as f64).collect();
                write_npy_map(&p, &shape, &narrow, f64::from, dt).unwrap();
                let q = dir.path().join("c.npy");
                write_npy(&q, &shape, &wide, dt).unwrap();
                assert_eq!(std::fs::read(&p).unwrap(), std::fs::read(&q).unwrap());
            }
        }
    }

    /// Reference: npyz's own reader (the reader used before the block reader), on files of
    /// both byte orders and every precision, with values that cross a block boundary.
    #[test]
    fn block_reader_matches_npyz() {
        let dir = tempfile::tempdir().unwrap();
        let mut g = crate::num::rng::Lcg(11);
        let n = 20_003;
        for (descr, size) in [
            ("<f2", 2),
            (">f2", 2),
            ("<f4", 4),
            (">f4", 4),
            ("<f8", 8),
            (">f8", 8),
        ] {
            let mut header =
                format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': ({n},), }}");
            while (10 + header.len() + 1) % 64 != 0 {
                header.push(' ');
            }
            header.push('\n');
            let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
            bytes.extend_from_slice(&(header.len() as u16).to_le_bytes());
            bytes.extend_from_slice(header.as_bytes());
            for _ in 0..n * size {
                // random bits, but no NaN/inf patterns needed: any finite or not, both readers
                // must agree bit for bit
                bytes.push((g.f() * 256.0) as u8);
            }
            let p = dir.path().join("r.npy");
            std::fs::write(&p, &bytes).unwrap();
            let want: Vec<f64> = {
                let npy = npyz::NpyFile::new(&bytes[..]).unwrap();
                match size {
                    2 => npy
                        .into_vec::<half::f16>()
                        .unwrap()
                        .into_iter()
                        .map(|v| v.to_f64())
                        .collect(),
                    4 => npy
                        .into_vec::<f32>()
                        .unwrap()
                        .into_iter()
                        .map(f64::from)
                        .collect(),
                    _ => npy.into_vec::<f64>().unwrap(),
                }
            };
            let got = read_npy(&p).unwrap();
            assert_eq!(got.shape, vec![n]);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&got.data), bits(&want), "{descr}");
        }
    }

    #[test]
    fn npy_round_trip_all_precisions() {
        let dir = tempfile::tempdir().unwrap();
        let data: Vec<f64> = (0..24).map(|i| i as f64 * 0.25 - 3.0).collect();
        for dt in [Dtype::F16, Dtype::F32, Dtype::F64] {
            let p = dir.path().join(format!("{dt:?}.npy"));
            write_npy(&p, &[2, 3, 4], &data, dt).unwrap();
            let a = read_npy(&p).unwrap();
            assert_eq!(a.shape, vec![2, 3, 4]);
            assert_eq!(a.dtype, dt);
            // all values are multiples of 1/4 below 8: exact in every precision
            assert_eq!(a.data, data);
        }
    }

    #[test]
    fn truncated_npy_is_refused_before_allocation() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.npy");
        write_npy(&p, &[4, 4], &[1.0; 16], Dtype::F64).unwrap();
        let mut bytes = std::fs::read(&p).unwrap();
        bytes.truncate(bytes.len() - 8);
        std::fs::write(&p, &bytes).unwrap();
        let e = read_npy(&p).unwrap_err().to_string();
        assert!(e.contains("holds only"), "{e}");
    }

    #[test]
    fn garbage_is_a_format_error() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.npy");
        std::fs::write(&p, b"hello world, not numpy").unwrap();
        assert!(matches!(read_npy(&p), Err(Error::Format { .. })));
        assert!(matches!(
            read_npy(&dir.path().join("missing.npy")),
            Err(Error::Io { .. })
        ));
    }

    #[test]
    fn fortran_order_is_transposed() {
        // hand-made header: 2x3 f64 in Fortran order holding column-major 0..6
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("f.npy");
        let mut header = "{'descr': '<f8', 'fortran_order': True, 'shape': (2, 3), }".to_string();
        while (10 + header.len() + 1) % 64 != 0 {
            header.push(' ');
        }
        header.push('\n');
        let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
        bytes.extend_from_slice(&(header.len() as u16).to_le_bytes());
        bytes.extend_from_slice(header.as_bytes());
        for v in [0.0f64, 1.0, 2.0, 3.0, 4.0, 5.0] {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
        std::fs::write(&p, &bytes).unwrap();
        let a = read_npy(&p).unwrap();
        // Fortran data 0..6 for shape (2,3): a[i][j] = i + 2j
        assert_eq!(a.data, vec![0.0, 2.0, 4.0, 1.0, 3.0, 5.0]);
    }
}
