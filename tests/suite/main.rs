//! The integration tests, as one test crate: one binary to build and link instead of one per
//! file (the test command spent most of its time compiling and linking some forty of them). Each
//! module is one topic, named as its file; `cargo test --release --test suite -- lmi::` runs one.
//! The helpers they share are in `common`.

mod common;

mod adversary;
mod analysis;
mod architecture;
mod design_errors;
mod designs;
mod detectability;
mod digital;
mod digital_attacks;
mod digital_maps;
mod digital_report;
mod docs_samples;
mod elementary_designs;
mod evidence_gates;
mod exact_loop;
mod exit_codes;
mod firmware;
mod gain_margin;
mod input_limits;
mod interruption;
mod lipschitz_elementary;
mod lmi;
mod machine_independence;
mod matrix_files;
mod output_safety;
mod properties_design_text;
mod properties_elementary;
mod properties_phi;
mod report;
mod riccati;
mod robustness;
mod scaling_search;
mod simulate;
mod size_limits;
mod stealth;
mod untrusted_text;
mod usability;
