//! Method 1: shells of points at distance `l` around one microstate of a
//! packing, the share of each that returns to it, and the core radius
//! `l_c` and volume that follow.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::engine::{Batch, Control, Engine};
use crate::error::BasinsError;
use crate::model::Protocol;
use crate::model::classify::classify_runs;
use crate::model::classify::{Catalogue, Microstate, Outcome, analyze};

use super::volumes::core_volume;

/// One shell of Method 1.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Shell {
    pub l: f64,
    /// Points drawn on the shell.
    pub points: usize,
    /// Points inside the box (the rest count as not returning, unsimulated).
    pub inside: usize,
    /// Points that reached the packing's microstate.
    pub returned: usize,
    /// `f_n(l) = returned / points`.
    pub f: f64,
    /// Binomial standard error of `f`.
    pub f_err: f64,
}

/// Method 1 around one microstate of a packing.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Method1 {
    pub packing: usize,
    pub microstate: Microstate,
    pub n: usize,
    pub protocol: Protocol,
    pub seed: u64,
    pub backend: String,
    pub shells: Vec<Shell>,
    /// Core size: the largest sampled `l` below which every shell returned fully.
    pub l_c: Option<f64>,
    /// Core volume `pi^N l_c^(2N) / Gamma(N + 1)`.
    pub v_c: Option<f64>,
}

/// Method 1 results of several runs (`basins profile --json`, each over a
/// group of one catalogue's packings, so that a long run is kept group by
/// group), joined for one figure: each packing once, and every run at one
/// setting (N, protocol, points a shell), since a fit across settings would
/// mix biases. `parts` are (where it came from, its results).
pub fn join_method1(parts: Vec<(String, Vec<Method1>)>) -> Result<Vec<Method1>, BasinsError> {
    let setting = |m: &Method1| (m.n, m.protocol, m.shells.first().map(|s| s.points));
    let mut joined: Vec<Method1> = Vec::new();
    for (source, part) in parts {
        for m in part {
            if let Some(first) = joined.first()
                && setting(first) != setting(&m)
            {
                return Err(BasinsError::invalid(format!(
                    "{source}: packing {} ran at another N, protocol or point count than packing {}; join runs of one setting",
                    m.packing, first.packing
                )));
            }
            if joined.iter().any(|o| o.packing == m.packing) {
                return Err(BasinsError::invalid(format!(
                    "packing {} is in more than one Method 1 file ({source})",
                    m.packing
                )));
            }
            joined.push(m);
        }
    }
    Ok(joined)
}

/// A point uniform on the sphere of radius `l` about `centre` (Gaussian
/// direction, normalised); stream `(seed, shell, index)`.
pub fn shell_point(centre: &[f64], l: f64, seed: u64, shell: u64, index: u64) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ shell.wrapping_mul(0x9E37_79B9_7F4A_7C15));
    rng.set_stream(index);
    let g: Vec<f64> = (0..centre.len())
        .map(|_| {
            // Box-Muller: two uniforms per normal keeps the stream simple.
            let u1: f64 = 1.0 - rng.random::<f64>();
            let u2: f64 = rng.random::<f64>();
            (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
        })
        .collect();
    let norm = g.iter().map(|x| x * x).sum::<f64>().sqrt();
    centre
        .iter()
        .zip(&g)
        .map(|(c, x)| c + l * x / norm)
        .collect()
}

/// The reference state of `packing` and the microstate it classifies as:
/// what Method 1's runs must return to.
pub(crate) fn method1_target(
    catalogue: &mut Catalogue,
    packing: usize,
) -> Result<(Vec<f64>, Microstate), BasinsError> {
    let system = catalogue.system();
    let entry = catalogue.packings.get(packing).ok_or_else(|| {
        BasinsError::invalid(format!(
            "the catalogue has no packing {packing} ({} packings)",
            catalogue.packings.len()
        ))
    })?;
    let (reference, phi) = (entry.reference.clone(), entry.phi_j);
    match catalogue.classify(&system, &reference, &analyze(&system, &reference, phi), phi) {
        Outcome::Stable { microstate, .. } => Ok((reference, microstate)),
        other => Err(BasinsError::invalid(format!(
            "packing {packing}'s reference state classifies as {other:?}"
        ))),
    }
}

fn check_radii(radii: &[f64]) -> Result<(), BasinsError> {
    match radii.iter().find(|l| !l.is_finite() || **l <= 0.0) {
        Some(bad) => Err(BasinsError::invalid(format!(
            "radius {bad} is not a positive finite number"
        ))),
        None => Ok(()),
    }
}

/// The `points` starts of shell number `shell` (radius `l`) that lie in the
/// box, flattened; the rest count as not returning and are never run.
pub(crate) fn shell_starts(
    reference: &[f64],
    l: f64,
    seed: u64,
    shell: usize,
    points: usize,
) -> Vec<f64> {
    (0..points as u64)
        .map(|i| shell_point(reference, l, seed, shell as u64, i))
        .filter(|p| p.iter().all(|c| (0.0..=1.0).contains(c)))
        .flatten()
        .collect()
}

fn shell_of(l: f64, points: usize, inside: usize, returned: usize) -> Shell {
    let f = returned as f64 / points.max(1) as f64;
    Shell {
        l,
        points,
        inside,
        returned,
        f,
        f_err: (f * (1.0 - f) / points.max(1) as f64).sqrt(),
    }
}

