//! The EDMD sums of one chunk of transitions: the upper triangle of
//! `Z^T Z` for the rows `z = [psi(x, u), x' - x]`, which holds both
//! `G = sum psi psi^T` (symmetric, so only i <= j is formed) and
//! `A = sum psi (x' - x)^T` (and, against a column of ones, `sum psi`).
//!
//! Rows are evaluated into a column-major (structure-of-arrays) block of
//! [`BLOCK`] samples, then a register-tiled kernel sweeps tiles of 4 x 3
//! entries of `Z^T Z` over the block, 4 samples per vector lane group: one
//! FMA per entry and sample, no packing, no lower triangle, and 7 loads per
//! 12 FMAs. Each lane keeps its own partial sum for the whole chunk; lanes
//! are combined once at the end in a fixed order, so the result depends only
//! on the chunk's data (never on threads or timing).

use nalgebra::DMatrix;

use crate::koopman::basis::Basis;
use crate::scene::{ACTION_DIM, STATE_DIM};

const _: () = assert!(TC == 3, "kernel_avx2 loads exactly 3 columns");

/// Samples per column-major block (a multiple of [`LANES`]); 36 columns of
/// 128 f64 are 36 KiB, and one tile touches 7 columns (7 KiB) of it.
pub(super) const BLOCK: usize = 128;
/// Samples per vector (AVX2 holds 4 f64).
const LANES: usize = 4;
/// Rows per register tile.
const TR: usize = 4;
/// Columns per register tile (TR * TC = 12 accumulators + 4 operands fit the
/// 16 vector registers).
const TC: usize = 3;
/// Accumulators per tile.
const TILE: usize = TR * TC;

/// Sums of one chunk (G and A unnormalised).
#[derive(Debug, Clone)]
pub(super) struct ChunkSums {
    pub g: DMatrix<f64>,
    pub a: DMatrix<f64>,
    pub sum_psi: Vec<f64>,
    pub n: usize,
}

/// Which tiles of `Z^T Z` are needed for a basis of `d` terms.
struct Layout {
    d: usize,
    /// Columns of z that carry data: psi (d), x' - x (STATE_DIM), ones.
    m: usize,
    /// Padded column count (extra columns stay zero).
    width: usize,
    /// (first row, first column) of each tile.
    tiles: Vec<(usize, usize)>,
}

impl Layout {
    fn new(d: usize) -> Self {
        let m = d + STATE_DIM + 1;
        let width = m.div_ceil(TC) * TC;
        let width = width.max(d.div_ceil(TR) * TR);
        let mut tiles = Vec::new();
        // Every entry (i, j) with i <= j, i < d lies in the tile of row
        // floor(i/TR)*TR and column floor(j/TC)*TC, which satisfies c + TC > r.
        for r in (0..d).step_by(TR) {
            for c in (0..width).step_by(TC) {
                if c + TC > r {
                    tiles.push((r, c));
                }
            }
        }
        Layout { d, m, width, tiles }
    }
}

/// Accumulates transitions `t0..t1` of one trajectory (flat row-major
/// `states` (T+1, 6) and `actions` (T, 2)).
pub(super) fn accumulate(
    basis: &dyn Basis,
    states: &[f64],
    actions: &[f64],
    t0: usize,
    t1: usize,
) -> ChunkSums {
    let d = basis.dim();
    let lay = Layout::new(d);
    let mut z = vec![0.0; lay.width * BLOCK];
    let mut acc = vec![[0.0; LANES]; lay.tiles.len() * TILE];
    // The ones column gives sum_psi as entries of Z^T Z.
    z[(lay.m - 1) * BLOCK..lay.m * BLOCK].fill(1.0);
    let mut t = t0;
    while t < t1 {
        let rows = (t1 - t).min(BLOCK);
        basis.eval_columns(
            &states[t * STATE_DIM..(t + rows) * STATE_DIM],
            &actions[t * ACTION_DIM..(t + rows) * ACTION_DIM],
            rows,
            &mut z[..d * BLOCK],
            BLOCK,
        );
        for i in 0..STATE_DIM {
            let col = &mut z[(d + i) * BLOCK..(d + i) * BLOCK + rows];
            let xs = &states[t * STATE_DIM + i..];
            for (r, v) in col.iter_mut().enumerate() {
                *v = xs[(r + 1) * STATE_DIM] - xs[r * STATE_DIM];
            }
        }
        let used = rows.div_ceil(LANES) * LANES;
        if rows < used {
            // A short block is always the last of the chunk: zero the samples
            // past its end (ones column included) so they add nothing.
            for j in 0..lay.m {
                z[j * BLOCK + rows..j * BLOCK + used].fill(0.0);
            }
        }
        kernel(&z, &lay.tiles, &mut acc, used);
        t += rows;
    }
    let mut g = DMatrix::zeros(d, d);
    let mut sum_psi = vec![0.0; d];
    let mut a = DMatrix::zeros(d, STATE_DIM);
    for (ti, &(r, c)) in lay.tiles.iter().enumerate() {
        for ii in 0..TR {
            for jj in 0..TC {
                let (i, j) = (r + ii, c + jj);
                if i >= lay.d || j >= lay.m || i > j {
                    continue;
                }
                let l = acc[ti * TILE + ii * TC + jj];
                let v = (l[0] + l[1]) + (l[2] + l[3]);
                if j == lay.m - 1 {
                    sum_psi[i] = v;
                } else if j < d {
                    g[(i, j)] = v;
                    g[(j, i)] = v;
                } else {
                    a[(i, j - d)] = v;
                }
            }
        }
    }
    ChunkSums {
        g,
        a,
        sum_psi,
        n: t1 - t0,
    }
}

