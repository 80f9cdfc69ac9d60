//! Isoparametric hexahedra: trilinear hex8 and serendipity hex20 (node order of VTK / ANSYS Solid186),
//! Gauss quadrature, element stiffness and consistent mass for isotropic linear elasticity.
//!
//! Natural coordinates (ξ, η, ζ) ∈ [-1, 1]³ map onto (x, y, z). Units: coordinates in m, E in Pa,
//! ρ in kg/m³; stiffness in N/m, mass in kg.

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

/// Element kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ElementKind {
    Hex8,
    Hex20,
}

impl ElementKind {
    pub fn nodes(self) -> usize {
        match self {
            ElementKind::Hex8 => 8,
            ElementKind::Hex20 => 20,
        }
    }
    /// Gauss points per direction: full integration (2 for hex8, 3 for hex20).
    pub fn gauss_order(self) -> usize {
        match self {
            ElementKind::Hex8 => 2,
            ElementKind::Hex20 => 3,
        }
    }
}

/// Natural coordinates of the nodes. Corners 0-7, then mid-edges 8-19 (VTK_QUADRATIC_HEXAHEDRON).
pub const HEX20_NAT: [[f64; 3]; 20] = [
    [-1.0, -1.0, -1.0],
    [1.0, -1.0, -1.0],
    [1.0, 1.0, -1.0],
    [-1.0, 1.0, -1.0],
    [-1.0, -1.0, 1.0],
    [1.0, -1.0, 1.0],
    [1.0, 1.0, 1.0],
    [-1.0, 1.0, 1.0],
    [0.0, -1.0, -1.0],
    [1.0, 0.0, -1.0],
    [0.0, 1.0, -1.0],
    [-1.0, 0.0, -1.0],
    [0.0, -1.0, 1.0],
    [1.0, 0.0, 1.0],
    [0.0, 1.0, 1.0],
    [-1.0, 0.0, 1.0],
    [-1.0, -1.0, 0.0],
    [1.0, -1.0, 0.0],
    [1.0, 1.0, 0.0],
    [-1.0, 1.0, 0.0],
];

/// Shape functions and their natural derivatives at (ξ, η, ζ) for `N` = 8 or 20 nodes.
pub fn shape<const N: usize>(p: [f64; 3]) -> ([f64; N], [[f64; 3]; N]) {
    let mut n = [0.0; N];
    let mut d = [[0.0; 3]; N];
    let [x, y, z] = p;
    for a in 0..N {
        let [xa, ya, za] = HEX20_NAT[a];
        if N == 8 {
            let (fx, fy, fz) = (1.0 + x * xa, 1.0 + y * ya, 1.0 + z * za);
            n[a] = 0.125 * fx * fy * fz;
            d[a] = [
                0.125 * xa * fy * fz,
                0.125 * ya * fx * fz,
                0.125 * za * fx * fy,
            ];
        } else if a < 8 {
            let (fx, fy, fz) = (1.0 + x * xa, 1.0 + y * ya, 1.0 + z * za);
            let s = x * xa + y * ya + z * za - 2.0;
            n[a] = 0.125 * fx * fy * fz * s;
            d[a] = [
                0.125 * xa * fy * fz * (s + fx),
                0.125 * ya * fx * fz * (s + fy),
                0.125 * za * fx * fy * (s + fz),
            ];
        } else if xa == 0.0 {
            let (gx, fy, fz) = (1.0 - x * x, 1.0 + y * ya, 1.0 + z * za);
            n[a] = 0.25 * gx * fy * fz;
            d[a] = [-0.5 * x * fy * fz, 0.25 * ya * gx * fz, 0.25 * za * gx * fy];
        } else if ya == 0.0 {
            let (fx, gy, fz) = (1.0 + x * xa, 1.0 - y * y, 1.0 + z * za);
            n[a] = 0.25 * fx * gy * fz;
            d[a] = [0.25 * xa * gy * fz, -0.5 * y * fx * fz, 0.25 * za * fx * gy];
        } else {
            let (fx, fy, gz) = (1.0 + x * xa, 1.0 + y * ya, 1.0 - z * z);
            n[a] = 0.25 * fx * fy * gz;
            d[a] = [0.25 * xa * fy * gz, 0.25 * ya * fx * gz, -0.5 * z * fx * fy];
        }
    }
    (n, d)
}

