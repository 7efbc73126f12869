//! The physics of docs/model.md checked against itself: forces and Hessian against
//! finite differences of the energy, the exact no-contact shortcut, and the
//! symmetries of the box.

use basins::model::FinderOptions;
use basins::model::classify::{Catalogue, Outcome, analyze, diameters};
use basins::model::contact::{NeighbourList, energy, forces, forces_listed, forces_n, hessian};
use basins::model::finder::Finder;
use basins::model::sampling::random_start;
use basins::model::symmetry::Symmetry;
use basins::model::{Preset, Protocol, Sizes, Status, System, find_packing};
use proptest::prelude::*;

mod common;

use common::protocols::preview_coarse_loose_k as loose;
use common::relabel;
use common::slice::paper_start as paper;

/// Compressed configurations with many overlaps (walls and pairs).
fn overlapping(n: usize) -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec(0.05f64..0.95, 2 * n)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// The Verlet list is exact: along a random walk with growing diameters
    /// (what a compression does to it) its forces equal the full pair loop's
    /// bit for bit, and it is rebuilt far less often than it is used.
    #[test]
    fn neighbour_list_forces_equal_the_pair_loop(
        x0 in overlapping(40),
        kicks in prop::collection::vec(-1.0f64..1.0, 80),
        phi0 in 0.4f64..0.85,
    ) {
        let n = 40;
        let system = System::new(n, Sizes::Bi).unwrap();
        let mut x = x0;
        let mut list = NeighbourList::default();
        let steps: u64 = 200;
        for step in 0..steps {
            // Diameters grow ~1% of phi per step; disks drift by up to 2e-3.
            let sigma = diameters(&system, phi0 * (1.0 + 1e-3 * step as f64));
            for (k, xk) in x.iter_mut().enumerate() {
                *xk += 2e-3 * kicks[(k + step as usize) % kicks.len()];
            }
            let (mut full, mut listed) = (vec![0.0; 2 * n], vec![0.0; 2 * n]);
            let touching_full = forces_n(n, &x, &sigma, &mut full);
            let touching_listed = forces_listed(n, &x, &sigma, &mut listed, &mut list);
            prop_assert_eq!(touching_full, touching_listed);
            for k in 0..2 * n {
                prop_assert_eq!(full[k].to_bits(), listed[k].to_bits(), "step {} coordinate {}", step, k);
            }
        }
        prop_assert!(list.rebuilds() < steps / 4, "{} rebuilds in {} steps", list.rebuilds(), steps);
        prop_assert!(list.len() < n * (n - 1) / 2, "the list holds all {} pairs", list.len());
    }

    /// F = -dV/dx by central differences, for every coordinate.
    #[test]
    fn forces_are_minus_the_energy_gradient(x in overlapping(5), phi in 0.3f64..0.9) {
        let system = System::new(5, Sizes::Bi).unwrap();
        let sigma = diameters(&system, phi);
        let mut f = vec![0.0; 10];
        forces(&x, &sigma, &mut f);
        let h = 1e-7;
        for k in 0..10 {
            let (mut xp, mut xm) = (x.clone(), x.clone());
            xp[k] += h;
            xm[k] -= h;
            let numeric = -(energy(&xp, &sigma) - energy(&xm, &sigma)) / (2.0 * h);
            prop_assert!((numeric - f[k]).abs() < 1e-5 * (1.0 + f[k].abs()), "coordinate {k}: analytic {} numeric {numeric}", f[k]);
        }
    }

    /// The Hessian is -dF/dx by central differences (away from contact edges,
    /// where V is not twice differentiable), and symmetric.
    #[test]
    fn hessian_is_minus_the_force_jacobian(x in overlapping(4), phi in 0.3f64..0.9) {
        let system = System::new(4, Sizes::Bi).unwrap();
        let sigma = diameters(&system, phi);
        let members: Vec<usize> = (0..4).collect();
        let hess = hessian(&x, &sigma, &members);
        let h = 1e-7;
        // Skip configurations with a contact within the difference step of its edge.
        let near_edge = {
            let mut near = false;
            for i in 0..4 {
                for j in i + 1..4 {
                    let r = ((x[2*i]-x[2*j]).powi(2) + (x[2*i+1]-x[2*j+1]).powi(2)).sqrt();
                    near |= (r - 0.5 * (sigma[i] + sigma[j])).abs() < 1e-5;
                }
                for c in [x[2*i], 1.0 - x[2*i], x[2*i+1], 1.0 - x[2*i+1]] {
                    near |= (c - 0.5 * sigma[i]).abs() < 1e-5;
                }
            }
            near
        };
        prop_assume!(!near_edge);
        for k in 0..8 {
            let (mut xp, mut xm) = (x.clone(), x.clone());
            xp[k] += h;
            xm[k] -= h;
            let (mut fp, mut fm) = (vec![0.0; 8], vec![0.0; 8]);
            forces(&xp, &sigma, &mut fp);
            forces(&xm, &sigma, &mut fm);
            for l in 0..8 {
                let numeric = -(fp[l] - fm[l]) / (2.0 * h);
                let analytic = hess[l * 8 + k];
                prop_assert!((numeric - analytic).abs() < 1e-4 * (1.0 + analytic.abs()), "H[{l},{k}]: analytic {analytic} numeric {numeric}");
                prop_assert!((hess[l * 8 + k] - hess[k * 8 + l]).abs() < 1e-9 * (1.0 + analytic.abs()));
            }
        }
    }
}

