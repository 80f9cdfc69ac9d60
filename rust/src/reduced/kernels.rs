//! Dense vector kernels of the reduced road's step, written so the compiler packs them into SIMD
//! registers: reductions run in independent partial sums (eight in the dot products, four in the
//! four-row kernels below; a single running sum is a dependency chain the compiler may not reorder),
//! element-wise loops run over exact chunks. The reduced road
//! calls them from a body compiled for AVX-512, AVX2 and SSE2 (chosen at run time); without FMA
//! contraction every path gives the same bits.

const LANES: usize = 8;

#[inline(always)]
fn fold(s: &[f64; LANES]) -> f64 {
    ((s[0] + s[4]) + (s[2] + s[6])) + ((s[1] + s[5]) + (s[3] + s[7]))
}

/// a·b.
#[inline(always)]
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    debug_assert_eq!(a.len(), b.len());
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut s = [0.0; LANES];
    let (ac, bc) = (a.chunks_exact(LANES), b.chunks_exact(LANES));
    let (ar, br) = (ac.remainder(), bc.remainder());
    for (x, y) in ac.zip(bc) {
        for k in 0..LANES {
            s[k] += x[k] * y[k];
        }
    }
    let tail: f64 = ar.iter().zip(br).map(|(x, y)| x * y).sum();
    fold(&s) + tail
}

/// (a·b, a·c) in one sweep over a.
#[inline(always)]
pub fn dot2(a: &[f64], b: &[f64], c: &[f64]) -> (f64, f64) {
    let n = a.len().min(b.len()).min(c.len());
    let (a, b, c) = (&a[..n], &b[..n], &c[..n]);
    let (mut s, mut t) = ([0.0; LANES], [0.0; LANES]);
    let (ac, bc, cc) = (
        a.chunks_exact(LANES),
        b.chunks_exact(LANES),
        c.chunks_exact(LANES),
    );
    let (ar, br, cr) = (ac.remainder(), bc.remainder(), cc.remainder());
    for ((x, y), z) in ac.zip(bc).zip(cc) {
        for k in 0..LANES {
            s[k] += x[k] * y[k];
            t[k] += x[k] * z[k];
        }
    }
    let (mut ts, mut tt) = (0.0, 0.0);
    for ((x, y), z) in ar.iter().zip(br).zip(cr) {
        ts += x * y;
        tt += x * z;
    }
    (fold(&s) + ts, fold(&t) + tt)
}

/// y += α·x.
#[inline(always)]
pub fn axpy(alpha: f64, x: &[f64], y: &mut [f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += alpha * xi;
    }
}

/// Partial sums of the kernels below that keep several sums live at once: 4 lanes each (one AVX2
/// register), so that ten sums and their operands fit in the 16 registers. They work on four rows at a
/// time (a bus's four tyres; a smaller group is padded with a row of zeros) and are written, like
/// [`dot2`], as sweeps over zipped exact chunks with named sums: the form the compiler vectorises.
const W: usize = 4;

#[inline(always)]
fn fold4(s: &[f64; W]) -> f64 {
    (s[0] + s[2]) + (s[1] + s[3])
}

/// Σ_i a_i·w_i·b_i.
#[inline(always)]
pub fn wdot(a: &[f64], w: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(w.len()).min(b.len());
    let (a, w, b) = (&a[..n], &w[..n], &b[..n]);
    let mut s = [0.0; W];
    let (ac, wc, bc) = (a.chunks_exact(W), w.chunks_exact(W), b.chunks_exact(W));
    let (ar, wr, br) = (ac.remainder(), wc.remainder(), bc.remainder());
    for ((x, v), y) in ac.zip(wc).zip(bc) {
        for k in 0..W {
            s[k] += (x[k] * v[k]) * y[k];
        }
    }
    let tail: f64 = ar
        .iter()
        .zip(wr)
        .zip(br)
        .map(|((x, v), y)| (x * v) * y)
        .sum();
    fold4(&s) + tail
}

