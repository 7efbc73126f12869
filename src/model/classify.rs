//! Classification of final states (docs/model.md, "Classification of a final state"):
//! contacts, rattlers, the backbone's dynamical matrix, the MS test, distinct
//! packings by spectrum, polarizations, permutations and microstates.

use std::path::Path;

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use super::contact::{self, Contact};
use super::outcome::{RunResult, Status};
use super::symmetry::Symmetry;
use super::system::{Sizes, System};
use crate::error::BasinsError;

/// Eigenvalues below this fraction of the largest count as zero modes.
pub const ZERO_MODE: f64 = 1e-8;
/// Relative tolerance on sorted spectra for "the same distinct packing".
/// Tight: the jamming window alone moves a small eigenvalue by ~1e-6 (one
/// N = 6 packing split at 1.25e-6, while distinct ones differ by > 1e-2;
/// docs/model.md). Kept as the default because every published count here
/// uses it; [`Catalogue::with_spectrum_tol`] (`--spectrum-tol`) sets another,
/// and every report states the spread and separations that justify one.
pub const SPECTRUM_TOL: f64 = 1e-6;
/// Distance within which two backbone disks are "the same position".
pub const POSITION_TOL: f64 = 1e-6;
/// A disk with fewer contacts than this (walls count) is a rattler.
pub const MIN_CONTACTS: usize = 3;

/// What classification learns from a final state alone.
#[derive(Clone, Debug)]
pub struct Analysis {
    pub contacts: Vec<Contact>,
    /// `true` for disks removed as rattlers.
    pub rattler: Vec<bool>,
    /// Backbone labels, increasing.
    pub backbone: Vec<usize>,
    /// Backbone disks per size class (small, large).
    pub backbone_counts: [usize; 2],
    /// Sorted eigenvalues of the backbone's dynamical matrix.
    pub spectrum: Vec<f64>,
    /// All `2 N_b` eigenvalues above `ZERO_MODE` times the largest, `N_b > 0`.
    pub stable: bool,
}

impl Analysis {
    pub fn n_rattlers(&self) -> usize {
        self.rattler.iter().filter(|&&r| r).count()
    }
}

/// Diameters of `system` at packing fraction `phi`.
pub fn diameters(system: &System, phi: f64) -> Vec<f64> {
    let s = system.scale_for_phi(phi);
    system.relative_diameters().iter().map(|a| s * a).collect()
}

/// A jammed end state whose [`force_imbalance`] exceeds this is still
/// creeping. Measured on a 300-start N = 8 census (docs/accuracy.md,
/// "Creeping states"): relaxed end states at most 1.6e-4, creeping ones
/// 1.0e-2 to 6.8e-2; the threshold sits in the gap.
pub const CREEPING: f64 = 1e-3;

/// How far a state is from force balance: the largest net force on one disk
/// over the mean pair-contact force, and that disk. A jammed state that is
/// still creeping (a disk with two contacts that are not collinear, sliding
/// too slowly for `K/N` to reach `K_tol`) shows a few percent; a relaxed
/// packing, rounding. `None` without pair contacts.
pub fn force_imbalance(system: &System, positions: &[f64], phi: f64) -> Option<(f64, usize)> {
    let n = system.n();
    let sigma = diameters(system, phi);
    let mut f = vec![0.0; 2 * n];
    contact::forces(positions, &sigma, &mut f);
    let pair_forces: Vec<f64> = contact::contacts(positions, &sigma)
        .iter()
        .filter_map(|c| match *c {
            Contact::Pair { i, j } => {
                let d = (positions[2 * i] - positions[2 * j])
                    .hypot(positions[2 * i + 1] - positions[2 * j + 1]);
                let c = 0.5 * (sigma[i] + sigma[j]);
                Some((c - d) / (c * c))
            }
            Contact::Wall { .. } => None,
        })
        .collect();
    if pair_forces.is_empty() {
        return None;
    }
    let mean = pair_forces.iter().sum::<f64>() / pair_forces.len() as f64;
    (0..n)
        .map(|i| (f[2 * i].hypot(f[2 * i + 1]) / mean, i))
        .max_by(|a, b| a.0.total_cmp(&b.0))
}

