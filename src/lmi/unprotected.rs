//! The unprotected estimator's gain when a design gives none: the observer LMI of the plant
//! alone (no mask, no nonlinearity), `P (A + alpha I) + (..)' P - N C - C' N' <= -eps I`,
//! `L = P^-1 N`, with `alpha` and `eps` from [`LmiSettings`] (`unprotected_decay_rate`,
//! `unprotected_eps`). The simulator runs it beside the masked loop, and the eavesdropper uses
//! it.

use super::feasibility::{Solved, solve_feasibility};
use super::observer_lmi::ObserverLmi;
use super::settings::{LmiForm, LmiSettings};
use super::verdict::gain_of;
use crate::design::Plant;
use crate::numerics::linalg::NoConvergence;
use crate::poly::PolyMap;
use crate::system::ExtendedSystem;
use faer::Mat;

/// A stabilising unprotected gain for `plant` (see the module documentation), or the answer
/// that gave none.
pub fn unprotected_gain(plant: &Plant, settings: &LmiSettings) -> Result<Result<Mat<f64>, Solved>, NoConvergence> {
    let sys = ExtendedSystem { a_bar: plant.a.clone(), b_bar: plant.b.clone(), c_bar: plant.c.clone(), nxi: 0 };
    let alpha = settings.unprotected_decay_rate;
    let mut lmi =
        ObserverLmi::new(&sys, &PolyMap::new(Vec::new()), LmiForm::Structured, alpha, settings.unprotected_eps);
    lmi.e_out.clear();
    lmi.e_in.clear();
    let solved = solve_feasibility(&lmi, 1.0, settings)?;
    Ok(match solved.found.verified().and_then(gain_of) {
        Some(l) => Ok(l),
        None => Err(solved),
    })
}
