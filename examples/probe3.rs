use chaosmask::analysis::*;
use chaosmask::design::*;
use chaosmask::lmi::*;
use chaosmask::scaling::Scaling;
fn show(tag: &str, s: &Synthesis) {
    println!("== {tag}: status {:?} :: {}", s.outcome.status, s.outcome.message);
    println!("   solver {:?} it {} t {:.4}", s.outcome.solver.status, s.outcome.solver.iterations, s.outcome.solver.solve_time);
    if let Some(g) = &s.outcome.gain { println!("   ||L|| {:.4} slowest {:.5} hurwitz {} ell_tol {:.5}", g.norm, g.slowest_pole, g.hurwitz, g.ell_tolerated); }
    for m in &s.margins { println!("   margin {:?}: gamma_min {:.4e} est {:.5} verified {:.5} margin {:.4} (est {:.4}) solves {} status {}", m.form, m.gamma_min, m.ell_max_estimate, m.ell_max_verified, m.margin, m.margin_estimate, m.solves, m.solver.status); }
    if let Some(mu) = &s.mu_search { println!("   mu_max {:.4e} mu {:.4e} bound {:.4} solves {}", mu.mu_max, mu.mu, mu.bound, mu.solves); }
    println!("   seconds {:.3}", s.seconds);
}
fn main() {
    let d = load(std::path::Path::new("designs/b747-rossler.toml")).unwrap();
    let pg = load(std::path::Path::new("designs/b747-rossler-paper-gain.toml")).unwrap();
    let sc = Scaling::beta(3, 2, 100.0, ScalingMode::Mask);
    let a = analyze(&d, Some(&sc), &AnalysisSettings::default()).unwrap();
    for form in [LmiForm::Paper, LmiForm::Structured] {
      for obj in [Objective::Feasibility, Objective::MinGain] {
        let st = LmiSettings { form, objective: obj, ..LmiSettings::default() };
        show(&format!("unscaled {form:?} {obj:?}"), &synthesize(&a.unscaled, &st, None).unwrap());
        show(&format!("scaled {form:?} {obj:?}"), &synthesize(a.scaled.as_ref().unwrap(), &st, None).unwrap());
      }
    }
    let st = LmiSettings { form: LmiForm::Paper, ..LmiSettings::default() };
    show("paper gain, scaled mask mode", &synthesize(a.scaled.as_ref().unwrap(), &st, pg.observer_gain.as_ref()).unwrap());
}