/// The ten products Σ_i r[c]_i·w_i·r[d]_i, c ≤ d, of four rows: order (0,0), (0,1), (0,2), (0,3),
/// (1,1), (1,2), (1,3), (2,2), (2,3), (3,3). Each product sums in W partial sums (element i into sum
/// i mod W, (r[c]_i·w_i)·r[d]_i), folded as [`fold4`], plus the tail in order. On AVX2 the sums are
/// held in registers by explicit intrinsics, two sweeps of five: written as plain loops, ten sums
/// and their operands do not fit in the 16 registers, and the compiler spilled them and vectorised
/// across the sums with shuffles (measured 2026-12-25: ~30 % of a lockstep step, ~20 % of a single
/// road's). Both paths give the same bits.
#[inline(always)]
pub fn weighted_gram4(r: [&[f64]; 4], w: &[f64]) -> [f64; 10] {
    let n = r.iter().fold(w.len(), |n, x| n.min(x.len()));
    let rows = [&r[0][..n], &r[1][..n], &r[2][..n], &r[3][..n]];
    let w = &w[..n];
    let m = n - n % W;
    #[cfg(target_arch = "x86_64")]
    let sums = if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2 (checked just above); every row and w hold n >= m values.
        unsafe { gram_sums_avx2(rows, w, m) }
    } else {
        gram_sums(rows, w, m)
    };
    #[cfg(not(target_arch = "x86_64"))]
    let sums = gram_sums(rows, w, m);
    let mut g = [0.0; 10];
    let mut p = 0;
    for c in 0..4 {
        for d in c..4 {
            let tail: f64 = (m..n).map(|i| (rows[c][i] * w[i]) * rows[d][i]).sum();
            g[p] = fold4(&sums[p]) + tail;
            p += 1;
        }
    }
    g
}

/// The partial sums of [`weighted_gram4`] over the first m (a multiple of W) elements.
#[inline(always)]
fn gram_sums(r: [&[f64]; 4], w: &[f64], m: usize) -> [[f64; W]; 10] {
    let mut s = [[0.0; W]; 10];
    for i in 0..m {
        let k = i % W;
        let t = [
            r[0][i] * w[i],
            r[1][i] * w[i],
            r[2][i] * w[i],
            r[3][i] * w[i],
        ];
        let mut p = 0;
        for c in 0..4 {
            for d in c..4 {
                s[p][k] += t[c] * r[d][i];
                p += 1;
            }
        }
    }
    s
}

/// [`gram_sums`] with the ten sums in AVX2 registers (one register of W = 4 lanes each), in two
/// sweeps: (0,0), (0,1), (0,2), (0,3), (1,1), then (1,2), (1,3), (2,2), (2,3), (3,3).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn gram_sums_avx2(r: [&[f64]; 4], w: &[f64], m: usize) -> [[f64; W]; 10] {
    use std::arch::x86_64::{
        _mm256_add_pd, _mm256_loadu_pd, _mm256_mul_pd, _mm256_setzero_pd, _mm256_storeu_pd,
    };
    let (r0, r1, r2, r3, w) = (&r[0][..m], &r[1][..m], &r[2][..m], &r[3][..m], &w[..m]);
    let mut out = [[0.0; W]; 10];
    // SAFETY (every load): i + W <= m, within each slice of length m.
    unsafe {
        let (mut s0, mut s1, mut s2, mut s3, mut s4) = (
            _mm256_setzero_pd(),
            _mm256_setzero_pd(),
            _mm256_setzero_pd(),
            _mm256_setzero_pd(),
            _mm256_setzero_pd(),
        );
        let mut i = 0;
        while i < m {
            let v = _mm256_loadu_pd(w.as_ptr().add(i));
            let a = _mm256_loadu_pd(r0.as_ptr().add(i));
            let b = _mm256_loadu_pd(r1.as_ptr().add(i));
            let (ta, tb) = (_mm256_mul_pd(a, v), _mm256_mul_pd(b, v));
            s0 = _mm256_add_pd(s0, _mm256_mul_pd(ta, a));
            s1 = _mm256_add_pd(s1, _mm256_mul_pd(ta, b));
            s2 = _mm256_add_pd(s2, _mm256_mul_pd(ta, _mm256_loadu_pd(r2.as_ptr().add(i))));
            s3 = _mm256_add_pd(s3, _mm256_mul_pd(ta, _mm256_loadu_pd(r3.as_ptr().add(i))));
            s4 = _mm256_add_pd(s4, _mm256_mul_pd(tb, b));
            i += W;
        }
        for (o, s) in out[..5].iter_mut().zip([s0, s1, s2, s3, s4]) {
            _mm256_storeu_pd(o.as_mut_ptr(), s);
        }
        let (mut s5, mut s6, mut s7, mut s8, mut s9) = (
            _mm256_setzero_pd(),
            _mm256_setzero_pd(),
            _mm256_setzero_pd(),
            _mm256_setzero_pd(),
            _mm256_setzero_pd(),
        );
        i = 0;
        while i < m {
            let v = _mm256_loadu_pd(w.as_ptr().add(i));
            let b = _mm256_loadu_pd(r1.as_ptr().add(i));
            let c = _mm256_loadu_pd(r2.as_ptr().add(i));
            let d = _mm256_loadu_pd(r3.as_ptr().add(i));
            let (tb, tc, td) = (
                _mm256_mul_pd(b, v),
                _mm256_mul_pd(c, v),
                _mm256_mul_pd(d, v),
            );
            s5 = _mm256_add_pd(s5, _mm256_mul_pd(tb, c));
            s6 = _mm256_add_pd(s6, _mm256_mul_pd(tb, d));
            s7 = _mm256_add_pd(s7, _mm256_mul_pd(tc, c));
            s8 = _mm256_add_pd(s8, _mm256_mul_pd(tc, d));
            s9 = _mm256_add_pd(s9, _mm256_mul_pd(td, d));
            i += W;
        }
        for (o, s) in out[5..].iter_mut().zip([s5, s6, s7, s8, s9]) {
            _mm256_storeu_pd(o.as_mut_ptr(), s);
        }
    }
    out
}

