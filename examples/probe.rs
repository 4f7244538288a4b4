use chaosmask::analysis::*;
use chaosmask::scaling::Scaling;
use chaosmask::design::ScalingMode;
fn main() {
    let d = chaosmask::design::load(std::path::Path::new("designs/b747-rossler.toml")).unwrap();
    let t = std::time::Instant::now();
    let sc = Scaling::beta(3, 2, 100.0, ScalingMode::Mask);
    let a = analyze(&d, Some(&sc), &AnalysisSettings::default()).unwrap();
    println!("total {:?}", t.elapsed());
    let b = &a.attractor;
    println!("sigma {:?} conv {} steps {:?} t {}", b.sigma, b.convergence, b.steps, b.seconds);
    for (name, c) in [("unscaled", &a.unscaled), ("scaled", a.scaled.as_ref().unwrap())] {
        println!("{name}: ell [{}, {}] vertex {:?} boxes {} t {}", c.lipschitz.lower, c.lipschitz.upper, c.lipschitz.vertex_exact, c.lipschitz.boxes, c.lipschitz.seconds);
        let u = &c.unobservability;
        println!("  delta_jw {:?}", u.delta_jw);
        println!("  cross {:?} agree {:?}", u.cross_check, u.methods_agree);
        println!("  delta_c {:?}", u.delta_c);
        println!("  warnings {:?}", u.warnings);
    }
    println!("other mode {:?}", a.scaled_other_mode.as_ref().unwrap().delta_jw);
}
