//! Stages 1-4 together: the attractor box, the certified Lipschitz bound and the distance to
//! unobservability, unscaled and in the design's scaled coordinates.

use crate::attractor::{AttractorBox, AttractorError, attractor_box};
use crate::design::{Design, ScalingMode};
use crate::lipschitz::{LipschitzBound, LipschitzError, LipschitzSettings, lipschitz_bound};
use crate::numerics::linalg::{NoConvergence, observable_dimension};
use crate::numerics::pbh::{Detectability, PbhSettings, pbh_test};
use crate::scaling::{Scaling, scale_mask};
use crate::system::{ExtendedSystem, MaskModel};
use crate::unobservability::{Unobservability, UnobservabilitySettings, distance_to_unobservability};
use serde::Serialize;

/// Why the analysis stopped.
#[derive(Debug, thiserror::Error)]
pub enum AnalysisError {
    /// No attractor box (diverging mask, zero-width box, integrator failure).
    #[error(transparent)]
    Attractor(#[from] AttractorError),
    /// `phi` overflows a double over the box, so no Lipschitz bound can be certified.
    #[error("{}: {source}", phi_key(source))]
    PhiOverflow {
        /// The Lipschitz stage's error ([`LipschitzError::Overflow`]).
        source: LipschitzError,
    },
    /// A dense decomposition failed to converge.
    #[error("numerical failure: {0}")]
    Numerics(NoConvergence),
}

/// The key of the `phi` component an overflow is in (`mask.phi[2]`, 1-based as the loader's).
fn phi_key(e: &LipschitzError) -> String {
    match e {
        LipschitzError::Overflow { row, .. } => format!("mask.phi[{}]", row + 1),
        LipschitzError::Numerics(_) => "mask.phi".into(),
    }
}

impl AnalysisError {
    /// Whether the design's input is what is wrong (exit 2 for every command): a mask that
    /// diverges, settles at 0, is too stiff to integrate or overflows over its box. A numerical
    /// failure of a decomposition is not.
    pub fn is_input(&self) -> bool {
        match self {
            Self::Attractor(e) => e.is_input(),
            Self::PhiOverflow { .. } => true,
            Self::Numerics(_) => false,
        }
    }
}

impl From<LipschitzError> for AnalysisError {
    fn from(e: LipschitzError) -> Self {
        match e {
            LipschitzError::Numerics(n) => Self::Numerics(n),
            overflow => Self::PhiOverflow { source: overflow },
        }
    }
}

/// The message carries the cause's text, so the cause is not also exposed as `source` (an error
/// chain would print it twice).
impl From<NoConvergence> for AnalysisError {
    fn from(e: NoConvergence) -> Self {
        Self::Numerics(e)
    }
}

/// Settings of the analysis stages.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AnalysisSettings {
    /// Lipschitz branch and bound.
    pub lipschitz: LipschitzSettings,
    /// Distance to unobservability.
    pub unobservability: UnobservabilitySettings,
    /// The PBH test of detectability.
    pub detectability: PbhSettings,
    /// Whether the distance to unobservability (and the screening indicator) is computed at all
    /// (default true).
    pub distance: bool,
}

impl Default for AnalysisSettings {
    fn default() -> Self {
        Self {
            lipschitz: LipschitzSettings::default(),
            unobservability: UnobservabilitySettings::default(),
            detectability: PbhSettings::default(),
            distance: true,
        }
    }
}

impl AnalysisSettings {
    /// What synthesis needs and nothing more: the box and the certified Lipschitz bound. The
    /// distance to unobservability is a screening figure that `synth`, `check` and `simulate` do
    /// not show (`analyze` and `report` do); at n = 200 it is most of the analysis (two
    /// Hamiltonian bisections on 400 x 400 matrices, about 3.7 s of 5.3 s).
    pub fn for_synthesis() -> Self {
        Self { distance: false, ..Self::default() }
    }
}

/// The box as seen in one coordinate system (the full evidence is in [`Analysis::attractor`]).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BoxInCoordinates {
    /// Half-widths `sigma` (inflated by the margin) in these coordinates.
    pub sigma: Vec<f64>,
    /// Measured maxima in these coordinates.
    pub sigma_measured: Vec<f64>,
}

/// The screening indicator `delta_jw > ell` (paper, Proposition 3). It is neither sufficient
/// nor necessary for feasibility (docs/method.md §3); the LMI decides.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Screening {
    /// `delta_jw.lower > ell.upper`: the indicator holds with certainty.
    pub delta_exceeds_ell: bool,
    /// `delta_jw.upper / ell.upper`.
    pub ratio: f64,
}

