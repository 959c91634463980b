//! SHA-256 checksums, in hex: of a config's text (a campaign's identity) and of the files a
//! campaign writes (what a shard's manifest and a run's progress record).

use anyhow::Context;
use sha2::{Digest, Sha256};
use std::path::Path;

/// SHA-256 of the config text, hex.
pub fn config_hash(source: &str) -> String {
    hex(&Sha256::digest(source.as_bytes()))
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
