//! The registry's arithmetic over a window: sums in NumPy's pairwise order ([`sum_by`]), an
//! order-preserving integer key for sorting ([`order_key`]), and `exp` and `ln` over slices
//! of `f64`, branch-free so the compiler runs them in SIMD lanes (portable code: no
//! intrinsics; the baseline's lanes, SSE2 on x86-64, NEON on aarch64). The registry's logarithmic features
//! take 125 logarithms per channel and FUZZYEN two exponentials per template pair; through
//! libm one at a time those cost more than the rest of the feature.
//!
//! `ln` is musl's `log`; `exp` is fdlibm's reduction with a Taylor polynomial. Both are within
//! 1 ulp of `std`'s value on their lanes' range (tested below).
//! Inputs outside it (zero, negative, subnormal, infinite, NaN for `ln`; below −708.39 or
//! above 709.78, NaN for `exp`) are handed to `std` in a second pass, so every input gets
//! `std`'s answer there.

/// `out[i] = ln(x[i])`. The slices must have the same length.
pub fn ln_into(x: &[f64], out: &mut [f64]) {
    if ln_generic(x, out) {
        fix(x, out, ln_outside, f64::ln);
    }
}

/// `out[i] = e^x[i]`. The slices must have the same length.
pub fn exp_into(x: &[f64], out: &mut [f64]) {
    if exp_generic(x, out) {
        fix(x, out, exp_outside, f64::exp);
    }
}

/// Σ f(xᵢ) in NumPy's pairwise order (`pairwise_sum` of its `add.reduce`, which LibEMG's
/// `np.sum` and `np.mean` over a window run): fewer than 8 values left to right; up to 128
/// in eight interleaved accumulators (value i into accumulator i mod 8, combined as
/// ((0 + 1) + (2 + 3)) + ((4 + 5) + (6 + 7)), then the values past the last multiple of 8
/// left to right); longer runs split in two at a multiple of 8 below the middle. So a sum is
/// LibEMG's to the bit, and the eight accumulators run in SIMD lanes.
#[inline(always)]
pub fn sum_by(x: &[f64], f: impl Fn(f64) -> f64 + Copy) -> f64 {
    sum_by2(x, x, move |a, _| f(a))
}

/// Σ f(aᵢ, bᵢ) over two slices (the shorter one's length), in [`sum_by`]'s order.
#[inline(always)]
pub fn sum_by2(a: &[f64], b: &[f64], f: impl Fn(f64, f64) -> f64 + Copy) -> f64 {
    let n = a.len().min(b.len());
    pairwise(&a[..n], &b[..n], f)
}

/// NumPy's block size of the pairwise sum.
const PAIRWISE_BLOCK: usize = 128;

#[inline(always)]
fn pairwise(a: &[f64], b: &[f64], f: impl Fn(f64, f64) -> f64 + Copy) -> f64 {
    let n = a.len();
    if n < 8 {
        let mut res = 0.0;
        for i in 0..n {
            res += f(a[i], b[i]);
        }
        res
    } else if n <= PAIRWISE_BLOCK {
        let mut r = [0.0f64; 8];
        for l in 0..8 {
            r[l] = f(a[l], b[l]);
        }
        let body = n - n % 8;
        for i in (8..body).step_by(8) {
            for l in 0..8 {
                r[l] += f(a[i + l], b[i + l]);
            }
        }
        let mut res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
        for i in body..n {
            res += f(a[i], b[i]);
        }
        res
    } else {
        let half = n / 2;
        let half = half - half % 8;
        pairwise_outlined(&a[..half], &b[..half], f) + pairwise_outlined(&a[half..], &b[half..], f)
    }
}

/// The recursion of [`pairwise`], out of line.
fn pairwise_outlined(a: &[f64], b: &[f64], f: impl Fn(f64, f64) -> f64 + Copy) -> f64 {
    pairwise(a, b, f)
}

/// An integer key that orders as the `f64` does (`-0.0` before `0.0`; NaN at the ends):
/// sorting these is faster than sorting the floats with a comparator.
#[inline(always)]
pub fn order_key(v: f64) -> i64 {
    let b = v.to_bits() as i64;
    b ^ (((b >> 63) as u64) >> 1) as i64
}

/// The `f64` of an [`order_key`] (the mapping is its own inverse).
#[inline(always)]
pub fn from_order_key(k: i64) -> f64 {
    f64::from_bits(order_key(f64::from_bits(k as u64)) as u64)
}

/// The second pass, when the lanes met an input outside their range: `std` for those.
fn fix(x: &[f64], out: &mut [f64], outside: fn(f64) -> bool, f: fn(f64) -> f64) {
    for (o, &v) in out.iter_mut().zip(x) {
        if outside(v) {
            *o = f(v);
        }
    }
}

#[inline(always)]
fn madd(a: f64, b: f64, c: f64) -> f64 {
    a * b + c
}

/// ln 2 split so that k·LN2_HI is exact for |k| < 2^20 (fdlibm's constants, by their bits).
const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);
/// 2^52 + 2^51: adding it rounds to an integer held in the low mantissa bits.
const ROUND: f64 = 6_755_399_441_055_744.0;

