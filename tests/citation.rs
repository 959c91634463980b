//! CITATION.cff is valid Citation File Format 1.2.0 and says what Cargo.toml says: PyYAML
//! reads it and `jsonschema` validates it (tests/citation_cff.py) against the format's own
//! JSON Schema, committed as tests/schemas/citation-cff-1.2.0.json (its source in
//! tests/schemas/README.md: cffconvert 2.0.0's wheel on PyPI); copies with a required field
//! removed or a licence written as an SPDX expression are shown invalid. Its version and
//! licences are Cargo.toml's, and each licence has its LICENSE file.

mod common;

use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};
use std::process::Output;

/// The Python modules tests/citation_cff.py imports.
const MODULES: &str = "yaml, jsonschema";

/// The schema file's SHA-256, as tests/schemas/README.md records it.
const SCHEMA_SHA256: &str = "0b8d22140da702d766df318dcff3a91af2f39521298dcf36d76315fd99cc169b";

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn schema() -> PathBuf {
    root().join("tests/schemas/citation-cff-1.2.0.json")
}

fn citation() -> String {
    std::fs::read_to_string(root().join("CITATION.cff")).unwrap()
}

/// tests/citation_cff.py on the file `cff`.
fn validate(cff: &Path) -> Output {
    std::process::Command::new(common::python_with(MODULES))
        .arg(root().join("tests/citation_cff.py"))
        .arg(cff)
        .arg(schema())
        .output()
        .unwrap()
}

/// `text` (a CITATION.cff) with its top-level entry `key` (its line and the indented lines
/// under it) left out.
fn without_key(text: &str, key: &str) -> String {
    let mut out = String::new();
    let mut skipping = false;
    for line in text.lines() {
        if line.starts_with(&format!("{key}:")) {
            skipping = true;
            continue;
        }
        if skipping && (line.starts_with(' ') || line.is_empty()) {
            continue;
        }
        skipping = false;
        out.push_str(line);
        out.push('\n');
    }
    assert_ne!(out, text, "CITATION.cff has no `{key}`");
    out
}

/// The value of a top-level `key: value` line of CITATION.cff.
fn top_level<'a>(text: &'a str, key: &str) -> &'a str {
    text.lines()
        .find_map(|l| l.strip_prefix(&format!("{key}: ")))
        .unwrap_or_else(|| panic!("CITATION.cff has no `{key}: ...` line"))
        .trim()
}

/// The items of the top-level list `key` of CITATION.cff.
fn top_level_list(text: &str, key: &str) -> Vec<String> {
    let mut lines = text.lines().skip_while(|l| *l != format!("{key}:"));
    assert!(lines.next().is_some(), "CITATION.cff has no `{key}:` list");
    lines
        .map_while(|l| l.strip_prefix("  - "))
        .map(|item| item.trim().to_string())
        .collect()
}

fn citation_file_is_valid_cff_1_2_0() {
    let out = validate(&root().join("CITATION.cff"));
    let stdout = common::stdout_of_success(&out);
    assert!(
        stdout.contains("valid against https://citation-file-format.github.io/1.2.0/schema.json"),
        "{stdout}"
    );
}

/// The negative tests of the one above: each copy is reported invalid, naming its error.
fn the_check_catches_an_invalid_citation_file() {
    let text = citation();
    let cases = [
        (
            without_key(&text, "cff-version"),
            "'cff-version' is a required property",
        ),
        (
            without_key(&text, "authors"),
            "'authors' is a required property",
        ),
        (
            without_key(&text, "license") + "license: MIT OR Apache-2.0\n",
            "license: 'MIT OR Apache-2.0' is not valid",
        ),
        (
            text.replace("cff-version: 1.2.0", "cff-version: 1.1.0"),
            "cff-version: '1.1.0'",
        ),
    ];
    let dir = tempfile::tempdir().unwrap();
    for (i, (bad, error)) in cases.iter().enumerate() {
        assert_ne!(bad, &text);
        let path = dir.path().join(format!("CITATION-{i}.cff"));
        std::fs::write(&path, bad).unwrap();
        let out = validate(&path);
        let stdout = String::from_utf8_lossy(&out.stdout);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{error}: {stdout}\n{stderr}");
        assert!(
            stdout.contains(error) && stdout.contains("invalid against"),
            "expected `{error}`:\n{stdout}\n{stderr}"
        );
    }
}

/// The committed schema is the CFF 1.2.0 one, byte for byte as recorded.
fn the_schema_is_cff_1_2_0_as_recorded() {
    let bytes = std::fs::read(schema()).unwrap();
    let hex: String = Sha256::digest(&bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    assert_eq!(
        hex, SCHEMA_SHA256,
        "tests/schemas/citation-cff-1.2.0.json changed"
    );
    let readme = std::fs::read_to_string(root().join("tests/schemas/README.md")).unwrap();
    assert!(readme.contains(SCHEMA_SHA256), "tests/schemas/README.md");
    let v: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
    assert_eq!(
        v["$id"],
        "https://citation-file-format.github.io/1.2.0/schema.json"
    );
    assert_eq!(v["$schema"], "http://json-schema.org/draft-07/schema");
    assert_eq!(
        v["properties"]["cff-version"]["pattern"], "^1\\.2\\.0$",
        "{}",
        v["properties"]["cff-version"]
    );
}

/// CITATION.cff's version and licences are the package's, and every licence has its file.
fn the_citation_agrees_with_cargo_toml() {
    let text = citation();
    assert_eq!(top_level(&text, "cff-version"), "1.2.0");
    assert_eq!(top_level(&text, "version"), env!("CARGO_PKG_VERSION"));
    assert_eq!(
        top_level(&text, "title"),
        format!("\"{}\"", env!("CARGO_PKG_NAME"))
    );
    let licences: Vec<String> = env!("CARGO_PKG_LICENSE")
        .split(" OR ")
        .map(String::from)
        .collect();
    assert_eq!(top_level_list(&text, "license"), licences);
    for licence in &licences {
        let file = root().join(format!(
            "LICENSE-{}",
            licence.split('-').next().unwrap().to_uppercase()
        ));
        let body = std::fs::read_to_string(&file)
            .unwrap_or_else(|e| panic!("{licence}: {}: {e}", file.display()));
        let heading = match licence.as_str() {
            "MIT" => "Permission is hereby granted, free of charge",
            "Apache-2.0" => "Apache License\n                           Version 2.0, January 2004",
            other => panic!("no check for the licence {other}"),
        };
        assert!(body.contains(heading), "{}", file.display());
    }
}

fn main() -> std::process::ExitCode {
    common::harness::prepare();
    let python = common::python_need(MODULES);
    let mut tests: Vec<_> = crate::tests![
        citation_file_is_valid_cff_1_2_0,
        the_check_catches_an_invalid_citation_file,
    ]
    .into_iter()
    .map(|t| t.needs(&python))
    .collect();
    tests.extend(crate::tests![
        the_schema_is_cff_1_2_0_as_recorded,
        the_citation_agrees_with_cargo_toml,
    ]);
    common::harness::run(tests)
}
