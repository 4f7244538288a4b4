//! The structure-aware eavesdropper's observer: the receiver's extended observer with its own
//! (guessed) mask parameters and the receiver's gain, driven by an intercepted recording of
//! `ybar` and `u`, interpolated linearly between the samples (docs/method.md §11: a hold
//! would leave a floor of order dt in the innovation that hides the parameters).

use crate::design::Plant;
use crate::numerics::ode::{Rk4Work, rk4_step};
use crate::poly::CompiledPolyMap;
use crate::sim::model::{Dense, saturate};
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

/// The eavesdropper's observer for one guess of the mask: `z' = (Abar - Lbar Cbar) z + Bbar u +
/// Lbar ybar + G phi(sat xi)`, with `Abar = diag(Phi, A)`, `Cbar = [Lambda C]` from the guess.
pub struct Eavesdropper {
    a_cl: Dense,
    c_bar: Dense,
    b_bar: Dense,
    l_bar: Dense,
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
        let (a_bar, b_bar, c_bar, nxi) = (sys.a_bar, sys.b_bar, sys.c_bar, sys.nxi);
        Self {
            a_cl: Dense::from_mat(&(&a_bar - l_bar * &c_bar)),
            c_bar: Dense::from_mat(&c_bar),
            b_bar: Dense::from_mat(&b_bar),
            l_bar: Dense::from_mat(l_bar),
            phi: CompiledPolyMap::new(&mask.phi),
            sigma: sigma.to_vec(),
            nxi,
        }
    }

    /// The forcing `Bbar u_k + Lbar ybar_k` of sample `k`.
    fn forcing(&self, rec: &Recording, k: usize, out: &mut [f64], tmp: &mut [f64]) {
        let (ny, nu, _) = rec.dims;
        self.b_bar.mv(&rec.u[k * nu..(k + 1) * nu], out);
        self.l_bar.mv(&rec.ybar[k * ny..(k + 1) * ny], tmp);
        out.iter_mut().zip(tmp.iter()).for_each(|(f, t)| *f += t);
    }

    /// Runs from `z = 0` at sample `from` to sample `to` of `rec`, scoring the samples in
    /// `[score_from, to)`; the forcing is interpolated linearly between samples (held over the
    /// last one).
    pub fn run(&self, rec: &Recording, (from, score_from, to): (usize, usize, usize)) -> Scored {
        let (ny, _, nx) = rec.dims;
        let (nxi, n) = (self.nxi, self.nxi + nx);
        let mut z = vec![0.0; n];
        let (mut f0, mut f1, mut tmp) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let (mut df, mut sat, mut innov) = (vec![0.0; n], vec![0.0; nxi], vec![0.0; ny]);
        let mut work = Rk4Work::new(n);
        let (mut energy, mut err, mut count) = (0.0, 0.0, 0usize);
        let last = rec.len() - 1;
        self.forcing(rec, from, &mut f1, &mut tmp);
        for k in from..to {
            let y = &rec.ybar[k * ny..(k + 1) * ny];
            if k >= score_from {
                self.c_bar.mv(&z, &mut innov);
                energy += innov.iter().zip(y).map(|(c, y)| (y - c).powi(2)).sum::<f64>();
                let x = &rec.xhat[k * nx..(k + 1) * nx];
                err += x.iter().zip(&z[nxi..]).map(|(a, b)| (a - b).powi(2)).sum::<f64>();
                count += 1;
            }
            std::mem::swap(&mut f0, &mut f1);
            self.forcing(rec, (k + 1).min(last), &mut f1, &mut tmp);
            df.iter_mut().zip(f1.iter().zip(&f0)).for_each(|(d, (b, a))| *d = (b - a) / rec.dt);
            rk4_step(
                |t, s, ds| {
                    self.a_cl.mv_offset(s, &f0, ds);
                    ds.iter_mut().zip(&df).for_each(|(d, g)| *d += t * g);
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