/// Whether `ln_normal` does not handle `v`.
#[inline(always)]
fn ln_outside(v: f64) -> bool {
    !(f64::MIN_POSITIVE..f64::INFINITY).contains(&v)
}

/// The lanes; true if some input is outside their range.
#[inline(always)]
fn ln_generic(x: &[f64], out: &mut [f64]) -> bool {
    let mut outside = 0u64;
    for (o, &v) in out.iter_mut().zip(x) {
        *o = ln_normal(v);
        outside |= u64::from(ln_outside(v));
    }
    outside != 0
}

/// musl's `log` for a positive normal finite `x` (other inputs give garbage, which
/// [`fix`] replaces).
#[inline(always)]
fn ln_normal(x: f64) -> f64 {
    const LG1: f64 = f64::from_bits(0x3fe5_5555_5555_5593);
    const LG2: f64 = f64::from_bits(0x3fd9_9999_9997_fa04);
    const LG3: f64 = f64::from_bits(0x3fd2_4924_9422_9359);
    const LG4: f64 = f64::from_bits(0x3fcc_71c5_1d8e_78af);
    const LG5: f64 = f64::from_bits(0x3fc7_4664_96cb_03de);
    const LG6: f64 = f64::from_bits(0x3fc3_9a09_d078_c69f);
    const LG7: f64 = f64::from_bits(0x3fc2_f112_df3e_5244);
    // Reduce to 2^k · m with m in [√2/2, √2): shift the exponent so that the mantissa of
    // √2/2 (0x3fe6a09e in the high word) becomes the lower edge.
    let bits = x.to_bits();
    let hx = (bits >> 32).wrapping_add(0x3ff0_0000 - 0x3fe6_a09e);
    let k = ((hx >> 20) as i64) - 0x3ff;
    let m = f64::from_bits((((hx & 0x000f_ffff) + 0x3fe6_a09e) << 32) | (bits & 0xffff_ffff));
    let f = m - 1.0;
    let hfsq = 0.5 * f * f;
    let s = f / (2.0 + f);
    let z = s * s;
    let w = z * z;
    let t1 = w * madd(w, madd(w, LG6, LG4), LG2);
    let t2 = z * madd(w, madd(w, madd(w, LG7, LG5), LG3), LG1);
    let r = t2 + t1;
    // k as f64 through the mantissa (SIMD lanes have no packed i64 → f64 conversion).
    let dk = f64::from_bits(ROUND.to_bits().wrapping_add(k as u64)) - ROUND;
    s * (hfsq + r) + dk * LN2_LO - hfsq + f + dk * LN2_HI
}

/// The range `exp` computes in lanes: e^x is a normal finite `f64`.
const EXP_LO: f64 = -708.396_418_532_264;
const EXP_HI: f64 = 709.782_712_893_384;

/// Whether `exp_normal` does not handle `v`.
#[inline(always)]
fn exp_outside(v: f64) -> bool {
    !(EXP_LO..=EXP_HI).contains(&v)
}

/// The lanes; true if some input is outside their range.
#[inline(always)]
fn exp_generic(x: &[f64], out: &mut [f64]) -> bool {
    let mut outside = 0u64;
    for (o, &v) in out.iter_mut().zip(x) {
        *o = exp_normal(v);
        outside |= u64::from(exp_outside(v));
    }
    outside != 0
}

/// e^x for x in [EXP_LO, EXP_HI]: x = k·ln 2 + r with |r| ≤ ln2/2, e^r by its degree-13
/// Taylor polynomial (truncation below 4e-18 relative), 2^k written into the exponent bits
/// (split in two factors so that k = 1024 and k = −1022 stay representable).
#[inline(always)]
fn exp_normal(x: f64) -> f64 {
    let (t, r) = exp_reduce(x.clamp(EXP_LO, EXP_HI));
    let e = exp_reduced(r);
    // k sits in t's low mantissa bits; 2^k as 2^(k − h) · 2^h with h = k / 2.
    let k = (t.to_bits().wrapping_sub(ROUND.to_bits())) as i64;
    let h = k >> 1;
    let s1 = f64::from_bits(((h + 1023) as u64) << 52);
    let s2 = f64::from_bits(((k - h + 1023) as u64) << 52);
    e * s1 * s2
}

/// e^x for x ≤ 0 (FUZZYEN's memberships), within 1 ulp of `std` on [EXP_LO, 0]: the
/// reduction and polynomial of [`exp_normal`], with one factor 2^k (k ≥ −1022 is normal).
/// Below EXP_LO it gives e^EXP_LO (< 2.3e-308) where `std` gives less or 0; NaN stays NaN.
#[inline(always)]
pub(super) fn exp_nonpositive(x: f64) -> f64 {
    let (t, r) = exp_reduce(if x < EXP_LO { EXP_LO } else { x });
    let k = t.to_bits().wrapping_sub(ROUND.to_bits());
    exp_reduced(r) * f64::from_bits(k.wrapping_add(1023) << 52)
}

