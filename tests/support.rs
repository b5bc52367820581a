//! What the test files share: the binary under test, paths in the repository and its bundled
//! campaigns, and a campaign run into a folder through the binary.

use std::path::{Path, PathBuf};

use assert_cmd::Command;

/// The `quadmc` binary this build made.
pub fn quadmc() -> Command {
    Command::cargo_bin("quadmc").unwrap()
}

/// A path in the repository.
pub fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(path)
}

/// The path of a bundled campaign (`campaigns/<file>`), as a string for argument lists.
pub fn bundled(file: &str) -> String {
    repo("campaigns").join(file).to_str().unwrap().to_string()
}

/// The text of a bundled campaign (`campaigns/<name>.toml`).
pub fn bundled_text(name: &str) -> String {
    std::fs::read_to_string(repo("campaigns").join(format!("{name}.toml"))).unwrap()
}

/// The smoke campaign (64 samples, two controllers, six checks): the suite's workhorse.
pub fn smoke() -> PathBuf {
    repo("campaigns/smoke.toml")
}

/// A Parquet file as a frame: runs are compared with `equals_missing`.
pub fn frame(path: &Path) -> polars::prelude::DataFrame {
    quadmc::results::parquet::read(path).unwrap()
}

/// `quadmc run <campaign> --out <out> --quiet <extra...>`, asserted to exit 0.
pub fn run_campaign(campaign: &Path, out: &Path, extra: &[&str]) {
    quadmc()
        .arg("run")
        .arg(campaign)
        .arg("--out")
        .arg(out)
        .arg("--quiet")
        .args(extra)
        .assert()
        .success();
}
