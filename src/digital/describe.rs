//! The sentences of a digital design's verdict that every output quotes (terminal, the CI gate,
//! the report): `Display` of [`WhyNot`]. The verdict's types hold data only; this file words them.

use super::{DigitalDesign, NotVerified};
use crate::text::Number;
use std::fmt;

/// Every reason a digital design is not verified, as one sentence (nothing for a verified one).
pub struct WhyNot<'a>(pub &'a DigitalDesign);

impl fmt::Display for WhyNot<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let d = self.0;
        for (k, r) in d.not_verified.iter().enumerate() {
            if k > 0 {
                f.write_str("; ")?;
            }
            match r {
                NotVerified::Lmi { given_gain: true, .. } => {
                    write!(f, "the given gain ([observer] L) fails the discrete LMI at ell_h: {}", d.synthesis.outcome)?
                }
                NotVerified::Lmi { .. } => write!(f, "the discrete LMI at ell_h: {}", d.synthesis.outcome)?,
                NotVerified::OrbitLeavesBox { worst_ratio } => write!(
                    f,
                    "the sensor's orbit leaves the box (largest |xi_i| / sigma_i = {:.4}), so no Lipschitz bound holds along it",
                    Number(*worst_ratio)
                )?,
                NotVerified::NotChaotic => f.write_str(
                    "the mask is not shown chaotic over the horizon: its box is a settling or periodic orbit's, and a predictable mask gives no protection",
                )?,
            }
        }
        Ok(())
    }
}
