//! Stage 3: the coordinate scaling `xi' = S xi`, `S = diag(s)`, applied to the mask exactly as
//! docs/method.md §4 says: `Phi' = S Phi S^-1`, `phi'(xi') = S phi(S^-1 xi')` (transformed on
//! the polynomial's coefficients), `xi0' = S xi0`, and `Lambda' = Lambda` ("mask") or
//! `Lambda S^-1` ("coordinates"). The box scales as `sigma' = S sigma`
//! ([`crate::attractor::AttractorBox::scaled`]); the scaled Lipschitz bound is recomputed from
//! `phi'`, never divided by hand.

use crate::design::{ScalingMode, ScalingSpec};
use crate::system::MaskModel;
use faer::Mat;
use serde::Serialize;

/// A concrete diagonal scaling and the meaning of the scaled output matrix.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Scaling {
    /// Diagonal of `S`.
    #[serde(rename = "S")]
    pub s: Vec<f64>,
    /// How `Lambda'` is formed.
    pub mode: ScalingMode,
    /// The beta of `S = diag(1, .., 1/beta, .., 1)`, when the scaling has that form.
    pub beta: Option<f64>,
    /// The 0-based coordinate divided by beta, when the scaling has that form.
    pub coordinate: Option<usize>,
}

impl Scaling {
    /// `S = I`.
    pub fn identity(nxi: usize) -> Self {
        Self { s: vec![1.0; nxi], mode: ScalingMode::Mask, beta: None, coordinate: None }
    }

    /// `S = diag(1, .., 1/beta at coordinate, .., 1)`.
    pub fn beta(nxi: usize, coordinate: usize, beta: f64, mode: ScalingMode) -> Self {
        let mut s = vec![1.0; nxi];
        s[coordinate] = 1.0 / beta;
        Self { s, mode, beta: Some(beta), coordinate: Some(coordinate) }
    }

    /// The fixed scaling a design names; `None` for a beta search (chosen later) or no scaling.
    pub fn from_spec(spec: &ScalingSpec, nxi: usize) -> Option<Self> {
        match spec {
            ScalingSpec::None => Some(Self::identity(nxi)),
            ScalingSpec::Fixed { s, mode } => Some(Self { s: s.clone(), mode: *mode, beta: None, coordinate: None }),
            ScalingSpec::Beta { coordinate, beta, mode } => Some(Self::beta(nxi, *coordinate, *beta, *mode)),
            ScalingSpec::Search(_) => None,
        }
    }

    /// True when `S = I` (then both modes coincide).
    pub fn is_identity(&self) -> bool {
        self.s.iter().all(|&v| v == 1.0)
    }
}

/// The mask in scaled coordinates (exact transformation; see the module documentation).
pub fn scale_mask(mask: &MaskModel, scaling: &Scaling) -> MaskModel {
    let s = &scaling.s;
    let n = mask.nxi();
    let phi_linear = Mat::from_fn(n, n, |i, j| s[i] * mask.phi_linear[(i, j)] / s[j]);
    let lambda = match scaling.mode {
        ScalingMode::Mask => mask.lambda.clone(),
        ScalingMode::Coordinates => Mat::from_fn(mask.lambda.nrows(), n, |i, j| mask.lambda[(i, j)] / s[j]),
    };
    MaskModel {
        phi_linear,
        phi: mask.phi.scaled(s),
        lambda,
        xi0: mask.xi0.iter().zip(s).map(|(x, si)| x * si).collect(),
    }
}