/// 1D Gauss–Legendre points and weights on [-1, 1] (orders 1..=4).
pub fn gauss_1d(order: usize) -> Vec<(f64, f64)> {
    match order {
        1 => vec![(0.0, 2.0)],
        2 => {
            let a = 1.0 / 3f64.sqrt();
            vec![(-a, 1.0), (a, 1.0)]
        }
        3 => {
            let a = (0.6f64).sqrt();
            vec![(-a, 5.0 / 9.0), (0.0, 8.0 / 9.0), (a, 5.0 / 9.0)]
        }
        4 => {
            let a = (3.0 / 7.0 - 2.0 / 7.0 * (6.0f64 / 5.0).sqrt()).sqrt();
            let b = (3.0 / 7.0 + 2.0 / 7.0 * (6.0f64 / 5.0).sqrt()).sqrt();
            let wa = (18.0 + 30f64.sqrt()) / 36.0;
            let wb = (18.0 - 30f64.sqrt()) / 36.0;
            vec![(-b, wb), (-a, wa), (a, wa), (b, wb)]
        }
        _ => panic!("gauss order {order} not tabulated"),
    }
}

/// Tensor-product Gauss rule on the cube: (point, weight).
pub fn gauss_3d(order: usize) -> Vec<([f64; 3], f64)> {
    let g = gauss_1d(order);
    let mut out = Vec::with_capacity(g.len().pow(3));
    for &(z, wz) in &g {
        for &(y, wy) in &g {
            for &(x, wx) in &g {
                out.push(([x, y, z], wx * wy * wz));
            }
        }
    }
    out
}

/// Isotropic material of one layer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Material {
    /// Young's modulus, Pa.
    pub e: f64,
    /// Poisson's ratio.
    pub nu: f64,
    /// Density, kg/m³.
    pub rho: f64,
    /// Rayleigh mass coefficient a0 (1/s): C = a0 M + a1 K.
    pub a0: f64,
    /// Rayleigh stiffness coefficient a1 (s).
    pub a1: f64,
}

impl Material {
    /// Lamé constants (λ, μ) in Pa.
    pub fn lame(&self) -> (f64, f64) {
        let lam = self.e * self.nu / ((1.0 + self.nu) * (1.0 - 2.0 * self.nu));
        let mu = self.e / (2.0 * (1.0 + self.nu));
        (lam, mu)
    }
    /// P-wave and S-wave speeds (m/s).
    pub fn wave_speeds(&self) -> (f64, f64) {
        let (lam, mu) = self.lame();
        (((lam + 2.0 * mu) / self.rho).sqrt(), (mu / self.rho).sqrt())
    }
    /// 6×6 elasticity matrix, Voigt order (xx, yy, zz, yz, xz, xy), engineering shear strains.
    pub fn d_matrix(&self) -> SMatrix<f64, 6, 6> {
        let (lam, mu) = self.lame();
        let mut d = SMatrix::<f64, 6, 6>::zeros();
        for i in 0..3 {
            for j in 0..3 {
                d[(i, j)] = lam;
            }
            d[(i, i)] = lam + 2.0 * mu;
            d[(i + 3, i + 3)] = mu;
        }
        d
    }
}

/// Rayleigh coefficients (a0, a1) giving damping ratio `zeta` at the two frequencies f1, f2 (Hz):
/// ζ(ω) = a0/(2ω) + a1 ω/2, exact at ω1 = 2π f1 and ω2 = 2π f2, lower in between.
pub fn rayleigh_coefficients(zeta: f64, f1: f64, f2: f64) -> (f64, f64) {
    let (w1, w2) = (
        2.0 * std::f64::consts::PI * f1,
        2.0 * std::f64::consts::PI * f2,
    );
    (2.0 * zeta * w1 * w2 / (w1 + w2), 2.0 * zeta / (w1 + w2))
}

