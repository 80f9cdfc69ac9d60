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
use crate::error::{HbrError, Result};
use crate::memory::Budget;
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

/// The road's displacement at `dofs` (all DOFs when None) every `every`-th sample (0, every, 2·every, …
/// up to the last step): the field over time for output (e.g. a VTU series), sized — and refused when
/// it would not fit in memory — before the pass starts.
pub struct Snapshots {
    every: usize,
    dofs: Option<Vec<usize>>,
    width: usize,
    data: Vec<f64>,
}

impl Snapshots {
    /// Snapshots of a road with `n_dof` DOFs over a pass of `n_steps` steps.
    pub fn new(
        every: usize,
        dofs: Option<Vec<usize>>,
        n_dof: usize,
        n_steps: usize,
    ) -> Result<Self> {
        if every == 0 {
            return Err(HbrError::invalid(
                "snapshot_every",
                "must be at least 1 (every k-th step), got 0",
            ));
        }
        if let Some(&d) = dofs.iter().flatten().find(|&&d| d >= n_dof) {
            return Err(HbrError::invalid(
                "snapshot_dofs",
                format!("DOF {d} is not below n_dof = {n_dof}"),
            ));
        }
        let width = dofs.as_ref().map_or(n_dof, Vec::len);
        let count = n_steps / every + 1;
        Budget::available().check(
            &format!("the road snapshots ({count} samples of {width} DOFs, every {every} steps)"),
            count.saturating_mul(width).saturating_mul(8),
            "record every k-th step with a larger k, the surface only, or a coarser mesh",
        )?;
        Ok(Snapshots {
            every,
            dofs,
            width,
            data: Vec::with_capacity(count * width),
        })
    }

    /// Steps between two snapshots.
    pub fn every(&self) -> usize {
        self.every
    }

    /// Values per snapshot (the DOFs kept).
    pub fn width(&self) -> usize {
        self.width
    }

    /// The snapshots, row-major (snapshot, DOF kept), m.
    pub fn data(&self) -> &[f64] {
        &self.data
    }

    fn keep(&mut self, step: usize, u: &[f64]) {
        if step % self.every != 0 {
            return;
        }
        match &self.dofs {
            Some(dofs) => self.data.extend(dofs.iter().map(|&d| u[d])),
            None => self.data.extend_from_slice(u),
        }
    }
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
        if snapshots.dofs.is_none() && snapshots.width != self.n_dof() {
            return Err(HbrError::shape(
                "snapshots",
                format!("{} DOFs", self.n_dof()),
                snapshots.width.to_string(),
            ));
        }
        if let Some(&d) = snapshots
            .dofs
            .iter()
            .flatten()
            .find(|&&d| d >= self.n_dof())
        {
            return Err(HbrError::invalid(
                "snapshot_dofs",
                format!("DOF {d} is not below n_dof = {}", self.n_dof()),
            ));
        }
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
            s.data.clear();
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
mod tests {
    use super::*;
    use crate::dynamics::pass::{simulate_pass, PassOptions};
    use crate::dynamics::profile::RoughnessProfile;
    use crate::dynamics::road::Footprint;
    use crate::dynamics::road::RigidRoad;
    use crate::dynamics::vehicle::{Contact, VehicleModel, VehicleRun};
    use faer::sparse::Triplet;

    fn diag(n: usize, v: &[f64]) -> SparseColMat<usize, f64> {
        let t: Vec<_> = (0..n).map(|i| Triplet::new(i, i, v[i])).collect();
        SparseColMat::try_new_from_triplets(n, n, &t).unwrap()
    }

    fn quarter_car(k_tyre: f64, c_tyre: f64, dofs: usize) -> VehicleModel {
        let (ms, mu, ks, cs) = (400.0, 40.0, 2.0e4, 1.5e3);
        let n = dofs;
        let mut m = vec![0.0; n * n];
        let mut k = vec![0.0; n * n];
        let mut c = vec![0.0; n * n];
        m[0] = ms;
        m[n + 1] = mu;
        for (mat, v) in [(&mut k, ks), (&mut c, cs)] {
            mat[0] += v;
            mat[1] -= v;
            mat[n] -= v;
            mat[n + 1] += v;
        }
        VehicleModel {
            n,
            m,
            c,
            k,
            contacts: vec![Contact {
                dof: 1,
                k: k_tyre,
                c: c_tyre,
                x: 0.0,
                y: 0.0,
                track: 0,
                static_force: 0.0,
                footprint: Footprint::POINT,
            }],
        }
    }

