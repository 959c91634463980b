//! A report is never replaced by another campaign's unless the user asks (`--force`): before
//! any work, a run compares the campaign it is about to write with the one whose
//! `summary.json` the output directory holds.

use super::identity::Campaign;
use crate::schema::summary::Summary;
use std::path::Path;

/// What a report in the output directory says of the campaign that wrote it, for the guard.
struct Found {
    name: String,
    config_hash: String,
    /// The command line's edits of the config.
    edits: Vec<String>,
    seed: u64,
    /// Trials per point, unless the campaign was adaptive (it then records the trials it
    /// ran, which a rerun of the same campaign may not match until it has run).
    trials: Option<u32>,
    points: u32,
    version: String,
    backend: String,
}

impl Found {
    fn of(s: Summary) -> Found {
        Found {
            trials: s.until.is_none().then_some(s.trials),
            points: s.points.len() as u32,
            name: s.name,
            config_hash: s.config_hash,
            edits: s.edits,
            seed: s.seed,
            version: s.version,
            backend: s.backend,
        }
    }

    /// What makes `c` another campaign than this one: its config's bytes and edits, its seed,
    /// its trials per point (where the command line sets them) and its sweep points.
    fn differences(&self, c: &Campaign, adaptive: bool) -> Vec<&'static str> {
        let trials = !adaptive && self.trials.is_some_and(|t| t != c.trials);
        let edits: Vec<String> = c.overrides.edits.iter().map(ToString::to_string).collect();
        [
            ("config", self.config_hash != c.config_hash),
            ("--set and --sweep edits", self.edits != edits),
            ("seed", self.seed != c.seed),
            ("trials per point", trials),
            ("sweep points", self.points != c.points),
        ]
        .iter()
        .filter(|f| f.1)
        .map(|f| f.0)
        .collect()
    }

    /// A line on what differs without making it another campaign (the version, the
    /// backend), if anything does.
    fn rerun_note(&self, c: &Campaign) -> Option<String> {
        let mut notes = Vec::new();
        if self.version != c.version {
            notes.push(format!("laservs {} (was {})", c.version, self.version));
        }
        if self.backend != c.backend {
            notes.push(format!("the {} backend (was {})", c.backend, self.backend));
        }
        (!notes.is_empty()).then(|| notes.join(" and "))
    }
}

/// One line naming a campaign: its name, the start of its config's SHA-256, its seed.
fn describe(name: &str, hash: &str, seed: u64, trials: Option<u32>) -> String {
    let trials = trials.map_or(String::new(), |t| format!(", {t} trials per point"));
    format!(
        "campaign `{name}` (config {}, seed {seed}{trials})",
        &hash[..hash.len().min(12)]
    )
}

/// Whether `campaign` (named `name`) may write its report into `dir`: yes when `dir` holds no
/// report, or a report of the same campaign (a rerun in place; the returned line then says
/// what differs, the version or the backend), or when `force`. Another campaign's report, or a
/// `summary.json` that cannot be read, is refused, naming both; nothing is changed.
pub fn may_write(
    dir: &Path,
    name: &str,
    campaign: &Campaign,
    adaptive: bool,
    force: bool,
) -> anyhow::Result<Option<String>> {
    let path = dir.join(crate::report::SUMMARY);
    if force || !path.is_file() {
        return Ok(None);
    }
    let found = std::fs::read_to_string(&path)
        .map_err(anyhow::Error::from)
        .and_then(|t| Ok(serde_json::from_str::<Summary>(&t)?))
        .map(Found::of)
        .map_err(|e| {
            anyhow::anyhow!(
                "{} holds a summary.json that laservs cannot read ({e}): nothing was changed; pass --force to replace that report, or choose another --out",
                dir.display()
            )
        })?;
    let differ = found.differences(campaign, adaptive);
    if differ.is_empty() {
        return Ok(found.rerun_note(campaign));
    }
    let trials = (!adaptive).then_some(campaign.trials);
    anyhow::bail!(
        "{} holds the report of {}; this run is {}: their {} differ. Nothing was changed; pass --force to replace that report, or choose another --out",
        dir.display(),
        describe(&found.name, &found.config_hash, found.seed, found.trials),
        describe(name, &campaign.config_hash, campaign.seed, trials),
        differ.join(", ")
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::campaign::identity::ShardOverrides;

    fn campaign(hash: &str, seed: u64, trials: u32) -> Campaign {
        Campaign {
            version: "0.1.0".into(),
            config_hash: hash.into(),
            seed,
            overrides: ShardOverrides::default(),
            trials,
            points: 1,
            backend: "cpu".into(),
            adapter: None,
            table: crate::table::Format::Parquet,
        }
    }

    fn found(hash: &str, seed: u64, trials: Option<u32>) -> Found {
        Found {
            name: "a".into(),
            config_hash: hash.into(),
            edits: Vec::new(),
            seed,
            trials,
            points: 1,
            version: "0.1.0".into(),
            backend: "cpu".into(),
        }
    }

    #[test]
    fn config_seed_and_trials_make_another_campaign() {
        let f = found("aa", 1, Some(10));
        assert!(f.differences(&campaign("aa", 1, 10), false).is_empty());
        assert_eq!(f.differences(&campaign("bb", 1, 10), false), ["config"]);
        assert_eq!(f.differences(&campaign("aa", 2, 10), false), ["seed"]);
        assert_eq!(
            f.differences(&campaign("aa", 1, 20), false),
            ["trials per point"]
        );
        // An adaptive campaign's trials are those it ran: not compared.
        assert!(f.differences(&campaign("aa", 1, 20), true).is_empty());
    }

    #[test]
    fn a_new_backend_or_version_is_said_not_refused() {
        let f = found("aa", 1, Some(10));
        let mut c = campaign("aa", 1, 10);
        assert_eq!(f.rerun_note(&c), None);
        c.backend = "gpu".into();
        c.version = "0.2.0".into();
        assert_eq!(
            f.rerun_note(&c).unwrap(),
            "laservs 0.2.0 (was 0.1.0) and the gpu backend (was cpu)"
        );
        assert!(f.differences(&c, false).is_empty());
    }
}
