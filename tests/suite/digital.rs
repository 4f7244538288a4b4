//! The digital protocol (docs/method.md §12): the discrete observer LMI against closed forms,
//! and the reference design's digital twin against figures computed independently of this
//! code.

use crate::common;

use chaosmask::design::{DigitalProtocol, LmiForm, LmiSettings};
use chaosmask::digital::h_max::{h_max, margin_curve};
use chaosmask::digital::sim::simulate;
use chaosmask::digital::{Context, digital_design};
use chaosmask::lmi::lipschitz_margin;
use chaosmask::lmi::observer_lmi::{ObserverLmi, Time};
use chaosmask::poly::{PolyMap, Polynomial};
use chaosmask::system::ExtendedSystem;
use faer::Mat;

/// A scalar error `e+ = a e + w` with `|w| <= ell |e|` is stable for every such `w` exactly when
/// `|a| + ell < 1` (the worst `w` is `ell e` with the sign of `a`), and the S-procedure is
/// lossless for one constraint, so the LMI's margin is `ell_max = rho - |a|` (decay `rho`).
#[test]
fn the_scalar_discrete_lmi_tolerates_exactly_one_minus_the_pole() {
    let sys = ExtendedSystem {
        a_bar: Mat::from_fn(1, 1, |_, _| 2.0),
        b_bar: Mat::zeros(1, 0),
        c_bar: Mat::from_fn(1, 1, |_, _| 1.0),
        nxi: 1,
    };
    let x2 = Polynomial::variable(1, 0).mul(&Polynomial::variable(1, 0));
    let phi = PolyMap::new(vec![x2]);
    let settings = LmiSettings::default();
    // The delta form's ell is ell_h / h: at h = 1 the two agree, at h = 0.1 ell_max = (rho - |a|) / h.
    for (rho, l, h) in [(1.0, 1.5, 1.0), (1.0, 2.3, 1.0), (0.9, 1.8, 1.0), (1.0, 1.5, 0.1), (0.9, 2.2, 0.01)] {
        let lmi =
            ObserverLmi::discrete(&sys, &phi, LmiForm::Paper, (rho, h), 1e-9).for_gain(&Mat::from_fn(1, 1, |_, _| l));
        let m = lipschitz_margin(&lmi, 0.1 / h, &settings).unwrap();
        let exact = (rho - (2.0f64 - l).abs()) / h;
        // The verified end is below the supremum (strict LMI, eps margins) and close to it.
        assert!(m.ell_max_verified <= exact * (1.0 + 1e-9), "rho {rho}, l {l}: {} > {exact}", m.ell_max_verified);
        assert!(m.ell_max_verified >= exact * (1.0 - 1e-3), "rho {rho}, l {l}: {} << {exact}", m.ell_max_verified);
        // The bounded-real lemma on the unit circle, without the LMI: the closed loop 2 - l
        // with decay rho has ||(z - (2 - l) / rho)^-1 / rho||_inf = 1 / (rho - |2 - l|) (ell_h units).
        let a_cl = Mat::from_fn(1, 1, |_, _| 2.0 - l);
        let br = lmi.bounded_real_norm_discrete(a_cl.as_ref(), 1e-10).unwrap();
        let inv = 1.0 / (exact * h);
        assert!(br.lower <= inv * (1.0 + 1e-9) && inv <= br.upper * (1.0 + 1e-9), "rho {rho}, l {l}: {br:?} vs {inv}");
    }
    // Synthesised: the deadbeat gain l = 2 makes the pole 0, so the supremum is 1 (not attained).
    let lmi = ObserverLmi::discrete(&sys, &phi, LmiForm::Paper, (1.0, 1.0), 1e-9);
    let m = lipschitz_margin(&lmi, 0.1, &settings).unwrap();
    assert!(m.ell_max_verified < 1.0 && m.ell_max_verified > 0.99, "{}", m.ell_max_verified);
}