/// Runs the tile sweep over the first `n` samples (a multiple of LANES) of
/// the block `z`, with the fastest kernel this CPU supports.
fn kernel(z: &[f64], tiles: &[(usize, usize)], acc: &mut [[f64; LANES]], n: usize) {
    assert!(n <= BLOCK && n.is_multiple_of(LANES) && acc.len() == tiles.len() * TILE);
    let width = z.len() / BLOCK;
    assert!(tiles
        .iter()
        .all(|&(r, c)| r + TR <= width && c + TC <= width));
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: the CPU supports AVX2 and FMA (checked above), and
            // every load stays inside `z` (the asserts above: rows r..r+TR
            // and columns c..c+TC are < width, samples < n <= BLOCK).
            unsafe { kernel_avx2(z, tiles, acc, n) };
            return;
        }
    }
    kernel_portable(z, tiles, acc, n);
}

/// Portable kernel (same tiling, separate multiply and add).
fn kernel_portable(z: &[f64], tiles: &[(usize, usize)], acc: &mut [[f64; LANES]], n: usize) {
    for (ti, &(r, c)) in tiles.iter().enumerate() {
        let s = &mut acc[ti * TILE..(ti + 1) * TILE];
        for k in (0..n).step_by(LANES) {
            for ii in 0..TR {
                let ri = &z[(r + ii) * BLOCK + k..(r + ii) * BLOCK + k + LANES];
                for jj in 0..TC {
                    let cj = &z[(c + jj) * BLOCK + k..(c + jj) * BLOCK + k + LANES];
                    let e = &mut s[ii * TC + jj];
                    for l in 0..LANES {
                        e[l] += ri[l] * cj[l];
                    }
                }
            }
        }
    }
}

/// AVX2 + FMA kernel: 12 accumulators in registers per tile.
///
/// # Safety
/// The CPU must support AVX2 and FMA, and for every tile (r, c) the rows
/// `r..r+TR` and columns `c..c+TC` must lie inside `z` (width * BLOCK values),
/// with `n <= BLOCK`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn kernel_avx2(z: &[f64], tiles: &[(usize, usize)], acc: &mut [[f64; LANES]], n: usize) {
    use std::arch::x86_64::*;
    let base = z.as_ptr();
    for (ti, &(r, c)) in tiles.iter().enumerate() {
        let s = &mut acc[ti * TILE..(ti + 1) * TILE];
        let mut v = [_mm256_setzero_pd(); TILE];
        for e in 0..TILE {
            v[e] = _mm256_loadu_pd(s[e].as_ptr());
        }
        let pr = base.add(r * BLOCK);
        let pc = base.add(c * BLOCK);
        let mut k = 0;
        while k < n {
            let c0 = _mm256_loadu_pd(pc.add(k));
            let c1 = _mm256_loadu_pd(pc.add(BLOCK + k));
            let c2 = _mm256_loadu_pd(pc.add(2 * BLOCK + k));
            for ii in 0..TR {
                let ri = _mm256_loadu_pd(pr.add(ii * BLOCK + k));
                v[ii * TC] = _mm256_fmadd_pd(ri, c0, v[ii * TC]);
                v[ii * TC + 1] = _mm256_fmadd_pd(ri, c1, v[ii * TC + 1]);
                v[ii * TC + 2] = _mm256_fmadd_pd(ri, c2, v[ii * TC + 2]);
            }
            k += LANES;
        }
        for e in 0..TILE {
            _mm256_storeu_pd(s[e].as_mut_ptr(), v[e]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn portable_kernel_matches_the_dispatched_one() {
        let lay = Layout::new(25);
        let z: Vec<f64> = (0..lay.width * BLOCK)
            .map(|k| ((k * 7919 % 1009) as f64 - 504.0) / 100.0)
            .collect();
        let mut fast = vec![[0.0; LANES]; lay.tiles.len() * TILE];
        let mut slow = fast.clone();
        kernel(&z, &lay.tiles, &mut fast, BLOCK - LANES);
        kernel_portable(&z, &lay.tiles, &mut slow, BLOCK - LANES);
        for (f, s) in fast.iter().flatten().zip(slow.iter().flatten()) {
            assert!((f - s).abs() <= 1e-12 * s.abs().max(1.0), "{f} vs {s}");
        }
    }
}
