//! Where the rattlers of one packing end up: every run of a census that
//! reached the packing, carried into the frame of the packing's reference
//! state (the inverse of its polarization's symmetry), so that the backbones
//! coincide and only the rattlers differ (the paper's Fig. "floater").

use serde::Serialize;

use crate::error::BasinsError;
use crate::model::Status;
use crate::model::classify::{Catalogue, Outcome, analyze};
use crate::model::symmetry::Symmetry;
use crate::study::census::CensusReport;
use crate::study::records::SampleRecord;

/// One run carried into the reference frame.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AlignedRun {
    /// Census sample index.
    pub index: u64,
    /// Final positions in the reference frame, in the run's own labels.
    pub positions: Vec<f64>,
    pub phi: f64,
    /// The run's rattler labels.
    pub rattlers: Vec<usize>,
}

/// The runs of one packing in its reference frame.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RattlerSnapshots {
    pub packing: usize,
    pub n: usize,
    /// Reference state (rattlers included) and its packing fraction.
    pub reference: Vec<f64>,
    pub phi_j: f64,
    /// Backbone labels of the reference state.
    pub backbone: Vec<usize>,
    pub runs: Vec<AlignedRun>,
    /// Runs of the packing in a polarization no symmetry explains (same
    /// spectrum, other positions): they have no frame to be drawn in.
    pub unexplained: usize,
    /// Largest distance of an aligned run's backbone disk from the nearest
    /// reference backbone disk of its size: near 0 (below the classification's
    /// position tolerance) when the alignment is right.
    pub max_backbone_offset: f64,
}

/// The inverse of `s` in the group of the square.
pub fn inverse(s: Symmetry) -> Symmetry {
    *Symmetry::ALL
        .iter()
        .find(|g| g.after(s) == Symmetry::Identity)
        .expect("every symmetry of the square has an inverse")
}

/// Classify `records` with `catalogue` (which grows with anything new) and
/// carry every run that reached `packing` into its reference frame.
pub fn rattler_snapshots(
    catalogue: &mut Catalogue,
    records: &[SampleRecord],
    packing: usize,
) -> Result<RattlerSnapshots, BasinsError> {
    let system = catalogue.system();
    let n = system.n();
    let entry = catalogue.packings.get(packing).ok_or_else(|| {
        BasinsError::invalid(format!(
            "the catalogue has no packing {packing} ({} packings)",
            catalogue.packings.len()
        ))
    })?;
    let (reference, phi_j, backbone) =
        (entry.reference.clone(), entry.phi_j, entry.backbone.clone());
    let mut runs = Vec::new();
    let mut unexplained = 0;
    let mut max_backbone_offset: f64 = 0.0;
    for record in records {
        if record.status != Status::Jammed || record.positions.len() != 2 * n {
            continue;
        }
        let analysis = analyze(&system, &record.positions, record.phi);
        let Outcome::Stable { microstate, .. } =
            catalogue.classify(&system, &record.positions, &analysis, record.phi)
        else {
            continue;
        };
        if microstate.packing != packing {
            continue;
        }
        let polarization = &catalogue.packings[packing].polarizations[microstate.polarization];
        let Some(symmetry) = polarization.symmetry else {
            unexplained += 1;
            continue;
        };
        let positions = inverse(symmetry).transform(&record.positions);
        for i in (0..n).filter(|&i| !analysis.rattler[i]) {
            let nearest = backbone
                .iter()
                .filter(|&&j| system.class_of(j) == system.class_of(i))
                .map(|&j| {
                    (positions[2 * i] - reference[2 * j])
                        .hypot(positions[2 * i + 1] - reference[2 * j + 1])
                })
                .fold(f64::INFINITY, f64::min);
            max_backbone_offset = max_backbone_offset.max(nearest);
        }
        runs.push(AlignedRun {
            index: record.index,
            positions,
            phi: record.phi,
            rattlers: (0..n).filter(|&i| analysis.rattler[i]).collect(),
        });
    }
    Ok(RattlerSnapshots {
        packing,
        n,
        reference,
        phi_j,
        backbone,
        runs,
        unexplained,
        max_backbone_offset,
    })
}

/// The census's most probable packing with at least one rattler.
pub fn most_probable_with_rattlers(census: &CensusReport) -> Option<usize> {
    census
        .distinct_packings
        .iter()
        .find(|p| p.rattlers > 0)
        .map(|p| p.id)
}