/// The margin of the continuous LMI with the discrete paper-like form's `E_out = E_in = [I_3;
/// 0]` on the reference design's scaled coordinates: the limit of the discrete margin as h -> 0.
fn continuous_limit() -> f64 {
    let d = common::reference_design();
    let (_, scaled) = common::reference_coordinates();
    let continuous = ObserverLmi {
        form: LmiForm::Paper,
        time: Time::Continuous,
        a_tilde: scaled.system.a_bar.clone(),
        c_bar: scaled.system.c_bar.clone(),
        e_out: (0..3).collect(),
        e_in: (0..3).collect(),
        decay_rate: 0.0,
        eps: d.lmi.eps,
    };
    lipschitz_margin(&continuous, scaled.lipschitz.upper, &d.lmi).unwrap().margin_estimate
}

/// The reference design's digital twin: the Rossler mask as its RK4 map (beta = 100, "mask"
/// mode), the paper-like discrete form (`E_out = E_in = [I_3; 0]`). Two independent figures:
/// - as h -> 0 the discrete LMI with `ell_h ~ h ell` tends to the continuous LMI with the same
///   `E_out`, `E_in`, solved here by the continuous form of the same builder (a different
///   matrix, no map, no sampling); at h = 3 ms the two differ by O(h ||Abar||) = 3 %;
/// - an independent implementation (other language, other solver) found the margin at h = 200
///   ms to be about 1.1: feasible, with little room.
#[test]
fn the_reference_digital_twin_tends_to_the_continuous_design_and_loses_margin_with_h() {
    let (_, scaled) = common::reference_coordinates();
    let digital = |h: f64| common::with_twin_context(|_, cx| digital_design(cx, &common::twin_protocol(h)).unwrap());
    let limit = continuous_limit();
    let small = digital(3e-3);
    let rel = small.margin.margin_estimate / limit - 1.0;
    assert!(rel.abs() < 0.05, "h = 3 ms: {} against the continuous limit {limit}", small.margin.margin_estimate);
    // ell_h = h ell (1 + O(h)): measured 1.2 % above at 3 ms.
    assert!((small.lipschitz.upper / (3e-3 * scaled.lipschitz.upper) - 1.0).abs() < 0.05);
    let margins: Vec<f64> = [1e-2, 3e-2, 0.1, 0.2]
        .into_iter()
        .map(|h| {
            let r = digital(h);
            // The sensor's orbit stays in the box the receiver clips to.
            assert!(r.box_check.inside, "h = {h}: {:?}", r.box_check);
            assert!(r.margin.margin <= r.margin.margin_estimate * (1.0 + 1e-9));
            r.margin.margin
        })
        .collect();
    assert!(margins.windows(2).all(|w| w[0] > w[1]), "{margins:?}");
    let last = margins[3];
    assert!(last > 1.0 && last < 1.2, "h = 200 ms: margin {last}, expected about 1.1 and feasible");
}

/// The largest sample period: the bisection's bracket is tight, the design verifies at its
/// lower end and not at its upper end (evaluated again here), and it lies where the margin
/// curve crosses 1 (above 187 ms, where the curve's margin is 1.27, below 433 ms, where
/// nothing verifies). The curve tends to the continuous limit as h shrinks (the delta form).
#[test]
fn h_max_brackets_the_largest_verified_sample_period() {
    common::with_twin_context(|_, cx| h_max_case(cx));
}

