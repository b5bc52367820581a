//! Mutated campaign files never crash or hang the tool: a few hundred mutants of the bundled
//! campaigns (fixed seed), each validated by `quadmc validate`, must end with exit 0 (valid) or 2
//! (an input error), never a panic (101), a signal or a hang; and a valid mutant flies: a few of
//! them, run with 4 samples, end with exit 0 and their outputs, or exit 2 with nothing written.

use std::path::PathBuf;
use std::time::Duration;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

const MUTANTS: usize = 500;

/// Valid mutants flown (each draws its report: seconds apiece).
const FLOWN: usize = 8;

/// Values that have broken parsers and validators before.
const HOSTILE: [&str; 20] = [
    "0",
    "-1",
    "-5",
    "1e308",
    "-1e308",
    "nan",
    "inf",
    "-inf",
    "18446744073709551615",
    "9223372036854775807",
    "1e-308",
    "\"\"",
    "\"..\"",
    "[]",
    "{}",
    "true",
    "\"x\"",
    "[1, 2]",
    "0.5",
    "1e7",
];

fn mutate(text: &str, rng: &mut ChaCha8Rng) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let n = lines.len().max(1);
    match rng.random_range(0..7) {
        0 => {
            lines.remove(rng.random_range(0..n).min(lines.len() - 1));
        }
        1 => {
            let i = rng.random_range(0..n).min(lines.len() - 1);
            let line = lines[i].clone();
            lines.insert(i, line);
        }
        2 | 3 => {
            // A value replaced by a hostile one (twice as often: it reaches the validators).
            let assignments: Vec<usize> = (0..lines.len()).filter(|&i| lines[i].contains(" = ")).collect();
            if let Some(&i) = assignments.get(rng.random_range(0..assignments.len().max(1))) {
                let key = lines[i].split(" = ").next().unwrap().to_string();
                let value = HOSTILE[rng.random_range(0..HOSTILE.len())];
                // Inside an inline table, replace one of its values instead.
                lines[i] = if lines[i].contains('{') && rng.random_bool(0.5) {
                    let fields: Vec<&str> = lines[i].split(", ").collect();
                    let j = rng.random_range(0..fields.len());
                    let mut fields: Vec<String> = fields.iter().map(|f| f.to_string()).collect();
                    if let Some((k, _)) = fields[j].rsplit_once(" = ") {
                        let close = if j == fields.len() - 1 { " }" } else { "" };
                        fields[j] = format!("{k} = {value}{close}");
                    }
                    fields.join(", ")
                } else {
                    format!("{key} = {value}")
                };
            }
        }
        4 => {
            let (i, j) = (rng.random_range(0..n), rng.random_range(0..n));
            if i < lines.len() && j < lines.len() {
                lines.swap(i, j);
            }
        }
        5 => {
            let extra = [
                "[[controller]]",
                "[uncertainty]",
                "x = 1",
                "[campaign]",
                "name = \"lqr\"",
                "type = \"mrac\"",
            ];
            let i = rng.random_range(0..=lines.len());
            lines.insert(i, extra[rng.random_range(0..extra.len())].to_string());
        }
        _ => {
            // Truncated at a random character, as an interrupted copy leaves it.
            let joined = lines.join("\n");
            let cut = rng.random_range(0..joined.chars().count().max(1));
            return joined.chars().take(cut).collect();
        }
    }
    lines.join("\n") + "\n"
}

#[test]
fn mutated_campaign_files_end_in_exit_0_or_2_never_a_panic_or_a_hang() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("campaigns");
    let sources: Vec<String> = [
        "smoke",
        "motor_faults",
        "gamma_sweep",
        "payload_robustness",
        "paper_scenario2",
    ]
    .iter()
    .map(|c| std::fs::read_to_string(root.join(format!("{c}.toml"))).unwrap())
    .collect();
    let dir = tempfile::tempdir().unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(14);
    let (mut valid, mut invalid) = (0, 0);
    let mut to_fly: Vec<(usize, PathBuf, String)> = Vec::new();
    for m in 0..MUTANTS {
        let text = mutate(&sources[m % sources.len()], &mut rng);
        let file = dir.path().join(format!("mutant-{m}.toml"));
        std::fs::write(&file, &text).unwrap();
        let out = assert_cmd::Command::cargo_bin("quadmc")
            .unwrap()
            .arg("validate")
            .arg(&file)
            .timeout(Duration::from_secs(30))
            .output()
            .unwrap();
        match out.status.code() {
            Some(0) => {
                valid += 1;
                // One per source in turn, so every bundled campaign's mutants fly.
                if to_fly.len() < FLOWN && m % sources.len() == to_fly.len() % sources.len() {
                    to_fly.push((m, file.clone(), text.clone()));
                }
            }
            Some(2) => {
                invalid += 1;
                let stderr = String::from_utf8_lossy(&out.stderr);
                assert!(stderr.starts_with("error: "), "mutant {m}: {stderr}\n{text}");
            }
            other => panic!(
                "mutant {m} ended with {other:?} (a panic, a signal or a hang):\n{}\n--- mutant ---\n{text}",
                String::from_utf8_lossy(&out.stderr)
            ),
        }
    }
    println!("{MUTANTS} mutants: {valid} valid (exit 0), {invalid} input errors (exit 2), no panic, no hang");
    let mut flew = 0;
    for (m, file, text) in &to_fly {
        let out = dir.path().join(format!("run-{m}"));
        let o = assert_cmd::Command::cargo_bin("quadmc")
            .unwrap()
            .args(["run", file.to_str().unwrap(), "--quiet", "--out", out.to_str().unwrap()])
            .args(["--set", "campaign.samples=4", "--set", "campaign.chunk_size=4"])
            .args(["--set", "campaign.trace_samples=[0]"])
            .timeout(Duration::from_secs(180))
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&o.stderr);
        match o.status.code() {
            Some(0) => {
                flew += 1;
                for f in ["samples.parquet", "summary.parquet", "manifest.json", "index.html"] {
                    assert!(out.join(f).is_file(), "mutant {m} flew without {f}:\n{text}");
                }
            }
            // An override can make a valid mutant invalid (4 samples below its trace samples).
            Some(2) => assert!(!out.exists(), "mutant {m} was refused after writing:\n{stderr}\n{text}"),
            other => panic!("mutant {m} flew to {other:?}:\n{stderr}\n--- mutant ---\n{text}"),
        }
    }
    println!(
        "{} valid mutants flown with 4 samples: {flew} with their outputs, the rest refused before writing",
        to_fly.len()
    );
    assert!(
        to_fly.len() == FLOWN && flew >= FLOWN / 2,
        "{flew} of {} flew",
        to_fly.len()
    );
    // The mutations reach both sides: a fuzzer whose mutants all fail to parse tests nothing.
    assert!(
        valid >= MUTANTS / 10 && invalid >= MUTANTS / 3,
        "{valid} valid, {invalid} invalid"
    );
}
