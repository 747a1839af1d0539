//! The `.npy` header, checked before it is parsed: its declared length against the file's
//! length and [`MAX_NPY_HEADER`], its bracket nesting against [`MAX_NPY_HEADER_DEPTH`]. The
//! dictionary itself is then parsed by npyz, whose Python-literal grammar takes time
//! exponential in the nesting depth.

use crate::error::{Error, Result};
use std::io::Read;
use std::path::Path;

/// Largest `.npy` header (the dictionary after the magic, version and length fields) brume
/// reads, in bytes: NumPy's own default cap (`numpy.lib.format._MAX_HEADER_SIZE`). The header
/// of a plain float array of rank 8 takes under 200 bytes.
pub const MAX_NPY_HEADER: u64 = 10_000;

/// Deepest bracket nesting (`(`, `[`, `{`, counted inside strings too) a `.npy` header may
/// have. A plain float array's header nests 2 deep (the dictionary and its `shape` tuple);
/// structured dtypes, which brume refuses anyway, nest a few levels more.
pub const MAX_NPY_HEADER_DEPTH: usize = 8;

/// Reads the header of the `.npy` file `path` (of `file_len` bytes) from `r`, positioned at
/// the file's start, leaving `r` at the first data byte. Returns npyz's header and the number
/// of bytes it took (the data's offset in the file).
///
/// # Errors
/// [`Error::Io`] when the file cannot be read; [`Error::Format`] naming the file when it is
/// not a `.npy` file, its header is longer than [`MAX_NPY_HEADER`] or than the file, nests
/// deeper than [`MAX_NPY_HEADER_DEPTH`], or is not a valid header.
pub(super) fn read_header(
    path: &Path,
    r: &mut impl Read,
    file_len: u64,
) -> Result<(npyz::NpyHeader, u64)> {
    let bad = |what: String| Error::format(path, format!("not a valid .npy file: {what}"));
    let mut pre = vec![0u8; 8];
    read_exact(path, r, &mut pre, "the magic string and version")?;
    if &pre[..6] != b"\x93NUMPY" {
        return Err(bad("magic not found for NPY file".into()));
    }
    let field = match pre[6] {
        1 => 2,
        2 | 3 => 4,
        v => return Err(bad(format!("unsupported version {v}.{}", pre[7]))),
    };
    let mut len = [0u8; 4];
    read_exact(path, r, &mut len[..field], "the header length")?;
    pre.extend_from_slice(&len[..field]);
    let header_len = u64::from(u32::from_le_bytes(len));
    let offset = 8 + field as u64 + header_len;
    if header_len > MAX_NPY_HEADER {
        return Err(bad(format!(
            "the header declares {header_len} bytes, more than the {MAX_NPY_HEADER} a .npy header may have"
        )));
    }
    if offset > file_len {
        return Err(bad(format!(
            "the header declares {header_len} bytes but the file holds only {file_len} bytes in all"
        )));
    }
    let start = pre.len();
    pre.resize(start + header_len as usize, 0);
    read_exact(path, r, &mut pre[start..], "the header")?;
    let depth = nesting_depth(&pre[start..]);
    if depth > MAX_NPY_HEADER_DEPTH {
        return Err(bad(format!(
            "the header nests brackets {depth} deep, more than {MAX_NPY_HEADER_DEPTH} (a plain float array's header nests 2)"
        )));
    }
    let header = npyz::NpyHeader::from_reader(&pre[..]).map_err(|e| bad(e.to_string()))?;
    Ok((header, offset))
}

fn read_exact(path: &Path, r: &mut impl Read, buf: &mut [u8], what: &str) -> Result<()> {
    r.read_exact(buf).map_err(|e| match e.kind() {
        std::io::ErrorKind::UnexpectedEof => Error::format(
            path,
            format!("not a valid .npy file: the file ends inside {what}"),
        ),
        _ => Error::io(path, e),
    })
}