/// Iterative rattler removal: drop disks with fewer than 3 contacts until none is left.
pub fn rattlers(n: usize, contacts: &[Contact]) -> Vec<bool> {
    let mut removed = vec![false; n];
    loop {
        let mut count = vec![0usize; n];
        for c in contacts {
            match *c {
                Contact::Pair { i, j } => {
                    if !removed[i] && !removed[j] {
                        count[i] += 1;
                        count[j] += 1;
                    }
                }
                Contact::Wall { i, .. } => {
                    if !removed[i] {
                        count[i] += 1;
                    }
                }
            }
        }
        let mut changed = false;
        for i in 0..n {
            if !removed[i] && count[i] < MIN_CONTACTS {
                removed[i] = true;
                changed = true;
            }
        }
        if !changed {
            return removed;
        }
    }
}

/// Contacts, rattlers, dynamical matrix and MS test of a final state.
///
/// The dynamical matrix counts only contacts within the backbone: a rattler
/// touching the backbone bears no load, and its contact stiffness `1/c^2` (which
/// does not vanish with the overlap) would otherwise split one packing into
/// several spectra depending on where its rattlers happened to stop. docs/model.md
/// says "the Hessian of V over the backbone's coordinates"; this is that
/// Hessian for the backbone alone, as its note on the code states.
pub fn analyze(system: &System, positions: &[f64], phi: f64) -> Analysis {
    let n = system.n();
    let sigma = diameters(system, phi);
    let contacts = contact::contacts(positions, &sigma);
    let rattler = rattlers(n, &contacts);
    let backbone: Vec<usize> = (0..n).filter(|&i| !rattler[i]).collect();
    let mut backbone_counts = [0usize; 2];
    for &i in &backbone {
        backbone_counts[system.class_of(i)] += 1;
    }
    let (spectrum, stable) = if backbone.is_empty() {
        (Vec::new(), false)
    } else {
        let dim = 2 * backbone.len();
        let h = contact::hessian(positions, &sigma, &backbone);
        let matrix = DMatrix::from_row_slice(dim, dim, &h);
        let mut spectrum: Vec<f64> = matrix.symmetric_eigenvalues().iter().copied().collect();
        spectrum.sort_by(f64::total_cmp);
        let largest = spectrum.last().copied().unwrap_or(0.0);
        let stable = largest > 0.0
            && spectrum
                .iter()
                .all(|&d| d.is_finite() && d > ZERO_MODE * largest);
        (spectrum, stable)
    };
    Analysis {
        contacts,
        rattler,
        backbone,
        backbone_counts,
        spectrum,
        stable,
    }
}

/// One polarization: a distinct image of the packing's reference state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Polarization {
    /// The first symmetry (docs/model.md's order) producing this image; `None` for an
    /// image met in a run that no symmetry of the reference explains (its
    /// spectrum matched within tolerance but its positions did not).
    pub symmetry: Option<Symmetry>,
    /// Positions of the image, label order of the reference state.
    pub image: Vec<f64>,
}

/// One distinct MS packing of the catalogue.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Packing {
    pub backbone_counts: [usize; 2],
    pub spectrum: Vec<f64>,
    pub phi_j: f64,
    pub n_rattlers: usize,
    /// Backbone labels of the reference state.
    pub backbone: Vec<usize>,
    /// Positions of the first state found (rattlers included).
    pub reference: Vec<f64>,
    pub polarizations: Vec<Polarization>,
    /// Label assignments seen: entry `k` of one permutation is the reference
    /// label whose image disk `k` sits on, or `-1` for a rattler.
    pub permutations: Vec<Vec<i32>>,
    /// The largest [`spectrum_distance`] from this packing's reference
    /// spectrum of a state classified into it: how far one packing's
    /// spectrum moves across its runs (0 in catalogues made before it was kept).
    #[serde(default)]
    pub spectrum_spread: f64,
}

/// A microstate: (packing, polarization, permutation) by number.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Microstate {
    pub packing: usize,
    pub polarization: usize,
    pub permutation: usize,
}

