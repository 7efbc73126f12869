use super::fractions::{Band, Fractions};
use super::tipping::Tipping;
use super::*;
use crate::model::System;
use crate::model::protocol::fields::Value;

#[test]
fn vary_reads_lists_and_ranges_and_refuses_what_a_field_cannot_take() {
    let v = Vary::parse("b_tilde=0.01,0.1,1,10").unwrap();
    assert_eq!(v.field.name, "b_tilde");
    assert_eq!(v.values, [0.01, 0.1, 1.0, 10.0].map(Value::Real));
    assert_eq!(v.describe(), "b_tilde=0.01,0.1,1,10");
    assert_eq!(Vary::parse(&v.describe()).unwrap(), v);
    let log = Vary::parse("b-tilde=log:0.01:10:7").unwrap();
    let got: Vec<f64> = log.values.iter().map(|v| v.as_f64()).collect();
    assert_eq!(got, [0.01, 0.03162, 0.1, 0.3162, 1.0, 3.162, 10.0]);
    let lin = Vary::parse("dphi=lin:0.001:0.004:4").unwrap();
    let got: Vec<f64> = lin.values.iter().map(|v| v.as_f64()).collect();
    for (g, want) in got.iter().zip([0.001, 0.002, 0.003, 0.004]) {
        assert!((g - want).abs() < 1e-15, "{g} against {want}");
    }
    let counts = Vary::parse("saddle_retries=lin:1:3:3").unwrap();
    assert_eq!(counts.values, [1, 2, 3].map(Value::Count));
    for (bad, says) in [
        ("b_tilde", "expected FIELD=VALUES"),
        ("damping=1,2", "no protocol field named 'damping'"),
        ("b_tilde=1,x", "'x' is not a number"),
        ("b_tilde=1,-2", "must be positive"),
        ("dphi=0.5", "is above 0.1"),
        ("b_tilde=log:0:1:3", "above 0"),
        ("b_tilde=lin:1:2", "lin:START:END:COUNT"),
        ("b_tilde=lin:1:2:0", "COUNT '0'"),
        ("b_tilde=lin:1:inf:3", "not a finite number"),
    ] {
        let err = Vary::parse(bad).unwrap_err().to_string();
        assert!(err.contains(says), "{bad}: {err}");
    }
}

#[test]
fn classification_order_depends_on_the_values_only() {
    let v = Vary::parse("b_tilde=10,0.1,1,0.1").unwrap();
    assert_eq!(v.classification_order(), [1, 3, 2, 0]);
    let sorted = Vary::parse("b_tilde=0.1,0.1,1,10").unwrap();
    let values = |v: &Vary| -> Vec<f64> {
        v.classification_order()
            .iter()
            .map(|&k| v.values[k].as_f64())
            .collect()
    };
    assert_eq!(values(&v), values(&sorted));
}

fn label(class: Option<Class>, determined: Option<bool>) -> StartLabel {
    StartLabel { class, determined }
}

fn series_of(labels: Vec<Vec<StartLabel>>, sampled: bool) -> Series {
    let values = (0..labels.len())
        .map(|k| Value::Real(k as f64 + 1.0))
        .collect();
    Series {
        vary: Vary::new("b_tilde", values).unwrap(),
        level: Level::Microstate,
        labels,
        sampled,
        catalogue: Catalogue::new(&System::new(3, crate::model::Sizes::Mono).unwrap()),
    }
}

