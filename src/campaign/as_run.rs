//! `config.toml` of a report: the config as run, the file's own bytes with the command line's
//! overrides written into its `[campaign]` table, so that `laservs run DIR/config.toml`
//! reproduces the report's rows and `replay DIR` needs nothing else. The file is edited in
//! place, so its comments and layout survive and no key is defined twice; without overrides it
//! is the file byte for byte (the same SHA-256, so the same table bytes on a rerun).

use super::identity::ShardOverrides;
use crate::config::{CameraConfig, LoadedConfig};
use toml_edit::{DocumentMut, Item, Value};

/// The name of the config as run, in a report's directory.
pub const FILE: &str = "config.toml";

/// The config `cfg` ran as: each calibration file's values written into its camera's table
/// (so the report needs no file beside it), then `over` applied.
pub fn of_config(cfg: &LoadedConfig, over: &ShardOverrides) -> anyhow::Result<String> {
    config_as_run(&with_camera_files(cfg)?, over)
}

/// `cfg.source` with each `[[camera]] file = ...` replaced by the values the camera took from
/// it, under a comment naming the file and its SHA-256; the source itself without files.
fn with_camera_files(cfg: &LoadedConfig) -> anyhow::Result<String> {
    if cfg.camera_files.is_empty() {
        return Ok(cfg.source.clone());
    }
    let mut doc: DocumentMut =
        (cfg.source.parse()).map_err(|e| anyhow::anyhow!("the config as run: {e}"))?;
    let tables = doc
        .get_mut("camera")
        .and_then(Item::as_array_of_tables_mut)
        .ok_or_else(|| anyhow::anyhow!("the config as run has no [[camera]] tables"))?;
    for used in &cfg.camera_files {
        let (Some(table), Some(cc)) = (
            tables.get_mut(used.camera),
            cfg.config.cameras.get(used.camera),
        ) else {
            anyhow::bail!("the config as run has no camera {}", used.camera);
        };
        table.remove("file");
        // The pose written below is in mm already.
        table.remove("translation_scale");
        let note = format!("# read from {} (SHA-256 {}):\n", used.given, used.sha256);
        let mut first = true;
        for (key, value) in file_values(cc) {
            if table.contains_key(key) {
                continue;
            }
            let mut item = toml_edit::Item::Value(value);
            if std::mem::take(&mut first) {
                if let Some(v) = item.as_value_mut() {
                    v.decor_mut().set_prefix(" ");
                }
                table.insert(key, item);
                if let Some(mut k) = table.key_mut(key) {
                    k.leaf_decor_mut().set_prefix(note.clone());
                }
            } else {
                table.insert(key, item);
            }
        }
    }
    Ok(doc.to_string())
}

/// The keys a calibration file can give a camera, with the values `cc` has for them.
fn file_values(cc: &CameraConfig) -> Vec<(&'static str, Value)> {
    let floats = |v: &[f64]| Value::Array(v.iter().copied().collect());
    let mut out = Vec::new();
    if let (Some(fx), Some(fy)) = (cc.fx, cc.fy) {
        out.push(("fx", Value::from(fx)));
        out.push(("fy", Value::from(fy)));
    }
    if let Some(p) = cc.principal_point {
        out.push(("principal_point", floats(&p)));
    }
    if let Some([w, h]) = cc.resolution {
        out.push((
            "resolution",
            Value::Array([i64::from(w), i64::from(h)].into_iter().collect()),
        ));
    }
    if let Some(d) = cc.distortion {
        out.push(("distortion", floats(&d)));
    }
    if let Some(x) = cc.from_camera0 {
        let mut t = toml_edit::InlineTable::new();
        let rows: toml_edit::Array = x.rotation.iter().map(|r| floats(r)).collect();
        t.insert("rotation", Value::Array(rows));
        t.insert("translation", floats(&x.translation));
        out.push(("from_camera0", Value::InlineTable(t)));
    }
    out
}

