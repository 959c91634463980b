//! Every validation error: a bad config is rejected before any work, with a message that names
//! the key and, where the parser knows it, the line.

mod common;

use laservs::internal::config::LoadedConfig;
use laservs::internal::resolve::Calibration;

/// The error for `source`, whether from parsing or from building the scenario.
fn error(source: &str) -> String {
    match LoadedConfig::parse(source) {
        Err(e) => e.to_string(),
        Ok(cfg) => match laservs::internal::resolve::single(&cfg, 0, Calibration::Exact) {
            Err(e) => e.to_string(),
            Ok(_) => panic!("config was accepted:\n{source}"),
        },
    }
}

/// 1-based line of the first line of `source` that contains `marker`.
fn line_of(source: &str, marker: &str) -> usize {
    source
        .lines()
        .position(|l| l.contains(marker))
        .unwrap_or_else(|| panic!("no `{marker}`"))
        + 1
}

/// Applies `edits` to the paper config and checks that the error names `key`, says `words`, and
/// points at the line containing `marker`.
fn expect(edits: &[(&str, &str)], key: &str, words: &str, marker: &str) {
    let source = common::paper_with(edits);
    let msg = error(&source);
    assert!(msg.contains(key), "`{key}` not named in: {msg}");
    assert!(msg.contains(words), "`{words}` not said in: {msg}");
    let line = format!("line {}", line_of(&source, marker));
    assert!(msg.contains(&line), "not at {line}: {msg}");
}

const CAMERA_1: &str = "[[camera]]            # camera 1\ncenter = [-8.0, -5.0, 0.0]\nlook_at = [0.0, 0.0, 30.0]\nf = 800.0\nprincipal_point = [320.0, 240.0]\nresolution = [640, 480]\n";
const PLANE: &str = "kind = \"plane\"\nnormal = [-0.29552020666133955, 0.0, 0.955336489125606]\ndistance = 28.66009467376818";

#[test]
fn unknown_law() {
    expect(
        &[(
            "\"standard\", \"alternate\"",
            "\"standard\", \"quadrifocal\"",
        )],
        "quadrifocal",
        "unknown variant",
        "quadrifocal",
    );
}

#[test]
fn unknown_key() {
    expect(
        &[("gain = 10.0", "gain = 10.0\ngian = 3.0")],
        "gian",
        "unknown field",
        "gian",
    );
    expect(
        &[("[sensor]", "[sensr]")],
        "sensr",
        "unknown field",
        "[sensr]",
    );
}

#[test]
fn wrong_type() {
    expect(
        &[("steps = 1000", "steps = -5")],
        "",
        "non-negative integer",
        "steps = -5",
    );
}

#[test]
fn duplicate_and_missing_controllers() {
    expect(
        &[("\"standard\", \"alternate\"", "\"standard\", \"standard\"")],
        "controllers",
        "listed twice",
        "controllers =",
    );
    let source = common::paper_with(&[(
        "\"standard\", \"alternate\", \"epipolar\", \"epipolar-printed\", \"trifocal\", \"trifocal-printed\"",
        "",
    )]);
    assert!(error(&source).contains("at least one controller"));
}

#[test]
fn trifocal_with_one_camera() {
    expect(
        &[(CAMERA_1, "")],
        "controllers",
        "needs 2 cameras",
        "controllers =",
    );
}

#[test]
fn three_cameras() {
    let third = format!(
        "{CAMERA_1}\n{}",
        CAMERA_1.replace("# camera 1", "# camera 2")
    );
    expect(
        &[(CAMERA_1, &third)],
        "camera",
        "1 or 2 [[camera]]",
        "[[camera]]",
    );
}

#[test]
fn pivot_collinear_with_the_camera_centres() {
    expect(
        &[("center = [-8.0, -5.0, 0.0]", "center = [-8.0, 5.0, 0.0]")],
        "camera[1].center",
        "line through the camera centres",
        "center = [-8.0, 5.0, 0.0]",
    );
}

#[test]
fn cameras_at_the_same_place() {
    expect(
        &[(
            "center = [-8.0, -5.0, 0.0]",
            "center = [8.0, -5.0, 0.0]  # as camera 0",
        )],
        "camera[1].center",
        "same centre",
        "# as camera 0",
    );
}