/// What the catalogue made of one final state.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Outcome {
    /// The run did not jam; no classification.
    NotJammed,
    /// Jammed, but with a zero mode or an empty backbone (a saddle state).
    Unstable,
    /// A mechanically stable packing.
    Stable {
        microstate: Microstate,
        /// Catalogue-wide microstate number.
        id: usize,
    },
}

impl Outcome {
    /// A category key: one per microstate, one for "unstable", one for
    /// "failed" (refinement and basin entropies compare outcomes by it).
    pub fn key(&self) -> u64 {
        match self {
            Outcome::Stable { id, .. } => *id as u64,
            Outcome::Unstable => u64::MAX - 1,
            Outcome::NotJammed => u64::MAX,
        }
    }

    pub fn microstate(&self) -> Option<(Microstate, usize)> {
        match *self {
            Outcome::Stable { microstate, id } => Some((microstate, id)),
            _ => None,
        }
    }
}

/// The growing list of distinct packings and microstates, shared by maps and
/// censuses so that they agree on numbers; saved and loaded as JSON.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Catalogue {
    pub n: usize,
    pub sizes: Sizes,
    pub packings: Vec<Packing>,
    pub microstates: Vec<Microstate>,
    /// Two backbones of the same composition are one packing when their
    /// [`spectrum_distance`] is below this ([`SPECTRUM_TOL`] by default).
    #[serde(default = "default_spectrum_tol")]
    pub spectrum_tol: f64,
}

fn default_spectrum_tol() -> f64 {
    SPECTRUM_TOL
}

/// The largest relative difference `|x - y| / y` between two sorted spectra,
/// eigenvalue by eigenvalue; infinite when their lengths differ.
pub fn spectrum_distance(a: &[f64], b: &[f64]) -> f64 {
    if a.len() != b.len() {
        return f64::INFINITY;
    }
    a.iter()
        .zip(b)
        .map(|(x, y)| ((x - y) / y).abs())
        .fold(0.0, f64::max)
}

/// Two packings of a catalogue whose spectra are closest, and how close.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SpectrumPair {
    pub packings: [usize; 2],
    pub distance: f64,
}

/// Match the backbone of `state` to the backbone disks of `image`, label class by
/// class; returns the assignment `state label -> image label` (rattlers `-1`).
fn match_backbone(
    system: &System,
    state: &[f64],
    state_backbone: &[usize],
    image: &[f64],
    image_backbone: &[usize],
) -> Option<Vec<i32>> {
    let mut assignment = vec![-1i32; system.n()];
    let mut used = vec![false; system.n()];
    for &i in state_backbone {
        let class = system.class_of(i);
        let (xi, yi) = (state[2 * i], state[2 * i + 1]);
        let found = image_backbone.iter().copied().find(|&j| {
            !used[j] && system.class_of(j) == class && {
                let (dx, dy) = (xi - image[2 * j], yi - image[2 * j + 1]);
                (dx * dx + dy * dy).sqrt() < POSITION_TOL
            }
        })?;
        used[found] = true;
        assignment[i] = found as i32;
    }
    Some(assignment)
}

impl Catalogue {
    pub fn new(system: &System) -> Self {
        Catalogue {
            n: system.n(),
            sizes: system.sizes(),
            packings: Vec::new(),
            microstates: Vec::new(),
            spectrum_tol: SPECTRUM_TOL,
        }
    }

    /// This empty catalogue with another tolerance for "the same packing";
    /// refused unless `0 < tol < 1` (a relative difference), or when the
    /// catalogue already holds packings classified at another tolerance.
    pub fn with_spectrum_tol(mut self, tol: f64) -> Result<Self, BasinsError> {
        if !(tol > 0.0 && tol < 1.0) {
            return Err(BasinsError::invalid(format!(
                "--spectrum-tol must be a relative tolerance in (0, 1), got {tol}"
            )));
        }
        if !self.packings.is_empty() && tol != self.spectrum_tol {
            return Err(BasinsError::invalid(format!(
                "the catalogue's {} packings were classified at spectrum tolerance {:e}, not {tol:e}: start a new catalogue to classify at another",
                self.packings.len(),
                self.spectrum_tol
            )));
        }
        self.spectrum_tol = tol;
        Ok(self)
    }

