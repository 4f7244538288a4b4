//! The box of a map mask (`[mask] map`, docs/method.md §12): the mask is already discrete, so
//! its orbits are iterated, not integrated. The box is measured over the attractor stage's
//! seeded starts other than `xi0` itself (each a transient, then its share of the horizon, in
//! steps of `h`) and inflated by the design's `attractor.margin` or the settings' default; the
//! box check of [`super::digital_design`] then runs the orbit from `xi0`, which the box never
//! saw, as the out-of-sample test. Beside the box, the map's largest Lyapunov exponent along
//! the first measured orbit over the whole horizon (tangent vectors through the exact Jacobian,
//! renormalised each step) says whether the orbit is chaotic, as the attractor stage says it of
//! a flow; the digital stage's verdict requires it.

use super::DigitalError;
use super::model::SensorStep;
use super::settings::DigitalSettings;
use crate::attractor::settings::AttractorSettings;
use crate::attractor::trajectory_starts;
use crate::poly::map::Integrator;
use crate::system::MaskModel;
use serde::Serialize;

/// The largest Lyapunov exponent of a map mask along one orbit.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MapLyapunov {
    /// Mean rate per step over the blocks.
    pub per_step: f64,
    /// Standard error of the mean over the blocks (per step).
    pub std_error: f64,
    /// The same per second, `per_step / h`.
    pub per_second: f64,
    /// `per_step` times the steps measured: the e-foldings over the orbit.
    pub lyapunov_times: f64,
    /// Chaotic at the attractor settings' confidence: `per_step - confidence * std_error > 0`
    /// and at least `min_lyapunov_times` e-foldings.
    pub chaotic: bool,
}

impl MapLyapunov {
    /// The estimate when the tangent vector's norm became `norm` (0: collapsed, so the exponent
    /// is `-inf`; not finite: overflowed, so no exponent is known), never chaotic.
    fn collapsed(h: f64, norm: f64) -> Self {
        let per_step = if norm == 0.0 { f64::NEG_INFINITY } else { f64::NAN };
        Self { per_step, std_error: 0.0, per_second: per_step / h, lyapunov_times: per_step, chaotic: false }
    }
}

/// The measured box of a map mask with its evidence.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MapBox {
    /// Half-widths the receiver clips to: `measured` inflated by `margin`.
    pub sigma: Vec<f64>,
    /// Largest `|xi_i|` over the measured steps of every orbit.
    pub measured: Vec<f64>,
    /// The relative inflation applied.
    pub margin: f64,
    /// Orbits measured (the starts other than `xi0`).
    pub orbits: usize,
    /// Steps discarded at the start of each orbit.
    pub transient_steps: usize,
    /// Steps measured on each orbit.
    pub measured_steps: usize,
    /// The largest Lyapunov exponent along the first measured orbit, over the whole horizon.
    pub lyapunov: MapLyapunov,
}