    /// Snapshots every k-th step are the recorded history at those steps (all DOFs, or the DOFs
    /// asked for), and bad requests are refused before the pass.
    #[test]
    fn snapshots_are_the_history_every_kth_step() {
        let nm = Newmark::average_acceleration(1e-3).unwrap();
        let surface =
            Surface::from_node_grid(vec![-1.0, 0.0, 50.0, 200.0], vec![-2.0, 2.0], &[Some(0); 8])
                .unwrap();
        let new_road = || {
            LinearRoad::new(
                diag(2, &[300.0, 100.0]),
                diag(2, &[2.0e3, 50.0]),
                diag(2, &[5.0e5, 1.0e5]),
                surface.clone(),
                &nm,
                &Ordering::Natural,
                SparseCholesky::sequential(),
                vec![0, 1],
            )
            .unwrap()
        };
        let prof = RoughnessProfile::new(
            -5.0,
            0.05,
            vec![(0..2000)
                .map(|i| 0.003 * ((i as f64) * 0.065).sin())
                .collect()],
        )
        .unwrap();
        let run = VehicleRun {
            model: quarter_car(2.0e5, 300.0, 2),
            x0: 0.5,
            y0: 0.0,
            speed: 10.0,
            q0: vec![0.01, 0.0],
            v0: vec![0.0, 0.0],
        };
        let n_steps = 100;
        let opts = PassOptions {
            n_steps,
            ..Default::default()
        };
        for (every, dofs) in [(7, None), (1, Some(vec![1])), (100, Some(vec![1, 0]))] {
            let mut road = new_road();
            road.set_initial_displacement(vec![0.0, 1e-3]).unwrap();
            let snaps = Snapshots::new(every, dofs.clone(), 2, n_steps).unwrap();
            road.keep_snapshots(snaps).unwrap();
            simulate_pass(std::slice::from_ref(&run), &mut road, &prof, &nm, &opts).unwrap();
            let kept = dofs.unwrap_or(vec![0, 1]);
            let s = road.snapshots().unwrap();
            assert_eq!(s.width(), kept.len());
            assert_eq!(s.data().len(), (n_steps / every + 1) * kept.len());
            let hist = road.history();
            for (row, step) in (0..=n_steps).step_by(every).enumerate() {
                for (j, &d) in kept.iter().enumerate() {
                    assert_eq!(s.data()[row * kept.len() + j], hist[step * 2 + d]);
                }
            }
            // DOF 1 carries no load: it oscillates from its initial offset (the snapshots are not
            // all zeros).
            assert!(hist.iter().skip(1).step_by(2).any(|&v| v != 1e-3));
        }
        assert!(Snapshots::new(0, None, 2, 10).is_err());
        assert!(Snapshots::new(1, Some(vec![2]), 2, 10).is_err());
        let HbrError::Memory(msg) = Snapshots::new(1, None, usize::MAX / 16, 10).err().unwrap()
        else {
            panic!("not a memory error")
        };
        assert!(msg.contains("the road snapshots"), "{msg}");
        let mut road = new_road();
        assert!(road
            .keep_snapshots(Snapshots::new(1, None, 3, 10).unwrap())
            .is_err());
    }

