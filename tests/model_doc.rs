//! `docs/model.md`, the project's model document, states the numbers the code is held to: its
//! reference table equals the one `tests/reference_table.rs` checks `simulate` against, and the
//! constants it names equal the code's.

mod common;

use laservs::internal::model::Law;

fn doc() -> String {
    std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/model.md")).unwrap()
}

/// The cells of the Markdown table rows of `doc` (between the outer bars).
fn rows(doc: &str) -> Vec<Vec<String>> {
    doc.lines()
        .filter(|l| l.starts_with('|') && !l.starts_with("|---"))
        .map(|l| {
            l.trim_matches('|')
                .split('|')
                .map(|c| c.trim().to_string())
                .collect()
        })
        .collect()
}

/// The leading number of each comma-separated item of `cell` ("80.8897 px, 9.537e-3 px").
fn numbers(cell: &str) -> Result<Vec<f64>, String> {
    cell.split(',')
        .map(|item| {
            let word = item.split_whitespace().next().unwrap_or("");
            word.parse::<f64>()
                .map_err(|_| format!("`{item}` does not start with a number"))
        })
        .collect()
}

/// The reference table of `doc` as (law, e_0, e(0.1 s), e(1 s), straightness, t90), in the
/// order of its rows.
fn reference_table(doc: &str) -> Result<Vec<common::Reference>, String> {
    let section = doc
        .split("\n## ")
        .find(|s| s.starts_with("Reference numbers"))
        .ok_or("no \"Reference numbers\" section")?;
    let rows = rows(section);
    let e0 = rows
        .iter()
        .find(|r| r[0].starts_with("$e_0$"))
        .ok_or("no e_0 row")?;
    let e0 = numbers(&e0[1])?[0];
    let mut table = Vec::new();
    for r in &rows {
        let Some((names, what)) = r[0].split_once(':') else {
            continue;
        };
        if !what.contains("e(1 s)") && !what.contains("same four") {
            continue;
        }
        let v = numbers(&r[1])?;
        let [e01, e1, straight, t90] = v[..] else {
            return Err(format!("{names}: {} numbers, not four", v.len()));
        };
        for name in names.split('/') {
            let law: Law = serde_json::from_value(serde_json::json!(name.trim()))
                .map_err(|_| format!("`{}` is not a law", name.trim()))?;
            table.push((law, e0, e01, e1, straight, t90));
        }
    }
    Ok(table)
}

#[test]
fn the_documents_reference_table_is_the_tested_one() {
    assert_eq!(reference_table(&doc()).unwrap(), common::REFERENCE_TABLE);
}

/// The comparison can fail: one digit changed in the document, or a row lost, is caught.
#[test]
fn a_changed_number_in_the_document_is_caught() {
    let doc = doc();
    let changed = doc.replacen("82.5707 px", "82.5708 px", 1);
    assert_ne!(changed, doc);
    assert_ne!(reference_table(&changed).unwrap(), common::REFERENCE_TABLE);
    let start = doc.find("| trifocal: same four").unwrap();
    let end = start + doc[start..].find('\n').unwrap() + 1;
    let lost = format!("{}{}", &doc[..start], &doc[end..]);
    assert_ne!(reference_table(&lost).unwrap(), common::REFERENCE_TABLE);
}

/// The constants the document names, as the code has them.
#[test]
fn the_documents_constants_are_the_codes() {
    let doc = doc();
    let row = |start: &str| {
        rows(&doc)
            .into_iter()
            .find(|r| r[0].starts_with(start))
            .unwrap_or_else(|| panic!("no row `{start}`"))
    };
    let bumps = numbers(&row("bumps residual")[1].replace(" / ", ", ")).unwrap();
    assert_eq!(
        bumps[0],
        laservs::internal::cpu::surface::BUMPS_RESIDUAL_TOL
    );
    let shader = include_str!("../shaders/surface.wgsl");
    assert!(
        shader.contains(&format!("BUMPS_RESIDUAL_TOL: f32 = {:e}", bumps[1]))
            || shader.contains(&format!("BUMPS_RESIDUAL_TOL: f32 = {}", bumps[1])),
        "shaders/surface.wgsl does not set BUMPS_RESIDUAL_TOL to {}",
        bumps[1]
    );
    assert_eq!(
        numbers(&row("pivot-on-baseline")[1]).unwrap()[0],
        laservs::internal::resolve::COLLINEAR_TOLERANCE_RAD
    );
    assert_eq!(
        numbers(&row("trifocal singular")[1]).unwrap()[0],
        laservs::internal::cpu::laws::TRIFOCAL_SINGULAR
    );
    assert!(doc.contains(&format!(
        "`MAX_LATENCY_FRAMES` = {}",
        laservs::internal::scenario::MAX_LATENCY_FRAMES
    )));
}