/// The box of the map `mask` (its `Phi` and `phi` are the map's parts, its states `names`) at
/// packet period `h`; a coordinate the orbits never move is a zero-width box, refused as the
/// attractor stage refuses a flow's.
pub fn map_box(
    mask: &MaskModel,
    h: f64,
    attractor: &AttractorSettings,
    settings: &DigitalSettings,
    names: &[String],
) -> Result<MapBox, DigitalError> {
    let starts = trajectory_starts(&mask.xi0, attractor);
    let others: Vec<&Vec<f64>> = starts.iter().skip(1).collect();
    let orbits = others.len().max(1);
    let transient_steps = (attractor.transient / h).ceil() as usize;
    let measured_steps =
        ((attractor.horizon / h / orbits as f64).ceil() as usize).min(settings.box_check_steps / orbits).max(1);
    let mut measured = vec![0.0f64; mask.nxi()];
    let mut step = SensorStep::new(mask, h, Integrator::Map);
    let starts_used: Vec<&Vec<f64>> = if others.is_empty() { vec![&starts[0]] } else { others };
    for start in starts_used {
        let mut xi = start.clone();
        for k in 0..transient_steps + measured_steps {
            step.step(&mut xi);
            if !xi.iter().all(|v| v.is_finite() && v.abs() < attractor.divergence_bound) {
                return Err(DigitalError::Diverged(k + 1));
            }
            if k >= transient_steps {
                measured.iter_mut().zip(&xi).for_each(|(m, v)| *m = m.max(v.abs()));
            }
        }
    }
    if let Some(i) = measured.iter().position(|&m| m == 0.0) {
        let state = names.get(i).cloned().unwrap_or_else(|| format!("xi{}", i + 1));
        return Err(DigitalError::ZeroBox { state });
    }
    let margin = attractor.margin.unwrap_or(settings.map_box_margin);
    let sigma = measured.iter().map(|m| m * (1.0 + margin)).collect();
    let first = starts.get(1).unwrap_or(&starts[0]);
    // The exponent over the whole horizon, as the attractor stage measures a flow's (the box's
    // orbits share the horizon between them; a slow exponent needs all of it to show).
    let horizon_steps = ((attractor.horizon / h).ceil() as usize).clamp(1, settings.box_check_steps);
    let lyapunov = map_lyapunov(mask, h, first, (transient_steps, horizon_steps), attractor);
    Ok(MapBox { sigma, measured, margin, orbits, transient_steps, measured_steps, lyapunov })
}

/// The largest Lyapunov exponent of the map along the orbit from `start`, over `measured`
/// steps after `transient`, in `attractor.lyapunov_blocks` blocks.
fn map_lyapunov(
    mask: &MaskModel,
    h: f64,
    start: &[f64],
    (transient, measured): (usize, usize),
    attractor: &AttractorSettings,
) -> MapLyapunov {
    let n = mask.nxi();
    let jac = mask.phi.jacobian();
    let mut step = SensorStep::new(mask, h, Integrator::Map);
    let mut xi = start.to_vec();
    for _ in 0..transient {
        step.step(&mut xi);
    }
    let blocks = attractor.lyapunov_blocks.clamp(1, measured.max(1));
    let per_block = (measured / blocks).max(1);
    let (mut j, mut v, mut w) = (vec![0.0; n * n], vec![1.0 / (n as f64).sqrt(); n], vec![0.0; n]);
    let mut rates = Vec::with_capacity(blocks);
    for _ in 0..blocks {
        let mut sum = 0.0;
        for _ in 0..per_block {
            jac.eval_into(&xi, &mut j);
            for (i, wi) in w.iter_mut().enumerate() {
                *wi = (0..n).map(|k| (mask.phi_linear[(i, k)] + j[i * n + k]) * v[k]).sum();
            }
            let norm = w.iter().map(|x| x * x).sum::<f64>().sqrt();
            if !(norm > 0.0 && norm.is_finite()) {
                // The tangent collapsed (a singular Jacobian along the orbit) or overflowed:
                // no exponent can be read off it, and it shows no chaos.
                return MapLyapunov::collapsed(h, norm);
            }
            sum += norm.ln();
            v.iter_mut().zip(&w).for_each(|(a, b)| *a = b / norm);
            step.step(&mut xi);
        }
        rates.push(sum / per_block as f64);
    }
    let k = rates.len() as f64;
    let per_step = rates.iter().sum::<f64>() / k;
    let var = rates.iter().map(|r| (r - per_step).powi(2)).sum::<f64>() / (k - 1.0).max(1.0);
    let std_error = (var / k).sqrt();
    let lyapunov_times = per_step * (per_block * blocks) as f64;
    MapLyapunov {
        per_step,
        std_error,
        per_second: per_step / h,
        lyapunov_times,
        chaotic: per_step - attractor.lyapunov_confidence * std_error > 0.0
            && lyapunov_times >= attractor.min_lyapunov_times,
    }
}
