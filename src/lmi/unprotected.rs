//! The unprotected estimator's gain when a design gives none: the observer LMI of the plant
//! alone (no mask, no nonlinearity), `P (A + alpha I) + (..)' P - N C - C' N' <= -eps I`,
//! `L = P^-1 N`, with the decay rate [`UNPROTECTED_DECAY_RATE`]. The simulator runs it beside the
//! masked loop, and the eavesdropper uses it.

use super::observer_lmi::ObserverLmi;
use super::solve::SolveOutcome;
use crate::design::{LmiForm, Plant};
use crate::numerics::linalg::NoConvergence;
use crate::poly::PolyMap;
use crate::system::ExtendedSystem;

/// Certified decay rate of the unprotected gain the toolkit designs.
pub const UNPROTECTED_DECAY_RATE: f64 = 0.5;

/// Strictness margin of that LMI.
pub const UNPROTECTED_EPS: f64 = 1e-6;

/// Synthesises a stabilising unprotected gain for `plant` (see the module documentation).
pub fn unprotected_gain(plant: &Plant) -> Result<SolveOutcome, NoConvergence> {
    let sys = ExtendedSystem { a_bar: plant.a.clone(), b_bar: plant.b.clone(), c_bar: plant.c.clone(), nxi: 0 };
    let mut lmi =
        ObserverLmi::new(&sys, &PolyMap::new(Vec::new()), LmiForm::Structured, UNPROTECTED_DECAY_RATE, UNPROTECTED_EPS);
    lmi.e_out.clear();
    lmi.e_in.clear();
    super::solve_feasibility(&lmi, 1.0)
}
