//! Links the system OpenBLAS (Debian's `libopenblas-dev`), which provides the BLAS and LAPACK
//! routines clarabel's SDP support calls (see README, "Set-up").
fn main() {
    println!("cargo:rustc-link-lib=dylib=openblas");
    println!("cargo:rerun-if-changed=build.rs");
}
