use super::*;
use crate::model::Protocol;
use crate::model::classify::Microstate;
use rand::{Rng, SeedableRng};

fn method1_of(packing: usize, points: usize) -> Method1 {
    Method1 {
        packing,
        microstate: Microstate {
            packing,
            polarization: 0,
            permutation: 0,
        },
        n: 6,
        protocol: Protocol::reference(),
        seed: 1,
        backend: "cpu".into(),
        shells: vec![Shell {
            l: 0.01,
            points,
            inside: points,
            returned: points,
            f: 1.0,
            f_err: 0.0,
        }],
        l_c: Some(0.01),
        v_c: Some(1e-20),
    }
}

/// Groups of packings join into one set; a packing in two groups, or
/// groups run at different point counts, are refused by name.
#[test]
fn method1_groups_join_once_each_at_one_setting() {
    let a = vec![method1_of(0, 400), method1_of(1, 400)];
    let b = vec![method1_of(2, 400)];
    let joined = join_method1(vec![("a".into(), a.clone()), ("b".into(), b)]).unwrap();
    assert_eq!(
        joined.iter().map(|m| m.packing).collect::<Vec<_>>(),
        [0, 1, 2]
    );
    let twice = join_method1(vec![
        ("a".into(), a.clone()),
        ("c".into(), vec![method1_of(1, 400)]),
    ])
    .unwrap_err()
    .to_string();
    assert!(
        twice.contains("packing 1") && twice.contains("(c)"),
        "{twice}"
    );
    let mixed = join_method1(vec![("a".into(), a), ("d".into(), vec![method1_of(3, 40)])])
        .unwrap_err()
        .to_string();
    assert!(
        mixed.contains("d: packing 3") && mixed.contains("point count"),
        "{mixed}"
    );
}

/// Method 2 on synthetic runs where every start returns: uniform starts
/// in the unit cube of `R^dims`, each run's `l` its distance to the
/// centre, so `f(l) = 1` exactly while the shell stays inside the cube
/// (`l < 1/2`) and `f < 1` beyond. Every bin's `f` is within 4 of its
/// errors of that, and none is above 1 beyond its interval.
#[test]
fn f_of_l_is_one_where_every_start_returns_and_never_above_one() {
    for (n, samples) in [(2usize, 400_000usize), (4, 400_000), (6, 12_000_000)] {
        let dims = 2 * n;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7 + n as u64);
        let distances: Vec<f64> = (0..samples)
            .map(|_| {
                (0..dims)
                    .map(|_| (rng.random::<f64>() - 0.5).powi(2))
                    .sum::<f64>()
                    .sqrt()
            })
            .collect();
        let options = ProfileOptions::default();
        let profile = Profile::method2(&distances, samples, n, dims, 1.0, &options);
        let mut checked = 0;
        for k in 0..options.bins {
            let (f, err) = (profile.f[k], profile.f_err[k]);
            assert!(f - 3.0 * err <= 1.0, "N = {n}, bin {k}: f = {f} +- {err}");
            if profile.edges[k + 1] < 0.5 && profile.counts[k] >= 50.0 {
                assert!(
                    (f - 1.0).abs() < 4.0 * err,
                    "N = {n}, bin {k}: f = {f} +- {err}"
                );
                checked += 1;
            }
        }
        assert!(checked >= 2, "N = {n}: {checked} bins inside the cube");
        // S integrates to the share of runs that reached the packing: all.
        let integral: f64 = (0..options.bins)
            .map(|k| profile.s[k] * (profile.edges[k + 1] - profile.edges[k]))
            .sum();
        assert!((integral - 1.0).abs() < 1e-9, "N = {n}: int S = {integral}");
    }
}

