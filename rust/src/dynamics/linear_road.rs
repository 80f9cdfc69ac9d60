//! A flexible road given as a linear structural model: sparse M, C, K (full symmetric, on the free
//! DOFs) and a structured top surface. The finite-element pavement and reduced road models are given to
//! the stepping loop in this form.
//!
//! Each step (Newmark with the vehicles' dt, β, γ; effective matrix K̂ = K + a0·M + a1·C factorised once):
//! 1. free response: u_free = K̂⁻¹·[M(a0u + a2v + a3a) + C(a1u + a4v + a5a)] — one solve;
//! 2. each contact is located on the surface; the bilinear shape functions of its surface cell give the
//!    weights w with which road displacement and velocity are interpolated and the contact force is
//!    spread back (the same weights both ways, so the work balances);
//! 3. the road's answer: d = d0 + G·P with d0 = −wᵀu_free and G = wᵀK̂⁻¹w; ḋ = v0 + a1·G·P;
//! 4. after the loop solves P: u₁ = u_free − Σ P_c·K̂⁻¹w_c.
//!
//! K̂⁻¹ columns of surface DOFs are computed when a footprint first reaches them — in the same solve as
//! that step's free response (several right-hand sides, one pass over the factor) — and kept while in
//! use, so a moving wheel costs a fraction of a solve per node line it crosses, not a solve per step.

use std::collections::HashMap;
use std::sync::Arc;

use faer::sparse::SparseColMat;

use crate::dynamics::history_product::HistoryProduct;
use crate::dynamics::newmark::{advance, at_rest, history_vectors, velocity, Newmark};
use crate::dynamics::road::{
    check_finite_state, check_initial_state, ContactPlace, Road, RoadResponse, Step,
};
use crate::dynamics::snapshots::Snapshots;
use crate::error::{HbrError, Result};
use crate::sparse::{linear_combination, Factor, Ordering, SparseCholesky};

use crate::fe::surface::{Surface, Weights};

/// A linear road model behind the [`Road`] interface.
pub struct LinearRoad {
    /// The history term's M and C: upper triangle when they share a pattern, else both whole.
    history_mc: HistoryProduct,
    factor: Factor,
    surface: Surface,
    consts: [f64; 8],
    dt: f64,
    u: Vec<f64>,
    v: Vec<f64>,
    a: Vec<f64>,
    u_free: Vec<f64>,
    scratch: [Vec<f64>; 2],
    weights: Vec<Weights>,
    columns: HashMap<usize, (Arc<Vec<f64>>, usize)>,
    capacity: usize,
    step: usize,
    /// Solves done (the free response each step plus new K̂⁻¹ columns) and the time they took (s): a
    /// cost report (the step's cost beyond its solves is what the coupling adds).
    pub n_solves: usize,
    pub solve_seconds: f64,
    /// Steps whose free response was a solve of its own (no new columns with it) and their solve time
    /// (s): the time of one solve with this factor.
    pub single_solves: usize,
    pub single_solve_seconds: f64,
    record: Vec<usize>,
    history: Vec<f64>,
    snapshots: Option<Snapshots>,
    initial: Option<Vec<f64>>,
}

/// A flexible road's M, C, K: square, of one size n (returned), all values finite.
pub(crate) fn check_road_matrices(
    m: &SparseColMat<usize, f64>,
    c: &SparseColMat<usize, f64>,
    k: &SparseColMat<usize, f64>,
) -> Result<usize> {
    let n = k.nrows();
    for (name, x) in [("M", m), ("C", c), ("K", k)] {
        if x.nrows() != n || x.ncols() != n {
            return Err(HbrError::shape(
                format!("road {name}"),
                format!("{n} x {n}"),
                format!("{} x {}", x.nrows(), x.ncols()),
            ));
        }
        if x.val().iter().any(|v| !v.is_finite()) {
            return Err(HbrError::invalid(
                format!("road {name}"),
                "contains NaN or inf",
            ));
        }
    }
    Ok(n)
}

