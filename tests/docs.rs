//! The documents stay true to the code: every relative link and `#anchor` of README.md,
//! ARCHITECTURE.md, CHANGELOG.md and docs/ resolves (anchors by GitHub's heading slugs); the
//! README stays at most 12 KB and its minimal config runs; the guide's key tables and the
//! outputs page's column table are the registry's; every key the config types accept is in the
//! guide; the Python snippets of docs/outputs.md run on the committed reports. Each check has a
//! negative test that feeds it a broken document.

mod common;

use common::harness;
use std::collections::{BTreeSet, HashMap};
use std::path::{Path, PathBuf};
use std::process::Command;

const README_LIMIT: usize = 12 * 1024;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn read(path: &str) -> String {
    std::fs::read_to_string(root().join(path)).unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// The Markdown files held to their links: the front door, the root pages and docs/.
fn documents() -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = ["README.md", "ARCHITECTURE.md", "CHANGELOG.md"]
        .iter()
        .map(|f| root().join(f))
        .collect();
    let mut docs: Vec<PathBuf> = std::fs::read_dir(root().join("docs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "md"))
        .collect();
    docs.sort();
    files.extend(docs);
    files
}

/// `text` without fenced code blocks, and (with `inline`) without inline code spans: links
/// and headings inside code are not links and headings.
fn without_code(text: &str, inline: bool) -> String {
    let mut out = String::new();
    let mut fenced = false;
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
            continue;
        }
        if fenced {
            continue;
        }
        if inline {
            let mut in_code = false;
            for c in line.chars() {
                if c == '`' {
                    in_code = !in_code;
                } else if !in_code {
                    out.push(c);
                }
            }
        } else {
            out.push_str(line);
        }
        out.push('\n');
    }
    out
}

/// GitHub's slug of a heading: lowercase, every character but letters, digits, `_`, `-` and
/// spaces dropped, spaces to `-`.
fn slug(heading: &str) -> String {
    heading
        .trim()
        .to_lowercase()
        .chars()
        .filter(|c| c.is_alphanumeric() || *c == '_' || *c == '-' || *c == ' ')
        .map(|c| if c == ' ' { '-' } else { c })
        .collect()
}

/// Every anchor of a document: its headings' slugs, `-1`, `-2` ... for repeats.
fn anchors(text: &str) -> BTreeSet<String> {
    let mut seen: HashMap<String, usize> = HashMap::new();
    let mut out = BTreeSet::new();
    for line in without_code(text, false).lines() {
        let hashes = line.chars().take_while(|&c| c == '#').count();
        if !(1..=6).contains(&hashes) || !line[hashes..].starts_with(' ') {
            continue;
        }
        let s = slug(&line[hashes..].replace('`', ""));
        let n = seen.entry(s.clone()).or_insert(0);
        out.insert(if *n == 0 {
            s.clone()
        } else {
            format!("{s}-{n}")
        });
        *n += 1;
    }
    out
}

/// The targets of `[text](target)` links outside code.
fn links(text: &str) -> Vec<String> {
    let text = without_code(text, true);
    let mut out = Vec::new();
    let mut rest = text.as_str();
    while let Some(at) = rest.find("](") {
        rest = &rest[at + 2..];
        if let Some(end) = rest.find(')') {
            out.push(rest[..end].to_string());
        }
    }
    out
}

/// The broken links of `text`, read as the file `path`: a relative file that does not exist,
/// or an anchor that no heading of its Markdown file makes.
fn broken_links(path: &Path, text: &str) -> Vec<String> {
    let mut broken = Vec::new();
    for link in links(text) {
        let external = link.split_once(':').is_some_and(|(scheme, _)| {
            !scheme.is_empty() && scheme.chars().all(|c| c.is_ascii_alphabetic())
        });
        if external {
            continue;
        }
        let (file, anchor) = link.split_once('#').unwrap_or((&link, ""));
        let target = if file.is_empty() {
            path.to_path_buf()
        } else {
            path.parent().unwrap().join(file)
        };
        if !target.exists() {
            broken.push(format!("{link}: no file {}", target.display()));
            continue;
        }
        if anchor.is_empty() || target.extension().is_none_or(|e| e != "md") {
            continue;
        }
        let target_text = if file.is_empty() {
            text.to_string()
        } else {
            std::fs::read_to_string(&target).unwrap()
        };
        if !anchors(&target_text).contains(anchor) {
            broken.push(format!(
                "{link}: no heading of {} has that anchor",
                target.display()
            ));
        }
    }
    broken
}