/// `S(l) = sum_n P_n S_n(l)`, the paper's Eq. (average), and its Gamma
/// fit is normalised: its moments are those of `S` divided by its own
/// integral (`sum_n P_n^2` here), so the fit is a density.
#[test]
fn the_average_profile_is_the_papers_sum_and_its_fit_a_density() {
    let options = ProfileOptions::default();
    let samples = 1000;
    // Packing a: 600 runs at l = 0.5; packing b: 400 runs at l = 1.0.
    let a = Profile::method2(&vec![0.5; 600], samples, 3, 6, 1.0, &options);
    let b = Profile::method2(&vec![1.0; 400], samples, 3, 6, 1.0, &options);
    let (pa, pb) = (0.6, 0.4);
    let avg = Profile::average([(pa, &a), (pb, &b)].into_iter(), 3, &options);
    for k in 0..options.bins {
        assert!((avg.s[k] - (pa * a.s[k] + pb * b.s[k])).abs() < 1e-12);
    }
    let fit = avg.gamma.expect("fit");
    // Weights P_n S_n: 0.6 * 0.6 at 0.5 and 0.4 * 0.4 at 1.0.
    let (wa, wb) = (pa * pa, pb * pb);
    let mean = (wa * 0.5 + wb * 1.0) / (wa + wb);
    assert!((fit.mean - mean).abs() < 1e-12, "{} vs {mean}", fit.mean);
    let area: f64 = (1..4000).map(|k| fit.density(k as f64 * 1e-3) * 1e-3).sum();
    assert!((area - 1.0).abs() < 1e-3, "int Gamma = {area}");
}

/// Gamma draws with integer shape `k`: sums of `k` exponentials.
fn gamma_draws(k: usize, theta: f64, n: usize, rng: &mut rand_chacha::ChaCha8Rng) -> Vec<f64> {
    (0..n)
        .map(|_| {
            -theta
                * (0..k)
                    .map(|_| (1.0 - rng.random::<f64>()).ln())
                    .sum::<f64>()
        })
        .collect()
}

/// The standard deviation of `values`.
fn spread(values: &[f64]) -> f64 {
    let m = values.iter().sum::<f64>() / values.len() as f64;
    (values.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (values.len() - 1) as f64).sqrt()
}

/// The errors of `ln k` and `ln theta` are the spread of the fit over
/// replicate samples: 60 equally weighted runs (the size of an N = 100
/// census), and an `S(l)` of two packings with weights `P_n` through
/// `Profile::average`, the path every census takes.
#[test]
fn gamma_fit_errors_match_the_spread_over_replicates() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let options = ProfileOptions::default();
    let replicates = 1500;
    let (mut single, mut averaged) = (Vec::new(), Vec::new());
    let (mut single_err, mut averaged_err) = ([0.0; 2], [0.0; 2]);
    for _ in 0..replicates {
        let l = gamma_draws(20, 0.02, 60, &mut rng);
        let fit = GammaFit::from_samples(&l).unwrap();
        let e = fit.log_errors.expect("errors with 60 runs");
        single.push((fit.k.ln(), fit.theta.ln()));
        single_err = [single_err[0] + e[0], single_err[1] + e[1]];
        let mut packing = |k, theta, runs| {
            Profile::method2(
                &gamma_draws(k, theta, runs, &mut rng),
                70,
                6,
                12,
                1.0,
                &options,
            )
        };
        let (a, b) = (packing(16, 0.03, 40), packing(30, 0.025, 30));
        let avg = Profile::average([(0.6, &a), (0.4, &b)].into_iter(), 6, &options);
        let fit = avg.gamma.unwrap();
        let e = fit.log_errors.expect("errors of the average");
        averaged.push((fit.k.ln(), fit.theta.ln()));
        averaged_err = [averaged_err[0] + e[0], averaged_err[1] + e[1]];
    }
    for (what, fits, err) in [
        ("single", &single, single_err),
        ("averaged", &averaged, averaged_err),
    ] {
        for (j, name) in ["ln k", "ln theta"].iter().enumerate() {
            let observed = spread(
                &fits
                    .iter()
                    .map(|f| if j == 0 { f.0 } else { f.1 })
                    .collect::<Vec<_>>(),
            );
            let predicted = err[j] / replicates as f64;
            assert!(
                (predicted / observed - 1.0).abs() < 0.15,
                "{what} {name}: predicted {predicted:.4}, observed {observed:.4}"
            );
        }
    }
    // Two runs' worth of weight give no error.
    assert!(
        GammaFit::from_samples(&[0.5, 0.6])
            .unwrap()
            .log_errors
            .is_none()
    );
}