#[test]
fn camera_at_the_pivot_with_an_epipolar_law() {
    expect(
        &[("center = [8.0, -5.0, 0.0]", "center = [0.0, 0.0, 0.0]")],
        "camera[0].center",
        "pivot",
        "center = [0.0, 0.0, 0.0]",
    );
}

#[test]
fn start_not_visible() {
    expect(
        &[("start = [-0.12, 0.10, 1.0]", "start = [0.0, 0.45, 1.0]")],
        "task.start",
        "not visible in camera",
        "start = [0.0, 0.45, 1.0]",
    );
}

#[test]
fn start_outside_the_mirror_range() {
    expect(
        &[("start = [-0.12, 0.10, 1.0]", "start = [0.7, 0.0, 1.0]")],
        "task.start",
        "outside the mirror range",
        "start = [0.7",
    );
}

#[test]
fn target_off_the_surface() {
    expect(
        &[
            (
                PLANE,
                "kind = \"sphere\"\ncenter = [0.0, 0.0, 45.0]\nradius = 16.0",
            ),
            ("target = [0.10, -0.08, 1.0]", "target = [0.45, 0.0, 1.0]"),
        ],
        "task.target",
        "misses the surface",
        "target = [0.45",
    );
}

#[test]
fn zero_beam() {
    expect(
        &[("target = [0.10, -0.08, 1.0]", "target = [0.0, 0.0, 0.0]")],
        "task.target",
        "non-zero direction",
        "target = [0.0, 0.0, 0.0]",
    );
}

#[test]
fn non_positive_sim_values() {
    expect(
        &[("dt = 0.001", "dt = 0.0")],
        "sim.dt",
        "must be positive",
        "dt = 0.0",
    );
    expect(
        &[("gain = 10.0", "gain = -1.0")],
        "sim.gain",
        "must be positive",
        "gain = -1.0",
    );
    expect(
        &[("tolerance_px = 0.5", "tolerance_px = 0.0")],
        "sim.tolerance_px",
        "must be positive",
        "tolerance_px = 0.0",
    );
    expect(
        &[("steps = 1000", "steps = 0")],
        "sim.steps",
        "at least 1",
        "steps = 0",
    );
}

#[test]
fn mirror_limits() {
    expect(
        &[("max_rate = 50.0", "max_rate = 0.0")],
        "mirror.max_rate",
        "must be positive",
        "max_rate = 0.0",
    );
    expect(
        &[("range_deg = 30.0", "range_deg = 95.0")],
        "mirror.range_deg",
        "(0, 90)",
        "range_deg = 95.0",
    );
}

#[test]
fn sensor_values() {
    expect(
        &[("pixel_noise_px = 0.0", "pixel_noise_px = -0.5")],
        "sensor.pixel_noise_px",
        "zero or positive",
        "pixel_noise_px = -0.5",
    );
    expect(
        &[("encoder_noise_rad = 0.0", "encoder_noise_rad = -1e-3")],
        "sensor.encoder_noise_rad",
        "zero or positive",
        "encoder_noise_rad",
    );
    expect(
        &[("latency_frames = 0", "latency_frames = 33")],
        "sensor.latency_frames",
        "at most 32",
        "latency_frames = 33",
    );
}

#[test]
fn focal_length() {
    expect(
        &[("f = 800.0", "f = 800.0\nfx = 700.0")],
        "camera[0].f",
        "not both",
        "f = 800.0",
    );
    expect(
        &[("f = 800.0\n", "")],
        "camera[0].fx",
        "focal length",
        "# camera 0",
    );
    expect(
        &[("f = 800.0", "f = -800.0")],
        "camera[0].f",
        "must be positive",
        "f = -800.0",
    );
}

#[test]
fn camera_geometry() {
    expect(
        &[("look_at = [0.0, 0.0, 30.0]", "look_at = [8.0, -5.0, 0.0]")],
        "camera[0].look_at",
        "equals the camera centre",
        "look_at = [8.0, -5.0, 0.0]",
    );
    expect(
        &[(
            "look_at = [0.0, 0.0, 30.0]",
            "look_at = [0.0, 0.0, 30.0]\ndown = [-8.0, 5.0, 30.0]",
        )],
        "camera[0].down",
        "parallel",
        "down =",
    );
    expect(
        &[("resolution = [640, 480]", "resolution = [0, 480]")],
        "camera[0].resolution",
        "at least 1 x 1",
        "resolution = [0, 480]",
    );
}

