//! Dense vector kernels of the reduced road's step, written so the compiler packs them into SIMD
//! registers: reductions run in four independent partial sums (a single running sum is a dependency
//! chain the compiler may not reorder), element-wise loops run over exact chunks. The reduced road
//! calls them from a body compiled twice, for SSE2 and AVX2 (chosen at run time); without FMA
//! contraction both give bit-identical results.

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

/// The ten products Σ_i r[c]_i·w_i·r[d]_i, c ≤ d, of four rows, in one sweep: order (0,0), (0,1),
/// (0,2), (0,3), (1,1), (1,2), (1,3), (2,2), (2,3), (3,3).
#[inline(always)]
pub fn weighted_gram4(r: [&[f64]; 4], w: &[f64]) -> [f64; 10] {
    let n = r.iter().fold(w.len(), |n, x| n.min(x.len()));
    let (r0, r1, r2, r3, w) = (&r[0][..n], &r[1][..n], &r[2][..n], &r[3][..n], &w[..n]);
    let z = [0.0; W];
    let (mut s0, mut s1, mut s2, mut s3, mut s4) = (z, z, z, z, z);
    let (mut s5, mut s6, mut s7, mut s8, mut s9) = (z, z, z, z, z);
    let m = n - n % W;
    let mut i = 0;
    while i < m {
        let a: &[f64; W] = r0[i..i + W].try_into().expect("W values");
        let b: &[f64; W] = r1[i..i + W].try_into().expect("W values");
        let c: &[f64; W] = r2[i..i + W].try_into().expect("W values");
        let d: &[f64; W] = r3[i..i + W].try_into().expect("W values");
        let v: &[f64; W] = w[i..i + W].try_into().expect("W values");
        for k in 0..W {
            let (ta, tb, tc, td) = (a[k] * v[k], b[k] * v[k], c[k] * v[k], d[k] * v[k]);
            s0[k] += ta * a[k];
            s1[k] += ta * b[k];
            s2[k] += ta * c[k];
            s3[k] += ta * d[k];
            s4[k] += tb * b[k];
            s5[k] += tb * c[k];
            s6[k] += tb * d[k];
            s7[k] += tc * c[k];
            s8[k] += tc * d[k];
            s9[k] += td * d[k];
        }
        i += W;
    }
    let sums = [s0, s1, s2, s3, s4, s5, s6, s7, s8, s9];
    let rows = [r0, r1, r2, r3];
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