    /// The largest spread of one packing's spectrum across its runs.
    pub fn largest_spectrum_spread(&self) -> f64 {
        self.packings
            .iter()
            .map(|p| p.spectrum_spread)
            .fold(0.0, f64::max)
    }

    /// The `count` closest pairs of packings of the same backbone
    /// composition, closest first: with [`Catalogue::largest_spectrum_spread`],
    /// the gap a tolerance must fall in.
    pub fn closest_spectra(&self, count: usize) -> Vec<SpectrumPair> {
        let mut pairs = Vec::new();
        for (a, p) in self.packings.iter().enumerate() {
            for (b, q) in self.packings.iter().enumerate().skip(a + 1) {
                if p.backbone_counts == q.backbone_counts {
                    let distance = spectrum_distance(&p.spectrum, &q.spectrum);
                    if distance.is_finite() {
                        pairs.push(SpectrumPair {
                            packings: [a, b],
                            distance,
                        });
                    }
                }
            }
        }
        pairs.sort_by(|x, y| x.distance.total_cmp(&y.distance));
        pairs.truncate(count);
        pairs
    }

    pub fn system(&self) -> System {
        System::new(self.n, self.sizes).expect("catalogue holds a valid system")
    }

    /// Classify one final state, growing the catalogue with what is new.
    pub fn classify(
        &mut self,
        system: &System,
        positions: &[f64],
        analysis: &Analysis,
        phi: f64,
    ) -> Outcome {
        if !analysis.stable {
            return Outcome::Unstable;
        }
        let tol = self.spectrum_tol;
        let mut packing = self.packings.iter().position(|p| {
            p.backbone_counts == analysis.backbone_counts
                && spectrum_distance(&analysis.spectrum, &p.spectrum) < tol
        });
        if packing.is_none() {
            self.packings
                .push(new_packing(system, positions, analysis, phi));
            packing = Some(self.packings.len() - 1);
        }
        let packing = packing.unwrap();
        let entry = &mut self.packings[packing];
        entry.spectrum_spread = entry
            .spectrum_spread
            .max(spectrum_distance(&analysis.spectrum, &entry.spectrum));
        let found = entry.polarizations.iter().enumerate().find_map(|(k, pol)| {
            match_backbone(
                system,
                positions,
                &analysis.backbone,
                &pol.image,
                &entry.backbone,
            )
            .map(|assignment| (k, assignment))
        });
        let (polarization, assignment) = match found {
            Some(hit) => hit,
            None => {
                // Same spectrum, but no image of the reference: keep it as an
                // unexplained polarization rather than force a wrong match.
                entry.polarizations.push(Polarization {
                    symmetry: None,
                    image: positions.to_vec(),
                });
                let k = entry.polarizations.len() - 1;
                let assignment = match_backbone(
                    system,
                    positions,
                    &analysis.backbone,
                    positions,
                    &analysis.backbone,
                )
                .expect("a state matches itself");
                (k, assignment)
            }
        };
        let permutation = match entry.permutations.iter().position(|p| *p == assignment) {
            Some(k) => k,
            None => {
                entry.permutations.push(assignment);
                entry.permutations.len() - 1
            }
        };
        let microstate = Microstate {
            packing,
            polarization,
            permutation,
        };
        let id = match self.microstates.iter().position(|m| *m == microstate) {
            Some(k) => k,
            None => {
                self.microstates.push(microstate);
                self.microstates.len() - 1
            }
        };
        Outcome::Stable { microstate, id }
    }

