use chaosmask::scaling::*;
use chaosmask::design::ScalingMode;
use chaosmask::system::*;
use chaosmask::unobservability::*;
use faer::Mat;
fn main() {
    let d = chaosmask::design::load(std::path::Path::new("designs/b747-rossler.toml")).unwrap();
    let sc = Scaling::beta(3, 2, 100.0, ScalingMode::Coordinates);
    let m = scale_mask(&MaskModel::from_mask(&d.mask), &sc);
    let sys = ExtendedSystem::new(&d.plant, &m);
    let a = &sys.a_bar; let c = &sys.c_bar;
    let mut curve = SingularValueCurve::new(a.as_ref(), c.as_ref(), 0.0);
    for w in [0.0, 1e-4, 1e-3, 1e-2, 0.05, 0.1] { println!("s({w}) = {:.12}", curve.s(w).unwrap()); }
    let g = curve.s(0.0).unwrap() - 1e-6;
    let n = a.nrows();
    let ctc = c.transpose() * c;
    let h = Mat::from_fn(2*n, 2*n, |i, j| match (i < n, j < n) {
        (true, true) => a[(i, j)], (true, false) => if i == j - n {1.0} else {0.0},
        (false, true) => ctc[(i - n, j)] - if i - n == j { g * g } else { 0.0 },
        (false, false) => -a[(j - n, i - n)] });
    let ev = chaosmask::numerics::linalg::eigenvalues(h.as_ref()).unwrap();
    for z in ev { println!("{:.3e} {:+.6e}", z.re, z.im); }
    println!("{:?}", curve.singular_values(0.0).unwrap());
}