fn every_relative_link_and_anchor_resolves() {
    let mut broken = Vec::new();
    for path in documents() {
        let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path:?}: {e}"));
        for b in broken_links(&path, &text) {
            broken.push(format!(
                "{}: {b}",
                path.strip_prefix(root()).unwrap().display()
            ));
        }
    }
    assert!(broken.is_empty(), "broken links:\n{}", broken.join("\n"));
}

fn a_broken_file_or_anchor_is_caught() {
    let path = root().join("docs/guide.md");
    let good = "[m](model.md#metrics) [s](#a-heading) [w](https://example.org/x)\n## A heading\n";
    assert_eq!(broken_links(&path, good), Vec::<String>::new());
    let bad = "[m](model.md#no-such-heading) [f](no_such_file.md) [s](#a-headin)\n## A heading\n";
    let broken = broken_links(&path, bad);
    assert_eq!(broken.len(), 3, "{broken:?}");
    // A link inside code is no link.
    assert!(broken_links(&path, "`[x](nowhere.md)`\n```\n[y](nowhere.md)\n```\n").is_empty());
}

fn anchors_follow_githubs_slugs() {
    let text = "# The paper's claims, tested\n## `summary.json`\n## Sobol' indices\n\
                ## Repeat\n## Repeat\n```\n# not a heading\n```\n#not one either\n";
    let expected: BTreeSet<String> = [
        "the-papers-claims-tested",
        "summaryjson",
        "sobol-indices",
        "repeat",
        "repeat-1",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    assert_eq!(anchors(text), expected);
    assert_eq!(slug("1. A first campaign"), "1-a-first-campaign");
    assert_eq!(slug("Shards, resume and Slurm"), "shards-resume-and-slurm");
}

/// Whether a README of these bytes fits the front door.
fn fits(readme: &str) -> Result<(), String> {
    if readme.len() <= README_LIMIT {
        Ok(())
    } else {
        Err(format!(
            "README.md is {} bytes, over {README_LIMIT}: move detail to docs/",
            readme.len()
        ))
    }
}

fn the_readme_is_at_most_12_kb() {
    fits(&read("README.md")).unwrap();
    assert!(fits(&"x".repeat(README_LIMIT)).is_ok());
    assert!(fits(&"x".repeat(README_LIMIT + 1)).is_err());
}

/// The README's minimal config: the `toml` block under "A minimal config", checked to be
/// 15 to 30 lines, each commented.
fn minimal_config(readme: &str) -> Result<String, String> {
    let section = readme
        .split_once("\n## A minimal config\n")
        .ok_or("no \"## A minimal config\" section")?
        .1;
    let block = section
        .split_once("```toml\n")
        .and_then(|(_, rest)| rest.split_once("\n```"))
        .ok_or("no ```toml block in \"A minimal config\"")?
        .0;
    let lines: Vec<&str> = block.lines().filter(|l| !l.trim().is_empty()).collect();
    if !(15..=30).contains(&lines.len()) {
        return Err(format!("{} lines, not 15 to 30", lines.len()));
    }
    if let Some(bare) = lines.iter().find(|l| !l.contains('#')) {
        return Err(format!("a line without a comment: {bare}"));
    }
    Ok(format!("{block}\n"))
}

fn laservs(args: &[&str], dir: &Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_laservs"))
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap()
}

fn the_readme_minimal_config_runs_as_the_readme_says() {
    let config = minimal_config(&read("README.md")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("first.toml"), &config).unwrap();
    // As the README runs it, with fewer trials and on the CPU reference so the test is quick
    // and needs no adapter.
    let out = laservs(
        &["run", "first.toml", "--trials", "12", "--backend", "cpu"],
        dir.path(),
    );
    common::stdout_of_success(&out);
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("runs/first/summary.json")).unwrap(),
    )
    .unwrap();
    let controllers = &summary["points"][0]["controllers"];
    for law in ["standard", "alternate", "epipolar", "trifocal"] {
        assert_eq!(controllers[law]["n"], 12, "{law} in {controllers}");
    }
    assert!(dir.path().join("runs/first/trials.parquet").exists());
    assert!(dir.path().join("runs/first/index.html").exists());
}