impl LinearRoad {
    /// Build the road for Newmark `nm` from symmetric M, C, K stored whole (both triangles): forms and
    /// factorises K̂ = K + a0·M + a1·C with the caller's fill-reducing
    /// `ordering` (the bindings pass geometric nested dissection for FE meshes). `record`: DOFs whose
    /// displacement is kept at every step.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        m: SparseColMat<usize, f64>,
        c: SparseColMat<usize, f64>,
        k: SparseColMat<usize, f64>,
        surface: Surface,
        nm: &Newmark,
        ordering: &Ordering,
        solver: SparseCholesky,
        record: Vec<usize>,
    ) -> Result<Self> {
        let n = check_road_matrices(&m, &c, &k)?;
        surface.validate(n)?;
        if let Some(&d) = record.iter().find(|&&d| d >= n) {
            return Err(HbrError::invalid(
                "record",
                format!("DOF {d} is not below n_dof = {n}"),
            ));
        }
        let consts = nm.constants();
        let k_hat = linear_combination(
            &[(&k, 1.0), (&m, consts[0]), (&c, consts[1])],
            "K + a0 M + a1 C",
        )?;
        let factor = solver.factor(k_hat.as_ref(), ordering)?;
        let history_mc = HistoryProduct::new(m, c);
        Ok(LinearRoad {
            history_mc,
            factor,
            surface,
            consts,
            dt: nm.dt,
            u: vec![0.0; n],
            v: vec![0.0; n],
            a: vec![0.0; n],
            u_free: vec![0.0; n],
            scratch: [vec![0.0; n], vec![0.0; n]],
            weights: Vec::new(),
            columns: HashMap::new(),
            capacity: 64,
            step: 0,
            n_solves: 0,
            solve_seconds: 0.0,
            single_solves: 0,
            single_solve_seconds: 0.0,
            record,
            history: Vec::new(),
            snapshots: None,
            initial: None,
        })
    }

    /// Start from a static displacement `u0` (m) instead of the undeformed road: the static deflection
    /// under the vehicles' weights when they start on the road (gravity preload), at rest.
    pub fn set_initial_displacement(&mut self, u0: Vec<f64>) -> Result<()> {
        check_initial_state("road u0", &u0, self.n_dof())?;
        self.initial = Some(u0);
        Ok(())
    }

    /// Keep [`Snapshots`] of the displacement during the passes that follow (sized for this road).
    pub fn keep_snapshots(&mut self, snapshots: Snapshots) -> Result<()> {
        snapshots.check_for(self.n_dof())?;
        self.snapshots = Some(snapshots);
        Ok(())
    }

    /// The snapshots of the last pass, if kept.
    pub fn snapshots(&self) -> Option<&Snapshots> {
        self.snapshots.as_ref()
    }

    pub fn n_dof(&self) -> usize {
        self.u.len()
    }

    /// The road's displacement (m) now.
    pub fn displacement(&self) -> &[f64] {
        &self.u
    }

    /// Recorded DOF displacements, row-major (sample, record DOF), samples 0..=steps.
    pub fn history(&self) -> &[f64] {
        &self.history
    }

    pub fn factor(&self) -> &Factor {
        &self.factor
    }

    fn column(&mut self, dof: usize) -> Result<Arc<Vec<f64>>> {
        if let Some((col, used)) = self.columns.get_mut(&dof) {
            *used = self.step;
            return Ok(Arc::clone(col));
        }
        let mut col = vec![0.0; self.n_dof()];
        col[dof] = 1.0;
        let t0 = std::time::Instant::now();
        self.factor.solve_in_place(&mut col)?;
        self.solve_seconds += t0.elapsed().as_secs_f64();
        self.n_solves += 1;
        Ok(self.insert_column(dof, col))
    }

    fn insert_column(&mut self, dof: usize, col: Vec<f64>) -> Arc<Vec<f64>> {
        if self.columns.len() >= self.capacity {
            // Drop the least recently used column (wheels move on; they do not come back).
            if let Some((&old, _)) = self.columns.iter().min_by_key(|(_, (_, used))| *used) {
                self.columns.remove(&old);
            }
        }
        let col = Arc::new(col);
        self.columns.insert(dof, (Arc::clone(&col), self.step));
        col
    }

    fn record_now(&mut self) {
        for &d in &self.record {
            self.history.push(self.u[d]);
        }
        if let Some(s) = &mut self.snapshots {
            s.keep(self.step, &self.u);
        }
    }
}

impl Road for LinearRoad {
    fn is_rigid(&self) -> bool {
        false
    }

    /// The road starts at rest with zero acceleration, undeformed or in the static state given by
    /// [`LinearRoad::set_initial_displacement`] (consistent when the initial contact forces are the loads
    /// that produced it, or zero on an undeformed road).
    fn start(&mut self, _places: &[ContactPlace], _static: &[f64], nm: &Newmark) -> Result<()> {
        if (nm.dt - self.dt).abs() > 1e-15 * self.dt || nm.constants() != self.consts {
            return Err(HbrError::invalid(
                "dt",
                "the road was factorised for another Newmark dt, beta or gamma",
            ));
        }
        at_rest(
            self.initial.as_deref(),
            &mut self.u,
            &mut self.v,
            &mut self.a,
        );
        self.history.clear();
        if let Some(s) = &mut self.snapshots {
            s.clear();
        }
        self.step = 0;
        self.record_now();
        Ok(())
    }

    fn deflection(&self, places: &[ContactPlace], out: &mut [f64]) -> Result<()> {
        for (o, p) in out.iter_mut().zip(places) {
            let w = p.surface_weights(&self.surface, 0, 0.0)?;
            *o = -w.iter().map(|&(dof, wt)| wt * self.u[dof]).sum::<f64>();
        }
        Ok(())
    }

