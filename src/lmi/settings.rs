//! Every setting of the LMI stage in one place, modelled on Clarabel's `DefaultSettings`: the
//! design's choices (form, objective, eps, decay rate, from the design file's `[lmi]` table) and
//! every tolerance, ladder and size switch of the solver, the route planner, the margin routes,
//! the Riccati route and the min-gain search, each a documented field with its default.
//! [`LmiSettings::validate`] checks them. Why a default has the value it has (the measurements
//! behind it) is in benches/NOTES.md.
//!
//! This file imports nothing from the crate, so the design loader can fill it without depending
//! on the stage.

use clarabel::solver::{DefaultSettings, DefaultSettingsBuilder};
use serde::Serialize;

/// Which form of the observer LMI to solve (docs/method.md §2).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum LmiForm {
    /// Proposition 1 as printed: the 2n x 2n block matrix.
    Paper,
    /// The structured form of size n + r with `E_out`, `E_in` (never more conservative).
    Structured,
}

impl LmiForm {
    /// The key value used in design files.
    pub fn as_str(&self) -> &'static str {
        match self {
            Self::Paper => "paper",
            Self::Structured => "structured",
        }
    }

    /// The other form.
    pub fn other(self) -> Self {
        match self {
            Self::Paper => Self::Structured,
            Self::Structured => Self::Paper,
        }
    }
}

/// What the synthesis optimises.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Objective {
    /// Any strictly feasible (P, N).
    Feasibility,
    /// The smallest bound on `||Lbar||` found by the mu search.
    MinGain,
}

impl Objective {
    /// The key value used in design files.
    pub fn as_str(&self) -> &'static str {
        match self {
            Self::Feasibility => "feasibility",
            Self::MinGain => "min-gain",
        }
    }
}

/// Settings of the LMI stage.
#[derive(Clone, Debug, PartialEq)]
pub struct LmiSettings {
    /// Strictness margin: the SDPs impose the LMI as `<= -eps I` and `P >= eps I` (design file,
    /// default 1e-6).
    pub eps: f64,
    /// Form of the LMI the gain comes from (design file, default structured).
    pub form: LmiForm,
    /// What the synthesis optimises (design file, default feasibility).
    pub objective: Objective,
    /// Certified decay rate alpha, `Abar + alpha I` in place of `Abar` (design file, default 0).
    pub decay_rate: f64,
    /// Clarabel's settings.
    pub solver: SolverSettings,
    /// The size and form gates of the route planner.
    pub plan: PlanSettings,
    /// The margin routes.
    pub margin: MarginSettings,
    /// The Riccati route.
    pub riccati: RiccatiSettings,
    /// The min-gain objective's search over mu.
    pub min_gain: MinGainSettings,
    /// The limits of the usability findings (lmi/usability.rs).
    pub usability: UsabilitySettings,
    /// Relative width of the H-infinity norm bracket of the bounded-real test of a gain
    /// (default 1e-9).
    pub bounded_real_tol: f64,
    /// Certified decay rate of the unprotected estimator's gain the toolkit designs when a design
    /// gives none (default 0.5).
    pub unprotected_decay_rate: f64,
    /// Strictness margin of that LMI (default 1e-6).
    pub unprotected_eps: f64,
}

impl Default for LmiSettings {
    fn default() -> Self {
        Self {
            eps: 1e-6,
            form: LmiForm::Structured,
            objective: Objective::Feasibility,
            decay_rate: 0.0,
            solver: SolverSettings::default(),
            plan: PlanSettings::default(),
            margin: MarginSettings::default(),
            riccati: RiccatiSettings::default(),
            min_gain: MinGainSettings::default(),
            usability: UsabilitySettings::default(),
            bounded_real_tol: 1e-9,
            unprotected_decay_rate: 0.5,
            unprotected_eps: 1e-6,
        }
    }
}

/// An interior-point accuracy profile.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerances {
    /// Absolute duality gap.
    pub gap_abs: f64,
    /// Relative duality gap.
    pub gap_rel: f64,
    /// Primal and dual feasibility.
    pub feas: f64,
    /// The kappa / tau ratio.
    pub ktratio: f64,
    /// Iterative refinement of the KKT solves.
    pub iterative_refinement: bool,
}

/// Which accuracy profile a solve uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Profile {
    /// [`SolverSettings::fast`].
    Fast,
    /// [`SolverSettings::accurate`].
    Accurate,
}

