//! The mask's parameters as a key: where each secret parameter sits in the observer's mask
//! model, its name, and the model with the parameters moved by relative errors.

use super::settings::Secret;
use crate::design::key::{Loc, mask_parameters};
use crate::poly::{Monomial, PolyMap, Polynomial};
use crate::system::MaskModel;

/// The secret parameters of a mask model (observer coordinates): names, true values, places.
#[derive(Clone, Debug)]
pub struct KeyParams {
    /// Names, e.g. `Phi(1,3)`, `Lambda(2,2)`, `phi(3):xi2^2` (1-based).
    pub names: Vec<String>,
    /// True values.
    pub values: Vec<f64>,
    locs: Vec<Loc>,
}

/// A parameter name the design lists that the mask does not have.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("unknown secret parameter \"{0}\": the mask's parameters are {1}")]
pub struct UnknownParameter(pub String, pub String);

impl KeyParams {
    /// The parameters `secret` selects from `mask`, named with the mask's `states`.
    pub fn select(mask: &MaskModel, states: &[String], secret: &Secret) -> Result<Self, UnknownParameter> {
        let all: Vec<(String, &'static str, f64, Loc)> =
            mask_parameters(&mask.phi_linear, &mask.lambda, &mask.phi, states)
                .into_iter()
                .map(|p| (p.name, p.group, p.value, p.loc))
                .collect();
        let keep: Vec<bool> = match secret {
            Secret::All => vec![true; all.len()],
            Secret::Named(list) => {
                for name in list {
                    if !all.iter().any(|(n, g, _, _)| n == name || g == name) {
                        let known: Vec<&str> = all.iter().map(|(n, _, _, _)| n.as_str()).collect();
                        return Err(UnknownParameter(name.clone(), known.join(", ")));
                    }
                }
                all.iter().map(|(n, g, _, _)| list.iter().any(|x| x == n || x == g)).collect()
            }
        };
        let chosen = all.into_iter().zip(keep).filter(|(_, k)| *k).map(|(a, _)| a);
        let (mut names, mut values, mut locs) = (Vec::new(), Vec::new(), Vec::new());
        for (n, _, v, l) in chosen {
            names.push(n);
            values.push(v);
            locs.push(l);
        }
        Ok(Self { names, values, locs })
    }

    /// Number of secret parameters.
    pub fn len(&self) -> usize {
        self.values.len()
    }

    /// Whether no parameter is secret.
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// `mask` with parameter `p` set to `values[p] (1 + rel[p])`.
    pub fn perturbed(&self, mask: &MaskModel, rel: &[f64]) -> MaskModel {
        let mut out = mask.clone();
        let mut comps: Vec<Vec<Monomial>> = mask.phi.components().iter().map(|p| p.terms().to_vec()).collect();
        for ((loc, v), r) in self.locs.iter().zip(&self.values).zip(rel) {
            let x = v * (1.0 + r);
            match *loc {
                Loc::Phi(i, j) => out.phi_linear[(i, j)] = x,
                Loc::Lambda(i, j) => out.lambda[(i, j)] = x,
                Loc::Coef(i, k) => comps[i][k].coef = x,
            }
        }
        let nvars = mask.nxi();
        let comps = comps.into_iter().map(|t| Polynomial::from_terms(nvars, t)).collect();
        out.phi = PolyMap::with_elementary(comps, mask.phi.elementary().to_vec());
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::Mat;

    fn rossler() -> (MaskModel, Vec<String>) {
        let names: Vec<String> = ["xi1", "xi2", "xi3"].iter().map(|s| s.to_string()).collect();
        let phi = crate::poly::parse("-0.005*xi2^2", &names).unwrap();
        let zero = Polynomial::zero(3);
        let m = MaskModel {
            phi_linear: Mat::from_fn(3, 3, |i, j| [[0.0, -1.0, -100.0], [1.0, 0.0, 0.0], [0.0, 0.005, -0.5]][i][j]),
            phi: PolyMap::new(vec![zero.clone(), zero, phi]),
            lambda: Mat::from_fn(2, 3, |i, j| [[1.0, 0.0, 0.0], [0.0, 2.0, 1.0]][i][j]),
            xi0: vec![0.1, 0.3, 0.0],
        };
        (m, names)
    }

    #[test]
    fn all_selects_the_nonzero_entries_and_coefficients_by_name() {
        let (m, names) = rossler();
        let k = KeyParams::select(&m, &names, &Secret::All).unwrap();
        assert_eq!(
            k.names,
            [
                "Phi(1,2)",
                "Phi(1,3)",
                "Phi(2,1)",
                "Phi(3,2)",
                "Phi(3,3)",
                "Lambda(1,1)",
                "Lambda(2,2)",
                "Lambda(2,3)",
                "phi(3):xi2^2"
            ]
        );
        assert_eq!(k.values, [-1.0, -100.0, 1.0, 0.005, -0.5, 1.0, 2.0, 1.0, -0.005]);
        let named = KeyParams::select(&m, &names, &Secret::Named(vec!["phi".into(), "Phi(1,3)".into()])).unwrap();
        assert_eq!(named.names, ["Phi(1,3)", "phi(3):xi2^2"]);
        let bad = KeyParams::select(&m, &names, &Secret::Named(vec!["Phi(9,9)".into()])).unwrap_err();
        assert!(bad.to_string().contains("Phi(9,9)") && bad.1.contains("Lambda(2,3)"), "{bad}");
    }

    #[test]
    fn perturbed_moves_exactly_the_selected_parameters() {
        let (m, names) = rossler();
        let k = KeyParams::select(&m, &names, &Secret::Named(vec!["Phi(1,3)".into(), "phi".into()])).unwrap();
        let p = k.perturbed(&m, &[0.1, -0.5]);
        // v (1 + r) in floating point: -100 * 1.1 and -0.005 * 0.5.
        assert_eq!(p.phi_linear[(0, 2)], -100.0 * (1.0 + 0.1));
        assert_eq!(p.phi.components()[2].terms()[0].coef, -0.005 * (1.0 - 0.5));
        assert_eq!(p.phi_linear[(0, 1)], -1.0);
        assert_eq!(p.lambda, m.lambda);
    }
}
