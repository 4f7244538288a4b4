//! Links the system OpenBLAS (Debian's `libopenblas-dev`), which provides the BLAS and LAPACK
//! routines clarabel's SDP support calls (see README, "Set-up"), and records the versions of
//! the numerical crates from Cargo.lock for the report's provenance section.
fn main() {
    println!("cargo:rustc-link-lib=dylib=openblas");
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-changed=Cargo.lock");
    let lock = std::fs::read_to_string("Cargo.lock").unwrap_or_default();
    for krate in ["faer", "clarabel", "nalgebra", "argmin", "plotters"] {
        let needle = format!("name = \"{krate}\"\nversion = \"");
        let version = lock.find(&needle).and_then(|i| lock[i + needle.len()..].split('"').next()).unwrap_or("unknown");
        println!("cargo:rustc-env=CHAOSMASK_DEP_{}={version}", krate.to_uppercase());
    }
    let rustc = std::env::var("RUSTC").unwrap_or_else(|_| "rustc".into());
    let version = std::process::Command::new(rustc)
        .arg("--version")
        .output()
        .ok()
        .and_then(|o| String::from_utf8(o.stdout).ok())
        .unwrap_or_else(|| "unknown".into());
    println!("cargo:rustc-env=CHAOSMASK_RUSTC={}", version.trim());
}