#[test]
fn surface_keys_by_kind() {
    expect(
        &[(
            "distance = 28.66009467376818",
            "distance = 28.66009467376818\nradius = 3.0",
        )],
        "surface.radius",
        "not a key of kind = \"plane\"",
        "radius = 3.0",
    );
    expect(
        &[(PLANE, "kind = \"sphere\"\ncenter = [0.0, 0.0, 45.0]")],
        "surface.radius",
        "required for kind = \"sphere\"",
        "[surface]",
    );
    expect(
        &[(
            PLANE,
            "kind = \"sphere\"\ncenter = [0.0, 0.0, 45.0]\nradius = -2.0",
        )],
        "surface.radius",
        "must be positive",
        "radius = -2.0",
    );
    expect(
        &[(
            PLANE,
            "kind = \"cylinder\"\npoint = [0.0, 0.0, 40.0]\naxis = [0.0, 0.0, 0.0]\nradius = 10.0",
        )],
        "surface.axis",
        "non-zero",
        "axis =",
    );
    expect(
        &[(
            PLANE,
            "kind = \"bumps\"\nnormal = [1.0, 0.0, 0.0]\ndistance = 30.0\namplitude = 1.0\nwavelength = 5.0",
        )],
        "surface.normal",
        "x axis",
        "normal = [1.0",
    );
    expect(
        &[(
            PLANE,
            "kind = \"bumps\"\nnormal = [0.0, 0.0, 1.0]\ndistance = 30.0\namplitude = 1.0\nwavelength = 0.0",
        )],
        "surface.wavelength",
        "must be positive",
        "wavelength = 0.0",
    );
    expect(
        &[(PLANE, "kind = \"torus\"")],
        "torus",
        "unknown variant",
        "torus",
    );
}

#[test]
fn motion_without_a_direction() {
    expect(
        &[(
            PLANE,
            "kind = \"sphere\"\ncenter = [0.0, 0.0, 0.0]\nradius = 40.0\nmotion = { amplitude = 0.5, frequency = 1.0 }",
        )],
        "surface.motion",
        "reference direction",
        "motion =",
    );
}

#[test]
fn task_keys_by_kind() {
    expect(
        &[(
            "target = [0.10, -0.08, 1.0]",
            "target = [0.10, -0.08, 1.0]\nradius_mm = 2.0",
        )],
        "task.radius_mm",
        "not used by kind = \"regulation\"",
        "radius_mm",
    );
    expect(
        &[("target = [0.10, -0.08, 1.0]", "")],
        "task.target",
        "required for regulation",
        "[task]",
    );
    let circle =
        "kind = \"tracking\"\npath = \"circle\"\ncenter = [0.0, 0.0, 1.0]\nspeed_mm_s = 5.0";
    expect(
        &[("target = [0.10, -0.08, 1.0]", circle)],
        "task.radius_mm",
        "required for path = \"circle\"",
        "[task]",
    );
    expect(
        &[(
            "target = [0.10, -0.08, 1.0]",
            "kind = \"tracking\"\npath = \"line\"\ntarget = [0.0, 0.0, 1.0]\nspeed_mm_s = 5.0",
        )],
        "task.direction",
        "required for path = \"line\"",
        "[task]",
    );
}

#[test]
fn tracking_path_that_leaves_the_image() {
    let circle = "kind = \"tracking\"\npath = \"circle\"\ncenter = [0.0, 0.0, 1.0]\nradius_mm = 14.0\nspeed_mm_s = 20.0";
    expect(
        &[("target = [0.10, -0.08, 1.0]", circle)],
        "task.center",
        "tracking path at t =",
        "center = [0.0, 0.0, 1.0]",
    );
}

#[test]
fn broken_toml() {
    expect(&[("dt = 0.001", "dt = = 0.001")], "", "", "dt = = 0.001");
}