    /// Join `other` into this catalogue: every microstate of `other`, in its
    /// order, is rebuilt as a state (its polarization's image, its disks on
    /// the image's labels, each rattler in a rattler cage of its size) and
    /// classified here by the same rule as a run's final state. Packings of
    /// `other` that match one here (same backbone composition, spectra
    /// within `spectrum_tol`) take its number; the rest are appended, so
    /// this catalogue's numbers never change. Refused, before anything
    /// changes, for another N, sizes or spectrum tolerance.
    pub fn merge(&mut self, other: &Catalogue) -> Result<Vec<MergedPacking>, BasinsError> {
        if (other.n, other.sizes) != (self.n, self.sizes) {
            return Err(BasinsError::invalid(format!(
                "cannot merge a catalogue of N = {} {} into one of N = {} {}",
                other.n, other.sizes, self.n, self.sizes
            )));
        }
        if other.spectrum_tol != self.spectrum_tol {
            return Err(BasinsError::invalid(format!(
                "cannot merge a catalogue classified at spectrum tolerance {:e} into one at {:e}: the same packing means another thing in each (classify both at one tolerance)",
                other.spectrum_tol, self.spectrum_tol
            )));
        }
        let system = self.system();
        let before = self.packings.len();
        let mut merged: Vec<Option<MergedPacking>> = vec![None; other.packings.len()];
        for m in &other.microstates {
            let packing = &other.packings[m.packing];
            let state = microstate_state(&system, packing, m)
                .map_err(|why| BasinsError::invalid(format!("packing {}: {why}", m.packing)))?;
            let analysis = analyze(&system, &state, packing.phi_j);
            let Outcome::Stable { microstate, .. } =
                self.classify(&system, &state, &analysis, packing.phi_j)
            else {
                return Err(BasinsError::invalid(format!(
                    "packing {} (polarization {}, permutation {}) is not stable when rebuilt: its catalogue does not hold a mechanically stable state",
                    m.packing, m.polarization, m.permutation
                )));
            };
            let entry = merged[m.packing].get_or_insert(MergedPacking {
                from: m.packing,
                into: microstate.packing,
                new: microstate.packing >= before,
            });
            if entry.into != microstate.packing {
                return Err(BasinsError::invalid(format!(
                    "packing {}'s microstates fall into packings {} and {} here: the spectrum tolerance does not separate them",
                    m.packing, entry.into, microstate.packing
                )));
            }
            self.packings[microstate.packing].spectrum_spread = self.packings[microstate.packing]
                .spectrum_spread
                .max(packing.spectrum_spread);
        }
        Ok(merged.into_iter().flatten().collect())
    }

    /// Number of polarizations of packing `p` explained by symmetries.
    pub fn symmetric_polarizations(&self, p: usize) -> usize {
        self.packings[p]
            .polarizations
            .iter()
            .filter(|pol| pol.symmetry.is_some())
            .count()
    }

    /// The paper's count of microstates: `sum_n P_pol_n N_s! N_l!`.
    pub fn microstates_by_formula(&self) -> f64 {
        let perms = self.system().label_permutations();
        (0..self.packings.len())
            .map(|p| self.symmetric_polarizations(p) as f64 * perms)
            .sum()
    }

    pub fn save(&self, path: &Path) -> Result<(), BasinsError> {
        let text =
            serde_json::to_string_pretty(self).map_err(|e| BasinsError::Format(e.to_string()))?;
        crate::output::write_bytes_atomic(path, text.as_bytes())
    }

    pub fn load(path: &Path) -> Result<Self, BasinsError> {
        let text = std::fs::read_to_string(path).map_err(|e| BasinsError::io(path, e))?;
        let catalogue: Catalogue = serde_json::from_str(&text).map_err(|e| BasinsError::Scene {
            path: path.to_path_buf(),
            message: format!("not a packing catalogue: {e}"),
        })?;
        catalogue.check().map_err(|message| BasinsError::Scene {
            path: path.to_path_buf(),
            message,
        })?;
        Ok(catalogue)
    }

    /// The catalogue at `path` if there is one (checked to be `system`'s),
    /// else a new one: how maps and censuses share packing numbers.
    pub fn load_for(path: Option<&Path>, system: &System) -> Result<Self, BasinsError> {
        match path {
            Some(p) if p.exists() => {
                let c = Catalogue::load(p)?;
                if c.n != system.n() || c.sizes != system.sizes() {
                    return Err(BasinsError::Scene {
                        path: p.to_path_buf(),
                        message: format!(
                            "catalogue is for N = {} {}, not N = {} {}",
                            c.n,
                            c.sizes,
                            system.n(),
                            system.sizes()
                        ),
                    });
                }
                Ok(c)
            }
            _ => Ok(Catalogue::new(system)),
        }
    }

