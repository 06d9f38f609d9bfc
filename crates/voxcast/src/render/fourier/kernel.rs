//! The gridding kernel: a Kaiser–Bessel window that interpolates the 3D spectrum, and its
//! Fourier transform, by which the volume is divided before the 3D FFT (deapodisation).
//!
//! Kernel, in frequency-grid units `u` (one unit is one DFT bin), of width `W` taps:
//! `C(u) = I₀(β·√(1 − (2u/W)²)) / I₀(β)` for `|u| ≤ W/2`, zero beyond. Its continuous
//! transform (Jackson et al., "Selection of a convolution function for Fourier inversion
//! using gridding", IEEE TMI 1991) is
//! `Ĉ(ν) = W·sinh(√(β² − (πWν)²)) / (√(β² − (πWν)²)·I₀(β))`, sin for the imaginary root.
//! With β from Beatty, Nishimura and Pauly ("Rapid gridding reconstruction with a minimal
//! oversampling ratio", IEEE TMI 2005): `β = π·√((W/σ)²·(σ − ½)² − 0.8)`, σ the
//! oversampling (padding) ratio.

/// The widest kernel supported, in taps.
pub(crate) const MAX_TAPS: usize = 8;

/// Table entries per grid unit (linear interpolation between them; relative error of the
/// tabulated kernel about 2e-7).
const TABLE_RESOLUTION: usize = 4096;

/// A Kaiser–Bessel kernel of `W` taps, tabulated.
#[derive(Debug, Clone)]
pub(crate) struct KaiserBessel {
    taps: usize,
    beta: f64,
    /// C(u) for u = i / TABLE_RESOLUTION, i = 0 … W/2·TABLE_RESOLUTION (+1 guard entry).
    table: Vec<f32>,
}

impl KaiserBessel {
    /// The kernel of `taps` taps (2 ≤ taps ≤ [`MAX_TAPS`]) for oversampling `sigma` (> 1).
    pub(crate) fn new(taps: usize, sigma: f64) -> KaiserBessel {
        debug_assert!((2..=MAX_TAPS).contains(&taps) && sigma > 1.0);
        let w = taps as f64;
        let arg = (w / sigma).powi(2) * (sigma - 0.5).powi(2) - 0.8;
        let beta = std::f64::consts::PI * arg.max(0.0).sqrt();
        let half = taps * TABLE_RESOLUTION / 2;
        let i0_beta = bessel_i0(beta);
        let table = (0..=half + 1)
            .map(|i| {
                let u = i as f64 / TABLE_RESOLUTION as f64;
                let r = 1.0 - (2.0 * u / w).powi(2);
                if r <= 0.0 {
                    0.0
                } else {
                    (bessel_i0(beta * r.sqrt()) / i0_beta) as f32
                }
            })
            .collect();
        KaiserBessel { taps, beta, table }
    }

    /// Number of taps.
    pub(crate) fn taps(&self) -> usize {
        self.taps
    }

    /// The kernel's shape parameter β.
    #[cfg(test)]
    pub(crate) fn beta(&self) -> f64 {
        self.beta
    }

    /// C(u), from the table.
    #[inline(always)]
    pub(crate) fn value(&self, u: f64) -> f32 {
        let x = u.abs() * TABLE_RESOLUTION as f64;
        let i = x as usize;
        if i + 1 >= self.table.len() {
            return 0.0;
        }
        let f = (x - i as f64) as f32;
        self.table[i] + (self.table[i + 1] - self.table[i]) * f
    }

    /// The taps that interpolate at grid position `u`: the first grid index and the W weights
    /// `C(u − (first + t))`, t = 0 … W − 1.
    #[inline(always)]
    pub(crate) fn weights(&self, u: f64) -> (i64, [f32; MAX_TAPS]) {
        let first = (u - 0.5 * self.taps as f64).floor() as i64 + 1;
        let mut w = [0.0f32; MAX_TAPS];
        for (t, w) in w.iter_mut().enumerate().take(self.taps) {
            *w = self.value(u - (first + t as i64) as f64);
        }
        (first, w)
    }