    fn predict(&mut self, at: Step, places: &[ContactPlace], out: &mut RoadResponse) -> Result<()> {
        let (step, t) = (at.index, at.time);
        self.step = step;
        let a = self.consts;
        let n = self.n_dof();
        self.weights.clear();
        for p in places {
            self.weights
                .push(p.surface_weights(&self.surface, step, t)?);
        }
        // Keep every column this step needs, and those of the cells just crossed, in the cache.
        let need: usize = self.weights.iter().map(Vec::len).sum();
        self.capacity = self.capacity.max(2 * need);
        let mut missing: Vec<usize> = Vec::new();
        for &(dof, _) in self.weights.iter().flatten() {
            match self.columns.get_mut(&dof) {
                Some((_, used)) => *used = step,
                None if !missing.contains(&dof) => missing.push(dof),
                None => {}
            }
        }
        // Free response: the history terms of Newmark, solved once — together with the K̂⁻¹ columns of
        // surface nodes a footprint has just reached (one pass over the factor for all of them).
        let [xm, xc] = &mut self.scratch;
        history_vectors(&a, &self.u, &self.v, &self.a, xm, xc);
        self.history_mc.apply(xm, xc, &mut self.u_free);
        let t0 = std::time::Instant::now();
        if missing.is_empty() {
            self.factor.solve_in_place(&mut self.u_free)?;
            self.single_solves += 1;
            self.single_solve_seconds += t0.elapsed().as_secs_f64();
        } else {
            let k = missing.len();
            let mut rhs = vec![0.0; n * (1 + k)];
            rhs[..n].copy_from_slice(&self.u_free);
            for (j, &dof) in missing.iter().enumerate() {
                rhs[n * (1 + j) + dof] = 1.0;
            }
            self.factor
                .solve_many(faer::MatMut::from_column_major_slice_mut(
                    &mut rhs,
                    n,
                    1 + k,
                ))?;
            self.u_free.copy_from_slice(&rhs[..n]);
            for (j, &dof) in missing.iter().enumerate() {
                self.insert_column(dof, rhs[n * (1 + j)..n * (2 + j)].to_vec());
            }
        }
        self.solve_seconds += t0.elapsed().as_secs_f64();
        self.n_solves += 1 + missing.len();

        let nc = places.len();
        for (ci, w) in self.weights.iter().enumerate() {
            let (mut d0, mut v0) = (0.0, 0.0);
            for &(dof, wt) in w {
                d0 -= wt * self.u_free[dof];
                v0 -= wt * velocity(&a, self.u_free[dof], self.u[dof], self.v[dof], self.a[dof]);
            }
            out.d0[ci] = d0;
            out.v0[ci] = v0;
        }
        out.g.fill(0.0);
        for cj in 0..nc {
            for k in 0..self.weights[cj].len() {
                let (dof_j, wj) = self.weights[cj][k];
                let col = self.column(dof_j)?;
                for ci in 0..nc {
                    let s: f64 = self.weights[ci]
                        .iter()
                        .map(|&(dof_i, wi)| wi * col[dof_i])
                        .sum();
                    out.g[ci * nc + cj] += wj * s;
                }
            }
        }
        for (h, g) in out.h.iter_mut().zip(&out.g) {
            *h = a[1] * g;
        }
        Ok(())
    }

    fn commit(&mut self, _places: &[ContactPlace], forces: &[f64]) -> Result<()> {
        let a = self.consts;
        // u₁ = u_free − Σ_d s_d·K̂⁻¹e_d with s_d = Σ_c P_c·w_cd over the loaded surface DOFs d, built in
        // place of u_free; then the Newmark update of v and a. One blocked pass reads each column once.
        let mut coef: Vec<(usize, f64)> = Vec::new();
        for (w, &p) in self.weights.iter().zip(forces) {
            for &(dof, wt) in w {
                match coef.iter_mut().find(|e| e.0 == dof) {
                    Some(e) => e.1 += wt * p,
                    None => coef.push((dof, wt * p)),
                }
            }
        }
        let cols = coef
            .iter()
            .map(|&(dof, s)| Ok((self.column(dof)?, s)))
            .collect::<Result<Vec<_>>>()?;
        let mut u_new = std::mem::take(&mut self.u_free);
        {
            use rayon::prelude::*;
            const BLOCK: usize = 4096;
            let u = &self.u;
            u_new
                .par_chunks_mut(BLOCK)
                .zip(self.v.par_chunks_mut(BLOCK))
                .zip(self.a.par_chunks_mut(BLOCK))
                .enumerate()
                .for_each(|(b, ((un, vb), ab))| {
                    let (off, len) = (b * BLOCK, un.len());
                    for (col, s) in &cols {
                        for (x, c) in un.iter_mut().zip(&col[off..off + len]) {
                            *x -= s * c;
                        }
                    }
                    for k in 0..len {
                        (vb[k], ab[k]) = advance(&a, un[k], u[off + k], vb[k], ab[k]);
                    }
                });
        }
        // Keep the old displacement's buffer for the next free response (no allocation per step).
        self.u_free = std::mem::replace(&mut self.u, u_new);
        check_finite_state(&self.u, "road DOF", self.step, self.dt)?;
        self.record_now();
        Ok(())
    }
}

#[cfg(test)]
mod tests;