/// Clarabel's settings for the toolkit's SDPs. The verdict always comes from the independent
/// check, so a looser solve can cost optimality in the last digits, never correctness.
#[derive(Clone, Debug, PartialEq)]
pub struct SolverSettings {
    /// Iteration limit (default 200).
    pub max_iter: u32,
    /// Clarabel's chordal decomposition (default off: these LMIs are small and dense).
    pub chordal_decomposition: bool,
    /// Problems with at least this many scalar variables use Clarabel's faer (supernodal) LDL
    /// instead of QDLDL (default 150).
    pub faer_ldl_from: usize,
    /// The first solve of every problem (default gap 1e-6, feasibility 1e-7, kappa/tau 1e-5, no
    /// iterative refinement).
    pub fast: Tolerances,
    /// The solve again when the fast answer is neither verified nor certified infeasible
    /// (default: Clarabel's own defaults, 1e-8 and 1e-6, with iterative refinement).
    pub accurate: Tolerances,
    /// Gap tolerances of a problem with no objective, whose gap measures only the dual's
    /// convergence (default 1e-3).
    pub feasibility_gap_tol: f64,
    /// Largest PSD block an SDP is run with (default 70). Clarabel's KKT system holds a dense
    /// `m x m` block per cone, `m = d (d + 1) / 2`: at d = 67 that is 2278 (about 0.5 s per
    /// interior-point iteration here), at d = 134 9045 (tens of seconds, over a GB), at
    /// d = 400 80200 (the 51 GB Clarabel once asked for). A larger SDP is not run: its answer
    /// is "not run" (no point, no certificate), and the Riccati routes decide alone.
    pub max_psd_dim: usize,
}

impl Default for SolverSettings {
    fn default() -> Self {
        Self {
            max_iter: 200,
            chordal_decomposition: false,
            faer_ldl_from: 150,
            fast: Tolerances { gap_abs: 1e-6, gap_rel: 1e-6, feas: 1e-7, ktratio: 1e-5, iterative_refinement: false },
            accurate: Tolerances {
                gap_abs: 1e-8,
                gap_rel: 1e-8,
                feas: 1e-8,
                ktratio: 1e-6,
                iterative_refinement: true,
            },
            feasibility_gap_tol: 1e-3,
            max_psd_dim: 40,
        }
    }
}

impl SolverSettings {
    /// Clarabel's settings for a problem with `nvars` variables, with or without an objective,
    /// in the given profile.
    pub fn clarabel(&self, profile: Profile, feasibility: bool, nvars: usize) -> DefaultSettings<f64> {
        let t = match profile {
            Profile::Fast => self.fast,
            Profile::Accurate => self.accurate,
        };
        let gap = |g: f64| if feasibility { g.max(self.feasibility_gap_tol) } else { g };
        let method = if nvars >= self.faer_ldl_from { "faer" } else { "qdldl" };
        DefaultSettingsBuilder::default()
            .verbose(false)
            .max_iter(self.max_iter)
            .chordal_decomposition_enable(self.chordal_decomposition)
            .direct_solve_method(method.into())
            .tol_gap_abs(gap(t.gap_abs))
            .tol_gap_rel(gap(t.gap_rel))
            .tol_feas(t.feas)
            .tol_ktratio(t.ktratio)
            .iterative_refinement_enable(t.iterative_refinement)
            .build()
            .expect("valid Clarabel settings")
    }
}

/// The size and form gates of the route planner (`lmi::plan`), as LMI dimensions `dim x dim`.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanSettings {
    /// LMIs larger than this try the Riccati route before an SDP (default 24).
    pub riccati_above_dim: usize,
    /// Largest LMI whose margin tries the reduced Riccati route (paper form only; default 256).
    pub reduce_max_dim: usize,
    /// Largest LMI whose margin tries the SDP with `N` eliminated (default 32).
    pub eliminate_max_dim: usize,
    /// Largest LMI whose margin SDP is solved again when its `gamma` is small (default 64).
    pub resolve_max_dim: usize,
    /// Largest LMI of the other form whose margin is computed for the side-by-side comparison
    /// (default 64).
    pub other_form_max_dim: usize,
    /// Largest LMI whose SDP-route margin gets the eps-floor probe (default 64).
    pub floor_probe_max_dim: usize,
}

