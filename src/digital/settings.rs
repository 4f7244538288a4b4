//! Settings of the digital protocol's analysis and synthesis (docs/method.md §12), each a
//! documented field with its default. This file imports nothing from the crate.

/// The digital stage's settings.
#[derive(Clone, Debug, PartialEq)]
pub struct DigitalSettings {
    /// Most terms of one component of one integrator stage when the sensor's map is expanded
    /// (default 20 000; the RK4 map of a quadratic three-state mask has at most 969).
    pub map_terms: usize,
    /// Most map steps of the box check along the sensor's orbit (default 5 000 000).
    pub box_check_steps: usize,
    /// Width of the certified bracket on the discrete distance to unobservability (default
    /// 1e-6).
    pub distance_tol: f64,
    /// The discrete FDI's size as a fraction of `sqrt(nu)`, the largest size the noise-free
    /// unprotected detector does not see (default 0.99).
    pub fdi_stealth_fraction: f64,
    /// Points per period where the report's intersample error evaluates the plant (default 10).
    pub intersample_points: usize,
    /// Relative width of the bracket on the gain's discrete bounded-real norm (default 1e-6).
    pub hinf_rel_tol: f64,
    /// Relative inflation of a map mask's measured box when the design gives no
    /// `attractor.margin` (default 0.05: 5 %).
    pub map_box_margin: f64,
    /// The largest-sample-period search.
    pub h_max: HMaxSettings,
}

/// The bisection for the largest sample period with a verified design.
#[derive(Clone, Debug, PartialEq)]
pub struct HMaxSettings {
    /// The range searched (s), default [1e-4, 1].
    pub range: [f64; 2],
    /// Stop when the bracket's ends are within this ratio (default 1.01: 1 %).
    pub ratio: f64,
    /// Points of the margin and gain-norm curve, log-spaced on the range (default 12).
    pub curve_points: usize,
}

impl Default for HMaxSettings {
    fn default() -> Self {
        Self { range: [1e-4, 1.0], ratio: 1.01, curve_points: 12 }
    }
}

impl Default for DigitalSettings {
    fn default() -> Self {
        Self {
            map_terms: 20_000,
            box_check_steps: 5_000_000,
            distance_tol: 1e-6,
            map_box_margin: 0.05,
            hinf_rel_tol: 1e-6,
            intersample_points: 10,
            fdi_stealth_fraction: 0.99,
            h_max: HMaxSettings::default(),
        }
    }
}
