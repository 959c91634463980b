//! SHA-256 checksums, in hex: of a config's text (a campaign's identity) and of the files a
//! campaign writes (what a shard's manifest and a run's progress record).

use crate::config::LoadedConfig;
use anyhow::Context;
use sha2::{Digest, Sha256};
use std::path::Path;

/// SHA-256 of the config text, hex.
pub fn config_hash(source: &str) -> String {
    hex(&Sha256::digest(source.as_bytes()))
}

/// The config's part of a campaign's identity: the SHA-256 of the config file as given, and
/// where cameras read calibration files, of each file's name and bytes too (so that shards,
/// resumes and merges never mix calibrations). Without files it is [`config_hash`].
pub fn campaign_config_hash(cfg: &LoadedConfig) -> String {
    if cfg.camera_files.is_empty() {
        return config_hash(&cfg.given);
    }
    let mut h = Sha256::new();
    h.update(cfg.given.as_bytes());
    for f in &cfg.camera_files {
        h.update(format!("\0camera[{}].file = {}\0{}", f.camera, f.given, f.sha256).as_bytes());
    }
    hex(&h.finalize())
}

/// Bytes as lowercase hex.
pub fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// SHA-256 of the file at `path`, hex.
pub fn sha256_of(path: &Path) -> anyhow::Result<String> {
    let mut file =
        std::fs::File::open(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut hasher = Sha256::new();
    let mut buffer = vec![0u8; 1 << 20];
    loop {
        let n = std::io::Read::read(&mut file, &mut buffer)
            .with_context(|| format!("cannot read {}", path.display()))?;
        if n == 0 {
            break;
        }
        hasher.update(&buffer[..n]);
    }
    Ok(hex(&hasher.finalize()))
}