/// The deepest nesting of `(`, `[` and `{` in `text` (strings are not skipped, so this never
/// counts less than a parser sees; a closing bracket below depth 0 is left to the parser).
fn nesting_depth(text: &[u8]) -> usize {
    let (mut depth, mut deepest) = (0usize, 0usize);
    for &b in text {
        match b {
            b'(' | b'[' | b'{' => {
                depth += 1;
                deepest = deepest.max(depth);
            }
            b')' | b']' | b'}' => depth = depth.saturating_sub(1),
            _ => {}
        }
    }
    deepest
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::{Duration, Instant};

    /// A version-`version` `.npy` file holding `dict` as its header (padded like NumPy's) and
    /// `data` after it.
    fn npy(version: u8, dict: &str, data: &[u8]) -> Vec<u8> {
        let field = if version == 1 { 2 } else { 4 };
        // spaces and a newline end the header so the data start at a multiple of 64
        let pad = " ".repeat(63 - (8 + field + dict.len()) % 64);
        let header = format!("{dict}{pad}\n");
        let mut bytes = b"\x93NUMPY".to_vec();
        bytes.extend_from_slice(&[version, 0]);
        let len = (header.len() as u32).to_le_bytes();
        bytes.extend_from_slice(&len[..field]);
        bytes.extend_from_slice(header.as_bytes());
        bytes.extend_from_slice(data);
        bytes
    }

    fn header_of(bytes: &[u8]) -> Result<(npyz::NpyHeader, u64)> {
        read_header(Path::new("x.npy"), &mut &bytes[..], bytes.len() as u64)
    }

    fn message(r: Result<(npyz::NpyHeader, u64)>) -> String {
        match r {
            Ok(_) => panic!("accepted"),
            Err(e) => e.to_string(),
        }
    }

    /// Reference: the offsets by the format's definition (8 bytes of magic and version, a
    /// 2- or 4-byte length, then the header), for headers NumPy would write.
    #[test]
    fn valid_headers_parse_and_end_where_the_data_begin() {
        let dict = "{'descr': '<f8', 'fortran_order': False, 'shape': (2, 3), }";
        for version in [1u8, 2, 3] {
            let bytes = npy(version, dict, &[0; 48]);
            let (h, offset) = header_of(&bytes).unwrap();
            assert_eq!(offset as usize, bytes.len() - 48);
            assert_eq!(offset % 64, 0);
            let npy = npyz::NpyFile::with_header(h, &[0u8; 48][..]);
            assert_eq!(npy.shape(), &[2, 3]);
        }
        assert_eq!(nesting_depth(dict.as_bytes()), 2);
    }

    /// A header length of 0xFFFFFFF0 in a 20-byte file: refused on the declared length, before
    /// anything of that size is allocated.
    #[test]
    fn a_forged_header_length_is_refused_before_allocating() {
        let mut bytes = b"\x93NUMPY\x02\x00".to_vec();
        bytes.extend_from_slice(&0xFFFF_FFF0u32.to_le_bytes());
        bytes.extend_from_slice(&[b' '; 8]);
        assert_eq!(bytes.len(), 20);
        let m = message(header_of(&bytes));
        assert!(m.contains("x.npy") && m.contains("4294967280 bytes"), "{m}");
        assert!(m.contains("10000"), "{m}");
        // within the cap but longer than the file
        let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
        bytes.extend_from_slice(&9000u16.to_le_bytes());
        bytes.extend_from_slice(b"{'descr': '<f8'");
        let m = message(header_of(&bytes));
        assert!(
            m.contains("9000 bytes") && m.contains("only 25 bytes"),
            "{m}"
        );
        // cut inside the length field
        let m = message(header_of(b"\x93NUMPY\x02\x00\x10"));
        assert!(m.contains("ends inside the header length"), "{m}");
    }

    /// 26 nested lists (the 2.2 KB file that took more than 10 s to parse) and deeper: refused
    /// at once, on the depth; 8 levels, the most allowed, still parse (as a refused dtype)
    /// quickly.
    #[test]
    fn deeply_nested_headers_are_refused_in_linear_time() {
        for (open, close) in [("[", "]"), ("(", ")"), ("{", "}"), ("[(", ")]")] {
            for depth in [26usize, 1000] {
                let dict = format!(
                    "{{'descr': {}1{}, 'fortran_order': False, 'shape': (2,), }}",
                    open.repeat(depth),
                    close.repeat(depth)
                );
                let bytes = npy(1, &dict, &[0; 16]);
                let t = Instant::now();
                let m = message(header_of(&bytes));
                assert!(t.elapsed() < Duration::from_secs(1));
                assert!(m.contains("x.npy") && m.contains("nests brackets"), "{m}");
            }
        }
        let dict = format!(
            "{{'descr': {}'<f8'{}, 'fortran_order': False, 'shape': (2,), }}",
            "[".repeat(7),
            "]".repeat(7)
        );
        let t = Instant::now();
        let _ = header_of(&npy(1, &dict, &[0; 16]));
        assert!(t.elapsed() < Duration::from_secs(1));
    }
}