/// Stages 2-4 in one coordinate system.
#[derive(Clone, Debug, Serialize)]
pub struct CoordinateAnalysis {
    /// The scaling that defines these coordinates (`S = I` when unscaled).
    pub scaling: Scaling,
    /// The box in these coordinates.
    pub attractor: BoxInCoordinates,
    /// Certified Lipschitz bracket of `phi` over the box in these coordinates.
    pub lipschitz: LipschitzBound,
    /// The PBH test of `(Abar, Cbar)` in these coordinates: its unobservable modes (always
    /// computed; no eigenvalue is tested when the pair is observable).
    pub detectability: Detectability,
    /// Distance to unobservability of `(Abar, Cbar)` in these coordinates (when computed).
    pub unobservability: Option<Unobservability>,
    /// `delta_jw > ell`, as a screening figure only (when the distance is computed).
    pub screening: Option<Screening>,
    /// The mask model in these coordinates.
    #[serde(skip)]
    pub mask: MaskModel,
    /// The extended system in these coordinates.
    #[serde(skip)]
    pub system: ExtendedSystem,
}

/// The whole analysis.
#[derive(Clone, Debug, Serialize)]
pub struct Analysis {
    /// The measured box in the design's own coordinates, with all its evidence.
    pub attractor: AttractorBox,
    /// Stages 2-4 unscaled.
    pub unscaled: CoordinateAnalysis,
    /// Stages 2-4 in the design's scaled coordinates, when it has a scaling.
    pub scaled: Option<CoordinateAnalysis>,
    /// `delta_jw` with the same S in the other scaling mode, for comparison.
    pub scaled_other_mode: Option<Unobservability>,
}

impl Analysis {
    /// The coordinates the observer is designed in (scaled when the design scales).
    pub fn design_coordinates(&self) -> &CoordinateAnalysis {
        self.scaled.as_ref().unwrap_or(&self.unscaled)
    }
}

/// Stages 2-4 for the mask model `mask` (already in its coordinates) with box `sigma`.
pub fn analyze_coordinates(
    design: &Design,
    mask: MaskModel,
    scaling: Scaling,
    bx: &AttractorBox,
    settings: &AnalysisSettings,
) -> Result<CoordinateAnalysis, AnalysisError> {
    let scaled_box = bx.scaled(&scaling.s);
    let lipschitz = lipschitz_bound(&mask.phi, &scaled_box.sigma, &scaled_box.trajectory.xi, &settings.lipschitz)?;
    let system = ExtendedSystem::new(&design.plant, &mask);
    let (a_bar, c_bar) = (system.a_bar.as_ref(), system.c_bar.as_ref());
    let observable = observable_dimension(a_bar, c_bar) == system.n();
    let detectability = pbh_test(a_bar, c_bar, observable, &settings.detectability)?;
    let unobservability = if settings.distance {
        Some(distance_to_unobservability(a_bar, c_bar, &settings.unobservability)?)
    } else {
        None
    };
    let screening = unobservability.as_ref().map(|u| Screening {
        delta_exceeds_ell: u.delta_jw.lower > lipschitz.upper,
        ratio: u.delta_jw.upper / lipschitz.upper,
    });
    Ok(CoordinateAnalysis {
        scaling,
        attractor: BoxInCoordinates { sigma: scaled_box.sigma, sigma_measured: scaled_box.sigma_measured },
        lipschitz,
        detectability,
        unobservability,
        screening,
        mask,
        system,
    })
}

/// Measures the attractor box of the design's mask (unscaled).
pub fn measure_box(design: &Design) -> Result<AttractorBox, AttractorError> {
    attractor_box(&MaskModel::from_mask(&design.mask), &design.attractor, &design.mask.states)
}

/// Runs stages 1-4, unscaled and with `scaling` (when it is not the identity).
pub fn analyze(
    design: &Design,
    scaling: Option<&Scaling>,
    settings: &AnalysisSettings,
) -> Result<Analysis, AnalysisError> {
    let bx = measure_box(design)?;
    analyze_with_box(design, bx, scaling, settings)
}

/// Stages 2-4 given an already measured box.
pub fn analyze_with_box(
    design: &Design,
    bx: AttractorBox,
    scaling: Option<&Scaling>,
    settings: &AnalysisSettings,
) -> Result<Analysis, AnalysisError> {
    let base = MaskModel::from_mask(&design.mask);
    let nxi = base.nxi();
    let unscaled = analyze_coordinates(design, base.clone(), Scaling::identity(nxi), &bx, settings)?;
    let (scaled, scaled_other_mode) = match scaling {
        Some(sc) if !sc.is_identity() => {
            let scaled = analyze_coordinates(design, scale_mask(&base, sc), sc.clone(), &bx, settings)?;
            let other = Scaling {
                mode: match sc.mode {
                    ScalingMode::Mask => ScalingMode::Coordinates,
                    ScalingMode::Coordinates => ScalingMode::Mask,
                },
                ..sc.clone()
            };
            let other_u = if settings.distance {
                let sys = ExtendedSystem::new(&design.plant, &scale_mask(&base, &other));
                let quick = UnobservabilitySettings {
                    eising_tol: None,
                    sweep_points: settings.unobservability.sweep_points,
                    ..settings.unobservability
                };
                Some(distance_to_unobservability(sys.a_bar.as_ref(), sys.c_bar.as_ref(), &quick)?)
            } else {
                None
            };
            (Some(scaled), other_u)
        }
        _ => (None, None),
    };
    Ok(Analysis { attractor: bx, unscaled, scaled, scaled_other_mode })
}