fn a_broken_minimal_config_is_caught() {
    let readme = read("README.md");
    let config = minimal_config(&readme).unwrap();
    // The config really is parsed: a misspelled key is refused.
    assert!(laservs::LoadedConfig::parse(&config).is_ok());
    let misspelled = config.replacen("pixel_noise_px", "pixel_nosie_px", 1);
    assert_ne!(misspelled, config);
    assert!(laservs::LoadedConfig::parse(&misspelled).is_err());
    // A line without its comment, or a block that is gone, fails the extraction.
    let bare = readme.replacen("seed = 1                          #", "seed = 1 ", 1);
    assert_ne!(bare, readme, "the README's config has no `seed = 1` line");
    assert!(minimal_config(&bare).is_err());
    assert!(minimal_config(&readme.replace("```toml", "```text")).is_err());
}

/// Whether `page` holds `table` whole, else what to paste where.
fn holds(page: &str, text: &str, table: &str) -> Result<(), String> {
    if text.contains(table) {
        Ok(())
    } else {
        Err(format!(
            "{page} lacks this table from the code; paste it:\n{table}"
        ))
    }
}

fn the_guide_lists_every_key_with_its_label_and_direction() {
    let table = laservs::internal::keys::markdown_table();
    holds("docs/guide.md", &read("docs/guide.md"), &table).unwrap();
    let edited =
        read("docs/guide.md").replacen("| camera rotation error |", "| camera rotation |", 1);
    assert_ne!(
        edited,
        read("docs/guide.md"),
        "the guide has no camera rotation row"
    );
    assert!(holds("docs/guide.md", &edited, &table).is_err());
}

fn the_outputs_page_lists_every_metric_column_as_the_model_defines_it() {
    let table = laservs::internal::model::Metric::markdown_table();
    let page = read("docs/outputs.md");
    holds("docs/outputs.md", &page, &table).unwrap();
    let edited = page.replacen("least squares over the steps", "fitted over the steps", 1);
    assert_ne!(edited, page);
    assert!(holds("docs/outputs.md", &edited, &table).is_err());
}

/// Where each table of the config sits, and a line that opens it in `configs/paper.toml` with
/// whatever it needs to parse up to its fields: each table's fields are read from the config
/// types' own refusal of an unknown field.
const TABLES: &[(&str, &str)] = &[
    ("", ""),
    ("sim", "[sim]"),
    ("mirror", "[mirror]"),
    ("surface", "[surface]"),
    ("surface.motion", "[surface.motion]"),
    ("camera", "[[camera]]"),
    ("task", "[task]"),
    ("sensor", "[sensor]"),
    ("campaign", "[campaign]"),
    ("campaign.until", "[campaign.until]"),
    ("scenario", "[scenario]"),
    ("perturb", "[perturb]"),
    ("calibration", "[calibration]"),
    ("sweep", "[[sweep]]"),
    ("analysis", "[analysis]"),
    ("rare", "[rare]"),
];

/// The fields serde names when it refuses `zzz` in one table ("expected one of `a`, `b`").
fn fields_of(opening: &str) -> Vec<String> {
    let base = common::paper_source();
    // A table the file opens gets the field after its heading (a heading may carry a
    // comment); any other is opened at the end (an array table adds an element).
    let heading = |line: &&str| line.split('#').next().unwrap().trim() == opening;
    let source = if opening.is_empty() {
        format!("zzz = 1\n{base}")
    } else if !opening.starts_with("[[") && base.lines().any(|l| heading(&l)) {
        base.lines()
            .flat_map(|l| {
                if heading(&l) {
                    vec![l, "zzz = 1"]
                } else {
                    vec![l]
                }
            })
            .collect::<Vec<_>>()
            .join("\n")
    } else {
        format!("{base}\n{opening}\nzzz = 1\n")
    };
    let err = laservs::LoadedConfig::parse(&source)
        .expect_err("a config with `zzz` parses")
        .to_string();
    let expected = err
        .split_once("unknown field `zzz`, expected")
        .unwrap_or_else(|| panic!("{opening}: not an unknown-field error: {err}"))
        .1;
    let fields: Vec<String> = expected
        .split('`')
        .skip(1)
        .step_by(2)
        .map(str::to_string)
        .collect();
    assert!(!fields.is_empty(), "{opening}: {err}");
    fields
}

