//! The command line's edits of a config, in the convention of Hydra and OmegaConf:
//! `--set KEY=VALUE` sets any key (dotted as in the docs, `camera[1].f` for an element of an
//! array of tables; VALUE in TOML syntax: a number, a string, a list, an inline table such as a
//! distribution `{ uniform = [0, 5] }`, or a bare word, read as a string), and
//! `--sweep KEY=V1,V2,...` replaces the config's sweep on KEY or adds one. The edits are made to
//! the TOML document itself (comments and layout kept), so a `--set` is exactly an edit of the
//! file: the same text, the same trials.

use super::ConfigError;
use serde::{Deserialize, Serialize};
use toml_edit::{ArrayOfTables, DocumentMut, Item, Table, Value};

/// One edit of the command line, as given (`KEY=VALUE`, or `KEY=V1,V2` for a sweep).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Edit {
    Set(String),
    Sweep(String),
}

impl std::fmt::Display for Edit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Edit::Set(s) => write!(f, "--set {s}"),
            Edit::Sweep(s) => write!(f, "--sweep {s}"),
        }
    }
}

impl Edit {
    /// The key and the value text of the edit.
    fn parts(&self) -> Result<(&str, &str), ConfigError> {
        let text = match self {
            Edit::Set(s) | Edit::Sweep(s) => s,
        };
        text.split_once('=')
            .map(|(k, v)| (k.trim(), v.trim()))
            .filter(|(k, _)| !k.is_empty())
            .ok_or_else(|| self.error("is not KEY=VALUE"))
    }

    /// The key the edit sets.
    pub fn key(&self) -> Option<&str> {
        self.parts().ok().map(|(k, _)| k)
    }

    fn error(&self, message: impl std::fmt::Display) -> ConfigError {
        ConfigError {
            key: String::new(),
            line: None,
            message: format!("{self}: {message}"),
        }
    }

    /// Makes the edit in `doc`.
    fn apply(&self, doc: &mut DocumentMut) -> Result<(), ConfigError> {
        let (key, value) = self.parts()?;
        match self {
            Edit::Set(_) => {
                set(doc.as_table_mut(), key, parse_value(value)).map_err(|e| self.error(e))
            }
            Edit::Sweep(_) => sweep(doc, key, value).map_err(|e| self.error(e)),
        }
    }
}

/// `text` with `edits` made, in order. No edits: `text` itself.
pub fn apply(text: &str, edits: &[Edit]) -> Result<String, ConfigError> {
    if edits.is_empty() {
        return Ok(text.to_string());
    }
    let mut doc: DocumentMut = text
        .parse()
        .map_err(|e: toml_edit::TomlError| ConfigError {
            key: String::new(),
            line: None,
            message: e.message().to_string(),
        })?;
    for edit in edits {
        edit.apply(&mut doc)?;
    }
    Ok(doc.to_string())
}

/// A value in TOML syntax, or else the text as a string (`--set surface.kind=sphere`).
fn parse_value(text: &str) -> Value {
    format!("v = {text}")
        .parse::<DocumentMut>()
        .ok()
        .and_then(|d| d.get("v").and_then(Item::as_value).cloned())
        .unwrap_or_else(|| Value::from(text))
}

/// One step of a dotted key: a name, and an index into its array of tables.
fn steps(key: &str) -> Result<Vec<(&str, Option<usize>)>, String> {
    key.split('.')
        .map(|step| match step.split_once('[') {
            None if !step.is_empty() => Ok((step, None)),
            Some((name, rest)) if !name.is_empty() => rest
                .strip_suffix(']')
                .and_then(|i| i.parse().ok())
                .map(|i| (name, Some(i)))
                .ok_or_else(|| format!("`{step}` is not NAME or NAME[INDEX]")),
            _ => Err(format!("`{key}` has an empty step")),
        })
        .collect()
}

/// Sets `key` (dotted) under `root` to `value`, making the tables on the way where the config
/// has none; a value it replaces keeps its comment.
fn set(root: &mut Table, key: &str, mut value: Value) -> Result<(), String> {
    let steps = steps(key)?;
    let ((last, index), path) = steps.split_last().expect("split gives one step at least");
    if index.is_some() {
        return Err(format!("`{key}` ends in an index: set the whole list"));
    }
    let mut table: &mut dyn toml_edit::TableLike = root;
    for (name, index) in path {
        table = step_into(table, name, *index)?;
    }
    match table.get_mut(last).and_then(Item::as_value_mut) {
        Some(old) => {
            *value.decor_mut() = old.decor().clone();
            *old = value;
        }
        None => {
            table.insert(last, Item::Value(value));
        }
    }
    Ok(())
}

