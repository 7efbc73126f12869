//! Valid files made by real runs (a census, a map, a catalogue), once per
//! test binary: what the edits start from.

use super::*;

/// N = 3 monodisperse everywhere, so one catalogue fits the census and the map.
pub(crate) const N: usize = 3;
pub(crate) const SAMPLES: u64 = 8;

pub(crate) fn census_spec(seed: u64) -> CensusSpec {
    CensusSpec {
        n: N,
        sizes: Sizes::Mono,
        protocol: Preset::Survey.protocol(),
        samples: SAMPLES,
        seed,
        nudges: 0,
    }
}

pub(crate) fn map_scene() -> Scene {
    let system = basins::model::System::new(N, Sizes::Mono).unwrap();
    Scene {
        title: "fuzz".into(),
        system,
        protocol: Preset::Quick.protocol(),
        slice: Slice {
            free: 0,
            partners: vec![[0.2, 0.6], [0.45, 0.85]],
            window: [0.0, 1.0, 0.0, 1.0],
            width: 3,
            height: 2,
            nudges: 0,
        },
        view: Default::default(),
    }
}

/// Valid files made by real runs, once per test binary.
pub(crate) struct Fixtures {
    pub(crate) census_text: Vec<u8>,
    /// Records lines (no header) of a census with another seed.
    pub(crate) foreign_lines: Vec<Vec<u8>>,
    pub(crate) census_records: Vec<SampleRecord>,
    pub(crate) map_text: Vec<u8>,
    pub(crate) catalogue_text: String,
    /// Tokens that the mutations put in place of a JSON value.
    pub(crate) tokens: Vec<String>,
}

pub(crate) fn run_census_file(spec: &CensusSpec, shard: Shard) -> (Vec<u8>, Vec<SampleRecord>) {
    let path = fresh("census.jsonl");
    let (mut writer, _) = open_records(&path, spec, shard).unwrap();
    let (cancel, progress) = control();
    let control = Control {
        progress: &progress,
        cancel: &cancel,
    };
    let records = run_samples(
        spec,
        shard.range(spec.samples),
        &BTreeSet::new(),
        3,
        &CpuEngine::default(),
        &control,
        &mut |b| writer.append(b),
    )
    .unwrap();
    (std::fs::read(&path).unwrap(), records)
}

pub(crate) fn fixtures() -> &'static Fixtures {
    static F: OnceLock<Fixtures> = OnceLock::new();
    F.get_or_init(|| {
        let spec = census_spec(5);
        let (census_text, census_records) = run_census_file(&spec, Shard::WHOLE);
        let (foreign, _) = run_census_file(&census_spec(6), Shard::WHOLE);
        let foreign_lines = lines(&foreign)[1..].to_vec();
        let scene = map_scene();
        let map_path = fresh("map.jsonl");
        let (cancel, progress) = control();
        let control = Control {
            progress: &progress,
            cancel: &cancel,
        };
        let map = compute_map_resumable(
            &scene,
            &CpuEngine::default(),
            Catalogue::new(&scene.system),
            &control,
            &MapRun {
                records: Some(&map_path),
                batch: 2,
                resumed: None,
                ..Default::default()
            },
        )
        .unwrap();
        let mut catalogue = map.catalogue.clone();
        let census = report(
            &spec,
            &census_records,
            &mut catalogue,
            &ProfileOptions::default(),
        )
        .unwrap();
        assert!(
            census.distinct_packings.len() + map.summary().packings > 0,
            "the fixtures found no packing: the catalogue would be empty"
        );
        let mut tokens: Vec<String> = [
            "NaN",
            "Infinity",
            "-Infinity",
            "null",
            "\"NaN\"",
            "\"inf\"",
            "\"-inf\"",
            "\"nan\"",
            "1e999",
            "-1e999",
            "1e308",
            "-1e308",
            "1.7976931348623157e308",
            "5e-324",
            "2.2250738585072014e-308",
            "-0.0",
            "0",
            "-1",
            "0.5",
            "1.0000000000000002",
            "2",
            "3",
            "7",
            "8",
            "100",
            "4294967296",
            "18446744073709551615",
            "18446744073709551616",
            "1e20",
            "[]",
            "{}",
            "\"\"",
            "true",
            "\"mono\"",
            "\"bi\"",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        tokens.extend(
            Status::ALL
                .iter()
                .map(|s| serde_json::to_string(s).unwrap()),
        );
        Fixtures {
            census_text,
            foreign_lines,
            census_records,
            map_text: std::fs::read(&map_path).unwrap(),
            catalogue_text: serde_json::to_string_pretty(&catalogue).unwrap(),
            tokens,
        }
    })
}

/// Lines with their newline.
pub(crate) fn lines(text: &[u8]) -> Vec<Vec<u8>> {
    text.split_inclusive(|&b| b == b'\n')
        .map(<[u8]>::to_vec)
        .collect()
}