impl Default for PlanSettings {
    fn default() -> Self {
        Self {
            riccati_above_dim: 24,
            reduce_max_dim: 256,
            eliminate_max_dim: 32,
            resolve_max_dim: 64,
            other_form_max_dim: 64,
            floor_probe_max_dim: 64,
        }
    }
}

/// The margin routes' tolerances and ladders.
#[derive(Clone, Debug, PartialEq)]
pub struct MarginSettings {
    /// A certificate within this relative distance above the eps floor counts as the floor's
    /// (default 1e-3).
    pub floor_slack: f64,
    /// A solver's `gamma_min` at most this multiple of `eps` sits at the eps floor (default 1.1).
    pub near_floor: f64,
    /// Away from the floor, a bracket stands alone when its verified end is at least this
    /// fraction of its estimate (default 0.99).
    pub accept_ratio: f64,
    /// While the scaled objective of a margin SDP is below this, it is solved again with the
    /// objective scaled by `1 / gamma` (default 1e-2).
    pub rescale_below: f64,
    /// At most this many solves of one margin SDP (default 3).
    pub max_solves: usize,
    /// Relative step above the smallest gamma a solver point certifies, at which it is checked
    /// (default 1e-7).
    pub best_gamma_slack: f64,
    /// Relative increases of `gamma_min` tried, in order, for the full form's verified end.
    pub ladder: Vec<f64>,
    /// Factor on `eps` of the eps-floor probe, which solves an SDP route's margin again at
    /// `eps * floor_probe` (default 1e-2).
    pub floor_probe: f64,
    /// Relative growth of the verified `ell_max` at the probe's `eps` above which the margin is
    /// set by the floor (default 0.5; an eps-limited figure grows tenfold, measured on
    /// sprott-f-dcmotor's structured form: 31.8, 100.9, 251 at eps 1e-6, 1e-7, 1e-8).
    pub floor_probe_growth: f64,
    /// Range of `ln gamma` of the bisection fallback (default [-30, 30]).
    pub bisection_range: [f64; 2],
    /// Steps of the bisection fallback (default 40).
    pub bisection_steps: usize,
    /// Width of `ln gamma` at which the bisection stops (default 1e-4).
    pub bisection_tol: f64,
    /// The N-eliminated SDP's closed-form certificate.
    pub projected: ProjectedSettings,
    /// The reduced SDP's Riccati-lifted certificate.
    pub reduced: ReducedSettings,
    /// Relative slacks above a given gain's bounded-real norm at which the Riccati route is tried
    /// (default 1e-3, 1e-2, 1e-1).
    pub given_gain_slacks: Vec<f64>,
}

impl Default for MarginSettings {
    fn default() -> Self {
        Self {
            floor_slack: 1e-3,
            near_floor: 1.1,
            accept_ratio: 0.99,
            rescale_below: 1e-2,
            max_solves: 3,
            best_gamma_slack: 1e-7,
            ladder: vec![1e-7, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 3e-2, 0.1, 0.3, 1.0, 3.0, 10.0, 100.0],
            floor_probe: 1e-2,
            floor_probe_growth: 0.5,
            bisection_range: [-30.0, 30.0],
            bisection_steps: 40,
            bisection_tol: 1e-4,
            projected: ProjectedSettings::default(),
            reduced: ReducedSettings::default(),
            given_gain_slacks: vec![1e-3, 1e-2, 1e-1],
        }
    }
}

/// The closed-form `N` of the N-eliminated SDP (docs/method.md §8).
#[derive(Clone, Debug, PartialEq)]
pub struct ProjectedSettings {
    /// Margins `delta` tried before giving up (default 8).
    pub max_tries: usize,
    /// Relative step above the smallest gamma a `P` allows (default 1e-6).
    pub gamma_slack: f64,
    /// The first `delta`, as a fraction of eps (default 0.5).
    pub first_delta: f64,
    /// Smallest gamma above `delta`, as a fraction of `delta` (default 1e-3).
    pub min_gamma_over_delta: f64,
    /// Growth of `delta` per try, at least (default 4).
    pub delta_growth: f64,
    /// `delta` at least this multiple of the check's rounding allowance after a failed try
    /// (default 2).
    pub rounding_multiple: f64,
    /// Factors by which an eps-floor `P` has its output coupling scaled (default 1e-1 .. 1e-4).
    pub coupling_scales: Vec<f64>,
}