/// Cartesian shape-function gradients and det J at one natural point.
#[inline]
pub fn gradients<const N: usize>(
    xyz: &[[f64; 3]; N],
    dnat: &[[f64; 3]; N],
) -> ([Vector3<f64>; N], f64) {
    let mut j = Matrix3::<f64>::zeros();
    for a in 0..N {
        for r in 0..3 {
            for c in 0..3 {
                // J[r][c] = ∂x_c/∂ξ_r
                j[(r, c)] += dnat[a][r] * xyz[a][c];
            }
        }
    }
    let det = j.determinant();
    let jinv = j.try_inverse().unwrap_or_else(Matrix3::zeros);
    let mut g = [Vector3::zeros(); N];
    for a in 0..N {
        g[a] = jinv * Vector3::new(dnat[a][0], dnat[a][1], dnat[a][2]);
    }
    (g, det)
}

/// Precomputed reference data of one element kind: Gauss points, weights, N and ∂N/∂ξ there.
pub struct Reference<const N: usize> {
    pub weights: Vec<f64>,
    pub n: Vec<[f64; N]>,
    pub dn: Vec<[[f64; 3]; N]>,
}

impl<const N: usize> Reference<N> {
    pub fn new(order: usize) -> Self {
        let rule = gauss_3d(order);
        let mut weights = Vec::new();
        let mut n = Vec::new();
        let mut dn = Vec::new();
        for (p, w) in rule {
            let (s, d) = shape::<N>(p);
            weights.push(w);
            n.push(s);
            dn.push(d);
        }
        Reference { weights, n, dn }
    }
}

/// Element stiffness (D = 3N) of an isotropic element, by the block formula
/// K_ab,ij = ∫ λ ∂iNa ∂jNb + μ (δij ∇Na·∇Nb + ∂jNa ∂iNb) dV  (equal to ∫ Bᵀ D B dV, tested).
/// Returns `None` if the element is inverted (det J ≤ 0 at a Gauss point).
pub fn stiffness<const N: usize, const D: usize>(
    xyz: &[[f64; 3]; N],
    mat: &Material,
    rf: &Reference<N>,
) -> Option<SMatrix<f64, D, D>> {
    debug_assert_eq!(D, 3 * N);
    let (lam, mu) = mat.lame();
    let mut k = SMatrix::<f64, D, D>::zeros();
    for q in 0..rf.weights.len() {
        let (g, det) = gradients::<N>(xyz, &rf.dn[q]);
        if det <= 0.0 {
            return None;
        }
        let w = rf.weights[q] * det;
        for a in 0..N {
            let ga = g[a] * w;
            for b in a..N {
                let gb = &g[b];
                let dot = ga.dot(gb);
                for i in 0..3 {
                    for jj in 0..3 {
                        let mut v = lam * ga[i] * gb[jj] + mu * ga[jj] * gb[i];
                        if i == jj {
                            v += mu * dot;
                        }
                        k[(3 * a + i, 3 * b + jj)] += v;
                    }
                }
            }
        }
    }
    // mirror the upper block triangle
    for a in 0..N {
        for b in (a + 1)..N {
            for i in 0..3 {
                for jj in 0..3 {
                    k[(3 * b + jj, 3 * a + i)] = k[(3 * a + i, 3 * b + jj)];
                }
            }
        }
    }
    Some(k)
}

/// Consistent mass ∫ ρ Na Nb dV · I₃ (kg).
pub fn mass<const N: usize, const D: usize>(
    xyz: &[[f64; 3]; N],
    rho: f64,
    rf: &Reference<N>,
) -> SMatrix<f64, D, D> {
    let mut m = SMatrix::<f64, D, D>::zeros();
    for q in 0..rf.weights.len() {
        let (_, det) = gradients::<N>(xyz, &rf.dn[q]);
        let w = rf.weights[q] * det * rho;
        let nq = &rf.n[q];
        for a in 0..N {
            for b in 0..N {
                let v = w * nq[a] * nq[b];
                for i in 0..3 {
                    m[(3 * a + i, 3 * b + i)] += v;
                }
            }
        }
    }
    m
}