    /// Whether a catalogue read from a file is one that classification can
    /// use: a valid system, and every label, position list and number in
    /// range, so that a catalogue edited by hand (or made for another N) is
    /// refused with the field that is wrong instead of panicking on an index
    /// while classifying or painting. The message names the field by its
    /// JSON path (`packings[2].backbone[1]`).
    pub fn check(&self) -> Result<(), String> {
        let system = System::new(self.n, self.sizes).map_err(|e| e.to_string())?;
        if !(self.spectrum_tol > 0.0 && self.spectrum_tol < 1.0) {
            return Err(format!(
                "spectrum_tol: {} is not a relative tolerance in (0, 1)",
                self.spectrum_tol
            ));
        }
        let n = self.n;
        let coordinates = |field: String, v: &[f64]| -> Result<(), String> {
            if v.len() != 2 * n {
                return Err(format!(
                    "{field}: {} coordinates, N = {n} needs {}",
                    v.len(),
                    2 * n
                ));
            }
            match v.iter().position(|c| !c.is_finite()) {
                Some(k) => Err(format!("{field}[{k}]: {} is not a finite number", v[k])),
                None => Ok(()),
            }
        };
        for (k, p) in self.packings.iter().enumerate() {
            let at = |field: &str| format!("packings[{k}].{field}");
            let mut counts = [0usize; 2];
            for (j, &label) in p.backbone.iter().enumerate() {
                if label >= n || (j > 0 && label <= p.backbone[j - 1]) {
                    return Err(format!(
                        "{}: label {label} is not a label 0..{n} above the one before it",
                        at(&format!("backbone[{j}]"))
                    ));
                }
                counts[system.class_of(label)] += 1;
            }
            if counts != p.backbone_counts {
                return Err(format!(
                    "{}: {:?}, but the backbone labels hold {counts:?}",
                    at("backbone_counts"),
                    p.backbone_counts
                ));
            }
            if p.n_rattlers != n - p.backbone.len() {
                return Err(format!(
                    "{}: {}, but N = {n} with {} backbone disks leaves {}",
                    at("n_rattlers"),
                    p.n_rattlers,
                    p.backbone.len(),
                    n - p.backbone.len()
                ));
            }
            if p.backbone.is_empty() || p.spectrum.len() != 2 * p.backbone.len() {
                return Err(format!(
                    "{}: {} eigenvalues for {} backbone disks (a stable packing has 2 per disk, and at least one disk)",
                    at("spectrum"),
                    p.spectrum.len(),
                    p.backbone.len()
                ));
            }
            if let Some(j) = p.spectrum.iter().position(|d| !(d.is_finite() && *d > 0.0)) {
                return Err(format!(
                    "{}: {} is not a positive eigenvalue (the packing is stable)",
                    at(&format!("spectrum[{j}]")),
                    p.spectrum[j]
                ));
            }
            if !(p.phi_j > 0.0 && p.phi_j < 1.0) {
                return Err(format!("{}: {} is not in (0, 1)", at("phi_j"), p.phi_j));
            }
            // The reference's own image comes first (`new_packing`): without
            // it `P_pol_n` is 0 and the census's `f_n(l)` divides by it.
            if p.polarizations
                .first()
                .is_none_or(|pol| pol.symmetry.is_none())
            {
                return Err(format!(
                    "{}: the first must be the reference's own image, with its symmetry",
                    at("polarizations")
                ));
            }
            coordinates(at("reference"), &p.reference)?;
            for (j, pol) in p.polarizations.iter().enumerate() {
                coordinates(at(&format!("polarizations[{j}].image")), &pol.image)?;
            }
            for (j, perm) in p.permutations.iter().enumerate() {
                let field = at(&format!("permutations[{j}]"));
                if perm.len() != n {
                    return Err(format!("{field}: {} labels, N = {n}", perm.len()));
                }
                if let Some(&bad) = perm.iter().find(|&&l| l < -1 || l >= n as i32) {
                    return Err(format!(
                        "{field}: {bad} is neither a label 0..{n} nor -1 (a rattler)"
                    ));
                }
            }
        }
        for (k, m) in self.microstates.iter().enumerate() {
            let field = format!("microstates[{k}]");
            let p = self.packings.get(m.packing).ok_or_else(|| {
                format!(
                    "{field}: packing {} does not exist ({} packings)",
                    m.packing,
                    self.packings.len()
                )
            })?;
            if m.polarization >= p.polarizations.len() || m.permutation >= p.permutations.len() {
                return Err(format!(
                    "{field}: polarization {} or permutation {} does not exist (packing {} has {} and {})",
                    m.polarization,
                    m.permutation,
                    m.packing,
                    p.polarizations.len(),
                    p.permutations.len()
                ));
            }
        }
        Ok(())
    }
}

