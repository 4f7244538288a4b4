//! Small dense matrices for time loops: column-major storage, allocation-free products written
//! as column updates (`out += a_j x_j`), so each entry's sum runs over `j` ascending from its
//! start value (the order the generated C code repeats), and the box clip `sat_sigma`.

use faer::Mat;

/// A small dense matrix, column-major, with products written as column updates
/// (`out += a_j x_j`), which the compiler vectorises without reassociating sums.
#[derive(Clone, Debug, PartialEq)]
pub struct Dense {
    rows: usize,
    cols: usize,
    data: Vec<f64>,
}

/// Runs `$body` with the const `$R` equal to `$rows` for 1..=16 rows (kernels whose column
/// accumulator stays in registers, row loop unrolled), `$generic` with `$r = $rows` otherwise.
#[rustfmt::skip]
macro_rules! specialised {
    ($rows:expr, $R:ident => $body:expr, $r:ident => $generic:expr) => {
        match $rows {
            0 => {}
            1 => { const $R: usize = 1; $body }
            2 => { const $R: usize = 2; $body }
            3 => { const $R: usize = 3; $body }
            4 => { const $R: usize = 4; $body }
            5 => { const $R: usize = 5; $body }
            6 => { const $R: usize = 6; $body }
            7 => { const $R: usize = 7; $body }
            8 => { const $R: usize = 8; $body }
            9 => { const $R: usize = 9; $body }
            10 => { const $R: usize = 10; $body }
            11 => { const $R: usize = 11; $body }
            12 => { const $R: usize = 12; $body }
            13 => { const $R: usize = 13; $body }
            14 => { const $R: usize = 14; $body }
            15 => { const $R: usize = 15; $body }
            16 => { const $R: usize = 16; $body }
            $r => $generic,
        }
    };
}

impl Dense {
    /// From a faer matrix.
    pub fn from_mat(m: &Mat<f64>) -> Self {
        let (rows, cols) = (m.nrows(), m.ncols());
        let data = (0..cols).flat_map(|j| (0..rows).map(move |i| (i, j))).map(|(i, j)| m[(i, j)]).collect();
        Self { rows, cols, data }
    }

    /// Rows.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Columns.
    pub fn cols(&self) -> usize {
        self.cols
    }

    /// Entry `(i, j)`.
    pub fn at(&self, i: usize, j: usize) -> f64 {
        self.data[j * self.rows + i]
    }

    /// `out = M x`.
    #[inline(always)]
    pub fn mv(&self, x: &[f64], out: &mut [f64]) {
        let (d, x) = (&self.data, &x[..self.cols]);
        specialised!(self.rows, R => {
            let out: &mut [f64; R] = (&mut out[..R]).try_into().expect("R rows");
            *out = kernel::<R>(d, x, [0.0; R]);
        }, r => {
            out[..r].fill(0.0);
            generic_add(d, x, &mut out[..r]);
        });
    }

    /// `out += M x`.
    #[inline(always)]
    pub fn mv_add(&self, x: &[f64], out: &mut [f64]) {
        let (d, x) = (&self.data, &x[..self.cols]);
        specialised!(self.rows, R => {
            let out: &mut [f64; R] = (&mut out[..R]).try_into().expect("R rows");
            *out = kernel::<R>(d, x, *out);
        }, r => generic_add(d, x, &mut out[..r]));
    }

    /// `out = offset + M x` (the sum starts from `offset`: no separate pass to add it).
    #[inline(always)]
    pub fn mv_offset(&self, x: &[f64], offset: &[f64], out: &mut [f64]) {
        let (d, x) = (&self.data, &x[..self.cols]);
        specialised!(self.rows, R => {
            let init: [f64; R] = offset[..R].try_into().expect("R rows");
            let out: &mut [f64; R] = (&mut out[..R]).try_into().expect("R rows");
            *out = kernel::<R>(d, x, init);
        }, r => {
            out[..r].copy_from_slice(&offset[..r]);
            generic_add(d, x, &mut out[..r]);
        });
    }

    /// `y = M y` for a square `M`, without a memory round trip for up to 16 rows; larger
    /// matrices copy `y` to `scratch` (at least as long as `y`) first.
    #[inline(always)]
    pub fn mv_in_place(&self, y: &mut [f64], scratch: &mut [f64]) {
        debug_assert_eq!(self.rows, self.cols, "mv_in_place needs a square matrix");
        let d = &self.data;
        specialised!(self.rows, R => {
            let y: &mut [f64; R] = (&mut y[..R]).try_into().expect("R rows");
            let x = *y;
            *y = kernel::<R>(d, &x, [0.0; R]);
        }, r => {
            scratch[..r].copy_from_slice(&y[..r]);
            self.mv(&scratch[..r], y);
        });
    }
}

/// `acc + M x` for a column-major `M` with `R` rows, as column updates `acc += a_j x_j`.
#[inline(always)]
fn kernel<const R: usize>(data: &[f64], x: &[f64], mut acc: [f64; R]) -> [f64; R] {
    for (col, &xj) in data.chunks_exact(R).zip(x) {
        let col: &[f64; R] = col.try_into().expect("R rows");
        for i in 0..R {
            acc[i] += col[i] * xj;
        }
    }
    acc
}

/// `out += M x` for any row count.
fn generic_add(data: &[f64], x: &[f64], out: &mut [f64]) {
    for (col, &xj) in data.chunks_exact(out.len()).zip(x) {
        for (o, a) in out.iter_mut().zip(col) {
            *o += a * xj;
        }
    }
}

/// `out = sat_sigma(x)`: each coordinate clipped to `[-sigma_i, sigma_i]`.
#[inline]
pub fn saturate(x: &[f64], sigma: &[f64], out: &mut [f64]) {
    for ((o, v), bound) in out.iter_mut().zip(x).zip(sigma) {
        *o = v.clamp(-bound, *bound);
    }
}