#[test]
fn coincident_centres_push_along_x_without_nan() {
    let system = System::new(2, Sizes::Mono).unwrap();
    let sigma = diameters(&system, 0.2);
    let x = [0.5, 0.5, 0.5, 0.5];
    let mut f = [0.0; 4];
    forces(&x, &sigma, &mut f);
    assert!(f.iter().all(|v| v.is_finite()));
    // Lower label pushed to +x with the full overlap force 1/sigma.
    assert!((f[0] - 1.0 / sigma[0]).abs() < 1e-12 && f[2] == -f[0]);
    assert_eq!((f[1], f[3]), (0.0, 0.0));
    let h = hessian(&x, &sigma, &[0, 1]);
    assert!(h.iter().all(|v| v.is_finite()));
}

/// The shortcut skips contact-free compression steps; it must change nothing,
/// bit for bit, MD-step counts included.
#[test]
fn no_contact_shortcut_equals_plain_stepping() {
    let system = System::new(3, Sizes::Mono).unwrap();
    let protocol = loose();
    for start in [
        paper(0.3, 0.3),
        vec![0.5, 0.5, 0.52, 0.5, 0.9, 0.1],
        paper(0.0, 0.0),
    ] {
        let run = |shortcut| {
            let mut f = Finder::with_options(
                &system,
                &protocol,
                &start,
                FinderOptions {
                    no_contact_shortcut: shortcut,
                    ..FinderOptions::default()
                },
            );
            f.advance(u64::MAX);
            f.result()
        };
        let (fast, plain) = (run(true), run(false));
        assert_eq!(fast, plain, "start {start:?}");
        assert_eq!(fast.status, Status::Jammed);
    }
}

/// Advancing in small budgets (as the GPU dispatches do) changes nothing.
#[test]
fn bounded_advances_equal_one_long_run() {
    let system = System::new(3, Sizes::Mono).unwrap();
    let protocol = loose();
    let start = paper(0.7, 0.2);
    let whole = find_packing(&system, &protocol, &start);
    let mut f = Finder::new(&system, &protocol, &start);
    let mut calls = 0;
    while f.status() == Status::Running {
        let used = f.advance(97);
        assert!(used <= 97);
        calls += 1;
    }
    assert_eq!(f.result(), whole);
    assert!(calls > 100);
}

