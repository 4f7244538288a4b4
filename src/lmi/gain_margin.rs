//! The exported gain's own margin (docs/method.md §2.8): the largest `ell` for which the LMI of
//! that fixed gain, in `P` alone, has a certificate that passed the independent check, over the
//! design's `ell`. The LMI's headroom (`Synthesis::margins`) is the best over all gains; this is
//! the figure of the gain that is exported, and the one `check`'s `min_margin` gates.

use super::certificate::{best_gamma, verify};
use super::margin::{CertificateOrigin, Margin, lipschitz_margin};
use super::observer_lmi::ObserverLmi;
use super::settings::LmiSettings;
use crate::numerics::linalg::NoConvergence;
use faer::Mat;

/// Relative steps above the smallest `gamma` a `P` certifies at which the check is tried (the
/// first that passes sets the verified end); the design's own `gamma` is tried last.
pub const GAMMA_LADDER: [f64; 3] = [1e-6, 1e-3, 1e-1];

/// The margin of the gain `l` on the LMI data `base` (the design's form), relative to `ell`. The
/// margin routes give a bracket; `synthesis_p`, the `P` of the synthesis certificate, is then
/// checked on the gain's own LMI, which proves the gain margin at least 1 whenever that check
/// passes at the design's `gamma`.
pub fn gain_margin(
    base: &ObserverLmi,
    l: &Mat<f64>,
    synthesis_p: Option<&Mat<f64>>,
    ell: f64,
    settings: &LmiSettings,
) -> Result<Margin, NoConvergence> {
    let lmi = base.for_gain(l);
    let mut margin = lipschitz_margin(&lmi, ell, settings)?;
    let Some(p) = synthesis_p else { return Ok(margin) };
    let design_gamma = if ell > 0.0 { ell.powi(-2) } else { f64::INFINITY };
    let mut tries: Vec<f64> = match best_gamma(&lmi, p, None)? {
        Some(g) => GAMMA_LADDER.iter().map(|s| g * (1.0 + s)).filter(|&t| t < design_gamma).collect(),
        None => Vec::new(),
    };
    if design_gamma.is_finite() {
        tries.push(design_gamma);
    }
    for gamma in tries {
        let ell_max = if gamma > 0.0 { gamma.powf(-0.5) } else { f64::INFINITY };
        if ell_max <= margin.ell_max_verified {
            break;
        }
        if let Some(v) = verify(&lmi, p, None, gamma)?.passed() {
            margin.raise_verified(ell_max, v, CertificateOrigin::SynthesisP);
            break;
        }
    }
    Ok(margin)
}
