//! Merges of census shards: any parts are merged exactly or refused.

use super::*;

/// One part of a merge: which spec its header holds, which shard, which
/// samples (by index; an index past the census is out of range).
#[derive(Clone, Debug)]
pub(crate) struct Part {
    pub(crate) spec: usize,
    pub(crate) shard: (u32, u32),
    pub(crate) indices: Vec<u64>,
}

pub(crate) fn part() -> impl Strategy<Value = Part> {
    (
        prop_oneof![4 => Just(0usize), 1 => 1usize..4],
        prop_oneof![3 => Just((0u32, 1u32)), 1 => (0u32..3, 1u32..4)],
        prop::collection::vec(0u64..(SAMPLES + 3), 0..10),
    )
        .prop_map(|(spec, shard, indices)| Part {
            spec,
            shard,
            indices,
        })
}

pub(crate) fn merge_specs() -> [CensusSpec; 4] {
    let base = census_spec(5);
    [
        base,
        census_spec(6),
        CensusSpec {
            samples: SAMPLES + 1,
            ..base
        },
        CensusSpec {
            protocol: Preset::Quick.protocol(),
            ..base
        },
    ]
}

#[test]
fn merges_of_any_parts_are_exact_or_refused() {
    let f = fixtures();
    let specs = merge_specs();
    let (_, accepted) = counted(
        "merge: parts",
        400,
        prop::collection::vec(part(), 0..4),
        |parts| {
            // Write each part as a file, as shards would.
            let mut read = Vec::new();
            let mut files_ok = true;
            for p in &parts {
                let header = RecordsHeader {
                    format: "basins-census-records/1".into(),
                    spec: specs[p.spec],
                    shard: Shard {
                        index: p.shard.0,
                        count: p.shard.1,
                    },
                };
                let mut text = serde_json::to_string(&header).unwrap() + "\n";
                for &i in &p.indices {
                    // Sample `i`'s record (an index past the fixture's
                    // samples reuses a record under the wrong index).
                    let mut r = f.census_records[(i % SAMPLES) as usize].clone();
                    r.index = i;
                    text += &(serde_json::to_string(&r).unwrap() + "\n");
                }
                let path = fresh("part.jsonl");
                std::fs::write(&path, text).unwrap();
                let result = read_records(&path);
                let _ = std::fs::remove_file(&path);
                // A file is refused exactly when its header or a record
                // does not fit: a shard beyond its count, an index outside
                // the shard, an index twice.
                let shard_ok = p.shard.0 < p.shard.1;
                let range = header.shard.range(header.spec.samples);
                let unique: BTreeSet<u64> = p.indices.iter().copied().collect();
                let expect_ok = shard_ok
                    && unique.len() == p.indices.len()
                    && p.indices.iter().all(|i| range.contains(i));
                match result {
                    Ok(part) => {
                        prop_assert!(expect_ok, "{:?} read", p);
                        read.push(part);
                    }
                    Err(e) => {
                        prop_assert!(!expect_ok, "{:?}: {}", p, e);
                        prop_assert!(e.to_string().contains(": line "), "{}", e);
                        files_ok = false;
                    }
                }
            }
            if !files_ok {
                return Ok(false);
            }
            let same_spec = parts.iter().all(|p| p.spec == parts[0].spec);
            let mut all = Vec::new();
            for p in &parts {
                all.extend(p.indices.iter().copied());
            }
            let union: BTreeSet<u64> = all.iter().copied().collect();
            let expect_ok = !parts.is_empty() && same_spec && union.len() == all.len();
            match merge_records(read) {
                Ok((spec, merged)) => {
                    prop_assert!(expect_ok, "{:?} merged", parts);
                    prop_assert_eq!(spec, specs[parts[0].spec]);
                    let indices: Vec<u64> = merged.iter().map(|r| r.index).collect();
                    prop_assert_eq!(indices, union.iter().copied().collect::<Vec<_>>());
                    let complete = merged.len() as u64 == spec.samples;
                    let mut catalogue = Catalogue::new(&spec.system().unwrap());
                    match report(&spec, &merged, &mut catalogue, &ProfileOptions::default()) {
                        Ok(r) => {
                            prop_assert!(complete);
                            prop_assert_eq!(r.samples as u64, spec.samples);
                            assert_finite_report(&r)?;
                        }
                        Err(e) => prop_assert!(!complete, "{}", e),
                    }
                    Ok(true)
                }
                Err(e) => {
                    prop_assert!(!expect_ok, "{:?}: {}", parts, e);
                    Ok(false)
                }
            }
        },
    );
    assert!(accepted > 0);
}
