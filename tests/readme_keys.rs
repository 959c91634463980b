//! The README's table of key labels and directions is the registry's (`keys::markdown_table`):
//! a key added, renamed or relabelled in `src/keys.rs` without the README fails here. Likewise
//! its table of metric columns is `Metric::markdown_table`.

fn readme() -> String {
    std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md")).unwrap()
}

/// Whether `readme` holds the registry's table, whole.
fn check(readme: &str) -> Result<(), String> {
    let table = laservs::internal::keys::markdown_table();
    if readme.contains(&table) {
        Ok(())
    } else {
        Err(format!(
            "README.md lacks the registry's table; paste this under \"Key labels and directions\":\n{table}"
        ))
    }
}

#[test]
fn the_readme_lists_every_key_with_its_label_and_direction() {
    check(&readme()).unwrap();
}

#[test]
fn a_relabelled_key_in_the_readme_is_caught() {
    let readme = readme();
    let edited = readme.replacen("| camera rotation error |", "| camera rotation |", 1);
    assert_ne!(
        edited, readme,
        "the README's table has no camera rotation row"
    );
    assert!(check(&edited).is_err());
}

#[test]
fn the_readme_lists_every_metric_column_as_the_model_defines_it() {
    let table = laservs::internal::model::Metric::markdown_table();
    assert!(
        readme().contains(&table),
        "README.md lacks the metric columns as src/model.rs defines them; paste this under \"Outputs\":\n{table}"
    );
    // The check can fail: a reworded meaning is not the model's table.
    let edited = readme().replacen("least squares over the steps", "fitted over the steps", 1);
    assert!(!edited.contains(&table));
}