/// 1 / i! for i = 13 down to 1: the exponential's Taylor coefficients.
const EXP_C: [f64; 13] = [
    1.0 / 6_227_020_800.0,
    1.0 / 479_001_600.0,
    1.0 / 39_916_800.0,
    1.0 / 3_628_800.0,
    1.0 / 362_880.0,
    1.0 / 40_320.0,
    1.0 / 5_040.0,
    1.0 / 720.0,
    1.0 / 120.0,
    1.0 / 24.0,
    1.0 / 6.0,
    0.5,
    1.0,
];

/// x = k·ln 2 + r with |r| ≤ ln2/2: `t` holds k in its low mantissa bits (t = k + ROUND),
/// and r is reduced with ln 2 split in two (LN2_HI · k exact).
#[inline(always)]
fn exp_reduce(x: f64) -> (f64, f64) {
    let t = madd(x, std::f64::consts::LOG2_E, ROUND);
    let kf = t - ROUND;
    (t, madd(-kf, LN2_LO, madd(-kf, LN2_HI, x)))
}

/// e^r for |r| ≤ ln2/2 by its degree-13 Taylor polynomial (truncation below 4e-18
/// relative).
#[inline(always)]
fn exp_reduced(r: f64) -> f64 {
    const C: [f64; 13] = EXP_C;
    // The terms r³/3! … r¹³/13! by Estrin's scheme (pairs, then pairs of pairs: a chain of
    // four multiply-adds), the last three by Horner's, whose final steps keep the error
    // within 1 ulp.
    let r2 = r * r;
    let r4 = r2 * r2;
    let r8 = r4 * r4;
    let pair = |a: f64, b: f64| madd(b, r, a);
    let s0 = madd(pair(C[8], C[7]), r2, pair(C[10], C[9]));
    let s1 = madd(pair(C[4], C[3]), r2, pair(C[6], C[5]));
    let s2 = madd(C[0], r2, pair(C[2], C[1]));
    let high = madd(s2, r8, madd(s1, r4, s0));
    madd(madd(madd(high, r, C[11]), r, C[12]), r, 1.0)
}

/// The population variance (NumPy's `var`).
pub(super) fn variance(x: &[f64]) -> f64 {
    let n = x.len() as f64;
    let m = sum_by(x, |v| v) / n;
    sum_by(x, |v| (v - m) * (v - m)) / n
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance in units in the last place (both finite, same sign or zero).
    fn ulps(a: f64, b: f64) -> u64 {
        let key = |v: f64| {
            let b = v.to_bits() as i64;
            if b < 0 {
                i64::MIN - b
            } else {
                b
            }
        };
        key(a).abs_diff(key(b))
    }

    fn inputs() -> Vec<f64> {
        let mut rng = crate::rng::Rng::new(11);
        let mut v: Vec<f64> = (0..20_000)
            .map(|_| (rng.uniform() * 1400.0 - 700.0) * rng.uniform().powi(3))
            .collect();
        v.extend((0..2_000).map(|_| 2f64.powf(rng.uniform() * 2000.0 - 1000.0)));
        v.extend([
            0.0,
            -0.0,
            1.0,
            -1.0,
            f64::MIN_POSITIVE,
            f64::MIN_POSITIVE / 3.0,
            f64::MAX,
            f64::EPSILON,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            EXP_LO,
            EXP_HI,
            EXP_LO - 1e-9,
            EXP_HI + 1e-9,
            -745.2,
            -800.0,
            710.0,
            std::f64::consts::LN_2 / 2.0,
            2f64.sqrt(),
            0.5f64.sqrt(),
        ]);
        v
    }

    #[test]
    fn ln_and_exp_are_within_one_ulp_of_std() {
        let x = inputs();
        let mut out = vec![0.0; x.len()];
        for (name, f, g) in [
            (
                "ln",
                ln_into as fn(&[f64], &mut [f64]),
                f64::ln as fn(f64) -> f64,
            ),
            ("exp", exp_into, f64::exp),
        ] {
            f(&x, &mut out);
            for (&v, &o) in x.iter().zip(&out) {
                let want = g(v);
                if want.is_nan() {
                    assert!(o.is_nan(), "{name}({v}) = {o}, want NaN");
                } else if want.is_infinite() || want == 0.0 || !want.is_normal() {
                    assert_eq!(o.to_bits(), want.to_bits(), "{name}({v})");
                } else {
                    assert!(ulps(o, want) <= 1, "{name}({v}) = {o}, std {want}");
                }
            }
        }
    }

    #[test]
    fn exp_nonpositive_is_within_one_ulp_of_std() {
        let mut x: Vec<f64> = inputs()
            .into_iter()
            .filter(|v| v.is_nan() || *v <= 0.0)
            .collect();
        x.extend([EXP_LO, EXP_LO / 2.0, -1e-300, -0.0]);
        for &v in &x {
            let got = exp_nonpositive(v);
            if v.is_nan() {
                assert!(got.is_nan(), "{v}");
            } else if v < EXP_LO {
                assert_eq!(got.to_bits(), exp_nonpositive(EXP_LO).to_bits(), "{v}");
            } else {
                assert!(ulps(got, v.exp()) <= 1, "e^{v} = {got}, std {}", v.exp());
            }
        }
    }
}