/// (r[c]·x, r[c]·y) for each of four rows, in one sweep over x and y.
#[inline(always)]
pub fn dots2x4(r: [&[f64]; 4], x: &[f64], y: &[f64]) -> [(f64, f64); 4] {
    let n = r.iter().fold(x.len().min(y.len()), |n, z| n.min(z.len()));
    let (r0, r1, r2, r3) = (&r[0][..n], &r[1][..n], &r[2][..n], &r[3][..n]);
    let (x, y) = (&x[..n], &y[..n]);
    let z = [0.0; W];
    let (mut s0, mut s1, mut s2, mut s3) = (z, z, z, z);
    let (mut t0, mut t1, mut t2, mut t3) = (z, z, z, z);
    let m = n - n % W;
    let mut i = 0;
    while i < m {
        let a: &[f64; W] = r0[i..i + W].try_into().expect("W values");
        let b: &[f64; W] = r1[i..i + W].try_into().expect("W values");
        let c: &[f64; W] = r2[i..i + W].try_into().expect("W values");
        let d: &[f64; W] = r3[i..i + W].try_into().expect("W values");
        let p: &[f64; W] = x[i..i + W].try_into().expect("W values");
        let q: &[f64; W] = y[i..i + W].try_into().expect("W values");
        for k in 0..W {
            s0[k] += a[k] * p[k];
            t0[k] += a[k] * q[k];
            s1[k] += b[k] * p[k];
            t1[k] += b[k] * q[k];
            s2[k] += c[k] * p[k];
            t2[k] += c[k] * q[k];
            s3[k] += d[k] * p[k];
            t3[k] += d[k] * q[k];
        }
        i += W;
    }
    let (s, t) = ([s0, s1, s2, s3], [t0, t1, t2, t3]);
    let rows = [r0, r1, r2, r3];
    std::array::from_fn(|c| {
        let ts: f64 = (m..n).map(|i| rows[c][i] * x[i]).sum();
        let tt: f64 = (m..n).map(|i| rows[c][i] * y[i]).sum();
        (fold4(&s[c]) + ts, fold4(&t[c]) + tt)
    })
}

