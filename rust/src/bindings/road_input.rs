//! The flexible road's dict of `simulate_pass` (`road="linear"`, and the reduced road's surface) read
//! into the core's [`LinearRoad`]: the built FE model or CSC matrices, the surface, ordering hints,
//! recorded DOFs, the static start.

use faer::sparse::SparseColMat;
use numpy::{PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::csc::{csc_matrix, IndexArray};
use super::fe::PyFeModel;
use super::sparse::settings;
use super::vehicle_input::{item, vec1};
use crate::dynamics::{LinearRoad, Newmark, Snapshots, Surface};
use crate::sparse::Ordering;

fn csc(d: &Bound<'_, PyDict>, key: &str, n: usize) -> PyResult<SparseColMat<usize, f64>> {
    let (indptr, indices, data): (IndexArray, IndexArray, PyReadonlyArray1<f64>) =
        item(d, key, "road_data")?.extract()?;
    csc_matrix(&format!("road_data.{key}"), n, &indptr, &indices, &data).map_err(super::to_py)
}

/// The road surface from its grid lines and its cells ((nx−1)(ny−1), 4 | 8) of face-node DOFs (−1 =
/// fixed), row-major over the cells (y, then x).
pub(crate) fn surface_of(
    xs: Vec<f64>,
    ys: Vec<f64>,
    cells: PyReadonlyArray2<'_, i64>,
) -> PyResult<Surface> {
    let c = cells.as_array();
    let n_cells = xs.len().saturating_sub(1) * ys.len().saturating_sub(1);
    if c.nrows() != n_cells || !(c.ncols() == 4 || c.ncols() == 8) {
        return Err(PyValueError::new_err(format!(
            "surface_cells must be ((len(surface_x) - 1) * (len(surface_y) - 1), 4 or 8) = ({n_cells}, 4|8), got {:?}",
            c.shape()
        )));
    }
    Ok(Surface {
        xs,
        ys,
        npc: c.ncols(),
        cells: c.iter().map(|&v| usize::try_from(v).ok()).collect(),
    })
}

/// A flexible road from its dict: "n", "K", "M", "C" as (indptr, indices, data) CSC tuples (full
/// symmetric), "surface_x", "surface_y", "surface_cells" (see [`surface_of`]), optional
/// "node_xyz" (N, 3) and "dof_node" (n,) for the nested-dissection ordering, "record" (DOFs kept over
/// time), "u0" (initial static displacement), "parallel" (bool), "snapshot_every" (keep the displacement
/// every k-th step) with optional "snapshot_dofs" (the DOFs kept; default all).
pub(crate) fn linear_road_input(d: &Bound<'_, PyDict>) -> PyResult<RoadInput> {
    let (m, c, k, surface, nodes) = match d.get_item("model")? {
        // The FE road: the built model itself, with its M, C, K values (assembled once, kept by
        // `hbr.pavement.RoadModel`), its surface and its nodes — nothing re-serialised.
        Some(model) => {
            let model = model.cast::<PyFeModel>()?.get();
            let fe = &model.inner;
            let values = |key: &str| -> PyResult<SparseColMat<usize, f64>> {
                let v: PyReadonlyArray1<f64> = item(d, key, "road_data")?.extract()?;
                fe.matrix_with_values(v.as_array().to_vec())
                    .map_err(super::to_py)
            };
            let nodes = (fe.node_xyz().to_vec(), fe.free_dof_node());
            (
                values("M")?,
                values("C")?,
                values("K")?,
                fe.surface(),
                Some(nodes),
            )
        }
        // Any other linear road: CSC matrices, its surface grid and optionally its nodes.
        None => {
            let n: usize = item(d, "n", "road_data")?.extract()?;
            let surface = surface_of(
                vec1(d, "surface_x", "road_data")?,
                vec1(d, "surface_y", "road_data")?,
                item(d, "surface_cells", "road_data")?.extract()?,
            )?;
            let nodes = match (d.get_item("node_xyz")?, d.get_item("dof_node")?) {
                (Some(xyz), Some(dn)) => {
                    let xyz: PyReadonlyArray2<f64> = xyz.extract()?;
                    let dn: Vec<usize> = dn.extract()?;
                    let xyz: Vec<[f64; 3]> = xyz
                        .as_array()
                        .rows()
                        .into_iter()
                        .map(|r| [r[0], r[1], r[2]])
                        .collect();
                    Some((xyz, dn))
                }
                _ => None,
            };
            (
                csc(d, "M", n)?,
                csc(d, "C", n)?,
                csc(d, "K", n)?,
                surface,
                nodes,
            )
        }
    };
    let record: Vec<usize> = match d.get_item("record")? {
        Some(r) => r.extract()?,
        None => Vec::new(),
    };
    let parallel: bool = match d.get_item("parallel")? {
        Some(p) => p.extract()?,
        None => true,
    };
    let u0 = match d.get_item("u0")? {
        Some(u0) => Some(u0.extract::<PyReadonlyArray1<f64>>()?.as_array().to_vec()),
        None => None,
    };
    let snapshot_every: Option<usize> = match d.get_item("snapshot_every")? {
        Some(k) => Some(k.extract()?),
        None => None,
    };
    let snapshot_dofs: Option<Vec<usize>> = match d.get_item("snapshot_dofs")? {
        Some(r) => Some(r.extract()?),
        None => None,
    };
    Ok(RoadInput {
        m,
        c,
        k,
        surface,
        nodes,
        record,
        parallel,
        u0,
        snapshot_every,
        snapshot_dofs,
    })
}

/// A flexible road as read from its dict (with the GIL); [`RoadInput::build`] orders and factorises it
/// (without the GIL, on the pass's worker thread).
pub(crate) struct RoadInput {
    pub(crate) m: SparseColMat<usize, f64>,
    pub(crate) c: SparseColMat<usize, f64>,
    pub(crate) k: SparseColMat<usize, f64>,
    pub(crate) surface: Surface,
    pub(crate) nodes: Option<(Vec<[f64; 3]>, Vec<usize>)>,
    record: Vec<usize>,
    pub(crate) parallel: bool,
    u0: Option<Vec<f64>>,
    snapshot_every: Option<usize>,
    snapshot_dofs: Option<Vec<usize>>,
}

impl RoadInput {
    /// The snapshots asked for ("snapshot_every", "snapshot_dofs"), checked and sized for a pass of
    /// `n_steps` steps — before anything is factorised.
    pub(crate) fn snapshots(&mut self, n_steps: usize) -> crate::error::Result<Option<Snapshots>> {
        match self.snapshot_every {
            Some(every) => Ok(Some(Snapshots::new(
                every,
                self.snapshot_dofs.take(),
                self.k.nrows(),
                n_steps,
            )?)),
            None if self.snapshot_dofs.is_some() => Err(crate::error::HbrError::invalid(
                "snapshot_dofs",
                "needs snapshot_every (every k-th step)",
            )),
            None => Ok(None),
        }
    }

    pub(crate) fn build(self, nm: &Newmark) -> crate::error::Result<LinearRoad> {
        let ordering = match &self.nodes {
            Some((xyz, dn)) => Ordering::nested_dissection(xyz, dn)?,
            None => Ordering::Amd,
        };
        let solver = settings(self.parallel, None);
        let mut road = LinearRoad::new(
            self.m,
            self.c,
            self.k,
            self.surface,
            nm,
            &ordering,
            solver,
            self.record,
        )?;
        if let Some(u0) = self.u0 {
            road.set_initial_displacement(u0)?;
        }
        Ok(road)
    }
}
