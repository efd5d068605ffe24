//! Small dense f32 matrix products for the convolutions (row-major slices), register-blocked:
//! a tile of 4 rows × 16 columns of C stays in registers while the shared dimension streams by,
//! so every loaded value of B feeds four multiply–adds and C is loaded and stored once per tile
//! instead of once per term. On x86-64 with AVX2 the same code is compiled a second time for
//! 8-wide vectors and picked at run time.
//!
//! The order of every sum is fixed by the code, independent of the vector width and the tiling
//! (no fused or reordered arithmetic): in [`gemm_nn`] and [`gemm_tn`] each element of C adds its
//! terms one after the other in the order of the shared index, exactly like the naive triple
//! loop; in [`gemm_nt`] each element is a dot product summed in 8 lanes and reduced in a fixed
//! tree. Both code paths therefore give the same bits.

/// Rows of C per tile.
const R: usize = 4;
/// Columns of C per tile.
const W: usize = 16;

/// One tile of `C += A·B`: rows `rows` of C (each given by a closure that yields the `R'` values
/// of A in column `p`), columns `j0..j0 + WW`.
#[inline(always)]
fn tile<const RR: usize, const WW: usize>(
    k: usize,
    a_col: impl Fn(usize) -> [f32; RR],
    b: &[f32],
    ldb: usize,
    c: &mut [f32],
    ldc: usize,
    j0: usize,
) {
    let mut acc = [[0f32; WW]; RR];
    for (i, row) in acc.iter_mut().enumerate() {
        row.copy_from_slice(&c[i * ldc + j0..][..WW]);
    }
    for p in 0..k {
        let bp: &[f32; WW] = b[p * ldb + j0..][..WW].try_into().expect("WW wide");
        let av = a_col(p);
        for i in 0..RR {
            for j in 0..WW {
                acc[i][j] += av[i] * bp[j];
            }
        }
    }
    for (i, row) in acc.iter().enumerate() {
        c[i * ldc + j0..][..WW].copy_from_slice(row);
    }
}

/// All columns of a block of `RR` rows of C.
#[inline(always)]
fn row_block<const RR: usize>(
    k: usize,
    n: usize,
    a_col: impl Fn(usize) -> [f32; RR] + Copy,
    b: &[f32],
    c: &mut [f32],
) {
    let mut j = 0;
    while j + W <= n {
        tile::<RR, W>(k, a_col, b, n, c, n, j);
        j += W;
    }
    if j + 8 <= n {
        tile::<RR, 8>(k, a_col, b, n, c, n, j);
        j += 8;
    }
    while j < n {
        tile::<RR, 1>(k, a_col, b, n, c, n, j);
        j += 1;
    }
}

#[inline(always)]
fn nn_body(m: usize, k: usize, n: usize, a: &[f32], b: &[f32], c: &mut [f32]) {
    let mut i = 0;
    while i + R <= m {
        let rows: [&[f32]; R] = std::array::from_fn(|r| &a[(i + r) * k..][..k]);
        row_block::<R>(
            k,
            n,
            |p| std::array::from_fn(|r| rows[r][p]),
            b,
            &mut c[i * n..],
        );
        i += R;
    }
    while i < m {
        let row = &a[i * k..][..k];
        row_block::<1>(k, n, |p| [row[p]], b, &mut c[i * n..]);
        i += 1;
    }
}

#[inline(always)]
fn tn_body(m: usize, n: usize, k: usize, a: &[f32], b: &[f32], c: &mut [f32]) {
    let mut i = 0;
    while i + R <= m {
        row_block::<R>(
            k,
            n,
            |p| a[p * m + i..][..R].try_into().expect("R wide"),
            b,
            &mut c[i * n..],
        );
        i += R;
    }
    while i < m {
        row_block::<1>(k, n, |p| [a[p * m + i]], b, &mut c[i * n..]);
        i += 1;
    }
}

/// Dot products of `RR` rows of A with `CC` rows of B (length k each), added to C.
#[inline(always)]
fn dot_tile<const RR: usize, const CC: usize>(
    k: usize,
    a: [&[f32]; RR],
    b: [&[f32]; CC],
    c: &mut [f32],
    ldc: usize,
    j0: usize,
) {
    let mut acc = [[[0f32; 8]; CC]; RR];
    let chunks = k / 8;
    for q in 0..chunks {
        let av: [&[f32; 8]; RR] =
            std::array::from_fn(|r| a[r][q * 8..][..8].try_into().expect("8 wide"));
        let bv: [&[f32; 8]; CC] =
            std::array::from_fn(|s| b[s][q * 8..][..8].try_into().expect("8 wide"));
        for r in 0..RR {
            for s in 0..CC {
                for l in 0..8 {
                    acc[r][s][l] += av[r][l] * bv[s][l];
                }
            }
        }
    }
    for r in 0..RR {
        for s in 0..CC {
            let x = &acc[r][s];
            let mut tail = 0f32;
            for p in chunks * 8..k {
                tail += a[r][p] * b[s][p];
            }
            c[r * ldc + j0 + s] +=
                ((x[0] + x[4]) + (x[1] + x[5])) + ((x[2] + x[6]) + (x[3] + x[7])) + tail;
        }
    }
}