fn h_max_case(cx: &Context<'_>) {
    let p = common::twin_protocol(0.01);
    let hm = h_max(cx, &p, digital_design(cx, &p).unwrap().feasible);
    let (good, bad) = (hm.verified.unwrap(), hm.fails.unwrap());
    assert!(bad / good <= cx.settings.h_max.ratio, "[{good}, {bad}]");
    let at = |h: f64| digital_design(cx, &DigitalProtocol { sample_time: h, ..p });
    assert!(at(good).unwrap().feasible);
    assert!(at(bad).map_or(true, |r| !r.feasible));
    let curve = margin_curve(cx, &p);
    let last_ok = curve.iter().rposition(|c| c.feasible).unwrap();
    assert!(curve[last_ok].h <= good && good < curve[last_ok + 1].h, "{curve:?}");
    assert!(curve[..=last_ok].iter().all(|c| c.feasible), "a gap below h_max: {curve:?}");
    // The smallest period's margin is within 0.2 % of the continuous form with the same
    // E_out, E_in: O(h ||Abar||) = 1e-3 at 0.1 ms.
    let limit = continuous_limit();
    assert!((curve[0].margin / limit - 1.0).abs() < 2e-3, "{} against {limit}", curve[0].margin);
}

/// The digital loop with no attack: the receiver's map is the sensor's, so the estimation error
/// at the samples falls to rounding (the continuous design run by a sampled receiver keeps a
/// floor that grows with h instead).
#[test]
fn the_digital_twin_unmasks_to_machine_precision() {
    let (d, r) = common::reference_digital(0.01);
    let (_, scaled) = common::reference_coordinates();
    let g = r.gain.as_ref().expect("verified");
    assert!(g.spectral_radius < 1.0);
    // The discrete distance's two methods agree on the twin.
    assert_eq!(r.unobservability_agree, Some(true), "{:?} vs {:?}", r.unobservability, r.unobservability_level_set);
    // The exported gain's own margin two ways: the LMI in P alone for that gain (Clarabel and
    // the verifier, the synthesis's figure, recomputed here by the margin driver) and the
    // bounded-real norm on the unit circle (level sets, no SDP); the S-procedure with one block
    // is lossless, so they agree up to the LMI's eps and the margin driver's bisection.
    let lmi = ObserverLmi::discrete(&r.model.system, &r.model.map.phi, d.lmi.form, (1.0, 0.01), d.lmi.eps);
    let m = lipschitz_margin(&lmi.for_gain(&g.l), g.ell_certified / 0.01, &d.lmi).unwrap();
    assert!(
        g.gain_margin > 1.0 && g.gain_margin < r.margin.margin,
        "{} vs the LMI's {}",
        g.gain_margin,
        r.margin.margin
    );
    assert!((m.margin / g.gain_margin - 1.0).abs() < 1e-3, "LMI {} vs the synthesis's {}", m.margin, g.gain_margin);
    let bounded_real = 1.0 / (g.ell_certified * g.bounded_real.upper);
    assert!((bounded_real / g.gain_margin - 1.0).abs() < 1e-3, "bounded-real {bounded_real} vs LMI {}", g.gain_margin);
    // 200 s: the slowest error mode (spectral radius 0.996 per 10 ms) falls below rounding
    // after about 90 s.
    let run = simulate(&r.model, &d.plant, &scaled.mask, &g.l, &scaled.attractor.sigma, 20_000);
    let first = run.error[0];
    let tail = run.error[18_000..].iter().fold(0.0f64, |m, v| m.max(*v));
    assert!(tail < 1e-13 * first, "the last 20 s: {tail:e} of {first:e}");
}

