//! The flexible road's displacement field kept every k-th step during a pass (for output such as a
//! VTU series), sized and checked against the memory available before the pass starts.

use crate::error::{HbrError, Result};
use crate::memory::check_available;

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
        let width = dofs.as_ref().map_or(n_dof, Vec::len);
        let snapshots = Snapshots {
            every,
            dofs,
            width,
            data: Vec::new(),
        };
        snapshots.check_for(n_dof)?;
        let count = n_steps / every + 1;
        check_available(
            &format!("the road snapshots ({count} samples of {width} DOFs, every {every} steps)"),
            count.saturating_mul(width).saturating_mul(8),
            "record every k-th step with a larger k, the surface only, or a coarser mesh",
        )?;
        Ok(Snapshots {
            data: Vec::with_capacity(count * width),
            ..snapshots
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

    /// An error unless these snapshots fit a road of `n_dof` DOFs.
    pub(crate) fn check_for(&self, n_dof: usize) -> Result<()> {
        if self.dofs.is_none() && self.width != n_dof {
            return Err(HbrError::shape(
                "snapshots",
                format!("{n_dof} DOFs"),
                self.width.to_string(),
            ));
        }
        if let Some(&d) = self.dofs.iter().flatten().find(|&&d| d >= n_dof) {
            return Err(HbrError::invalid(
                "snapshot_dofs",
                format!("DOF {d} is not below n_dof = {n_dof}"),
            ));
        }
        Ok(())
    }

    /// Forget the snapshots kept (a new pass starts).
    pub(crate) fn clear(&mut self) {
        self.data.clear();
    }

    /// Keep the displacement `u` (m) of step `step` if it is a snapshot step.
    pub(crate) fn keep(&mut self, step: usize, u: &[f64]) {
        if step % self.every != 0 {
            return;
        }
        match &self.dofs {
            Some(dofs) => self.data.extend(dofs.iter().map(|&d| u[d])),
            None => self.data.extend_from_slice(u),
        }
    }
}
