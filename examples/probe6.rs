use chaosmask::analysis::AnalysisSettings;
use chaosmask::pipeline::{Quiet, synth};
use chaosmask::sim::{model::SimModel, run::*, visibility::*, sampled::SampledT};
fn main() {
    let d = chaosmask::design::load(std::path::Path::new("designs/b747-rossler.toml")).unwrap();
    let r = synth(&d, &AnalysisSettings::default(), &mut Quiet).unwrap();
    let c = r.analysis.design_coordinates();
    let g = r.synthesis.outcome.gain.as_ref().unwrap();
    let lp = d.eavesdropper_gain.clone().unwrap();
    let mut model = SimModel::new(&d, &c.mask, &c.system, &c.attractor.sigma, &g.l, &lp);
    let t = TransferT::new(&c.system.a_bar, &c.system.c_bar, &g.l, &d.plant.a, &d.plant.c, &lp);
    for zero_phi in [false, true] {
      if zero_phi { model.phi = chaosmask::poly::PolyMap::new(vec![chaosmask::poly::Polynomial::zero(3); 3]); }
      for (w, dir) in [(1.1069, None), (0.5, Some(vec![0.7071, 0.7071])), (3.0, Some(vec![1.0, 0.0]))] {
        let (v, _) = t.worst_direction(w).unwrap();
        let v: Vec<faer::c64> = match dir { Some(d) => d.iter().map(|x| faer::c64::new(*x, 0.0)).collect(), None => v };
        let peak = phasor_peak(&v, w);
        let tc = t.at(w); let td = SampledT::new(&model, 1e-3).at(w);
        let tv = |m: &faer::Mat<faer::c64>| -> f64 { let x: Vec<faer::c64> = (0..2).map(|i| (0..2).map(|j| m[(i,j)]*v[j]).sum()).collect(); phasor_peak(&x, w) / peak };
        let steps = 300_000; let start = 30_000;
        let cfg = RunConfig { steps, dt: 1e-3, plan: Plan::Fdi { start, end: steps+1, phi_a: PhiA::Phasor { vr: v.iter().map(|z| z.re).collect(), vi: v.iter().map(|z| z.im).collect(), omega: w, scale: 0.5/peak } }, windows: vec![(start, steps+1)], noise: None, threshold: 1e-4, trace: false, steady_from: Some(250_000) };
        let o = run(&model, &cfg);
        println!("phi0={zero_phi} w={w}: cont {:.6} sampled {:.6} sim {:.6}", 0.5*tv(&tc), 0.5*tv(&td), o.dz_max_steady[0]);
      }
    }
}