#[test]
fn tipping_rows_sum_to_one_and_leave_out_the_undetermined() {
    use Class::*;
    let a = vec![
        label(Some(State(0)), Some(true)),
        label(Some(State(0)), Some(true)),
        label(Some(State(0)), Some(true)),
        label(Some(State(1)), Some(true)),
        label(Some(State(1)), Some(false)),
        label(None, None),
        label(Some(Unstable), Some(true)),
    ];
    let b = vec![
        label(Some(State(0)), Some(true)),
        label(Some(State(2)), Some(true)),
        label(Some(State(2)), Some(true)),
        label(Some(State(0)), Some(true)),
        label(Some(State(1)), Some(true)),
        label(Some(State(1)), Some(true)),
        label(Some(State(2)), Some(true)),
    ];
    let t = Tipping::between(
        "b_tilde",
        (0, "1".into()),
        (1, "2".into()),
        &a,
        &b,
        Level::Microstate,
    )
    .unwrap();
    assert_eq!(t.classes, [State(0), State(1), State(2), Unstable]);
    assert_eq!((t.counted, t.undetermined, t.not_run), (5, 1, 1));
    assert!(t.determinacy_known);
    assert_eq!(t.counts[0], [1, 0, 2, 0]);
    assert_eq!(t.fraction(0, 2), Some(2.0 / 3.0));
    assert_eq!(t.fraction(1, 0), Some(1.0));
    assert_eq!(
        t.fraction(2, 2),
        None,
        "state 2 is not met at the first value"
    );
    for i in 0..t.classes.len() {
        if t.row_total(i) > 0 {
            let sum: f64 = (0..t.classes.len())
                .map(|j| t.fraction(i, j).unwrap())
                .sum();
            assert!((sum - 1.0).abs() < 1e-12);
        }
    }
    assert!((t.kept() - 1.0 / 5.0).abs() < 1e-12);
    let mut csv = Vec::new();
    t.write_csv_to(&mut csv).unwrap();
    let csv = String::from_utf8(csv).unwrap();
    assert!(
        csv.contains("microstate 0,microstate 2,2,0.6666666666666666"),
        "{csv}"
    );
    assert!(csv.contains("unstable,microstate 2,1,1"), "{csv}");
}

#[test]
fn equal_labels_give_identity_matrices_and_flat_fractions() {
    use Class::*;
    let one = vec![
        label(Some(State(3)), None),
        label(Some(State(1)), None),
        label(Some(Failed), None),
        label(Some(State(1)), None),
    ];
    let series = series_of(vec![one.clone(), one.clone(), one], true);
    for t in Tipping::neighbours(&series) {
        assert!(!t.determinacy_known);
        for i in 0..t.classes.len() {
            for j in 0..t.classes.len() {
                assert_eq!(t.fraction(i, j), Some(if i == j { 1.0 } else { 0.0 }));
            }
        }
    }
    let f = Fractions::of(&series);
    assert_eq!(
        f.bands,
        [
            Band::Class(State(1)),
            Band::Class(State(3)),
            Band::Class(Failed)
        ]
    );
    for k in 0..3 {
        assert_eq!(f.fraction(k, Band::Class(State(1))), 0.5);
        assert_eq!(f.shares[k], f.shares[0]);
    }
    assert!(f.appears.is_empty() && f.vanishes.is_empty());
    let ci = f.shares[0][0].ci.unwrap();
    assert!(ci[0] < 0.5 && ci[1] > 0.5, "{ci:?}");
}

#[test]
fn fractions_band_the_undetermined_and_mark_what_appears_and_vanishes() {
    use Class::*;
    let series = series_of(
        vec![
            vec![
                label(Some(State(0)), Some(true)),
                label(Some(State(0)), Some(false)),
                label(Some(State(1)), Some(true)),
            ],
            vec![
                label(Some(State(0)), Some(true)),
                label(Some(State(2)), Some(true)),
                label(Some(State(2)), Some(true)),
            ],
        ],
        false,
    );
    let f = Fractions::of(&series);
    assert_eq!(f.fraction(0, Band::Undetermined), 1.0 / 3.0);
    assert_eq!(f.fraction(0, Band::Class(State(0))), 1.0 / 3.0);
    assert_eq!(f.fraction(1, Band::Class(State(2))), 2.0 / 3.0);
    assert_eq!(f.fraction(1, Band::Undetermined), 0.0);
    assert!(
        f.shares[0].iter().all(|s| s.ci.is_none()),
        "a grid has no interval"
    );
    for k in 0..2 {
        let total: f64 = f.shares[k].iter().map(|s| s.fraction).sum();
        assert!((total - 1.0).abs() < 1e-12);
    }
    assert_eq!(
        f.appears,
        [fractions::Change {
            class: State(2),
            at: 1
        }]
    );
    assert_eq!(
        f.vanishes,
        [fractions::Change {
            class: State(1),
            at: 1
        }]
    );
    let mut csv = Vec::new();
    f.write_csv_to(&mut csv).unwrap();
    let csv = String::from_utf8(csv).unwrap();
    assert!(csv.starts_with("index,b_tilde,band,id,count,fraction,ci_lo,ci_hi\n"));
    assert!(
        csv.contains("0,1,undetermined,,1,0.3333333333333333,,\n"),
        "{csv}"
    );
    assert!(
        csv.contains("1,2,microstate,2,2,0.6666666666666666,,\n"),
        "{csv}"
    );
}