/// x_i −= w_i·(f₀·r[0]_i + f₁·r[1]_i + f₂·r[2]_i + f₃·r[3]_i), in one sweep.
#[inline(always)]
pub fn sub_weighted4(r: [&[f64]; 4], f: [f64; 4], w: &[f64], x: &mut [f64]) {
    let n = r.iter().fold(w.len().min(x.len()), |n, z| n.min(z.len()));
    let (r0, r1, r2, r3) = (&r[0][..n], &r[1][..n], &r[2][..n], &r[3][..n]);
    let (w, x) = (&w[..n], &mut x[..n]);
    let it = x.iter_mut().zip(w).zip(r0).zip(r1).zip(r2).zip(r3);
    for (((((xi, wi), a), b), c), d) in it {
        *xi -= wi * (((f[0] * a + f[1] * b) + f[2] * c) + f[3] * d);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The Gram sums with AVX2 intrinsics are the portable loop's, bit for bit.
    #[test]
    fn gram_sums_are_the_same_on_every_path() {
        for n in [0, 4, 8, 12, 64, 588] {
            let rows: Vec<Vec<f64>> = (0..4)
                .map(|c| {
                    (0..n)
                        .map(|i| ((i * (c + 3)) as f64 * 0.37).sin())
                        .collect()
                })
                .collect();
            let w: Vec<f64> = (0..n)
                .map(|i| 0.5 + (i as f64 * 0.23).cos().abs())
                .collect();
            let r = [&rows[0][..], &rows[1][..], &rows[2][..], &rows[3][..]];
            let plain = gram_sums(r, &w, n);
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: AVX2 is supported (checked just above); the slices hold n values.
                let fast = unsafe { gram_sums_avx2(r, &w, n) };
                assert_eq!(plain, fast, "n = {n}");
            }
        }
    }

    /// Against the plain sums, on lengths that leave every remainder of the lanes.
    #[test]
    fn kernels_match_plain_loops() {
        for n in [0, 1, 3, 4, 5, 8, 11, 64, 587] {
            let a: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
            let b: Vec<f64> = (0..n).map(|i| (i as f64 * 0.11).cos()).collect();
            let c: Vec<f64> = (0..n).map(|i| 1.0 / (1.0 + i as f64)).collect();
            let ab: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
            let ac: f64 = a.iter().zip(&c).map(|(x, y)| x * y).sum();
            let scale = 1.0 + a.iter().map(|x| x.abs()).sum::<f64>();
            assert!((dot(&a, &b) - ab).abs() <= 1e-14 * scale, "n = {n}");
            let (p, q) = dot2(&a, &b, &c);
            assert!((p - ab).abs() <= 1e-14 * scale && (q - ac).abs() <= 1e-14 * scale);
            let w: Vec<f64> = (0..n)
                .map(|i| 0.5 + (i as f64 * 0.23).cos().abs())
                .collect();
            let awb: f64 = (0..n).map(|i| a[i] * w[i] * b[i]).sum();
            let wscale = 1.0 + (0..n).map(|i| (a[i] * w[i]).abs()).sum::<f64>();
            assert!((wdot(&a, &w, &b) - awb).abs() <= 1e-14 * wscale, "n = {n}");
            let rows = [&a[..], &b[..], &c[..], &w[..]];
            let g = weighted_gram4(rows, &w);
            let dd = dots2x4(rows, &b, &c);
            let mut x = a.clone();
            sub_weighted4(rows, [0.5, -1.5, 2.0, 0.25], &w, &mut x);
            let mut p = 0;
            for (ci, r) in rows.iter().enumerate() {
                for s in rows.iter().skip(ci) {
                    let e: f64 = (0..n).map(|i| r[i] * w[i] * s[i]).sum();
                    let sc = 1.0 + (0..n).map(|i| (r[i] * w[i] * s[i]).abs()).sum::<f64>();
                    assert!((g[p] - e).abs() <= 1e-14 * sc, "n = {n}");
                    p += 1;
                }
                let (eb, ec): (f64, f64) = (
                    (0..n).map(|i| r[i] * b[i]).sum(),
                    (0..n).map(|i| r[i] * c[i]).sum(),
                );
                let sc = 1.0 + (0..n).map(|i| r[i].abs() * 2.0).sum::<f64>();
                assert!((dd[ci].0 - eb).abs() <= 1e-14 * sc && (dd[ci].1 - ec).abs() <= 1e-14 * sc);
            }
            for i in 0..n {
                let e = a[i] - w[i] * (0.5 * a[i] - 1.5 * b[i] + 2.0 * c[i] + 0.25 * w[i]);
                assert!((x[i] - e).abs() <= 1e-14 * (1.0 + e.abs()) * 8.0);
            }
            let mut y = c.clone();
            axpy(-2.5, &a, &mut y);
            for i in 0..n {
                assert_eq!(y[i], c[i] - 2.5 * a[i]);
            }
        }
    }
}