/// The table `name` (element `index` of the array of tables `name`) of `table`, made where
/// absent (a plain table only).
fn step_into<'a>(
    table: &'a mut dyn toml_edit::TableLike,
    name: &str,
    index: Option<usize>,
) -> Result<&'a mut dyn toml_edit::TableLike, String> {
    match index {
        None => table
            .entry(name)
            .or_insert_with(toml_edit::table)
            .as_table_like_mut()
            .ok_or_else(|| format!("`{name}` is not a table")),
        Some(i) => {
            let array = table
                .get_mut(name)
                .and_then(Item::as_array_of_tables_mut)
                .ok_or_else(|| format!("the config has no [[{name}]] tables"))?;
            let n = array.len();
            array
                .get_mut(i)
                .map(|t| t as &mut dyn toml_edit::TableLike)
                .ok_or_else(|| format!("`{name}[{i}]`: the config has {n} [[{name}]] tables"))
        }
    }
}

/// Sets the values of the config's sweep on `key`, or adds a sweep on it.
fn sweep(doc: &mut DocumentMut, key: &str, values: &str) -> Result<(), String> {
    let mut list = toml_edit::Array::new();
    for v in values.split(',') {
        match parse_value(v.trim()) {
            v @ (Value::Float(_) | Value::Integer(_)) => list.push(v),
            _ => return Err(format!("`{}` is not a number", v.trim())),
        }
    }
    let sweeps = doc
        .entry("sweep")
        .or_insert_with(|| Item::ArrayOfTables(ArrayOfTables::new()))
        .as_array_of_tables_mut()
        .ok_or("the config's `sweep` is not a list of [[sweep]] tables")?;
    let on_key = |t: &Table| t.get("key").and_then(Item::as_str) == Some(key);
    if let Some(t) = sweeps.iter_mut().find(|t| on_key(t)) {
        t.insert("values", toml_edit::value(list));
        return Ok(());
    }
    let mut t = Table::new();
    t.insert("key", toml_edit::value(key));
    t.insert("values", toml_edit::value(list));
    sweeps.push(t);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = "controllers = [\"standard\"]\n\n[sensor]\npixel_noise_px = 0.0  # px\n\n[[camera]]\nf = 800.0\n\n[[camera]]\nf = 800.0\n";

    fn edited(edits: &[Edit]) -> String {
        apply(TEXT, edits).unwrap()
    }

    #[test]
    fn a_set_replaces_a_value_in_place_keeping_its_comment() {
        let text = edited(&[Edit::Set("sensor.pixel_noise_px=0.5".into())]);
        assert_eq!(
            text,
            TEXT.replace("pixel_noise_px = 0.0  # px", "pixel_noise_px = 0.5  # px")
        );
    }

    #[test]
    fn a_set_reaches_arrays_of_tables_new_tables_strings_and_distributions() {
        let text = edited(&[
            Edit::Set("camera[1].f=900".into()),
            Edit::Set("surface.kind=sphere".into()),
            Edit::Set("perturb.camera_rotation_deg={ uniform = [0.0, 5.0] }".into()),
        ]);
        let t: toml::Table = toml::from_str(&text).unwrap();
        assert_eq!(
            t["camera"].as_array().unwrap()[0]["f"].as_float(),
            Some(800.0)
        );
        assert_eq!(
            t["camera"].as_array().unwrap()[1]["f"].as_integer(),
            Some(900)
        );
        assert_eq!(t["surface"]["kind"].as_str(), Some("sphere"));
        let u = &t["perturb"]["camera_rotation_deg"]["uniform"];
        assert_eq!(u.as_array().unwrap().len(), 2);
    }

    #[test]
    fn a_sweep_is_added_or_its_values_replaced() {
        let once = edited(&[Edit::Sweep("sensor.pixel_noise_px=0, 0.5,1".into())]);
        let twice = apply(&once, &[Edit::Sweep("sensor.pixel_noise_px=2".into())]).unwrap();
        let t: toml::Table = toml::from_str(&twice).unwrap();
        let sweeps = t["sweep"].as_array().unwrap();
        assert_eq!(sweeps.len(), 1);
        assert_eq!(sweeps[0]["values"].as_array().unwrap().len(), 1);
        let t: toml::Table = toml::from_str(&once).unwrap();
        assert_eq!(
            t["sweep"].as_array().unwrap()[0]["values"]
                .as_array()
                .unwrap()
                .len(),
            3
        );
    }

    #[test]
    fn bad_edits_name_the_flag() {
        for (edit, needle) in [
            (
                Edit::Set("sensor.pixel_noise_px".into()),
                "is not KEY=VALUE",
            ),
            (Edit::Set("camera[2].f=1".into()), "has 2 [[camera]] tables"),
            (Edit::Set("controllers.x=1".into()), "is not a table"),
            (Edit::Set("camera[0]=1".into()), "ends in an index"),
            (
                Edit::Sweep("sim.gain=1,fast".into()),
                "`fast` is not a number",
            ),
        ] {
            let e = apply(TEXT, std::slice::from_ref(&edit))
                .unwrap_err()
                .to_string();
            assert!(
                e.starts_with(&edit.to_string()) && e.contains(needle),
                "{e}"
            );
        }
    }
}
