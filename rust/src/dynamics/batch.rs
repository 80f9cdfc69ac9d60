//! Many rigid-road runs of one vehicle in one call (a Monte Carlo campaign's inner loop).
//!
//! Each run is a single-vehicle pass on a rigid road with its own roughness profile, start, speed,
//! initial state and number of steps. Without loss of contact a run's step is one product
//! q₁ = [A | B | S₀ | S]·[q; q̇; f₀; f₁] with the same matrix for every run ([`rigid`](super::rigid)),
//! so runs
//! go in lockstep blocks of [`LANES`]: one step of a block is a small matrix–matrix product with the
//! runs along the contiguous (SIMD) axis. Every lane sums in the order and with the roundings of the
//! single-run product, and the rest of the step (road input, Newmark update, divergence check, records)
//! is the single run's, so each run equals its own [`simulate_pass`] bit for bit, whatever block,
//! lane or thread it ran in. With loss of contact a step needs the contact solve of the general loop:
//! those runs go one by one through [`simulate_pass`].

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use crate::buffer::Buffer;
use crate::dynamics::newmark::Newmark;
use crate::dynamics::output::VehicleOutput;
use crate::dynamics::pass::{simulate_pass, PassOptions};
use crate::dynamics::profile::RoughnessProfile;
use crate::dynamics::road::RigidRoad;
use crate::dynamics::vehicle::{VehicleModel, VehicleRun, VehicleStepper};
use crate::error::{HbrError, Result};
use crate::memory::check_available;

mod block;

pub use block::LANES;
use block::{step_block, Lane};

/// One run of a batch: where the vehicle's reference point is at t = 0 (m), its lateral offset (m),
/// speed (m/s, non-zero), initial displacements and velocities (n values each), the roughness it
/// drives on and its number of time steps.
#[derive(Debug, Clone)]
pub struct BatchRun<'a> {
    pub x0: f64,
    pub y0: f64,
    pub speed: f64,
    pub q0: Vec<f64>,
    pub v0: Vec<f64>,
    pub profile: &'a RoughnessProfile,
    pub n_steps: usize,
}

impl BatchRun<'_> {
    /// This run as the single pass's vehicle: the batch's answer for it is that pass's, bit for bit.
    pub fn vehicle(&self, model: &VehicleModel) -> VehicleRun {
        VehicleRun {
            model: model.clone(),
            x0: self.x0,
            y0: self.y0,
            speed: self.speed,
            q0: self.q0.clone(),
            v0: self.v0.clone(),
        }
    }
}

/// Options of a batch.
#[derive(Debug, Clone, Default)]
pub struct BatchOptions {
    /// Displacement magnitude (m or rad) beyond which a run is declared divergent (≤ 0: 1e3).
    pub divergence_limit: f64,
    /// Allow loss of contact (the runs then go one by one through the general loop).
    pub contact_loss: bool,
    /// Threads over blocks of runs (≥ 1); the results do not depend on it.
    pub threads: usize,
    /// Set to true from another thread to stop the batch with an error.
    pub cancel: Option<Arc<AtomicBool>>,
    /// What each run keeps (loss of contact always keeps everything).
    pub record: Record,
}

/// What a run of a batch keeps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Record {
    /// Every history of [`VehicleOutput`] (what [`simulate_pass`] returns).
    #[default]
    All,
    /// The accelerations only (what the comfort metrics need): a fifth of the memory written.
    Accelerations,
}

/// The histories of one run of a batch.
#[derive(Debug)]
pub enum BatchOutput {
    All(VehicleOutput),
    /// Accelerations (m/s², rad/s²), row-major (sample, DOF): n_samples × n_dof values of `slab` (one
    /// buffer for the runs of a lockstep block) from `start`.
    Accelerations {
        n_dof: usize,
        n_samples: usize,
        slab: Arc<Buffer>,
        start: usize,
    },
}

impl BatchOutput {
    /// Accelerations (m/s², rad/s²), row-major (sample, DOF).
    pub fn a(&self) -> &[f64] {
        match self {
            BatchOutput::All(v) => v.a(),
            BatchOutput::Accelerations {
                n_dof,
                n_samples,
                slab,
                start,
            } => &slab.as_slice()[*start..start + n_dof * n_samples],
        }
    }
}