    /// Ĉ(ν): the continuous Fourier transform of the (exact) kernel at ν cycles per grid
    /// unit. For a grid of M bins, the spatial weight of a voxel at offset m from the DFT
    /// origin is Ĉ(m/M).
    pub(crate) fn transform(&self, nu: f64) -> f64 {
        let w = self.taps as f64;
        let z2 = self.beta * self.beta - (std::f64::consts::PI * w * nu).powi(2);
        let shape = if z2 > 1e-12 {
            let z = z2.sqrt();
            z.sinh() / z
        } else if z2 < -1e-12 {
            let z = (-z2).sqrt();
            z.sin() / z
        } else {
            1.0
        };
        w * shape / bessel_i0(self.beta)
    }
}

/// The modified Bessel function of the first kind of order zero, by its power series
/// `Σ ((x/2)^k / k!)²` (converges for every x; ample for the β ≤ 30 used here).
pub(crate) fn bessel_i0(x: f64) -> f64 {
    let q = 0.25 * x * x;
    let (mut term, mut sum) = (1.0f64, 1.0f64);
    for k in 1..500 {
        term *= q / (k * k) as f64;
        sum += term;
        if term < sum * 1e-17 {
            break;
        }
    }
    sum
}

/// The smallest `n ≥ at_least` whose prime factors are all 2, 3, 5 or 7 (sizes the FFT
/// handles with its fast butterflies), and even when `even`.
pub(crate) fn fast_size(at_least: usize, even: bool) -> usize {
    let mut n = at_least.max(1);
    loop {
        if !(even && n % 2 == 1) {
            let mut m = n;
            for p in [2, 3, 5, 7] {
                while m.is_multiple_of(p) {
                    m /= p;
                }
            }
            if m == 1 {
                return n;
            }
        }
        n += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn i0_matches_known_values() {
        // Abramowitz and Stegun, table 9.8.
        assert!((bessel_i0(0.0) - 1.0).abs() < 1e-15);
        assert!((bessel_i0(1.0) - 1.266_065_877_752_008_4).abs() < 1e-14);
        assert!((bessel_i0(10.0) / 2_815.716_628_466_254 - 1.0).abs() < 1e-13);
    }

    /// The closed-form transform equals the quadrature of the tabulated kernel: what makes
    /// the deapodisation exact.
    #[test]
    fn transform_is_the_fourier_transform_of_the_kernel() {
        for (taps, sigma) in [(4, 2.0), (6, 1.5), (5, 1.25)] {
            let k = KaiserBessel::new(taps, sigma);
            assert!(k.beta() > 0.0);
            for nu in [0.0, 0.1, 0.25, 0.4, 0.6] {
                // Midpoint rule over [−W/2, W/2]; the kernel is smooth inside and zero at
                // the ends' derivative jumps only in higher orders.
                let n = 200_000;
                let h = taps as f64 / n as f64;
                let sum: f64 = (0..n)
                    .map(|i| {
                        let u = -0.5 * taps as f64 + (i as f64 + 0.5) * h;
                        k.value(u) as f64 * (2.0 * std::f64::consts::PI * u * nu).cos()
                    })
                    .sum::<f64>()
                    * h;
                let want = k.transform(nu);
                assert!((sum - want).abs() < 2e-6 * k.transform(0.0), "{taps} {nu}: {sum} {want}");
            }
        }
    }

    #[test]
    fn weights_cover_the_taps_around_u() {
        let k = KaiserBessel::new(4, 2.0);
        let (first, w) = k.weights(10.3);
        assert_eq!(first, 9);
        assert!((w[1] - k.value(0.3)).abs() < 1e-7 && w[4..].iter().all(|&x| x == 0.0));
        let (first, _) = k.weights(-0.2);
        assert_eq!(first, -2);
    }

    #[test]
    fn fast_sizes() {
        assert_eq!(fast_size(127, false), 128);
        assert_eq!(fast_size(127, true), 128);
        assert_eq!(fast_size(121, false), 125);
        assert_eq!(fast_size(121, true), 126);
        assert_eq!(fast_size(1, true), 2);
    }
}
