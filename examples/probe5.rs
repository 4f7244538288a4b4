use chaosmask::analysis::AnalysisSettings;
use chaosmask::pipeline::{Quiet, synth};
use chaosmask::sim::*;
fn main() {
    for f in ["designs/b747-rossler.toml", "designs/b747-rossler-paper-gain.toml"] {
        let d = chaosmask::design::load(std::path::Path::new(f)).unwrap();
        let r = synth(&d, &AnalysisSettings::default(), &mut Quiet).unwrap();
        let t = std::time::Instant::now();
        match simulate(&d, &r, &SimOptions::default(), &mut Quiet) {
            Ok(s) => {
                println!("{f}: {:.3}s", t.elapsed().as_secs_f64());
                println!("  none {:?}", s.no_attack);
                println!("  eav {:?}", s.eavesdrop);
                println!("  replay {:?}", s.replay);
                let fd = s.fdi.as_ref().unwrap();
                println!("  fdi dz m {:.4} u {:.4} exposed {} dev {:.4} vis {:.4} at {:.4} dir {:?} pred {:.5} sampled {:.5} sim {:.5}", fd.max_dz_masked, fd.max_dz_unmasked, fd.exposed, fd.estimate_deviation, fd.visibility, fd.visibility_omega, fd.visibility_direction, fd.worst_case_predicted, fd.worst_case_predicted_sampled, fd.worst_case_max_dz);
            }
            Err(e) => println!("{f}: error {e}"),
        }
    }
}