/// A new distinct packing with its polarizations: the distinct images of the
/// reference under the 8 symmetries, up to relabeling, numbered by the first
/// symmetry that produces each.
fn new_packing(system: &System, positions: &[f64], analysis: &Analysis, phi: f64) -> Packing {
    let mut polarizations: Vec<Polarization> = Vec::new();
    for symmetry in Symmetry::ALL {
        let image = symmetry.transform(positions);
        let seen = polarizations.iter().any(|pol| {
            match_backbone(
                system,
                &image,
                &analysis.backbone,
                &pol.image,
                &analysis.backbone,
            )
            .is_some()
        });
        if !seen {
            polarizations.push(Polarization {
                symmetry: Some(symmetry),
                image,
            });
        }
    }
    Packing {
        backbone_counts: analysis.backbone_counts,
        spectrum: analysis.spectrum.clone(),
        phi_j: phi,
        n_rattlers: analysis.n_rattlers(),
        backbone: analysis.backbone.clone(),
        reference: positions.to_vec(),
        polarizations,
        permutations: Vec::new(),
        spectrum_spread: 0.0,
    }
}

/// Where one packing of a merged catalogue went ([`Catalogue::merge`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct MergedPacking {
    /// Its number in the catalogue merged in.
    pub from: usize,
    /// Its number in the joined catalogue.
    pub into: usize,
    /// Whether it was new there (appended) rather than matched.
    pub new: bool,
}

/// The final state of microstate `m` of `packing`: disk `d` on the image's
/// position of the reference label its permutation names, and each rattler
/// on the image's position of a reference rattler of its size class.
fn microstate_state(
    system: &System,
    packing: &Packing,
    m: &Microstate,
) -> Result<Vec<f64>, String> {
    let image = &packing
        .polarizations
        .get(m.polarization)
        .ok_or("its polarization does not exist")?
        .image;
    let permutation = packing
        .permutations
        .get(m.permutation)
        .ok_or("its permutation does not exist")?;
    let n = system.n();
    let mut cages: Vec<usize> = (0..n).filter(|l| !packing.backbone.contains(l)).collect();
    let mut state = vec![0.0; 2 * n];
    for d in 0..n {
        let label = match permutation[d] {
            -1 => {
                let at = cages
                    .iter()
                    .position(|&c| system.class_of(c) == system.class_of(d))
                    .ok_or("a rattler has no cage of its size")?;
                cages.remove(at)
            }
            l => l as usize,
        };
        state[2 * d] = image[2 * label];
        state[2 * d + 1] = image[2 * label + 1];
    }
    Ok(state)
}

/// Classify finished runs in batch order, growing `catalogue`.
pub fn classify_runs(
    catalogue: &mut Catalogue,
    runs: &[Option<RunResult>],
) -> Vec<(Outcome, Option<usize>)> {
    let system = catalogue.system();
    runs.iter()
        .map(|run| match run {
            Some(r) if r.status == Status::Jammed => {
                let analysis = analyze(&system, &r.positions, r.phi);
                let outcome = catalogue.classify(&system, &r.positions, &analysis, r.phi);
                (outcome, Some(analysis.n_rattlers()))
            }
            _ => (Outcome::NotJammed, None),
        })
        .collect()
}
