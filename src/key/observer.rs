//! The structure-aware eavesdropper's observer: the receiver's extended observer with its own
//! (guessed) mask parameters and the receiver's gain, driven by an intercepted recording of
//! `ybar` and `u`, interpolated linearly between the samples (docs/method.md §11: a hold
//! would leave a floor of order dt in the innovation that hides the parameters).

use crate::design::Plant;
use crate::numerics::dense::{Dense, saturate};
use crate::numerics::linalg::eigenvalues;
use crate::numerics::ode::{Rk4Work, rk4_step};
use crate::poly::CompiledPolyMap;
use crate::system::{ExtendedSystem, MaskModel};
use faer::Mat;

/// What the eavesdropper intercepted, sample by sample at `dt`, with the truth beside it.
#[derive(Clone, Debug)]
pub struct Recording {
    /// Sample period (s).
    pub dt: f64,
    /// Received `ybar` (ny per sample, noise included).
    pub ybar: Vec<f64>,
    /// Commanded `u` (nu per sample).
    pub u: Vec<f64>,
    /// The receiver's plant estimate `xhat` (nx per sample): what the key's holder learns, to
    /// score the eavesdropper against.
    pub xhat: Vec<f64>,
    /// Outputs, inputs and plant states.
    pub dims: (usize, usize, usize),
}

impl Recording {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.ybar.len() / self.dims.0.max(1)
    }

    /// Whether it holds no sample.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// The observer's forcing `f_k = Bbar u_k + Lbar ybar_k` at every sample of a recording and its
/// slope `(f_{k+1} - f_k) / dt` (zero over the last sample): it does not depend on the guessed
/// mask (`Bbar = [0; B]`, the receiver's gain), so every guess shares it.
pub struct Drive {
    f: Vec<f64>,
    df: Vec<f64>,
    n: usize,
}

impl Drive {
    /// The forcing of `rec` with the `plant` and the gain `l_bar` for `nxi` mask states.
    pub fn new(rec: &Recording, plant: &Plant, l_bar: &Mat<f64>, nxi: usize) -> Self {
        let (ny, nu, nx) = rec.dims;
        let n = nxi + nx;
        let (b, l) = (Dense::from_mat(&plant.b), Dense::from_mat(l_bar));
        let len = rec.len();
        let mut f = vec![0.0; len * n];
        let mut tmp = vec![0.0; n];
        for k in 0..len {
            let fk = &mut f[k * n..(k + 1) * n];
            b.mv(&rec.u[k * nu..(k + 1) * nu], &mut fk[nxi..]);
            l.mv(&rec.ybar[k * ny..(k + 1) * ny], &mut tmp);
            fk.iter_mut().zip(&tmp).for_each(|(a, t)| *a += t);
        }
        let mut df = vec![0.0; len * n];
        for k in 0..len.saturating_sub(1) {
            for i in 0..n {
                df[k * n + i] = (f[(k + 1) * n + i] - f[k * n + i]) / rec.dt;
            }
        }
        Self { f, df, n }
    }
}

/// The eavesdropper's observer for one guess of the mask: `z' = (Abar - Lbar Cbar) z + Bbar u +
/// Lbar ybar + G phi(sat xi)`, with `Abar = diag(Phi, A)`, `Cbar = [Lambda C]` from the guess.
pub struct Eavesdropper {
    a_cl_mat: Mat<f64>,
    a_cl: Dense,
    c_bar: Dense,
    phi: CompiledPolyMap,
    sigma: Vec<f64>,
    nxi: usize,
}

/// What one run of the eavesdropper measured.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scored {
    /// Mean `||ybar - Cbar z||^2` over the scored samples (the innovation energy).
    pub innovation_energy: f64,
    /// RMS of the eavesdropper's plant estimate's distance to the receiver's over the scored
    /// samples.
    pub plant_error: f64,
}

impl Eavesdropper {
    /// The observer for the guessed `mask` with the `plant`, the gain `l_bar` and the box
    /// `sigma` the receiver clips to.
    pub fn new(mask: &MaskModel, plant: &Plant, l_bar: &Mat<f64>, sigma: &[f64]) -> Self {
        let sys = ExtendedSystem::new(plant, mask);
        let (a_bar, c_bar, nxi) = (sys.a_bar, sys.c_bar, sys.nxi);
        let a_cl = &a_bar - l_bar * &c_bar;
        Self {
            a_cl: Dense::from_mat(&a_cl),
            a_cl_mat: a_cl,
            c_bar: Dense::from_mat(&c_bar),
            phi: CompiledPolyMap::new(&mask.phi),
            sigma: sigma.to_vec(),
            nxi,
        }
    }

    /// The spectral abscissa of the guessed `Abar - Lbar Cbar` (infinite when the eigenvalue
    /// iteration fails): positive when the guess makes the observer's linear part unstable.
    pub fn abscissa(&self) -> f64 {
        eigenvalues(self.a_cl_mat.as_ref())
            .map_or(f64::INFINITY, |ev| ev.iter().map(|z| z.re).fold(f64::NEG_INFINITY, f64::max))
    }

    /// Runs from `z = 0` at sample `from` to sample `to` of `rec` (whose forcing is `drive`),
    /// scoring the samples in `[score_from, to)`; the forcing is interpolated linearly between
    /// samples (held over the last one).
    pub fn run(&self, rec: &Recording, drive: &Drive, (from, score_from, to): (usize, usize, usize)) -> Scored {
        let (ny, _, nx) = rec.dims;
        let (nxi, n) = (self.nxi, self.nxi + nx);
        debug_assert_eq!(n, drive.n);
        let mut z = vec![0.0; n];
        let (mut sat, mut innov) = (vec![0.0; nxi], vec![0.0; ny]);
        let mut work = Rk4Work::new(n);
        let (mut energy, mut err, mut count) = (0.0, 0.0, 0usize);
        for k in from..to {
            let y = &rec.ybar[k * ny..(k + 1) * ny];
            if k >= score_from {
                self.c_bar.mv(&z, &mut innov);
                energy += innov.iter().zip(y).map(|(c, y)| (y - c).powi(2)).sum::<f64>();
                let x = &rec.xhat[k * nx..(k + 1) * nx];
                err += x.iter().zip(&z[nxi..]).map(|(a, b)| (a - b).powi(2)).sum::<f64>();
                count += 1;
            }
            let (f0, df) = (&drive.f[k * n..(k + 1) * n], &drive.df[k * n..(k + 1) * n]);
            rk4_step(
                |t, s, ds| {
                    self.a_cl.mv_offset(s, f0, ds);
                    ds.iter_mut().zip(df).for_each(|(d, g)| *d += t * g);
                    saturate(&s[..nxi], &self.sigma, &mut sat);
                    self.phi.eval_add(&sat, &mut ds[..nxi]);
                },
                0.0,
                rec.dt,
                &mut z,
                &mut work,
            );
            if !z.iter().all(|v| v.is_finite() && v.abs() < 1e8) {
                return Scored { innovation_energy: f64::INFINITY, plant_error: f64::INFINITY };
            }
        }
        let c = count.max(1) as f64;
        Scored { innovation_energy: energy / c, plant_error: (err / c).sqrt() }
    }

    /// RMS of the receiver's `||xhat||` over the samples `[from, to)` of `rec`: the scale of
    /// what it learns.
    pub fn estimate_rms(rec: &Recording, (from, to): (usize, usize)) -> f64 {
        let nx = rec.dims.2;
        let ss: f64 = rec.xhat[from * nx..to * nx].iter().map(|v| v * v).sum();
        (ss / (to - from).max(1) as f64).sqrt()
    }
}