impl Default for ProjectedSettings {
    fn default() -> Self {
        Self {
            max_tries: 8,
            gamma_slack: 1e-6,
            first_delta: 0.5,
            min_gamma_over_delta: 1e-3,
            delta_growth: 4.0,
            rounding_multiple: 2.0,
            coupling_scales: vec![1e-1, 1e-2, 1e-3, 1e-4],
        }
    }
}

/// The reduced SDP's certificate from the maximal Riccati solution (docs/method.md §8).
#[derive(Clone, Debug, PartialEq)]
pub struct ReducedSettings {
    /// Relative increases of the solver's gamma at which a certificate is built, smallest first.
    pub back_off: Vec<f64>,
    /// Strictness `kappa` of the Riccati equation, relative to its scale, tried in turn.
    pub kappas: Vec<f64>,
    /// Largest relative residual of an accepted Riccati solution (default 1e-8).
    pub max_residual: f64,
    /// `P11` slack, as a fraction of its scale (default 1e-3).
    pub p11_slack: f64,
    /// Steps of the reduced Riccati route's bisection on `ln ell` in the octave where the margin
    /// lies (default 20: to 7e-7 relative, below the certificate's smallest back-off).
    pub bisection_steps: usize,
    /// Halvings of `ell` below the design's at which that route gives up (default 60).
    pub search_halvings: usize,
}

impl Default for ReducedSettings {
    fn default() -> Self {
        Self {
            back_off: vec![1e-6, 1e-5, 1e-4, 3e-4, 1e-3, 3e-3, 1e-2],
            kappas: vec![1e-10, 1e-8],
            max_residual: 1e-8,
            p11_slack: 1e-3,
            bisection_steps: 20,
            search_halvings: 60,
        }
    }
}

/// The Riccati route (docs/method.md §8).
#[derive(Clone, Debug, PartialEq)]
pub struct RiccatiSettings {
    /// Decades of `rho` tried from `1 / ||Cbar||_F^2` (default 13).
    pub rho_decades: i32,
    /// Strictness values `kappa` tried, largest first (default 1e-2, 1e-4, 1e-6).
    pub kappas: Vec<f64>,
    /// `delta` relative to `1 + ||E_out E_out' / gamma||_F / sqrt(n)` (default 1e-6).
    pub delta: f64,
    /// Steps of the margin's bisection on `ln ell` in the octave below the eps floor where the
    /// route's limit lies (default 5: the limit to 2.2 %, below the certificate's first back-off).
    pub bisection_steps: usize,
    /// Halvings of `ell` below the smaller of the design's `ell` and the floor's at which the
    /// margin's search gives up (default 10).
    pub search_halvings: usize,
    /// Relative back-offs of `ell` from the route's limit at which the margin's certificate is
    /// tried, in turn (default 5e-2, 0.15, 0.4).
    pub certify_back_off: Vec<f64>,
    /// Decades of `rho` tried for the margin's certificate from the smallest one admitted
    /// (default 2).
    pub certify_span: usize,
    /// Strictness values `kappa` tried for the margin's certificate (default 1e-2).
    pub certify_kappas: Vec<f64>,
}

impl Default for RiccatiSettings {
    fn default() -> Self {
        Self {
            rho_decades: 13,
            kappas: vec![1e-2, 1e-4, 1e-6],
            delta: 1e-6,
            bisection_steps: 5,
            search_halvings: 10,
            certify_back_off: vec![5e-2, 0.15, 0.4],
            certify_span: 2,
            certify_kappas: vec![1e-2],
        }
    }
}

/// The limits beyond which a usability finding is reported (lmi/usability.rs).
#[derive(Clone, Debug, PartialEq)]
pub struct UsabilitySettings {
    /// `||Lbar||_2` above this is reported (default 1e6: a sensor quantised to 16 bits feeds the
    /// observer an error of `||Lbar||` times its step).
    pub max_gain_norm: f64,
    /// `cond(P) = max eig(P) / min eig(P)` above this is reported (default 1e10: the Lyapunov
    /// certificate then rests on eigenvalues 10 orders apart, near the limit of what f64 checks).
    pub max_cond_p: f64,
    /// `|lambda_max| dt` above this is reported, for the fastest observer pole and the
    /// simulation step (default 1: RK4 then resolves the pole poorly; beyond 2.785 it is unstable
    /// on the real axis).
    pub max_pole_step: f64,
}

