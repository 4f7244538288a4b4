//! Using chaosmask as a library: load a design, synthesise a gain, check it independently and
//! print it.
//!
//! ```text
//! cargo run --release --example synthesize -- designs/b747-rossler.toml
//! ```

use chaosmask::Quiet;
use chaosmask::analysis::AnalysisSettings;
use chaosmask::design::load;
use chaosmask::lmi::verify;
use chaosmask::pipeline::synth;
use std::path::PathBuf;

fn main() -> anyhow::Result<()> {
    let path: PathBuf = std::env::args().nth(1).unwrap_or_else(|| "designs/b747-rossler.toml".into()).into();
    let design = load(&path)?;
    let report = synth(&design, &AnalysisSettings::default(), &mut Quiet)?;
    let syn = &report.synthesis;
    println!("{}: {} ({})", design.name, syn.outcome.status().as_str(), syn.outcome);
    println!("ell = {:.6}, margin of the {} form = {:.4}", syn.ell, syn.form.as_str(), syn.margin().margin);
    // A feasible verdict holds a verified certificate and its gain; nothing else does.
    let Some((cert, gain)) = syn.outcome.feasible() else { return Ok(()) };
    // The certificate is already checked; check it once more by hand to show the API.
    let coords = report.analysis.design_coordinates();
    let lmi = chaosmask::lmi::ObserverLmi::new(&coords.system, &coords.mask.phi, syn.form, syn.decay_rate, syn.eps);
    let lmi = if syn.given_gain { lmi.for_gain(&gain.l) } else { lmi };
    let again = verify(&lmi, &cert.p, cert.n.as_ref(), syn.gamma)?;
    let e = again.evidence();
    println!(
        "independent check: max eig(LMI) = {:.3e}, min eig(P) = {:.3e}, passed = {}",
        e.max_eig_lmi,
        e.min_eig_p,
        again.is_passed()
    );
    println!("||L||_2 = {:.4}, slowest observer pole {:.4}", gain.norm, gain.slowest_pole);
    for i in 0..gain.l.nrows() {
        let row: Vec<String> = (0..gain.l.ncols()).map(|j| format!("{:>12.6}", gain.l[(i, j)])).collect();
        println!("  {}", row.join(" "));
    }
    Ok(())
}