/// The shipped digital twin through the commands: `synth --json` verifies it with `h_max`
/// bracketed, `check` passes it and fails a `min_h_max` above the bracket, `export --c` writes
/// four files that compile, and refuses a continuous design with exit 2.
#[test]
fn the_shipped_digital_twin_through_the_commands() {
    let bin = env!("CARGO_BIN_EXE_chaosmask");
    let design = "designs/b747-rossler-digital.toml";
    let out = std::process::Command::new(bin).args(["synth", "--json", design]).output().unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["digital"]["feasible"], true);
    let (good, bad) = (v["h_max"]["verified"].as_f64().unwrap(), v["h_max"]["fails"].as_f64().unwrap());
    assert!(good > 0.1 && bad > good, "[{good}, {bad}]");
    let out = std::process::Command::new(bin).args(["check", design]).output().unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stdout));
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(design).unwrap().replace("min_h_max = 0.1", "min_h_max = 0.5");
    let strict = dir.path().join("strict.toml");
    std::fs::write(&strict, text).unwrap();
    let out = std::process::Command::new(bin).arg("check").arg(&strict).output().unwrap();
    let said = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "{said}");
    assert!(said.contains("min_h_max = 0.5"), "{said}");
    let fw = dir.path().join("fw");
    let out = std::process::Command::new(bin).args(["export", "-q", design, "--c"]).arg(&fw).output().unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    for f in ["chaosmask_sensor.c", "chaosmask_receiver.c"] {
        let cc = std::process::Command::new("cc")
            .args(["-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", "-c", f])
            .current_dir(&fw)
            .output()
            .unwrap();
        assert!(cc.status.success(), "{f}: {}", String::from_utf8_lossy(&cc.stderr));
    }
    let out = std::process::Command::new(bin)
        .args(["export", "-q", "designs/b747-rossler.toml", "--c"])
        .arg(dir.path().join("fw2"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("protocol.kind"));
    assert!(!dir.path().join("fw2").exists(), "nothing written for a refused design");
}

/// The discrete distance to unobservability against closed forms: with `C = 0` it is the
/// distance of the eigenvalues to the unit circle, `min_i | |lambda_i| - 1 |`, attained at the
/// eigenvalue's angle; for a scalar pair it is `sqrt((1 - |a|)^2 + c^2)`. Both methods, the
/// branch and bound over the angle and the level sets of the Cayley-transformed pencil, each
/// bracket the exact value (the minima at `theta = pi` are the Cayley map's point at infinity).
#[test]
fn the_circle_distance_matches_closed_forms() {
    use chaosmask::numerics::linalg::mat_from_rows;
    use chaosmask::unobservability::{circle_distance, circle_distance_level_set};
    let tol = 1e-9;
    let check = |a: Mat<f64>, c: Mat<f64>, exact: f64, at: Option<f64>| {
        let by_bnb = circle_distance(a.as_ref(), c.as_ref(), tol).unwrap();
        let by_level_set = circle_distance_level_set(a.as_ref(), c.as_ref(), tol).unwrap().expect("resolved");
        for b in [by_bnb, by_level_set] {
            assert!(b.lower <= exact + 1e-12 && exact <= b.upper + 1e-12, "{b:?} against {exact}");
            assert!(b.upper - b.lower <= tol * 1.01, "{b:?}");
            if let Some(t) = at {
                assert!((b.argmin - t).abs() < 1e-4, "{b:?} at {t}");
            }
        }
    };
    check(mat_from_rows(&[vec![0.5, 0.0], vec![0.0, -0.8]]), Mat::zeros(1, 2), 0.2, Some(std::f64::consts::PI));
    check(mat_from_rows(&[vec![-0.6]]), mat_from_rows(&[vec![0.3]]), 0.5, Some(std::f64::consts::PI));
    let (r, phi) = (0.7f64, 1.1f64);
    let rot = mat_from_rows(&[vec![r * phi.cos(), -r * phi.sin()], vec![r * phi.sin(), r * phi.cos()]]);
    check(rot.clone(), Mat::zeros(1, 2), 0.3, Some(phi));
    // The rotation seen through its first coordinate: no closed form, but the two methods'
    // brackets overlap, and stacking rows can only raise sigma_min above the C = 0 value 0.3.
    let c = mat_from_rows(&[vec![0.2, 0.0]]);
    let a = circle_distance(rot.as_ref(), c.as_ref(), tol).unwrap();
    let b = circle_distance_level_set(rot.as_ref(), c.as_ref(), tol).unwrap().expect("resolved");
    assert!(a.lower <= b.upper + 1e-12 && b.lower <= a.upper + 1e-12, "{a:?} against {b:?}");
    assert!(b.lower > 0.3 && a.lower > 0.3, "{a:?}, {b:?}");
}