    /// A quarter car on a one-DOF road (every surface node is the same DOF: a mass on a spring and
    /// damper) equals, step for step, a three-DOF vehicle on a rigid road whose third mass is the road.
    #[test]
    fn coupled_step_equals_the_extended_monolithic_system() {
        let (mr, kr, cr, kt, ct) = (300.0, 5.0e5, 2.0e3, 2.0e5, 300.0);
        let nm = Newmark::average_acceleration(1e-3).unwrap();
        let surface =
            Surface::from_node_grid(vec![-1.0, 0.0, 50.0, 200.0], vec![-2.0, 2.0], &[Some(0); 8])
                .unwrap();
        let mut road = LinearRoad::new(
            diag(1, &[mr]),
            diag(1, &[cr]),
            diag(1, &[kr]),
            surface,
            &nm,
            &Ordering::Natural,
            SparseCholesky::sequential(),
            vec![0],
        )
        .unwrap();
        let prof = RoughnessProfile::new(
            -5.0,
            0.05,
            vec![(0..5000)
                .map(|i| {
                    0.003 * ((i as f64) * 0.05 * 1.3).sin()
                        + 0.002 * ((i as f64) * 0.05 * 4.1).cos()
                })
                .collect()],
        )
        .unwrap();
        // The road starts at rest: start with zero tyre force (z_u = r, ż_u = ṙ) so both systems start
        // from the same consistent accelerations.
        let (r0, slope0) = prof.sample(0, 0.5).unwrap();
        let q0 = vec![0.01, r0];
        let v0 = vec![0.0, slope0 * 10.0];
        let run = VehicleRun {
            model: quarter_car(kt, ct, 2),
            x0: 0.5,
            y0: 0.0,
            speed: 10.0,
            q0: q0.clone(),
            v0: v0.clone(),
        };
        let opts = PassOptions {
            n_steps: 3000,
            ..Default::default()
        };
        let flex = simulate_pass(std::slice::from_ref(&run), &mut road, &prof, &nm, &opts).unwrap();

        // The extended system [ms, mu, mr] with the road spring to ground on mr, written in the
        // coordinates (z_s, y = z_u − z_r, z_r) so that the tyre is a contact on one DOF (y) with input r.
        let (ms, mu, ks, cs) = (400.0, 40.0, 2.0e4, 1.5e3);
        // T maps (z_s, y, z_r) to (z_s, z_u, z_r).
        let t = [[1.0, 0.0, 0.0], [0.0, 1.0, 1.0], [0.0, 0.0, 1.0]];
        let m_phys = [[ms, 0.0, 0.0], [0.0, mu, 0.0], [0.0, 0.0, mr]];
        let k_phys = [[ks, -ks, 0.0], [-ks, ks, 0.0], [0.0, 0.0, kr]];
        let c_phys = [[cs, -cs, 0.0], [-cs, cs, 0.0], [0.0, 0.0, cr]];
        let tr = |a: &[[f64; 3]; 3]| -> Vec<f64> {
            let mut out = vec![0.0; 9];
            for i in 0..3 {
                for j in 0..3 {
                    out[i * 3 + j] = (0..3)
                        .map(|p| (0..3).map(|q| t[p][i] * a[p][q] * t[q][j]).sum::<f64>())
                        .sum();
                }
            }
            out
        };
        let ext = VehicleModel {
            n: 3,
            m: tr(&m_phys),
            c: tr(&c_phys),
            k: tr(&k_phys),
            contacts: vec![Contact {
                dof: 1,
                k: kt,
                c: ct,
                x: 0.0,
                y: 0.0,
                track: 0,
                static_force: 0.0,
                footprint: Footprint::POINT,
            }],
        };
        // Same initial physical state: road at rest, so y = z_u.
        let run_ext = VehicleRun {
            model: ext,
            x0: 0.5,
            y0: 0.0,
            speed: 10.0,
            q0: vec![q0[0], q0[1], 0.0],
            v0: vec![v0[0], v0[1], 0.0],
        };
        let rigid = simulate_pass(&[run_ext], &mut RigidRoad, &prof, &nm, &opts).unwrap();
        let (f, r) = (&flex.vehicles[0], &rigid.vehicles[0]);
        let hist = road.history();
        let mut err: f64 = 0.0;
        let mut scale: f64 = 0.0;
        for s in 0..flex.n_samples {
            let zr = r.q()[s * 3 + 2];
            let zu = r.q()[s * 3 + 1] + zr;
            err = err
                .max((f.q()[s * 2] - r.q()[s * 3]).abs())
                .max((f.q()[s * 2 + 1] - zu).abs())
                .max((hist[s] - zr).abs());
            // The road's deflection under the wheel is −z_r; forces agree too.
            err = err.max((f.road_deflection()[s] + zr).abs());
            scale = scale.max(zu.abs());
            assert!(
                (f.contact_force()[s] - r.contact_force()[s]).abs() < 1e-6 * kt * scale.max(1e-6)
            );
        }
        assert!(scale > 1e-3);
        assert!(
            err < 1e-12 * scale.max(1.0),
            "max difference {err} (scale {scale})"
        );
        // One free-response solve per step plus the single column: the cache works.
        assert_eq!(road.n_solves, 3000 + 1);

        // The paper's iteration converges to the exact step as eps -> 0.
        let mut last = f64::INFINITY;
        for eps in [1e-2, 1e-4, 1e-8] {
            let mut road_it = LinearRoad::new(
                diag(1, &[mr]),
                diag(1, &[cr]),
                diag(1, &[kr]),
                Surface::from_node_grid(
                    vec![-1.0, 0.0, 50.0, 200.0],
                    vec![-2.0, 2.0],
                    &[Some(0); 8],
                )
                .unwrap(),
                &nm,
                &Ordering::Natural,
                SparseCholesky::sequential(),
                vec![0],
            )
            .unwrap();
            let it_opts = PassOptions {
                coupling: crate::dynamics::pass::Coupling::Iterative { eps, max_iter: 100 },
                ..opts.clone()
            };
            let it = simulate_pass(
                std::slice::from_ref(&run),
                &mut road_it,
                &prof,
                &nm,
                &it_opts,
            )
            .unwrap();
            let e = it.vehicles[0]
                .q()
                .iter()
                .zip(f.q())
                .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
            assert!(
                e < last || e < 1e-14,
                "eps {eps}: error {e} did not fall below {last}"
            );
            assert!(it.iterations[1..].iter().all(|&n| (1..=100).contains(&n)));
            last = e;
        }
        assert!(
            last < 1e-9 * scale,
            "iteration at eps 1e-8 is {last} from the exact step"
        );
    }
}
