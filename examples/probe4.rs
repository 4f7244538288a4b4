use chaosmask::analysis::*;
use chaosmask::design::*;
use chaosmask::lmi::*;
use chaosmask::lmi::sdp::*;
use clarabel::solver::DefaultSettingsBuilder;
fn main() {
    let d = load(std::path::Path::new("designs/b747-rossler.toml")).unwrap();
    let a = analyze(&d, None, &AnalysisSettings::default()).unwrap();
    let c = &a.unscaled;
    let ell = c.lipschitz.upper;
    let lmi = ObserverLmi::new(&c.system, &c.mask.phi, LmiForm::Paper, 0.0, 1e-6);
    for (name, st) in [
        ("default", DefaultSettingsBuilder::default().verbose(false).build().unwrap()),
        ("noequil", DefaultSettingsBuilder::default().verbose(false).equilibrate_enable(false).build().unwrap()),
        ("nochordal", DefaultSettingsBuilder::default().verbose(false).chordal_decomposition_enable(false).build().unwrap()),
        ("nopresolve", DefaultSettingsBuilder::default().verbose(false).presolve_enable(false).build().unwrap()),
        ("reltol", DefaultSettingsBuilder::default().verbose(false).tol_infeas_rel(1e-6).tol_infeas_abs(1e-6).build().unwrap()),
        ("verbose", DefaultSettingsBuilder::default().verbose(true).build().unwrap()),
    ] {
        let mut prob = SdpProblem::new();
        let vars = lmi.add_to(&mut prob, Gamma::Fixed(ell.powi(-2)));
        let _ = vars;
        let sol = prob.solve(st);
        let cert = prob.check_infeasibility(&sol.z);
        println!("{name}: {:?} it {} time {:.4} cert {:?}", sol.status, sol.report.iterations, sol.report.solve_time, cert);
    }
}