/// `[observer] L` on a digital design is checked, not replaced: the twin's own synthesised gain
/// given back verifies with the same bounded-real margin, and `L = 0` (the open loop, whose
/// B747 phugoid pole lies outside the unit circle once sampled) does not.
#[test]
fn a_given_digital_gain_is_checked_by_the_lmi_and_the_bounded_real_norm() {
    let (_, r) = common::reference_digital(0.01);
    let g = r.gain.as_ref().expect("verified");
    let rows = |m: &Mat<f64>| {
        let r: Vec<String> = (0..m.nrows())
            .map(|i| format!("[{}]", (0..m.ncols()).map(|j| format!("{:e}", m[(i, j)])).collect::<Vec<_>>().join(", ")))
            .collect();
        format!("[observer]\nL = [{}]\n", r.join(", "))
    };
    let load = |l: &Mat<f64>| {
        let text = format!("{}\n{}", common::DIGITAL_TWIN, rows(l));
        let d = chaosmask::design::parse_design(text.as_bytes(), std::path::Path::new("given.toml")).unwrap();
        chaosmask::pipeline::digital(&d, &mut chaosmask::progress::Quiet).unwrap()
    };
    let back = load(&g.l);
    let given = back.digital.gain.as_ref().expect("the given gain verifies");
    assert!(given.given && back.digital.feasible);
    assert!((given.gain_margin / g.gain_margin - 1.0).abs() < 1e-9, "{} vs {}", given.gain_margin, g.gain_margin);
    let open = load(&Mat::zeros(g.l.nrows(), g.l.ncols()));
    assert!(!open.digital.feasible && open.digital.gain.is_none());
}

/// `[lmi] objective = "min-gain"` on the twin: the min-gain search's gain is exported when it is
/// smaller than the feasibility solve's, and it still verifies, so its own bounded-real margin
/// (computed without the LMI) is at least 1: it tolerates the certified ell_h.
#[test]
fn the_min_gain_objective_exports_a_smaller_gain_that_still_tolerates_ell_h() {
    let (_, feasibility) = common::reference_digital(0.01);
    let text = common::replace_once(common::DIGITAL_TWIN, "objective = \"feasibility\"", "objective = \"min-gain\"");
    let d = chaosmask::design::parse_design(text.as_bytes(), std::path::Path::new("mg.toml")).unwrap();
    let r = chaosmask::pipeline::digital(&d, &mut chaosmask::progress::Quiet).unwrap();
    let (g, f) = (r.digital.gain.as_ref().expect("verified"), feasibility.gain.as_ref().unwrap());
    assert!(g.min_gain && g.norm < 0.5 * f.norm, "{} vs {}", g.norm, f.norm);
    assert!(g.gain_margin >= 1.0 && g.spectral_radius < 1.0, "{g:?}");
}

/// `[protocol] spectral_radius = 0.99`: the LMI then certifies `V(e+) <= rho^2 V(e)` for the
/// linear part, so the verified gain's closed loop has every eigenvalue inside the circle of
/// radius 0.99 (checked from the eigenvalues, not the LMI), where the unconstrained design's
/// gain has 0.996; the margin can only shrink.
#[test]
fn a_spectral_radius_bound_is_met_by_the_verified_gain() {
    let (_, free) = common::reference_digital(0.01);
    let text = common::replace_once(
        common::DIGITAL_TWIN,
        "sample_time = 0.01\n",
        "sample_time = 0.01\nspectral_radius = 0.99\n",
    );
    let d = chaosmask::design::parse_design(text.as_bytes(), std::path::Path::new("rho.toml")).unwrap();
    let r = chaosmask::pipeline::digital(&d, &mut chaosmask::progress::Quiet).unwrap();
    let g = r.digital.gain.as_ref().expect("verified with the decay");
    assert!(g.spectral_radius < 0.99, "{}", g.spectral_radius);
    assert!(free.gain.as_ref().unwrap().spectral_radius > 0.995);
    assert!(r.digital.margin.margin < free.margin.margin, "{} vs {}", r.digital.margin.margin, free.margin.margin);
}
