//! Distances between teachers' learned mappings and their 2-D layout by classical
//! multidimensional scaling (003 §4.2, Fig. 16).
//!
//! corr(u₁, u₂) = avg_i (M_{i,u₁} · M_{i,u₂}) / (|M_{i,u₁}| |M_{i,u₂}|) over a common test set of
//! inputs, 1 for u₁ = u₂; dist = −log |corr|. Inputs for which either mapping answers "no change"
//! are left out of the average (the cosine is undefined there); |corr| is floored at
//! [`MIN_CORRELATION`] so that unrelated mappings get a large but finite distance.

use nalgebra::{DMatrix, SymmetricEigen};

use crate::teach::TeachError;

/// Floor of |corr| before the logarithm.
pub const MIN_CORRELATION: f64 = 1e-3;

/// The 003 correlation of two mappings' outputs on the same inputs (rows = inputs).
pub fn correlation(a: &[Vec<f64>], b: &[Vec<f64>]) -> f64 {
    let mut sum = 0.0;
    let mut n = 0usize;
    for (x, y) in a.iter().zip(b) {
        let (nx, ny) = (
            x.iter().map(|v| v * v).sum::<f64>().sqrt(),
            y.iter().map(|v| v * v).sum::<f64>().sqrt(),
        );
        if nx < 1e-12 || ny < 1e-12 {
            continue;
        }
        sum += x.iter().zip(y).map(|(p, q)| p * q).sum::<f64>() / (nx * ny);
        n += 1;
    }
    if n == 0 { 0.0 } else { sum / n as f64 }
}

/// Distance matrix between mappings; `outputs[u][i]` is mapping u's answer to input i.
pub fn mapping_distances(outputs: &[Vec<Vec<f64>>]) -> DMatrix<f64> {
    let n = outputs.len();
    DMatrix::from_fn(n, n, |a, b| {
        if a == b {
            0.0
        } else {
            -correlation(&outputs[a], &outputs[b])
                .abs()
                .max(MIN_CORRELATION)
                .ln()
        }
    })
}

/// Classical MDS of a symmetric distance matrix into `dims` dimensions: B = −½ J D⁽²⁾ J, the top
/// eigenvectors scaled by √λ (negative eigenvalues count as 0). Signs are fixed so that the
/// largest-magnitude entry of each axis is positive, for reproducible layouts.
pub fn classical_mds(d: &DMatrix<f64>, dims: usize) -> Result<Vec<Vec<f64>>, TeachError> {
    let n = d.nrows();
    if n == 0 || d.ncols() != n {
        return Err(TeachError::Value(format!(
            "MDS needs a square, non-empty distance matrix, got {}×{}",
            n,
            d.ncols()
        )));
    }
    if d.iter().any(|v| !v.is_finite()) {
        return Err(TeachError::Value(
            "MDS distance matrix has a value that is not finite".into(),
        ));
    }
    let d2 = d.map(|v| v * v);
    let j = DMatrix::identity(n, n) - DMatrix::from_element(n, n, 1.0 / n as f64);
    let b = -0.5 * &j * d2 * &j;
    let b = (&b + b.transpose()) * 0.5;
    let eig = SymmetricEigen::new(b);
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&x, &y| eig.eigenvalues[y].total_cmp(&eig.eigenvalues[x]));
    let mut coords = vec![vec![0.0; dims]; n];
    for (k, &col) in order.iter().take(dims).enumerate() {
        let lambda = eig.eigenvalues[col].max(0.0).sqrt();
        let v = eig.eigenvectors.column(col);
        let big = v
            .iter()
            .copied()
            .max_by(|a, b| a.abs().total_cmp(&b.abs()))
            .unwrap_or(1.0);
        let sign = if big < 0.0 { -1.0 } else { 1.0 };
        for (i, c) in coords.iter_mut().enumerate() {
            c[k] = sign * v[i] * lambda;
        }
    }
    Ok(coords)
}
