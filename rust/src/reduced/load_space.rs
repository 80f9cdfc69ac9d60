//! The load space of the wheel paths (step 1 of the basis build, [`crate::reduced::basis`]): for each
//! path the footprint's surface weights sampled wherever they change form along the road (each grid
//! line ± half the footprint length, and three points between), and an orthonormal basis of their span
//! — every load a tyre on that path can apply, exactly, since between break points the weights are
//! polynomials of degree ≤ 3.

use std::collections::HashMap;

use faer::Mat;

use crate::dynamics::road::Footprint;
use crate::error::{HbrError, Result};
use crate::fe::surface::{footprint_weights, Surface, Weights};
use crate::reduced::basis::WheelPath;
use crate::reduced::dense::eigen;

/// Break points of the footprint's weights along x and three points between each pair.
fn sample_positions(xs: &[f64], fp: &Footprint) -> Vec<f64> {
    let half = fp.length / 2.0;
    let mut br: Vec<f64> = Vec::with_capacity(xs.len() * 3);
    for &x in xs {
        br.push(x - half);
        br.push(x + half);
        br.push(x);
    }
    br.sort_by(|a, b| a.partial_cmp(b).unwrap());
    br.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
    let (lo, hi) = (xs[0] - half, xs[xs.len() - 1] + half);
    let br: Vec<f64> = br.into_iter().filter(|&x| x >= lo && x <= hi).collect();
    let mut out = Vec::with_capacity(br.len() * 4);
    for w in br.windows(2) {
        out.push(w[0]);
        for k in 1..=3 {
            out.push(w[0] + (w[1] - w[0]) * k as f64 / 4.0);
        }
    }
    out.push(*br.last().unwrap());
    out
}

/// One path's sampled footprint weights (on basis rows) and an orthonormal basis of their span (as
/// dense vectors over `band` rows).
pub(super) struct PathLoads {
    pub(super) samples: Vec<Weights>,
    pub(super) band: Vec<usize>,
    /// Column-major band.len() × rank.
    pub(super) vectors: Vec<f64>,
    pub(super) rank: usize,
}

pub(super) fn path_loads(surface: &Surface, path: &WheelPath) -> Result<PathLoads> {
    let mut samples = Vec::new();
    for x in sample_positions(&surface.xs, &path.footprint) {
        let w = footprint_weights(surface, x, path.y, &path.footprint)
            .map_err(|m| HbrError::invalid("wheel path", format!("y = {} m: {m}", path.y)))?;
        if !w.is_empty() {
            samples.push(w);
        }
    }
    let mut band: Vec<usize> = samples.iter().flatten().map(|e| e.0).collect();
    band.sort_unstable();
    band.dedup();
    let nbnd = band.len();
    if nbnd == 0 {
        return Err(HbrError::invalid(
            "wheel path",
            format!("y = {} m loads no free surface DOF", path.y),
        ));
    }
    let pos: HashMap<usize, usize> = band.iter().enumerate().map(|(i, &d)| (d, i)).collect();
    // Gram matrix A·Aᵀ of the samples (band × band); its eigenvectors with non-negligible eigenvalues
    // span the samples.
    let mut gram = Mat::<f64>::zeros(nbnd, nbnd);
    for w in &samples {
        for &(di, wi) in w {
            for &(dj, wj) in w {
                gram[(pos[&di], pos[&dj])] += wi * wj;
            }
        }
    }
    let (s, u) = eigen(gram.as_ref(), "the load space's Gram matrix")?;
    let top = (0..nbnd).map(|i| s[i]).fold(0.0f64, f64::max);
    let keep: Vec<usize> = (0..nbnd).filter(|&i| s[i] > 1e-10 * top).collect();
    let mut vectors = Vec::with_capacity(nbnd * keep.len());
    for &k in &keep {
        vectors.extend((0..nbnd).map(|i| u[(i, k)]));
    }
    Ok(PathLoads {
        samples,
        band,
        rank: keep.len(),
        vectors,
    })
}

/// The surface renumbered by basis row, and the full DOF of each row.
pub(super) fn surface_rows(surface: &Surface) -> (Surface, Vec<usize>) {
    let mut dofs: Vec<usize> = surface.cells.iter().flatten().copied().collect();
    dofs.sort_unstable();
    dofs.dedup();
    let row: HashMap<usize, usize> = dofs.iter().enumerate().map(|(i, &d)| (d, i)).collect();
    let local = Surface {
        xs: surface.xs.clone(),
        ys: surface.ys.clone(),
        npc: surface.npc,
        cells: surface.cells.iter().map(|c| c.map(|d| row[&d])).collect(),
    };
    (local, dofs)
}