/// Runs of `runs` that reached `target`; `None` when the engine was interrupted.
fn returned_to(
    catalogue: &mut Catalogue,
    runs: &[Option<crate::model::RunResult>],
    target: Microstate,
) -> Option<usize> {
    if runs.iter().any(Option::is_none) {
        return None;
    }
    Some(
        classify_runs(catalogue, runs)
            .iter()
            .filter(
                |(o, _)| matches!(o, Outcome::Stable { microstate, .. } if *microstate == target),
            )
            .count(),
    )
}

#[allow(clippy::too_many_arguments)]
fn method1_result(
    packing: usize,
    target: Microstate,
    n: usize,
    protocol: &Protocol,
    seed: u64,
    engine: &dyn Engine,
    shells: Vec<Shell>,
) -> Method1 {
    let mut sorted: Vec<&Shell> = shells.iter().collect();
    sorted.sort_by(|a, b| a.l.total_cmp(&b.l));
    let l_c = sorted
        .iter()
        .take_while(|s| s.returned == s.points && s.points > 0)
        .last()
        .map(|s| s.l);
    Method1 {
        packing,
        microstate: target,
        n,
        protocol: *protocol,
        seed,
        backend: engine.describe(),
        shells,
        l_c,
        v_c: l_c.map(|l| core_volume(n, l)),
    }
}

/// Method 1: `points` starts on each shell of `radii` around the reference
/// state of `packing`; the fraction that returns to its microstate. Shell
/// `s` draws its points from stream `(seed, s)`, `s` its place in `radii`.
#[allow(clippy::too_many_arguments)]
pub fn method1(
    catalogue: &mut Catalogue,
    packing: usize,
    radii: &[f64],
    points: usize,
    seed: u64,
    protocol: &Protocol,
    engine: &dyn Engine,
    control: &Control,
) -> Result<Method1, BasinsError> {
    protocol.validate()?;
    let system = catalogue.system();
    let (reference, target) = method1_target(catalogue, packing)?;
    check_radii(radii)?;
    let mut shells = Vec::new();
    for (s, &l) in radii.iter().enumerate() {
        let initial = shell_starts(&reference, l, seed, s, points);
        let batch = Batch {
            system: &system,
            protocol,
            initial: &initial,
        };
        let runs = engine.run(&batch, control)?;
        let returned = returned_to(catalogue, &runs, target).ok_or(BasinsError::Interrupted)?;
        shells.push(shell_of(l, points, runs.len(), returned));
    }
    Ok(method1_result(
        packing,
        target,
        system.n(),
        protocol,
        seed,
        engine,
        shells,
    ))
}

/// Method 1 up to the core only, for Fig. 4: the shells of `radii` in
/// increasing order, each packing stopping at its first shell that does not
/// fully return (larger shells cannot change `l_c`). One engine batch per
/// radius holds every packing still in its core, so the batches stay wide
/// however few points a shell has. Shell `s` of the sorted radii draws from
/// stream `(seed, s)`, as [`method1`] does with the same radii in that order,
/// so each result is a prefix of [`method1`]'s.
#[allow(clippy::too_many_arguments)]
pub fn method1_cores(
    catalogue: &mut Catalogue,
    packings: &[usize],
    radii: &[f64],
    points: usize,
    seed: u64,
    protocol: &Protocol,
    engine: &dyn Engine,
    control: &Control,
) -> Result<Vec<Method1>, BasinsError> {
    protocol.validate()?;
    check_radii(radii)?;
    let system = catalogue.system();
    let mut sorted = radii.to_vec();
    sorted.sort_by(f64::total_cmp);
    let mut targets = Vec::with_capacity(packings.len());
    for &p in packings {
        targets.push(method1_target(catalogue, p)?);
    }
    let mut shells: Vec<Vec<Shell>> = vec![Vec::new(); packings.len()];
    let mut in_core = vec![true; packings.len()];
    for (s, &l) in sorted.iter().enumerate() {
        let active: Vec<usize> = (0..packings.len()).filter(|&k| in_core[k]).collect();
        if active.is_empty() {
            break;
        }
        let starts: Vec<Vec<f64>> = active
            .iter()
            .map(|&k| shell_starts(&targets[k].0, l, seed, s, points))
            .collect();
        let initial: Vec<f64> = starts.iter().flatten().copied().collect();
        let batch = Batch {
            system: &system,
            protocol,
            initial: &initial,
        };
        let runs = engine.run(&batch, control)?;
        let mut offset = 0;
        for (&k, own) in active.iter().zip(&starts) {
            let count = own.len() / (2 * system.n());
            let mine = &runs[offset..offset + count];
            offset += count;
            let returned =
                returned_to(catalogue, mine, targets[k].1).ok_or(BasinsError::Interrupted)?;
            in_core[k] = returned == points && points > 0;
            shells[k].push(shell_of(l, points, count, returned));
        }
    }
    Ok(packings
        .iter()
        .zip(targets)
        .zip(shells)
        .map(|((&p, (_, target)), shells)| {
            method1_result(p, target, system.n(), protocol, seed, engine, shells)
        })
        .collect())
}
