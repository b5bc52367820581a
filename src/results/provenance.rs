//! Provenance recorded in every output: tool version, git revision of the build, campaign hash and
//! seed.

use sha2::{Digest, Sha256};

/// Version of this build.
pub const TOOL_VERSION: &str = env!("CARGO_PKG_VERSION");
/// Git revision of the source this binary was built from ("unknown" outside a git checkout).
pub const GIT_REVISION: &str = env!("QUADMC_GIT_REV");

/// Where a result came from.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Provenance {
    pub tool: String,
    pub tool_version: String,
    pub git_revision: String,
    pub campaign_name: String,
    /// SHA-256 of the campaign file's bytes.
    pub campaign_sha256: String,
    pub master_seed: u64,
}

impl Provenance {
    pub fn new(campaign_name: &str, campaign_text: &str, master_seed: u64) -> Self {
        Self {
            tool: "quadmc".into(),
            tool_version: TOOL_VERSION.into(),
            git_revision: GIT_REVISION.into(),
            campaign_name: campaign_name.into(),
            campaign_sha256: sha256_hex(campaign_text.as_bytes()),
            master_seed,
        }
    }

    /// Key-value pairs for Parquet metadata.
    pub fn key_values(&self) -> Vec<(String, String)> {
        vec![
            ("quadmc_tool".into(), self.tool.clone()),
            ("quadmc_version".into(), self.tool_version.clone()),
            ("quadmc_git_revision".into(), self.git_revision.clone()),
            ("quadmc_campaign_name".into(), self.campaign_name.clone()),
            ("quadmc_campaign_sha256".into(), self.campaign_sha256.clone()),
            ("quadmc_master_seed".into(), self.master_seed.to_string()),
        ]
    }
}

pub fn sha256_hex(bytes: &[u8]) -> String {
    let digest = Sha256::digest(bytes);
    digest.iter().map(|b| format!("{b:02x}")).collect()
}

#[cfg(test)]
mod tests {
    #[test]
    fn sha256_of_a_known_string() {
        assert_eq!(
            super::sha256_hex(b"abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
    }
}
