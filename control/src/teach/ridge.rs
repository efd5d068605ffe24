//! The linear baseline: ridge regression L = (XᵀX + αI)⁻¹ XᵀY (003 eq. 4, 004 eq. 9), α = 0.1.
//! A row of X is one example's input — push durations (seconds), joint angles, orientation, CoG
//! velocity — followed by a 1 for the constant term (003 §4.1).

use nalgebra::{DMatrix, DVector};

use crate::teach::{Context, Example, TeachError, TouchVector};

/// α of 003 §4.1 ("all the results reported here were obtained setting it to 0.1").
pub const RIDGE_ALPHA: f64 = 0.1;

/// A fitted linear map from input features to joint modifications.
#[derive(Debug, Clone, PartialEq)]
pub struct Ridge {
    /// (features + 1) × joints.
    pub l: DMatrix<f64>,
    pub alpha: f64,
}

/// The feature row of an input: [T (s), P (rad), O (rad), V (m/s), 1].
pub fn features(touch: &TouchVector, context: &Context) -> DVector<f64> {
    let mut x: Vec<f64> = touch.as_slice().iter().map(|ms| ms / 1000.0).collect();
    x.extend_from_slice(&context.joints_rad);
    x.extend(context.orientation_rad.iter());
    x.extend(context.cog_velocity_m_s.iter());
    x.push(1.0);
    DVector::from_vec(x)
}

impl Ridge {
    /// Fit to `examples` with regularization `alpha` (> 0).
    pub fn fit(examples: &[Example], alpha: f64) -> Result<Self, TeachError> {
        if !(alpha > 0.0 && alpha.is_finite()) {
            return Err(TeachError::Value(format!(
                "ridge α = {alpha} must be positive"
            )));
        }
        let first = examples
            .first()
            .ok_or_else(|| TeachError::Value("ridge regression needs examples".into()))?;
        let n_in = features(&first.touch, &first.context).len();
        let n_out = first.modification_rad.len();
        let mut x = DMatrix::zeros(examples.len(), n_in);
        let mut y = DMatrix::zeros(examples.len(), n_out);
        for (i, e) in examples.iter().enumerate() {
            let f = features(&e.touch, &e.context);
            if f.len() != n_in || e.modification_rad.len() != n_out {
                return Err(TeachError::Dimension {
                    what: format!("example {i} input"),
                    expected: n_in,
                    got: f.len(),
                });
            }
            x.set_row(i, &f.transpose());
            y.set_row(
                i,
                &DVector::from_column_slice(&e.modification_rad).transpose(),
            );
        }
        let xt = x.transpose();
        let a = &xt * &x + DMatrix::identity(n_in, n_in) * alpha;
        let b = &xt * &y;
        let chol = a.cholesky().ok_or_else(|| {
            TeachError::Value("ridge normal equations are not positive definite".into())
        })?;
        Ok(Self {
            l: chol.solve(&b),
            alpha,
        })
    }

    /// Predicted joint modification for an input.
    pub fn predict(&self, touch: &TouchVector, context: &Context) -> Result<Vec<f64>, TeachError> {
        let f = features(touch, context);
        if f.len() != self.l.nrows() {
            return Err(TeachError::Dimension {
                what: "ridge input".into(),
                expected: self.l.nrows(),
                got: f.len(),
            });
        }
        Ok((self.l.transpose() * f).iter().copied().collect())
    }
}

/// Root-mean-square joint error (degrees) of predictions against the examples' modifications:
/// √(Σ_i ‖M̂_i − M_i‖² / (E · J)).
pub fn rmsd_deg(predictions: &[Vec<f64>], examples: &[Example]) -> f64 {
    let mut sq = 0.0;
    let mut n = 0usize;
    for (p, e) in predictions.iter().zip(examples) {
        sq += p
            .iter()
            .zip(&e.modification_rad)
            .map(|(a, b)| (a - b) * (a - b))
            .sum::<f64>();
        n += e.modification_rad.len();
    }
    if n == 0 {
        0.0
    } else {
        (sq / n as f64).sqrt().to_degrees()
    }
}