impl Default for UsabilitySettings {
    fn default() -> Self {
        Self { max_gain_norm: 1e6, max_cond_p: 1e10, max_pole_step: 1.0 }
    }
}

/// The min-gain objective's search over mu (docs/method.md §8).
#[derive(Clone, Debug, PartialEq)]
pub struct MinGainSettings {
    /// Step of the coarse log grid over mu, in decades; its points are the whole multiples of it
    /// inside the range (default 1.5: about 7 points over the 9 decades of the range).
    pub grid_decades: f64,
    /// The grid's lower end, as a fraction of the largest feasible mu (default 1e-9).
    pub lowest: f64,
    /// The grid's upper end stays this fraction below the largest feasible mu (default 1e-3).
    pub below_max: f64,
    /// Verified evaluations whose `||Lbar||` is within this relative tolerance of the smallest
    /// are equally good by the objective; of those the one whose gain tolerates the largest ell
    /// (its bounded-real figure) is kept, so that the exported gain's margin does not ride on
    /// which of near-equal norms rounding picks (default 2e-2).
    pub norm_tie: f64,
    /// Evaluations evenly spaced in `ln mu` strictly between the neighbours of the best grid
    /// point (default 12).
    pub comb: usize,
}

impl Default for MinGainSettings {
    fn default() -> Self {
        Self { grid_decades: 1.5, lowest: 1e-9, below_max: 1e-3, norm_tie: 2e-2, comb: 12 }
    }
}

/// A setting out of its range.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{field}: {reason}")]
pub struct SettingsError {
    /// The field, as a dotted path.
    pub field: &'static str,
    /// Why it is refused.
    pub reason: String,
}

fn require(ok: bool, field: &'static str, reason: &str) -> Result<(), SettingsError> {
    if ok { Ok(()) } else { Err(SettingsError { field, reason: reason.into() }) }
}

fn increasing_positive(v: &[f64]) -> bool {
    !v.is_empty() && v.iter().all(|x| x.is_finite() && *x > 0.0) && v.windows(2).all(|w| w[0] < w[1])
}

