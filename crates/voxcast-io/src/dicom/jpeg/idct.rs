//! The inverse DCT of one 8×8 block: IJG libjpeg's accurate integer IDCT (`jidctint.c`,
//! `jpeg_idct_islow`, the Loeffler–Ligtenberg–Moschytz algorithm with 13-bit constants),
//! with its descaling, level shift and range limit, so that decoded samples are those of
//! libjpeg (and of GDCM and DCMTK, which build it for 8 and 12 bits).
//!
//! The sums are taken in i64: for any stream libjpeg decodes without overflowing its 32-bit
//! `INT32`, the results are the same, and a damaged stream cannot overflow here.

/// `FIX(x)`: x in 13-bit fixed point, as `jidctint.c` rounds it.
const CONST_BITS: u32 = 13;
const FIX_0_298631336: i64 = 2446;
const FIX_0_390180644: i64 = 3196;
const FIX_0_541196100: i64 = 4433;
const FIX_0_765366865: i64 = 6270;
const FIX_0_899976223: i64 = 7373;
const FIX_1_175875602: i64 = 9633;
const FIX_1_501321110: i64 = 12299;
const FIX_1_847759065: i64 = 15137;
const FIX_1_961570560: i64 = 16069;
const FIX_2_053119869: i64 = 16819;
const FIX_2_562915447: i64 = 20995;
const FIX_3_072711026: i64 = 25172;

/// x / 2ⁿ rounded half up (libjpeg's `DESCALE`).
fn descale(x: i64, n: u32) -> i64 {
    (x + (1 << (n - 1))) >> n
}

/// One 1-D IDCT of `input` (8 values, already dequantised), the outputs before descaling
/// (scaled by 2^`CONST_BITS`), in the order 0..8.
fn idct_1d(input: [i64; 8]) -> [i64; 8] {
    // Even part: the rotator is sqrt(2)·c(−6).
    let (z2, z3) = (input[2], input[6]);
    let z1 = (z2 + z3) * FIX_0_541196100;
    let tmp2 = z1 - z3 * FIX_1_847759065;
    let tmp3 = z1 + z2 * FIX_0_765366865;
    let tmp0 = (input[0] + input[4]) << CONST_BITS;
    let tmp1 = (input[0] - input[4]) << CONST_BITS;
    let (tmp10, tmp13) = (tmp0 + tmp3, tmp0 - tmp3);
    let (tmp11, tmp12) = (tmp1 + tmp2, tmp1 - tmp2);
    // Odd part (figure 8 of the paper; its matrix is unitary, so the transpose inverts it).
    let (mut t0, mut t1, mut t2, mut t3) = (input[7], input[5], input[3], input[1]);
    let z1 = t0 + t3;
    let z2 = t1 + t2;
    let z3 = t0 + t2;
    let z4 = t1 + t3;
    let z5 = (z3 + z4) * FIX_1_175875602;
    t0 *= FIX_0_298631336;
    t1 *= FIX_2_053119869;
    t2 *= FIX_3_072711026;
    t3 *= FIX_1_501321110;
    let z1 = -z1 * FIX_0_899976223;
    let z2 = -z2 * FIX_2_562915447;
    let z3 = -z3 * FIX_1_961570560 + z5;
    let z4 = -z4 * FIX_0_390180644 + z5;
    t0 += z1 + z3;
    t1 += z2 + z4;
    t2 += z2 + z3;
    t3 += z1 + z4;
    [tmp10 + t3, tmp11 + t2, tmp12 + t1, tmp13 + t0, tmp13 - t0, tmp12 - t1, tmp11 - t2, tmp10 - t3]
}

/// libjpeg's post-IDCT range limit for `precision`-bit samples: x + 2^(P−1) clamped to
/// [0, 2^P − 1] for |x| < 2^(P+1), and wrapped (x masked to P + 2 bits) beyond, as its
/// `sample_range_limit` table does.
fn range_limit(x: i64, precision: u32) -> u16 {
    let size = 1i64 << precision; // MAXJSAMPLE + 1
    let center = size / 2;
    let i = x & (4 * size - 1);
    let v = if i < size - center {
        i + center
    } else if i < 2 * size {
        size - 1
    } else if i < 4 * size - center {
        0
    } else {
        i - (4 * size - center)
    };
    v as u16
}