fn max_distance(a: &[f64], b: &[f64]) -> f64 {
    a.chunks(2)
        .zip(b.chunks(2))
        .map(|(p, q)| ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt())
        .fold(0.0, f64::max)
}

/// Apply a square symmetry and a relabeling of equal-size disks to the start:
/// the final state is the same transformation of the original final state, and
/// the classifier decodes the matching polarization and permutation.
#[test]
fn final_states_are_equivariant_under_symmetries_and_relabelings() {
    let system = System::new(4, Sizes::Bi).unwrap();
    let protocol = Preset::Fast.protocol();
    let start = vec![0.31, 0.22, 0.64, 0.41, 0.27, 0.71, 0.76, 0.78];
    let base = find_packing(&system, &protocol, &start);
    assert_eq!(base.status, Status::Jammed);
    let mut catalogue = Catalogue::new(&system);
    let base_outcome = catalogue.classify(
        &system,
        &base.positions,
        &analyze(&system, &base.positions, base.phi),
        base.phi,
    );
    let Outcome::Stable {
        microstate: base_micro,
        ..
    } = base_outcome
    else {
        panic!("the base start should reach an MS packing, got {base_outcome:?}");
    };
    // Swap the two small disks and the two large ones.
    let perm = [1, 0, 3, 2];
    for g in Symmetry::ALL {
        let moved = relabel(&g.transform(&start), &perm);
        let run = find_packing(&system, &protocol, &moved);
        assert_eq!(run.status, Status::Jammed, "{g:?}");
        let expected = relabel(&g.transform(&base.positions), &perm);
        let d = max_distance(&run.positions, &expected);
        assert!(
            d < 1e-6,
            "{g:?}: final state is off the transformed one by {d:e}"
        );
        assert!((run.phi - base.phi).abs() < 1e-9);
        let got = catalogue.classify(
            &system,
            &run.positions,
            &analyze(&system, &run.positions, run.phi),
            run.phi,
        );
        let direct = catalogue.classify(
            &system,
            &expected,
            &analyze(&system, &expected, base.phi),
            base.phi,
        );
        assert_eq!(got, direct, "{g:?}");
        let Outcome::Stable { microstate, .. } = got else {
            panic!("{g:?}: {got:?}")
        };
        assert_eq!(microstate.packing, base_micro.packing);
        // The polarization is the image of the composed symmetry g ∘ (base's).
        let packing = &catalogue.packings[microstate.packing];
        let base_sym = packing.polarizations[base_micro.polarization]
            .symmetry
            .unwrap();
        let composed = g.after(base_sym);
        let pol_image = &packing.polarizations[microstate.polarization].image;
        let composed_image = composed.transform(&packing.reference);
        let same_up_to_labels = pol_image.chunks(2).all(|p| {
            composed_image
                .chunks(2)
                .any(|q| ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt() < 1e-6)
        });
        assert!(
            same_up_to_labels,
            "{g:?}: polarization {} is not the image of {composed:?}",
            microstate.polarization
        );
        // The permutation maps each label to the reference slot of its preimage.
        let assignment = &packing.permutations[microstate.permutation];
        let base_assignment = &packing.permutations[base_micro.permutation];
        for (label, &slot) in assignment.iter().enumerate() {
            if slot >= 0 && base_assignment[perm[label]] >= 0 {
                let img = composed_image[2 * slot as usize..2 * slot as usize + 2].to_vec();
                let p = &run.positions[2 * label..2 * label + 2];
                assert!(
                    ((p[0] - img[0]).powi(2) + (p[1] - img[1]).powi(2)).sqrt() < 1e-6
                        || packing.polarizations.len() < 8
                );
            }
        }
    }
}

