//! Local 1-D minimisation with argmin's Brent method, for polishing a candidate found by a
//! certified global search (frequencies, beta, mu). Brent itself certifies nothing: callers use
//! it only to improve an upper bound or to pick a good point.

use argmin::core::{CostFunction, Error, Executor, State};
use argmin::solver::brent::BrentOpt;
use std::cell::RefCell;

struct Cost<'a, F> {
    f: RefCell<&'a mut F>,
}

impl<F> CostFunction for Cost<'_, F>
where
    F: FnMut(f64) -> Result<f64, String>,
{
    type Param = f64;
    type Output = f64;

    fn cost(&self, x: &f64) -> Result<f64, Error> {
        (self.f.borrow_mut())(*x).map_err(|e| argmin::core::ArgminError::InvalidParameter { text: e }.into())
    }
}

/// The best point found by Brent's method on `[a, b]` and its value. `f` returns `Err` to
/// abort (the message is passed through). Converges to a local minimum to `x_tol`.
pub fn brent_minimize<F>(mut f: F, a: f64, b: f64, x_tol: f64, max_iters: u64) -> Result<(f64, f64), String>
where
    F: FnMut(f64) -> Result<f64, String>,
{
    if b <= a {
        let v = f(a)?;
        return Ok((a, v));
    }
    let cost = Cost { f: RefCell::new(&mut f) };
    let solver = BrentOpt::new(a, b).set_tolerance(1e-10, x_tol.max(1e-15));
    let res = Executor::new(cost, solver).configure(|s| s.max_iters(max_iters)).run().map_err(|e| e.to_string())?;
    let st = res.state();
    let x = *st.get_best_param().ok_or("Brent returned no point")?;
    Ok((x, st.get_best_cost()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn brent_finds_parabola_vertex() {
        let (x, v) = brent_minimize(|x| Ok((x - 1.25).powi(2) + 3.0), -4.0, 7.0, 1e-10, 100).unwrap();
        assert!((x - 1.25).abs() < 1e-7 && (v - 3.0).abs() < 1e-13);
    }
}