/// Every key the config accepts, `table.field` (a sub-table's fields under its own name).
fn config_keys() -> Vec<String> {
    let tables: BTreeSet<&str> = TABLES.iter().map(|(t, _)| *t).collect();
    let mut keys = Vec::new();
    for (table, opening) in TABLES {
        for field in fields_of(opening) {
            let key = match (*table, field.as_str()) {
                ("", "camera") => "[[camera]]".to_string(),
                ("", "sweep") => "[[sweep]]".to_string(),
                ("", f) => f.to_string(),
                (t, f) => format!("{t}.{f}"),
            };
            if !tables.contains(key.as_str()) {
                keys.push(key);
            }
        }
    }
    keys
}

fn undocumented(guide: &str, keys: &[String]) -> Vec<String> {
    keys.iter()
        .filter(|k| !guide.contains(&format!("`{k}`")))
        .cloned()
        .collect()
}

fn the_guide_documents_every_key_the_config_accepts() {
    let keys = config_keys();
    // The read of the types is complete: keys of every kind are among them.
    for key in [
        "controllers",
        "surface.kind",
        "surface.motion.frequency",
        "camera.look_at",
        "campaign.until.block",
        "calibration.method",
        "sweep.values",
        "analysis.sobol_groups",
        "sensor.stereo_correction",
    ] {
        assert!(keys.iter().any(|k| k == key), "{key} not in {keys:?}");
    }
    let missing = undocumented(&read("docs/guide.md"), &keys);
    assert!(
        missing.is_empty(),
        "docs/guide.md does not document {missing:?}"
    );
    let edited = read("docs/guide.md").replace("`sim.gain`", "`sim.gian`");
    assert_eq!(undocumented(&edited, &keys), ["sim.gain"]);
}

/// The Python snippets of docs/outputs.md's section on reading the outputs.
fn snippets(page: &str) -> Vec<String> {
    let section = page
        .split_once("\n## Reading the outputs from Python\n")
        .expect("docs/outputs.md has a section \"Reading the outputs from Python\"")
        .1;
    let section = section.split("\n## ").next().unwrap();
    section
        .split("```python\n")
        .skip(1)
        .map(|s| {
            s.split_once("\n```")
                .expect("a closed python block")
                .0
                .to_string()
        })
        .collect()
}

/// Runs one snippet from the repository's root, as the page says to.
fn run_snippet(code: &str) -> std::process::Output {
    Command::new(common::python_with(PYTHON_MODULES))
        .args(["-c", code])
        .current_dir(root())
        .output()
        .unwrap()
}

const PYTHON_MODULES: &str = "pandas, pyarrow, mcap";

fn the_outputs_pages_python_snippets_run_on_the_committed_reports() {
    let snippets = snippets(&read("docs/outputs.md"));
    assert!(snippets.len() >= 4, "{} snippets", snippets.len());
    for code in &snippets {
        let out = run_snippet(code);
        assert!(
            out.status.success() && !out.stdout.is_empty(),
            "this snippet of docs/outputs.md fails:\n{code}\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

fn a_snippet_that_reads_a_wrong_column_fails() {
    let snippets = snippets(&read("docs/outputs.md"));
    let first = snippets
        .iter()
        .find(|s| s.contains("\"converged\""))
        .expect("a snippet reads the converged column");
    let wrong = first.replace("\"converged\"", "\"convergd\"");
    assert!(!run_snippet(&wrong).status.success());
}

fn main() -> std::process::ExitCode {
    harness::prepare();
    let python = common::python_need(PYTHON_MODULES);
    let mut tests = crate::tests![
        every_relative_link_and_anchor_resolves,
        a_broken_file_or_anchor_is_caught,
        anchors_follow_githubs_slugs,
        the_readme_is_at_most_12_kb,
        the_readme_minimal_config_runs_as_the_readme_says,
        a_broken_minimal_config_is_caught,
        the_guide_lists_every_key_with_its_label_and_direction,
        the_outputs_page_lists_every_metric_column_as_the_model_defines_it,
        the_guide_documents_every_key_the_config_accepts,
    ];
    tests.extend(
        crate::tests![
            the_outputs_pages_python_snippets_run_on_the_committed_reports,
            a_snippet_that_reads_a_wrong_column_fails,
        ]
        .into_iter()
        .map(|t| t.needs(&python)),
    );
    harness::run(tests)
}
