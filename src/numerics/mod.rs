//! Shared numerics: integrators, dense linear algebra, interval arithmetic, and the
//! Hamiltonian imaginary-axis test used by the distance to unobservability and the
//! H-infinity norm. Every stage calls these instead of carrying its own copy.

pub mod dense;
pub mod evt;
pub mod expm;
pub mod hamiltonian;
pub mod hinf;
pub mod interval;
pub mod interval_elementary;
pub mod linalg;
pub mod lipschitz1d;
pub mod ode;
pub mod optimize;
pub mod pbh;
pub mod riccati;
pub mod stats;
