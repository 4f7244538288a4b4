//! The mask nonlinearity `phi`: exact multivariate polynomials plus elementary-function terms.
//!
//! A design writes each `phi_i` as an expression string ("-0.5*xi2^2"). [`parse`] turns it into a
//! [`Polynomial`] in canonical form (monomials sorted, like terms merged, zero terms dropped), so
//! evaluation, the exact Jacobian, interval bounds and coordinate scaling are all computed on the
//! polynomial itself rather than on a numerical approximation.

pub mod expr;
pub mod map;
mod parse;
mod phi_map;
mod polynomial;

pub use expr::{Expr, Func};
pub use parse::{MAX_DEGREE, MAX_DEPTH, MAX_LENGTH, MAX_TERMS, ParseError, parse, parse_elementary};
pub use phi_map::{CompiledPolyMap, Jacobian, PolyMap};
pub use polynomial::{Display, Monomial, Polynomial};
