//! A test skipped for want of a GPU adapter shows in the plain summary: the `gpu_host` test
//! binary, run with the Vulkan loader pointed at no driver, reports its GPU tests `ignored`
//! and counts them in its `test result:` line (under libtest they printed `ok`).

use std::path::PathBuf;
use std::process::Command;

/// The most recently built test binary `name-<hash>` beside this one.
fn sibling_test(name: &str) -> PathBuf {
    use std::os::unix::fs::PermissionsExt;
    let me = std::env::current_exe().unwrap();
    let dir = me.parent().unwrap();
    std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| {
            let file = e.file_name().to_string_lossy().into_owned();
            let executable = e
                .metadata()
                .is_ok_and(|m| m.is_file() && m.permissions().mode() & 0o111 != 0);
            executable
                && file
                    .strip_prefix(&format!("{name}-"))
                    .is_some_and(|hash| hash.chars().all(|c| c.is_ascii_hexdigit()))
        })
        .max_by_key(|e| e.metadata().and_then(|m| m.modified()).ok())
        .map(|e| e.path())
        .unwrap_or_else(|| {
            panic!(
                "no {name} test binary in {}: `cargo test` builds it",
                dir.display()
            )
        })
}

#[test]
fn a_missing_adapter_is_counted_as_ignored() {
    let out = Command::new(sibling_test("gpu_host"))
        .env("VK_ICD_FILENAMES", "/nonexistent/no_driver.json")
        .env("VK_DRIVER_FILES", "/nonexistent/no_driver.json")
        .env_remove("CI")
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stdout}\n{stderr}");
    assert!(
        stdout.contains("test batching_keeps_every_item_in_order")
            && stdout.contains("... ignored"),
        "{stdout}"
    );
    let summary = stdout
        .lines()
        .find(|l| l.starts_with("test result:"))
        .unwrap_or_else(|| panic!("no summary in {stdout}"));
    assert!(summary.contains(" 8 ignored"), "{summary}");
    assert!(
        stderr.contains("SKIPPED") && stderr.contains("no GPU/Vulkan adapter"),
        "{stderr}"
    );
}

/// And under `CI=true` the same missing adapter is a failure, never a skip.
#[test]
fn in_ci_a_missing_adapter_fails() {
    let out = Command::new(sibling_test("gpu_host"))
        .env("VK_ICD_FILENAMES", "/nonexistent/no_driver.json")
        .env("VK_DRIVER_FILES", "/nonexistent/no_driver.json")
        .env("CI", "true")
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("CI=true"));
}