/// Hard cases end with finite numbers and an honest status.
#[test]
fn hard_starts_finish_without_nan() {
    let system = System::new(3, Sizes::Mono).unwrap();
    let cases: Vec<(&str, Vec<f64>, Protocol)> = vec![
        (
            "free disk on a partner's centre",
            paper(0.2, 0.6),
            Preset::Fast.protocol(),
        ),
        (
            "disk at the corner (0, 0)",
            paper(0.0, 0.0),
            Preset::Fast.protocol(),
        ),
        (
            "b_tilde = 0.01",
            paper(0.7, 0.3),
            Protocol {
                b_tilde: 0.01,
                ..Preset::Fast.protocol()
            },
        ),
        // K_tol = 1e-25: overdamped disks creep so slowly that K_tol = 1e-20
        // stops them on a saddle (see `overdamped_loose_tolerance_stops_on_a_saddle`).
        (
            "b_tilde = 10",
            paper(0.7, 0.3),
            Protocol {
                b_tilde: 10.0,
                dphi: 1e-3,
                ..Protocol::reference()
            },
        ),
    ];
    for (name, start, protocol) in cases {
        let run = find_packing(&system, &protocol, &start);
        assert!(
            run.positions.iter().all(|c| c.is_finite()),
            "{name}: {run:?}"
        );
        assert!(run.phi.is_finite() && run.v_per_n.is_finite(), "{name}");
        assert_ne!(run.status, Status::Running, "{name}");
        assert_ne!(run.status, Status::NonFinite, "{name}");
        // All four reach the one three-disk packing of the square.
        assert_eq!(run.status, Status::Jammed, "{name}: {}", run.status);
        assert!(
            (run.phi - 0.6096448).abs() < 1e-6,
            "{name}: phi_J {}",
            run.phi
        );
        let a = analyze(&system, &run.positions, run.phi);
        assert!(a.stable, "{name}: not MS");
    }
}

/// With b_tilde = 10 and K_tol = 1e-20 the relaxation ends while the disks
/// still creep, and the bisection "jams" a state with no backbone at
/// phi = 0.595: classification must call it unstable, never MS.
#[test]
fn overdamped_loose_tolerance_stops_on_a_saddle() {
    let system = System::new(3, Sizes::Mono).unwrap();
    let protocol = Protocol {
        b_tilde: 10.0,
        ..Preset::Fast.protocol()
    };
    let run = find_packing(&system, &protocol, &paper(0.7, 0.3));
    assert_eq!(run.status, Status::Jammed);
    assert!(run.phi < 0.6, "phi {}", run.phi);
    let a = analyze(&system, &run.positions, run.phi);
    assert!(!a.stable);
    let mut catalogue = Catalogue::new(&system);
    assert_eq!(
        catalogue.classify(&system, &run.positions, &a, run.phi),
        Outcome::Unstable
    );
    assert!(catalogue.packings.is_empty());
}

/// The finder's neighbour list changes how forces are summed, never what:
/// the same run at N = 24 with and without it is bitwise the same, in the
/// middle of a relaxation (bounded budget) and at its end.
#[test]
fn neighbour_list_leaves_runs_bitwise_unchanged() {
    let n = 24;
    let system = System::new(n, Sizes::Bi).unwrap();
    let protocol = Protocol {
        dphi: 1e-2,
        k_tol: 1e-16,
        max_relax_steps: 20_000,
        ..Protocol::reference()
    };
    let start = random_start(n, 24, 0);
    let run = |neighbour_list, budget| {
        let mut f = Finder::with_options(
            &system,
            &protocol,
            &start,
            FinderOptions {
                neighbour_list,
                ..FinderOptions::default()
            },
        );
        f.advance(budget);
        f.result()
    };
    for budget in [5_000, 400_000] {
        let (with, without) = (run(true, budget), run(false, budget));
        assert!(with.md_steps > 1_000, "the run did work: {with:?}");
        assert_eq!(with.status, without.status);
        assert_eq!(with.md_steps, without.md_steps);
        for (a, b) in with.positions.iter().zip(&without.positions) {
            assert_eq!(a.to_bits(), b.to_bits());
        }
        assert_eq!(with.phi.to_bits(), without.phi.to_bits());
    }
}
