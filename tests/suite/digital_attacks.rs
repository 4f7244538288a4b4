//! The attacks in discrete time (docs/method.md §12) on the reference design's digital twin.
//! The FDI's construction is checked against a second, independent simulation of the
//! unprotected loop; the scenarios' verdicts against what the construction implies.

use crate::common;

use chaosmask::digital::attacks::fdi_injection;
use chaosmask::numerics::expm::zoh;
use faer::Mat;

/// The unprotected loop `xe+ = Ad xe + Bd u + G (y + a - C xe)`, `u = -K xe`, plant `x+ = Ad x
/// + Bd u`, with faer products (not the library's loops): its innovations over `len` steps.
fn plain_innovations(
    ad: &Mat<f64>,
    bd: &Mat<f64>,
    g: &Mat<f64>,
    p: &chaosmask::design::Plant,
    a: &[f64],
    len: usize,
) -> Vec<f64> {
    let ny = p.ny();
    let mut x = Mat::from_fn(p.nx(), 1, |i, _| p.x0[i]);
    let mut xe = Mat::<f64>::zeros(p.nx(), 1);
    let mut out = Vec::new();
    for k in 0..len {
        let y = &p.c * &x;
        let ak = Mat::from_fn(ny, 1, |i, _| a.get(k * ny + i).copied().unwrap_or(0.0));
        let z = &y + &ak - &p.c * &xe;
        out.extend((0..ny).map(|i| z[(i, 0)]));
        let u = -(&p.k * &xe);
        x = ad * &x + bd * &u;
        xe = ad * &xe + bd * &u + g * &z;
    }
    out
}

/// Superposition: with the injection, the unprotected innovation is the attack-free one plus
/// `phi_a`, to rounding, for a sine of size 0.3 in the direction (0.6, 0.8).
#[test]
fn the_fdi_makes_the_unprotected_innovation_exactly_free_plus_phi_a() {
    let (d, r) = common::reference_digital(0.01);
    let lc = d.eavesdropper_gain.clone().expect("the reference design gives one");
    let (_, g) = zoh(d.plant.a.as_ref(), lc.as_ref(), 0.01).unwrap();
    let len = 3000;
    let phi: Vec<f64> = (0..len)
        .flat_map(|k| {
            let s = 0.3 * (0.7 * k as f64 * 0.01).sin();
            [0.6 * s, 0.8 * s]
        })
        .collect();
    let a = fdi_injection(&r.model, &d.plant, &g, &phi, len);
    let free = plain_innovations(&r.model.a_d, &r.model.b_d, &g, &d.plant, &[], len);
    let hit = plain_innovations(&r.model.a_d, &r.model.b_d, &g, &d.plant, &a, len);
    let worst = (0..2 * len).map(|j| (hit[j] - free[j] - phi[j]).abs()).fold(0.0, f64::max);
    assert!(worst < 1e-9, "largest departure {worst:e}");
}

/// The shipped twin's scenarios: the eavesdropper's error without the mask decays (spectral
/// radius below 1) to rounding while the masked one stays of the mask's size; the replay of
/// 10 s old packets is caught at once and the window is quiet without it; the FDI is sized
/// to 0.99 sqrt(nu) and reported with its verdict.
#[test]
fn the_twins_attacks_in_discrete_time() {
    let d = chaosmask::design::load(std::path::Path::new("designs/b747-rossler-digital.toml")).unwrap();
    let full = chaosmask::pipeline::digital_full(&d, &mut chaosmask::progress::Quiet).unwrap();
    let a = full.attacks.expect("a verified gain").expect("the scenarios run");
    let e = &a.eavesdrop;
    assert!(e.spectral_radius < 1.0);
    assert!(e.unmasked_floor < 1e-12 && e.masked_floor > 0.1 && e.masked_floor > 1e6 * e.state_scale, "{e:?}");
    let r = &a.replay[0];
    assert_eq!(r.detected_at, Some(40.0), "{r:?}");
    assert!(r.attack_free_max < a.threshold && r.max_statistic > a.threshold, "{r:?}");
    let f = &a.fdi[0];
    assert!((f.m_used - 0.99 * a.threshold.sqrt()).abs() < 1e-15 && f.m_design == 0.5, "{f:?}");
    assert_eq!(f.detected_at.is_some(), f.max_statistic > a.threshold, "{f:?}");
}
