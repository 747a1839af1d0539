//! Integral patches (thesis 8.3.2.2): exact arc-length integrals of the 2D basis functions
//! φφ, φψ, ψφ, ψψ along segments, and the thesis' sampled patch tables with their texture
//! layout.
//!
//! - [`exact`]: [`segment_pieces`] — a basis function along a segment as polynomial pieces in
//!   the segment's parameter, the primitive the exact fog integrators build on — and
//!   [`segment_integral`], the exact integral, optionally restricted to one unit cell, with its
//!   stated error bound ([`segment_integral_bound`]).
//! - [`table`]: [`PatchTable`], the sampled patches of 8.3.2.2 as one f32 texture, its
//!   [`PatchTable::lookup`] (what Algorithm 9's shader does per cell), its exact counterpart
//!   [`exact_patch`] (same arguments, no sampling; [`cell_patch_integrals`] gives all patches of
//!   a cell segment in one pass), its EXR file, and [`table::table_error`], the measured error
//!   of the table against the exact integral.
//!
//! # Function coordinates
//! A 2D basis function `f(x)·g(y)` ([`Product`]) is taken in its own units: x is the first
//! factor's variable, y the second's, the support starts at the origin (φ = N_m on `[0, m]`,
//! ψ_m on `[0, 2m − 1]`), knot intervals are half-open (`[k, k+1)` for φ, `[k/2, (k+1)/2)` for
//! ψ) so a segment on a knot line takes the value of the + side. A patch is one unit cell
//! `[i, i+1) × [j, j+1)` of the support. In a fog level of cell size `h`, the function attached
//! to coefficient `(p, q)` (p along world x, q along world z: the fogmap's `C[q][p]`, rows along
//! z) is `f((X − X0)/h − p)·g((Z − Z0)/h − q)`, so the patch `(r, s)` of it is the grid cell
//! `(p + r, q + s)`: eq. 8.18's `d_{p−r, q−s}` uses patch `(r, s)` in cell `(p, q)`, with the
//! cell-local entry and exit points of the ray in that cell.
//!
//! # The patch-table contract (8.3.2.2, 8.3.3)
//! The thesis is ambiguous on several points (see `notes/errata.md`, "Patch integrals"); brume
//! fixes them as follows, and a GPU port reading `brume patch table` output must follow the
//! same rules.
//!
//! 1. **Patches.** s1 = m (φ's support in cells) and s2 = 2m − 1 (ψ's). Product φφ has s1×s1
//!    patches, φψ s1×s2 (s1 along x, s2 along y), ψφ s2×s1, ψψ s2×s2: s1² + s1·s2 + s2·s1 + s2²
//!    = (s1 + s2)² patches in all.
//! 2. **Samples.** n ≥ 2 samples per axis at the cell-local positions `u_a = a/(n − 1)`,
//!    `a = 0..n−1`: a regular grid over the *closed* cell, corners and border included (8.3.2.2
//!    says "within" the cell; 8.3.3 needs entry and exit points on the border: with the border
//!    in the grid, an entry point on an edge snaps to a sample on that same edge). The n×n
//!    samples of a patch are indexed `(a, b)`, a along x, b along y.
//! 3. **Entries.** The entry of patch P for start sample `(a, b)` and end sample `(c, d)` is the
//!    exact arc-length integral, along the straight segment from `(i + u_a, j + u_b)` to
//!    `(i + u_c, j + u_d)`, of P's function as the polynomial pieces of the *closed* cell
//!    `[i, i+1] × [j, j+1]` ([`closed_cell_integral`]), rounded to f32. On the cell's lower and
//!    left edges that is the function's value (half-open rule); on its upper and right edges it
//!    is the limit from inside the cell — equal to the value for m ≥ 2, where φ and ψ are
//!    continuous, and the cell's own constant for Haar — so a ray that merely *snaps* onto the
//!    upper or right edge is not lost (storing the half-open value, 0 there, made the table's
//!    worst-case error independent of n; see `notes/errata.md`). `(a, b) = (c, d)` stores 0. A
//!    traversal visits a ray lying exactly on a cell edge in one cell only, so nothing is
//!    counted twice.
//! 4. **Units.** Arc length in cell units (a cell side is 1), for a unit coefficient: a shader
//!    multiplies the texel by the coefficient and by the level's cell size in world units.
//! 5. **Snapping.** An entry or exit point with cell-local coordinates `(u, v) ∈ [0, 1]²` uses
//!    the sample `(snap(u), snap(v))`, `snap(u) = clamp(floor(u·(n − 1) + ½), 0, n − 1)`, each
//!    axis independently (GLSL: `clamp(int(floor(u * float(n - 1) + 0.5)), 0, n - 1)`); ties go
//!    up. No interpolation between samples (the thesis does none).
//! 6. **Texel address.** The thesis' "(a·b, c·d)" is read as mixed-radix digits: within a
//!    patch's block, column `a·n + b` (start sample) and row `c·n + d` (end sample), n² × n²
//!    texels per block.
//! 7. **Blocks.** The texture is a (s1 + s2) × (s1 + s2) grid of blocks; patch `(i, j)` of a
//!    function whose x factor is φ sits in block column `bx = i`, ψ in `bx = s1 + i`; its y
//!    factor φ gives block row `by = j`, ψ gives `by = s1 + j`. So φφ fills the top-left s1×s1
//!    blocks, φψ the bottom-left, ψφ the top-right, ψψ the bottom-right (top = low rows). Texel
//!    `(col, row) = (bx·n² + a·n + b, by·n² + c·n + d)`; side `(s1 + s2)·n²`.
//! 8. **File.** `brume patch table` writes an OpenEXR image, one f32 channel `R`, width = height
//!    = side, lossless compression; EXR line `row` (line 0 is the first in the file, the top in
//!    an image viewer) holds texture row `row`. With `--precision f16` every texel is first
//!    rounded to half precision ([`PatchTable::rounded`]), for an R16F texture; the file stays
//!    f32.
//! 9. **GPU upload and sampling.** Upload the lines in file order with no vertical flip
//!    (OpenGL: `glTexImage2D` puts the first line at t = 0; Vulkan/D3D/Metal put it at v = 0),
//!    so texel `(col, row)` is at integer coordinates `(col, row)`: read it with
//!    `texelFetch(tex, ivec2(col, row), 0)`, or sample at `((col + ½)/side, (row + ½)/side)`
//!    with **nearest** filtering, no mipmaps, clamp-to-edge. Bilinear filtering mixes
//!    neighbouring entries that belong to unrelated (start, end) pairs and must not be used. A
//!    loader that flips images vertically (to make them upright in OpenGL) must use
//!    `side − 1 − row` instead.
//!
//! In GLSL (`n`, `s1` uniforms; `bx`, `by` from rule 7; entry and exit in cell-local
//! coordinates):
//!
//! ```glsl
//! float patchIntegral(sampler2D table, int bx, int by, vec2 entry, vec2 exit) {
//!     ivec2 e = clamp(ivec2(floor(entry * float(n - 1) + 0.5)), 0, n - 1);
//!     ivec2 x = clamp(ivec2(floor(exit * float(n - 1) + 0.5)), 0, n - 1);
//!     int n2 = n * n;
//!     return texelFetch(table, ivec2(bx * n2 + e.x * n + e.y, by * n2 + x.x * n + x.y), 0).r;
//! }
//! ```
//!
//! brume snaps in f64; a shader snapping in f32 can pick the other sample when
//! `u·(n − 1) + ½` is within f32 rounding of an integer (a point within ~1e-7 of the midpoint
//! between two samples), so diffs against a GPU port should expect rare one-sample differences.
//!
//! [`PatchTable::lookup`] implements rules 5–7 on the in-memory table; `PatchTable::read_exr`
//! reads a table back (from brume or from a GPU pipeline) and checks its size.

pub mod exact;
pub mod table;

pub use exact::{
    cell_patch_integrals, check_segment, closed_cell_integral, closed_cell_pieces_into,
    integral_of_pieces, pieces_into, segment_integral, segment_integral_bound, segment_pieces,
    AxisFunction, Piece, Product,
};
pub use table::{
    exact_patch, sample_position, snap, snapped_value, table_error, table_error_at, Patch,
    PatchTable, TableError,
};