/// The samples of one block from its `coefficients` (natural order, quantised) and the
/// quantisation table `quant` (natural order), for `precision` 8 or 12.
pub(super) fn idct_block(coefficients: &[i32; 64], quant: &[u16; 64], precision: u32) -> [u16; 64] {
    // libjpeg keeps one bit less in the 12-bit build "to avoid overflow".
    let pass1_bits = if precision == 8 { 2 } else { 1 };
    let mut work = [0i64; 64];
    // Pass 1: columns, into the work array, scaled up by 2^pass1_bits.
    for c in 0..8 {
        let input: [i64; 8] =
            std::array::from_fn(|r| coefficients[8 * r + c] as i64 * quant[8 * r + c] as i64);
        let out = idct_1d(input);
        for r in 0..8 {
            work[8 * r + c] = descale(out[r], CONST_BITS - pass1_bits);
        }
    }
    // Pass 2: rows, descaled by 8 (2³) and the pass-1 scale, level-shifted and limited.
    let mut samples = [0u16; 64];
    for r in 0..8 {
        let input: [i64; 8] = std::array::from_fn(|c| work[8 * r + c]);
        let out = idct_1d(input);
        for c in 0..8 {
            samples[8 * r + c] =
                range_limit(descale(out[c], CONST_BITS + pass1_bits + 3), precision);
        }
    }
    samples
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A DC-only block is flat: DC·q / 8 (rounded) + 2^(P−1).
    #[test]
    fn dc_only_blocks_are_flat() {
        let mut coefficients = [0i32; 64];
        let quant = [1u16; 64];
        for (dc, precision, want) in [(0, 12, 2048), (80, 12, 2058), (-16384, 12, 0), (-4, 8, 128)]
        {
            coefficients[0] = dc;
            let s = idct_block(&coefficients, &quant, precision);
            // −4/8 = −0.5 rounds half up to 0.
            assert!(s.iter().all(|v| *v == want), "{dc} at {precision} bits: {s:?}");
        }
        coefficients[0] = 8 * 5000;
        assert!(idct_block(&coefficients, &quant, 12).iter().all(|v| *v == 4095));
    }

    /// The IDCT against the textbook formula (A.3.3 of ITU-T T.81) on a block with every
    /// coefficient set: within 1 of the rounded real value.
    #[test]
    fn matches_the_definition_within_one() {
        let coefficients: [i32; 64] = std::array::from_fn(|i| ((i as i32 * 37 + 11) % 61 - 30) * 7);
        let quant = [3u16; 64];
        let s = idct_block(&coefficients, &quant, 12);
        let c = |u: usize| if u == 0 { std::f64::consts::FRAC_1_SQRT_2 } else { 1.0 };
        let pi = std::f64::consts::PI;
        for y in 0..8 {
            for x in 0..8 {
                let mut sum = 0.0;
                for v in 0..8 {
                    for u in 0..8 {
                        let f = (coefficients[8 * v + u] * 3) as f64;
                        sum += c(u)
                            * c(v)
                            * f
                            * (((2 * x + 1) as f64 * u as f64 * pi) / 16.0).cos()
                            * (((2 * y + 1) as f64 * v as f64 * pi) / 16.0).cos();
                    }
                }
                let want = (sum / 4.0 + 2048.0).round().clamp(0.0, 4095.0);
                let got = s[8 * y + x] as f64;
                assert!((got - want).abs() <= 1.0, "({x}, {y}): {got} vs {want}");
            }
        }
    }

    #[test]
    fn the_range_limit_clamps_and_wraps_as_libjpeg() {
        assert_eq!(range_limit(0, 8), 128);
        assert_eq!(range_limit(127, 8), 255);
        assert_eq!(range_limit(128, 8), 255);
        assert_eq!(range_limit(-128, 8), 0);
        assert_eq!(range_limit(-129, 8), 0);
        assert_eq!(range_limit(-2048, 12), 0);
        assert_eq!(range_limit(2047, 12), 4095);
        // Past ±2^(P+1) the table wraps.
        assert_eq!(range_limit(1024, 8), 128);
    }
}