#[inline(always)]
fn nt_body(m: usize, n: usize, k: usize, a: &[f32], b: &[f32], c: &mut [f32]) {
    const RA: usize = 2;
    const CB: usize = 4;
    let brow = |j: usize| &b[j * k..][..k];
    let mut i = 0;
    while i < m {
        let rr = (m - i).min(RA);
        let mut j = 0;
        while j < n {
            let cc = (n - j).min(CB);
            let ci = &mut c[i * n..];
            if rr == RA && cc == CB {
                let ar: [&[f32]; RA] = std::array::from_fn(|r| &a[(i + r) * k..][..k]);
                let br: [&[f32]; CB] = std::array::from_fn(|s| brow(j + s));
                dot_tile::<RA, CB>(k, ar, br, ci, n, j);
            } else {
                for r in 0..rr {
                    for s in 0..cc {
                        dot_tile::<1, 1>(
                            k,
                            [&a[(i + r) * k..][..k]],
                            [brow(j + s)],
                            &mut ci[r * n..],
                            n,
                            j + s,
                        );
                    }
                }
            }
            j += cc;
        }
        i += rr;
    }
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn nn(m: usize, k: usize, n: usize, a: &[f32], b: &[f32], c: &mut [f32]) {
        super::nn_body(m, k, n, a, b, c)
    }
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn nt(m: usize, n: usize, k: usize, a: &[f32], b: &[f32], c: &mut [f32]) {
        super::nt_body(m, n, k, a, b, c)
    }
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn tn(m: usize, n: usize, k: usize, a: &[f32], b: &[f32], c: &mut [f32]) {
        super::tn_body(m, n, k, a, b, c)
    }
}

#[inline]
fn has_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        static FLAG: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
        *FLAG.get_or_init(|| std::is_x86_feature_detected!("avx2"))
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// C[m×n] += A[m×k] · B[k×n].
pub fn gemm_nn(m: usize, k: usize, n: usize, a: &[f32], b: &[f32], c: &mut [f32]) {
    assert!(a.len() >= m * k && b.len() >= k * n && c.len() >= m * n);
    #[cfg(target_arch = "x86_64")]
    if has_avx2() {
        // SAFETY: the CPU supports AVX2 (checked at run time); the body is safe code.
        return unsafe { avx2::nn(m, k, n, a, b, c) };
    }
    nn_body(m, k, n, a, b, c)
}

/// C[m×n] += A[m×k] · B[n×k]ᵀ.
pub fn gemm_nt(m: usize, n: usize, k: usize, a: &[f32], b: &[f32], c: &mut [f32]) {
    assert!(a.len() >= m * k && b.len() >= n * k && c.len() >= m * n);
    #[cfg(target_arch = "x86_64")]
    if has_avx2() {
        // SAFETY: as above.
        return unsafe { avx2::nt(m, n, k, a, b, c) };
    }
    nt_body(m, n, k, a, b, c)
}

/// C[m×n] += A[k×m]ᵀ · B[k×n].
pub fn gemm_tn(m: usize, n: usize, k: usize, a: &[f32], b: &[f32], c: &mut [f32]) {
    assert!(a.len() >= k * m && b.len() >= k * n && c.len() >= m * n);
    #[cfg(target_arch = "x86_64")]
    if has_avx2() {
        // SAFETY: as above.
        return unsafe { avx2::tn(m, n, k, a, b, c) };
    }
    tn_body(m, n, k, a, b, c)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The reference: each element sums its terms in the order of the shared index.
    fn naive(m: usize, k: usize, n: usize, a: &[f32], b: &[f32], c0: &[f32]) -> Vec<f32> {
        let mut c = c0.to_vec();
        for i in 0..m {
            for j in 0..n {
                for p in 0..k {
                    c[i * n + j] += a[i * k + p] * b[p * n + j];
                }
            }
        }
        c
    }

    #[test]
    fn the_three_products_agree_with_a_naive_one() {
        // shapes that exercise full tiles, the 8-wide and 1-wide column tails and row tails
        for (m, k, n) in [(5, 19, 11), (12, 72, 196), (9, 25, 49), (3, 3, 3)] {
            let a: Vec<f32> = (0..m * k)
                .map(|i| ((i * 7 % 13) as f32 - 6.0) * 0.1)
                .collect();
            let b: Vec<f32> = (0..k * n)
                .map(|i| ((i * 5 % 11) as f32 - 5.0) * 0.1)
                .collect();
            let c0: Vec<f32> = (0..m * n).map(|i| (i % 3) as f32 * 0.25).collect();
            let want = naive(m, k, n, &a, &b, &c0);
            let mut c = c0.clone();
            gemm_nn(m, k, n, &a, &b, &mut c);
            // same order of the sums: the same bits
            assert_eq!(c, want, "nn {m}×{k}×{n}");
            let at: Vec<f32> = (0..k * m).map(|i| a[(i % m) * k + i / m]).collect();
            let mut c = c0.clone();
            gemm_tn(m, n, k, &at, &b, &mut c);
            assert_eq!(c, want, "tn {m}×{k}×{n}");
            let bt: Vec<f32> = (0..n * k).map(|i| b[(i % k) * n + i / k]).collect();
            let mut c = c0.clone();
            gemm_nt(m, n, k, &a, &bt, &mut c);
            let close = c
                .iter()
                .zip(&want)
                .all(|(u, v)| (u - v).abs() < 1e-4 * (1.0 + v.abs()));
            assert!(close, "nt {m}×{k}×{n}");
            // the portable path gives the same bits as the vectorized one
            let mut p = c0.clone();
            nt_body(m, n, k, &a, &bt, &mut p);
            assert_eq!(p, c);
            let mut p = c0.clone();
            nn_body(m, k, n, &a, &b, &mut p);
            assert_eq!(p, want);
        }
    }
}