/// A power law is recovered exactly from exact points, and on noisy
/// points its 95% interval holds the true exponent in about 95% of
/// replicates (seven points, as in the S(l)-over-N figure).
#[test]
fn power_law_fit_recovers_the_exponent_and_its_interval_covers() {
    let xs = [2.0_f64, 4.0, 6.0, 8.0, 10.0, 12.0, 100.0];
    let exact: Vec<(f64, f64, f64)> = xs.iter().map(|&x| (x, 6.5 * x.powf(0.5), 0.1)).collect();
    let law = PowerLaw::fit(&exact).unwrap();
    assert!((law.exponent - 0.5).abs() < 1e-12 && (law.prefactor - 6.5).abs() < 1e-9);
    assert!(law.reduced_chi2 < 1e-20 && law.admits(0.5) && !law.admits(1.0));
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let replicates = 2000;
    let covered = (0..replicates)
        .filter(|_| {
            let points: Vec<(f64, f64, f64)> = xs
                .iter()
                .enumerate()
                .map(|(i, &x)| {
                    let sigma = 0.05 + 0.02 * i as f64;
                    // A normal draw from twelve uniforms.
                    let z = (0..12).map(|_| rng.random::<f64>()).sum::<f64>() - 6.0;
                    (x, 6.5 * x.powf(-0.25) * (sigma * z).exp(), sigma)
                })
                .collect();
            PowerLaw::fit(&points).unwrap().admits(-0.25)
        })
        .count();
    let coverage = covered as f64 / replicates as f64;
    assert!((0.93..=0.995).contains(&coverage), "coverage {coverage}");
    assert!(PowerLaw::fit(&exact[..2]).is_none());
    // Student's t: the table meets the expansion at 30 and falls to 1.96.
    assert!((student_t_975(30) - student_t_975(31)).abs() < 3e-3);
    assert!(student_t_975(5) > student_t_975(6) && (student_t_975(100_000) - 1.96).abs() < 1e-3);
}

/// At N = 100, `l^(2N)` underflows in the small-`l` bins and the
/// microstate count is ~1e131: `f_n(l)` stays a number (0 where no run
/// is), the log-space shell volume agrees with the direct one where
/// both are finite, and the profile's JSON reads back.
#[test]
fn f_of_l_stays_finite_at_n100() {
    for (dims, lo, hi) in [(12, 0.3, 0.4), (40, 0.9, 1.1), (200, 0.95, 1.0)] {
        let direct = (ball_volume(dims, hi) - ball_volume(dims, lo)).ln();
        let logs = ln_shell_volume(dims, lo, hi);
        assert!(
            (direct - logs).abs() < 1e-9 * direct.abs().max(1.0),
            "{dims}: {direct} vs {logs}"
        );
    }
    let options = ProfileOptions::default();
    let distances: Vec<f64> = (0..40).map(|k| 0.8 + 0.01 * k as f64).collect();
    let profile = Profile::method2(&distances, 40, 100, 200, 1.6e131, &options);
    assert!(
        profile
            .f
            .iter()
            .chain(&profile.f_err)
            .all(|v| v.is_finite())
    );
    assert_eq!(profile.f[0], 0.0);
    assert!(profile.f.iter().any(|&v| v > 0.0));
    let json = serde_json::to_string(&profile).unwrap();
    let back: Profile = serde_json::from_str(&json).unwrap();
    assert_eq!(back, profile);
    // A report written before this kept NaN as null: it still reads.
    let with_null = json.replacen("\"f\":[0.0", "\"f\":[null", 1);
    let old: Profile = serde_json::from_str(&with_null).unwrap();
    assert!(old.f[0].is_nan());
}