/// `source` with `over` applied: each override sets its `[campaign]` key (the table is added
/// at the end where the file has none).
pub fn config_as_run(source: &str, over: &ShardOverrides) -> anyhow::Result<String> {
    let edits = edits(over)?;
    if edits.is_empty() {
        return Ok(source.to_string());
    }
    let mut doc: DocumentMut = source
        .parse()
        .map_err(|e| anyhow::anyhow!("the config as run: {e}"))?;
    let campaign = doc
        .entry("campaign")
        .or_insert_with(toml_edit::table)
        .as_table_like_mut()
        .ok_or_else(|| anyhow::anyhow!("the config's `campaign` is not a table"))?;
    for (key, value) in edits {
        set(campaign, key, value);
    }
    Ok(doc.to_string())
}

/// The `[campaign]` keys the overrides set, and their values.
fn edits(over: &ShardOverrides) -> anyhow::Result<Vec<(&'static str, Value)>> {
    let mut out = Vec::new();
    if let Some(t) = over.trials {
        out.push(("trials", Value::from(i64::from(t))));
    }
    if let Some(r) = over.record {
        out.push(("record", Value::from(i64::from(r))));
    }
    if let Some(s) = over.seed {
        let seed = i64::try_from(s)
            .map_err(|_| anyhow::anyhow!("--seed {s} does not fit a TOML integer"))?;
        out.push(("seed", Value::from(seed)));
    }
    if let Some(b) = &over.backend {
        out.push(("backend", setting_name(b)?));
    }
    if let Some(t) = &over.table {
        out.push(("table", setting_name(t)?));
    }
    Ok(out)
}

/// A setting's name as the config writes it: its serde string.
fn setting_name(v: &impl serde::Serialize) -> anyhow::Result<Value> {
    match serde_json::to_value(v)? {
        serde_json::Value::String(s) => Ok(Value::from(s)),
        v => anyhow::bail!("{v} is not a setting's name"),
    }
}

/// Sets `key` to `value`, keeping the comment and spacing of a value it replaces.
fn set(table: &mut dyn toml_edit::TableLike, key: &str, mut value: Value) {
    match table.get_mut(key).and_then(Item::as_value_mut) {
        Some(old) => {
            *value.decor_mut() = old.decor().clone();
            *old = value;
        }
        None => {
            table.insert(key, Item::Value(value));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Backend;
    use crate::table::Format;

    const SOURCE: &str = "# a rig\ncontrollers = [\"standard\"]\n\n[campaign]\ntrials = 10   # per law\nseed = 3\n\n[sim]\nsteps = 5\n";

    #[test]
    fn without_overrides_the_bytes_are_the_files() {
        let text = config_as_run(SOURCE, &ShardOverrides::default()).unwrap();
        assert_eq!(text, SOURCE);
    }

    #[test]
    fn an_override_replaces_its_value_and_keeps_the_comments() {
        let over = ShardOverrides {
            trials: Some(25),
            backend: Some(Backend::Cpu),
            table: Some(Format::Csv),
            ..ShardOverrides::default()
        };
        let text = config_as_run(SOURCE, &over).unwrap();
        assert!(text.contains("trials = 25   # per law\n"), "{text}");
        assert!(
            text.contains("# a rig\n") && text.contains("seed = 3\n"),
            "{text}"
        );
        assert!(text.contains("backend = \"cpu\"") && text.contains("table = \"csv\""));
        assert_eq!(text.matches("trials").count(), 1, "{text}");
        let t: toml::Table = toml::from_str(&text).unwrap();
        assert_eq!(t["campaign"]["trials"].as_integer(), Some(25));
    }

    #[test]
    fn a_config_without_campaign_gets_the_table() {
        let source = "controllers = [\"standard\"]\n";
        let over = ShardOverrides {
            seed: Some(9),
            ..ShardOverrides::default()
        };
        let text = config_as_run(source, &over).unwrap();
        assert!(text.starts_with(source), "{text}");
        let t: toml::Table = toml::from_str(&text).unwrap();
        assert_eq!(t["campaign"]["seed"].as_integer(), Some(9));
    }
}