/// Simulate every run of `runs` with vehicle `model` on a rigid road. The outer error is the call's
/// (bad model, options or sizes; cancelled); each run's own fault (off its profile, diverged, bad
/// start) is its entry, as [`simulate_pass`] would report it for that run alone.
pub fn simulate_batch(
    model: &VehicleModel,
    runs: &[BatchRun],
    nm: &Newmark,
    opts: &BatchOptions,
) -> Result<Vec<Result<BatchOutput>>> {
    model.validate("model")?;
    if runs.is_empty() {
        return Err(HbrError::invalid("runs", "a batch needs at least one run"));
    }
    if opts.threads == 0 {
        return Err(HbrError::invalid(
            "threads",
            "must be >= 1 (1: this thread only)",
        ));
    }
    let values_per_sample = match (opts.record, opts.contact_loss) {
        (Record::Accelerations, false) => model.n,
        _ => VehicleOutput::values_per_sample(model.n, model.contacts.len()) + 1,
    };
    check_history_memory(runs, values_per_sample)?;
    let pass_opts = |r: &BatchRun| PassOptions {
        n_steps: r.n_steps,
        divergence_limit: opts.divergence_limit,
        contact_loss: opts.contact_loss,
        cancel: opts.cancel.clone(),
        ..Default::default()
    };
    let out: Vec<Result<BatchOutput>> = if opts.contact_loss {
        // Loss of contact makes a step a contact solve: each run through the general loop.
        parallel_map(opts.threads, runs, |r| {
            simulate_pass(
                &[r.vehicle(model)],
                &mut RigidRoad,
                r.profile,
                nm,
                &pass_opts(r),
            )
            .map(|mut p| BatchOutput::All(p.vehicles.remove(0)))
        })
    } else {
        // One stepper for every run (they drive one vehicle); where it cannot be formed, each run
        // reports why, as its pass alone would.
        let stepper = VehicleStepper::new(model, nm, "vehicles[0]").ok();
        let mut lanes: Vec<Result<Lane>> = parallel_map(opts.threads, runs, |r| {
            Lane::start(
                &r.vehicle(model),
                stepper.as_ref(),
                r.profile,
                nm,
                &pass_opts(r),
                opts.record,
            )
        });
        let mut started: Vec<&mut Lane> =
            lanes.iter_mut().filter_map(|l| l.as_mut().ok()).collect();
        let mut blocks: Vec<&mut [&mut Lane]> = started.chunks_mut(LANES).collect();
        let per_thread = blocks.len().div_ceil(opts.threads).max(1);
        std::thread::scope(|scope| {
            for group in blocks.chunks_mut(per_thread) {
                scope.spawn(|| {
                    for block in group.iter_mut() {
                        step_block(block, nm, opts.cancel.as_deref());
                    }
                });
            }
        });
        lanes
            .into_iter()
            .map(|l| l.and_then(Lane::finish))
            .collect()
    };
    check_cancelled(opts.cancel.as_deref())?;
    Ok(out)
}

/// The time histories of `runs` (`values_per_sample` f64 a sample, n_steps + 1 samples a run) refused
/// before allocating when they could not fit in the memory available.
pub(super) fn check_history_memory(runs: &[BatchRun], values_per_sample: usize) -> Result<()> {
    let bytes = runs.iter().fold(0usize, |acc, r| {
        acc.saturating_add(
            r.n_steps
                .saturating_add(1)
                .saturating_mul(values_per_sample)
                .saturating_mul(8),
        )
    });
    check_available(
        &format!("the time histories of a batch of {} runs", runs.len()),
        bytes,
        "run the batch in smaller parts, or use a larger dt or a shorter distance",
    )
}

/// A batch whose `cancel` flag was set ends with this error (its runs unfinished).
pub(super) fn check_cancelled(cancel: Option<&AtomicBool>) -> Result<()> {
    if cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
        return Err(HbrError::Simulation {
            step: 0,
            time: 0.0,
            message: "cancelled".into(),
        });
    }
    Ok(())
}

