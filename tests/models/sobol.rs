//! The Sobol' estimators against SALib (tests/reference/sobol_reference.json, produced by
//! tests/reference/sobol_reference.py): on the same A and B matrices, the same responses and the
//! same first-order and total indices, ungrouped and grouped.

use quadmc::stats::sobol::{self, Block, Bootstrap, PickFreeze, analytic};
use serde_json::Value;

fn reference() -> Value {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/reference/sobol_reference.json"
    ))
    .unwrap();
    serde_json::from_str(&text).unwrap()
}

fn numbers(v: &Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
}

#[test]
fn indices_agree_with_salib_on_the_same_matrices() {
    let r = reference();
    let cases = r["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 3);
    for case in cases {
        let name = case["name"].as_str().unwrap();
        let a: Vec<Vec<f64>> = case["a"].as_array().unwrap().iter().map(numbers).collect();
        let b: Vec<Vec<f64>> = case["b"].as_array().unwrap().iter().map(numbers).collect();
        let groups: Vec<Vec<usize>> = case["groups"]
            .as_array()
            .unwrap()
            .iter()
            .map(|g| numbers(g).into_iter().map(|c| c as usize).collect())
            .collect();
        let f = |u: &[f64]| match name {
            "ishigami" => analytic::ishigami(u, 7.0, 0.1),
            _ => analytic::g_function(u, &[0.0, 1.0, 4.5, 9.0, 99.0, 99.0, 99.0, 99.0]),
        };
        // The points quadmc builds from A and B give SALib's responses.
        let y = numbers(&case["y"]);
        let mut ours = Vec::new();
        for (ra, rb) in a.iter().zip(&b) {
            for block in Block::of_row(groups.len()) {
                ours.push(f(&sobol::point(ra, rb, block, &groups)));
            }
        }
        assert_eq!(ours.len(), y.len(), "{name}: N (g + 2) points");
        for (i, (o, s)) in ours.iter().zip(&y).enumerate() {
            assert!((o - s).abs() <= 1e-12 * s.abs().max(1.0), "{name} y[{i}]: {o} vs {s}");
        }
        let boot = Bootstrap {
            resamples: 100,
            confidence: 0.95,
            seed: 1,
        };
        let got = sobol::indices(&PickFreeze::from_rows(&y, groups.len()), boot).unwrap();
        for (what, ours, theirs) in [
            ("S1", &got.s1, numbers(&case["s1"])),
            ("ST", &got.st, numbers(&case["st"])),
        ] {
            assert_eq!(ours.len(), theirs.len());
            for (i, (o, t)) in ours.iter().zip(&theirs).enumerate() {
                assert!((o - t).abs() <= 1e-12, "{name} {what}[{i}]: {o} vs SALib {t}");
            }
        }
    }
}