impl LmiSettings {
    /// Checks every field against its range.
    pub fn validate(&self) -> Result<(), SettingsError> {
        let m = &self.margin;
        let pos = |v: f64| v.is_finite() && v > 0.0;
        require(pos(self.eps) && self.eps <= 1.0, "eps", "must be in (0, 1]")?;
        require(self.decay_rate.is_finite() && self.decay_rate >= 0.0, "decay_rate", "must be >= 0")?;
        require(self.solver.max_iter > 0, "solver.max_iter", "must be positive")?;
        for (t, name) in [(&self.solver.fast, "solver.fast"), (&self.solver.accurate, "solver.accurate")] {
            require(pos(t.gap_abs) && pos(t.gap_rel) && pos(t.feas) && pos(t.ktratio), name, "tolerances must be > 0")?;
        }
        require(pos(self.solver.feasibility_gap_tol), "solver.feasibility_gap_tol", "must be > 0")?;
        require(pos(m.floor_slack) && m.floor_slack < 1.0, "margin.floor_slack", "must be in (0, 1)")?;
        require(pos(m.floor_probe) && m.floor_probe < 1.0, "margin.floor_probe", "must be in (0, 1)")?;
        require(pos(m.floor_probe_growth), "margin.floor_probe_growth", "must be > 0")?;
        require(m.near_floor > 1.0 && m.near_floor.is_finite(), "margin.near_floor", "must be > 1")?;
        require(pos(m.accept_ratio) && m.accept_ratio <= 1.0, "margin.accept_ratio", "must be in (0, 1]")?;
        require(pos(m.rescale_below) && m.rescale_below < 1.0, "margin.rescale_below", "must be in (0, 1)")?;
        require(m.max_solves >= 1, "margin.max_solves", "must be at least 1")?;
        require(pos(m.best_gamma_slack), "margin.best_gamma_slack", "must be > 0")?;
        require(increasing_positive(&m.ladder), "margin.ladder", "must be positive and increasing")?;
        require(m.bisection_range[0] < m.bisection_range[1], "margin.bisection_range", "must be increasing")?;
        require(pos(m.bisection_tol), "margin.bisection_tol", "must be > 0")?;
        require(
            increasing_positive(&m.given_gain_slacks),
            "margin.given_gain_slacks",
            "must be positive and increasing",
        )?;
        let p = &m.projected;
        require(p.max_tries >= 1, "margin.projected.max_tries", "must be at least 1")?;
        require(
            pos(p.gamma_slack) && pos(p.first_delta) && pos(p.min_gamma_over_delta),
            "margin.projected",
            "slacks must be > 0",
        )?;
        require(p.delta_growth > 1.0 && p.rounding_multiple >= 1.0, "margin.projected", "delta must grow")?;
        require(
            p.coupling_scales.iter().all(|s| *s > 0.0 && *s <= 1.0),
            "margin.projected.coupling_scales",
            "must be in (0, 1]",
        )?;
        let r = &m.reduced;
        require(increasing_positive(&r.back_off), "margin.reduced.back_off", "must be positive and increasing")?;
        require(!r.kappas.is_empty() && r.kappas.iter().all(|k| pos(*k)), "margin.reduced.kappas", "must be > 0")?;
        require(pos(r.max_residual) && pos(r.p11_slack), "margin.reduced", "tolerances must be > 0")?;
        let q = &self.riccati;
        require(q.rho_decades >= 1, "riccati.rho_decades", "must be at least 1")?;
        require(!q.kappas.is_empty() && q.kappas.iter().all(|k| pos(*k)), "riccati.kappas", "must be > 0")?;
        require(pos(q.delta), "riccati.delta", "must be > 0")?;
        require(
            increasing_positive(&q.certify_back_off),
            "riccati.certify_back_off",
            "must be positive and increasing",
        )?;
        require(
            !q.certify_kappas.is_empty() && q.certify_kappas.iter().all(|k| pos(*k)),
            "riccati.certify_kappas",
            "must be > 0",
        )?;
        let g = &self.min_gain;
        require(pos(g.grid_decades), "min_gain.grid_decades", "must be positive")?;
        require(pos(g.lowest) && g.lowest < 1.0, "min_gain.lowest", "must be in (0, 1)")?;
        require(pos(g.below_max) && g.below_max < 1.0, "min_gain.below_max", "must be in (0, 1)")?;
        require(g.comb >= 1, "min_gain.comb", "must be at least 1")?;
        require(g.norm_tie.is_finite() && g.norm_tie >= 0.0, "min_gain", "norm_tie must be finite and >= 0")?;
        require(pos(self.bounded_real_tol) && self.bounded_real_tol < 1.0, "bounded_real_tol", "must be in (0, 1)")?;
        require(
            pos(self.unprotected_decay_rate) || self.unprotected_decay_rate == 0.0,
            "unprotected_decay_rate",
            "must be >= 0",
        )?;
        require(pos(self.unprotected_eps), "unprotected_eps", "must be > 0")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_defaults_validate_and_a_bad_field_is_named() {
        assert_eq!(LmiSettings::default().validate(), Ok(()));
        let mut s = LmiSettings::default();
        s.margin.ladder = vec![1e-3, 1e-4];
        assert_eq!(s.validate().unwrap_err().field, "margin.ladder");
        let mut s = LmiSettings::default();
        s.margin.accept_ratio = 1.5;
        assert_eq!(s.validate().unwrap_err().field, "margin.accept_ratio");
    }

    #[test]
    fn clarabel_settings_follow_the_profile_the_objective_and_the_size() {
        let s = SolverSettings::default();
        let fast = s.clarabel(Profile::Fast, false, 10);
        assert_eq!((fast.tol_gap_abs, fast.tol_feas, fast.iterative_refinement_enable), (1e-6, 1e-7, false));
        assert_eq!(fast.direct_solve_method, "qdldl");
        // Clarabel's own defaults are the accurate profile.
        let clarabel = DefaultSettings::<f64>::default();
        let acc = s.clarabel(Profile::Accurate, false, 150);
        assert_eq!((acc.tol_gap_abs, acc.tol_gap_rel), (clarabel.tol_gap_abs, clarabel.tol_gap_rel));
        assert_eq!((acc.tol_feas, acc.tol_ktratio), (clarabel.tol_feas, clarabel.tol_ktratio));
        assert!(acc.iterative_refinement_enable && acc.direct_solve_method == "faer");
        let feas = s.clarabel(Profile::Accurate, true, 10);
        assert_eq!((feas.tol_gap_abs, feas.tol_gap_rel), (1e-3, 1e-3));
    }
}
