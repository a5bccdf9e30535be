//! The fast integrator against the reference: the shipped `wall` and
//! `wall3d` scenarios run with Dormand-Prince 5(4) at rtol 1e-6 (the
//! reference: explicit, no Jacobian) and with the Rosenbrock-W default.
//! The true contact force and every estimator's output must agree sample
//! by sample.
//!
//! Fails on: a wrong coefficient or stage in ROS34PW2, a wrong stiff
//! Jacobian (a sign of D or K, a missing contact term), an event located
//! at the wrong time, a lost quaternion renormalisation; any of them moves
//! the trajectory and, through the finite differences, the dynamic
//! estimates far beyond the bounds below.
//!
//! Bounds are the measured differences (rtol 1e-4 against the reference's
//! 1e-6) times about 4 (the step controller's choices move with any change
//! of rounding), outside the impact and in the 50 ms after first contact,
//! where the force spikes within one sample:
//! * wall: true force 4.5e-5 N outside, 1.8e-3 N inside (a 17.5 N spike);
//!   every estimate at most 3.0e-5 N outside: bounds 2e-4 N and 1e-2 N.
//! * wall3d: true force 1.3e-5 N outside, 3.9e-3 N inside; the static
//!   estimate 2.2e-4 N outside (its J_EE is the worst conditioned),
//!   the others at most 1.1e-4 N: bounds 1e-3 N and 2e-2 N.

use estimator::planar4::Planar4;
use estimator::spatial4::Spatial4;
use estimator::GeneratedModel;
use sim::estimators::EstimatorSpec;
use sim::integrate::{Scheme, Settings};
use sim::scenario::{self, Source};
use sim::simulate::{simulate_with, Run};

fn run<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    name: &str,
    settings: Settings,
) -> Run<NQ, NV, NU, NF> {
    let source = Source::load(name).unwrap();
    let sc = scenario::check::<G, NQ, NV, NU, NF>(&source, source.parse().unwrap(), &Default::default()).unwrap();
    simulate_with(&sc, &EstimatorSpec::all(sc.estimators), settings, |_| {}).unwrap()
}

/// Largest difference over the samples outside the impact window (50 ms
/// from the first contact), and inside it.
fn max_difference<const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    a: &Run<NQ, NV, NU, NF>,
    b: &Run<NQ, NV, NU, NF>,
    value: impl Fn(&Run<NQ, NV, NU, NF>, usize) -> Option<f64>,
) -> (f64, f64) {
    let t_c = a.first_contact().unwrap();
    let (mut outside, mut inside) = (0.0f64, 0.0f64);
    for k in 0..a.samples.len() {
        let (Some(x), Some(y)) = (value(a, k), value(b, k)) else { continue };
        let d = (x - y).abs();
        if (t_c..t_c + 0.05).contains(&a.samples[k].t) {
            inside = inside.max(d);
        } else {
            outside = outside.max(d);
        }
    }
    (outside, inside)
}

fn agree<G: GeneratedModel<NQ, NV, NU, NF>, const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    name: &str,
    bound_outside: f64,
    bound_inside: f64,
) {
    let reference = run::<G, NQ, NV, NU, NF>(name, Settings::REFERENCE);
    let fast = run::<G, NQ, NV, NU, NF>(name, Settings::SIMULATION);
    assert_eq!(reference.samples.len(), fast.samples.len());
    let (t_ref, t_fast) = (reference.first_contact().unwrap(), fast.first_contact().unwrap());
    println!("{name}: first contact: reference {t_ref:.6} s, Rosenbrock-W {t_fast:.6} s");
    assert!((t_ref - t_fast).abs() < 1e-4, "first contact {t_ref} vs {t_fast}");
    let check = |what: String, value: &dyn Fn(&Run<NQ, NV, NU, NF>, usize) -> Option<f64>| {
        let (out, inside) = max_difference(&reference, &fast, value);
        println!("{name} {what}: max difference {out:.2e} N outside the impact, {inside:.2e} N inside");
        assert!(out < bound_outside, "{name} {what} differs by {out} N outside the impact");
        assert!(inside < bound_inside, "{name} {what} differs by {inside} N in the impact");
    };
    for axis in 0..NF {
        check(format!("true {}", G::FORCE_AXES[axis]), &|r, k| Some(r.samples[k].force[axis]));
        for (m, spec) in reference.estimators.iter().enumerate() {
            check(format!("{} {}", spec.method.name(), G::FORCE_AXES[axis]), &|r, k| {
                r.estimates[m][k].as_ref().map(|e| e.force[axis])
            });
        }
    }
}

#[test]
fn the_default_is_the_rosenbrock_w_method() {
    assert_eq!(Settings::SIMULATION.scheme, Scheme::RosenbrockW);
    assert_eq!(Settings::REFERENCE.scheme, Scheme::Dopri5);
}

#[test]
fn rosenbrock_w_agrees_with_dormand_prince_on_the_wall_scenario() {
    agree::<Planar4, 7, 7, 4, 2>("wall", 2e-4, 1e-2);
}

#[test]
fn rosenbrock_w_agrees_with_dormand_prince_on_the_wall3d_scenario() {
    agree::<Spatial4, 15, 14, 8, 3>("wall3d", 1e-3, 2e-2);
}
