//! Tests of the general pass loop: a flat road, refused sizes, leaving the profile.

use super::*;
use crate::test_util::{quarter_car, rigid_pass, run_from_rest, sine_profile};

#[test]
fn smooth_road_gives_zero_response() {
    let run = run_from_rest(quarter_car(100.0), 0.0, 0.0, 10.0);
    let prof = RoughnessProfile::flat(1, 0.0, 200.0);
    let nm = Newmark::average_acceleration(1e-3).unwrap();
    let opts = PassOptions {
        n_steps: 1000,
        ..Default::default()
    };
    let out = rigid_pass(&run, &prof, &nm, &opts).unwrap();
    assert!(out.vehicles[0].q().iter().all(|&v| v == 0.0));
    let p = &out.vehicles[0].contact_force();
    assert!(p.iter().all(|&v| (v - 440.0 * 9.81).abs() < 1e-9));
}

/// A pass whose histories could not fit (a tiny dt over a long time) is refused before anything is
/// allocated, with a memory error that names the sizes — not an abort.
#[test]
fn oversized_histories_are_refused_before_allocation() {
    let run = run_from_rest(quarter_car(100.0), 0.0, 0.0, 1e-9);
    let prof = RoughnessProfile::flat(1, 0.0, 200.0);
    let nm = Newmark::average_acceleration(1e-3).unwrap();
    for n_steps in [1usize << 40, usize::MAX] {
        let opts = PassOptions {
            n_steps,
            ..Default::default()
        };
        let err = rigid_pass(&run, &prof, &nm, &opts).unwrap_err();
        let HbrError::Memory(msg) = &err else {
            panic!("expected a memory error, got {err}")
        };
        assert!(
            msg.contains("time histories of this pass") && msg.contains("use a larger dt"),
            "{msg}"
        );
    }
}

#[test]
fn leaving_the_profile_is_an_error_with_step_and_time() {
    let run = run_from_rest(quarter_car(100.0), 0.0, 0.0, 10.0);
    let prof = sine_profile(0.01, 5.0, 5.0, 0.05);
    let nm = Newmark::average_acceleration(1e-3).unwrap();
    let opts = PassOptions {
        n_steps: 1000,
        ..Default::default()
    };
    let err = rigid_pass(&run, &prof, &nm, &opts).unwrap_err();
    match err {
        HbrError::Simulation {
            step,
            time,
            message,
        } => {
            assert_eq!(step, 501);
            assert!((time - 0.501).abs() < 1e-12);
            assert!(message.contains("outside the roughness profile"));
        }
        e => panic!("unexpected error {e:?}"),
    }
}