/// `f` over `items` on `threads` threads (contiguous shares), results in `items` order.
fn parallel_map<T: Sync, R: Send>(
    threads: usize,
    items: &[T],
    f: impl Fn(&T) -> R + Sync,
) -> Vec<R> {
    if threads <= 1 || items.len() <= 1 {
        return items.iter().map(f).collect();
    }
    let share = items.len().div_ceil(threads);
    std::thread::scope(|scope| {
        let handles: Vec<_> = items
            .chunks(share)
            .map(|part| scope.spawn(|| part.iter().map(&f).collect::<Vec<R>>()))
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().expect("batch worker panicked"))
            .collect()
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_util::{quarter_car, sine_profile};

    fn single(
        model: &VehicleModel,
        r: &BatchRun,
        nm: &Newmark,
        contact_loss: bool,
        divergence_limit: f64,
    ) -> Result<VehicleOutput> {
        let opts = PassOptions {
            n_steps: r.n_steps,
            contact_loss,
            divergence_limit,
            ..Default::default()
        };
        simulate_pass(&[r.vehicle(model)], &mut RigidRoad, r.profile, nm, &opts)
            .map(|mut p| p.vehicles.remove(0))
    }

    fn histories(o: &BatchOutput) -> [&[f64]; 6] {
        let BatchOutput::All(o) = o else {
            panic!("not a whole history")
        };
        [
            o.q(),
            o.v(),
            o.a(),
            o.contact_force(),
            o.roughness(),
            o.contact_x(),
        ]
    }

    /// Runs of different profiles, speeds (both directions), starts, initial states and lengths — more
    /// than one block, a partial last block, one run leaving its profile and one diverging — each equal
    /// to its own single pass bit for bit, the faults included, at 1 and 3 threads.
    #[test]
    fn every_run_equals_its_single_pass_bit_for_bit() {
        let model = quarter_car(120.0);
        let profiles: Vec<RoughnessProfile> = (0..3)
            .map(|k| sine_profile(0.004 + 0.003 * k as f64, 2.0 + 1.3 * k as f64, 300.0, 0.05))
            .collect();
        let nm = Newmark::average_acceleration(1e-3).unwrap();
        let mut runs: Vec<BatchRun> = (0..19)
            .map(|i| {
                let fi = i as f64;
                let speed = if i % 5 == 4 {
                    -(8.0 + fi)
                } else {
                    8.0 + 0.7 * fi
                };
                BatchRun {
                    x0: if speed > 0.0 { 5.0 + fi } else { 290.0 - fi },
                    y0: 0.0,
                    speed,
                    q0: vec![1e-3 * (fi - 9.0), 0.0],
                    v0: vec![0.0, 0.01 * fi],
                    profile: &profiles[i % 3],
                    n_steps: 2000 + 97 * i,
                }
            })
            .collect();
        // Leaves the far end (300 m) during its pass.
        runs[6].x0 = 280.0;
        runs[6].speed = 15.0;
        // Too far for the limit: diverges at once.
        runs[11].q0 = vec![5.0, 0.0];
        let expected: Vec<_> = runs
            .iter()
            .map(|r| single(&model, r, &nm, false, 1.0))
            .collect();
        assert!(expected[6]
            .as_ref()
            .is_err_and(|e| e.to_string().contains("outside")));
        assert!(expected[11]
            .as_ref()
            .is_err_and(|e| e.to_string().contains("diverged")));
        assert!(expected.iter().filter(|e| e.is_ok()).count() == 17);
        for threads in [1, 3] {
            let opts = BatchOptions {
                divergence_limit: 1.0,
                threads,
                ..Default::default()
            };
            let got = simulate_batch(&model, &runs, &nm, &opts).unwrap();
            assert_eq!(got.len(), runs.len());
            for (i, (g, e)) in got.iter().zip(&expected).enumerate() {
                match (g, e) {
                    (Ok(g), Ok(e)) => {
                        for (a, b) in histories(g)
                            .iter()
                            .zip(histories(&BatchOutput::All(e.clone())))
                        {
                            assert!(
                                a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits()),
                                "run {i} differs from its single pass"
                            );
                        }
                    }
                    (Err(g), Err(e)) => assert_eq!(g.to_string(), e.to_string()),
                    _ => panic!("run {i}: batch {g:?} against single {e:?}"),
                }
            }
            // Keeping the accelerations only changes nothing in them.
            let only = BatchOptions {
                record: Record::Accelerations,
                ..opts
            };
            let lean = simulate_batch(&model, &runs, &nm, &only).unwrap();
            for (i, (g, e)) in lean.iter().zip(&expected).enumerate() {
                match (g, e) {
                    (Ok(g), Ok(e)) => {
                        assert!(matches!(g, BatchOutput::Accelerations { .. }));
                        assert!(g
                            .a()
                            .iter()
                            .zip(e.a())
                            .all(|(x, y)| x.to_bits() == y.to_bits()));
                        assert_eq!(g.a().len(), e.a().len(), "run {i}");
                    }
                    (Err(g), Err(e)) => assert_eq!(g.to_string(), e.to_string()),
                    _ => panic!("run {i}: batch {g:?} against single {e:?}"),
                }
            }
        }
    }

    /// With loss of contact (a rough profile at speed lifts the light wheel) every run goes through
    /// the general loop and equals its single pass bit for bit.
    #[test]
    fn contact_loss_runs_equal_their_single_passes() {
        let model = quarter_car(60.0);
        let prof = sine_profile(0.03, 1.5, 400.0, 0.05);
        let nm = Newmark::average_acceleration(1e-3).unwrap();
        let runs: Vec<BatchRun> = (0..5)
            .map(|i| BatchRun {
                x0: 10.0,
                y0: 0.0,
                speed: 15.0 + 2.0 * i as f64,
                q0: vec![0.0; 2],
                v0: vec![0.0; 2],
                profile: &prof,
                n_steps: 3000,
            })
            .collect();
        let opts = BatchOptions {
            contact_loss: true,
            threads: 2,
            ..Default::default()
        };
        let got = simulate_batch(&model, &runs, &nm, &opts).unwrap();
        let mut lifted = 0;
        for (g, r) in got.iter().zip(&runs) {
            let (g, e) = (
                g.as_ref().unwrap(),
                BatchOutput::All(single(&model, r, &nm, true, 0.0).unwrap()),
            );
            for (a, b) in histories(g).iter().zip(histories(&e)) {
                assert!(a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits()));
            }
            lifted += histories(g)[3].iter().filter(|&&p| p == 0.0).count();
            // Without loss of contact the tyre would pull: the runs differ.
            let no_loss = single(&model, r, &nm, false, 0.0).unwrap();
            assert!(no_loss.contact_force().iter().any(|&p| p < 0.0));
        }
        assert!(
            lifted > 0,
            "no wheel lifted: the test does not exercise loss of contact"
        );
    }

    #[test]
    fn bad_calls_are_refused() {
        let model = quarter_car(100.0);
        let prof = sine_profile(0.01, 3.0, 100.0, 0.05);
        let nm = Newmark::average_acceleration(1e-3).unwrap();
        let opts = BatchOptions {
            threads: 1,
            ..Default::default()
        };
        assert!(simulate_batch(&model, &[], &nm, &opts)
            .unwrap_err()
            .to_string()
            .contains("runs"));
        let run = BatchRun {
            x0: 1.0,
            y0: 0.0,
            speed: 0.0,
            q0: vec![0.0; 2],
            v0: vec![0.0; 2],
            profile: &prof,
            n_steps: 10,
        };
        let zero = BatchOptions::default();
        assert!(
            simulate_batch(&model, std::slice::from_ref(&run), &nm, &zero)
                .unwrap_err()
                .to_string()
                .contains("threads")
        );
        // A bad run is that run's error; the others run.
        let good = BatchRun {
            speed: 10.0,
            ..run.clone()
        };
        let got = simulate_batch(&model, &[run, good], &nm, &opts).unwrap();
        assert!(got[0].as_ref().unwrap_err().to_string().contains("speed"));
        assert!(got[1].is_ok());
    }
}