/// Strain–displacement matrix B (6 × 3N, Voigt order xx, yy, zz, yz, xz, xy) at a natural point.
pub fn b_matrix<const N: usize, const D: usize>(
    xyz: &[[f64; 3]; N],
    p: [f64; 3],
) -> SMatrix<f64, 6, D> {
    let (_, dn) = shape::<N>(p);
    let (g, _) = gradients::<N>(xyz, &dn);
    let mut b = SMatrix::<f64, 6, D>::zeros();
    for a in 0..N {
        let (gx, gy, gz) = (g[a][0], g[a][1], g[a][2]);
        b[(0, 3 * a)] = gx;
        b[(1, 3 * a + 1)] = gy;
        b[(2, 3 * a + 2)] = gz;
        b[(3, 3 * a + 1)] = gz;
        b[(3, 3 * a + 2)] = gy;
        b[(4, 3 * a)] = gz;
        b[(4, 3 * a + 2)] = gx;
        b[(5, 3 * a)] = gy;
        b[(5, 3 * a + 1)] = gx;
    }
    b
}

/// Displacement, strain and stress at natural point `p` from the element's nodal displacements.
pub fn recover<const N: usize, const D: usize>(
    xyz: &[[f64; 3]; N],
    ue: &SVector<f64, D>,
    mat: &Material,
    p: [f64; 3],
) -> ([f64; 3], [f64; 6], [f64; 6]) {
    let (n, _) = shape::<N>(p);
    let mut u = [0.0; 3];
    for a in 0..N {
        for i in 0..3 {
            u[i] += n[a] * ue[3 * a + i];
        }
    }
    let b = b_matrix::<N, D>(xyz, p);
    let eps = b * ue;
    let sig = mat.d_matrix() * eps;
    let mut e6 = [0.0; 6];
    let mut s6 = [0.0; 6];
    for i in 0..6 {
        e6[i] = eps[i];
        s6[i] = sig[i];
    }
    (u, e6, s6)
}

/// Face integration data: for the face where natural axis `axis` equals `side` (±1), the Gauss
/// points (as 3D natural points), weights times the area Jacobian, and the local face nodes.
pub fn face_rule<const N: usize>(
    xyz: &[[f64; 3]; N],
    axis: usize,
    side: f64,
    order: usize,
) -> (Vec<([f64; 3], f64)>, Vec<usize>) {
    let g = gauss_1d(order);
    let (t1, t2) = match axis {
        0 => (1, 2),
        1 => (0, 2),
        _ => (0, 1),
    };
    let mut pts = Vec::new();
    for &(s, ws) in &g {
        for &(t, wt) in &g {
            let mut p = [0.0; 3];
            p[axis] = side;
            p[t1] = s;
            p[t2] = t;
            let da = face_area_jacobian::<N>(xyz, p, t1, t2);
            pts.push((p, ws * wt * da));
        }
    }
    let nodes = (0..N).filter(|&a| HEX20_NAT[a][axis] == side).collect();
    (pts, nodes)
}

/// |∂x/∂s × ∂x/∂t| at natural point p, for the two tangential natural axes.
pub fn face_area_jacobian<const N: usize>(
    xyz: &[[f64; 3]; N],
    p: [f64; 3],
    t1: usize,
    t2: usize,
) -> f64 {
    let (_, d) = shape::<N>(p);
    let mut a = Vector3::zeros();
    let mut b = Vector3::zeros();
    for k in 0..N {
        let x = Vector3::new(xyz[k][0], xyz[k][1], xyz[k][2]);
        a += x * d[k][t1];
        b += x * d[k][t2];
    }
    a.cross(&b).norm()
}

#[cfg(test)]
mod tests;
