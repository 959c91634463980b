//! What a campaign tested, in words: the conditions that open `summary.json` and the page
//! and travel in the table's metadata, so that a report (or a table concatenated with
//! others) says what it ran under without its config.

use crate::config::{CalibrationMethod, Config, Gain, StereoCorrection, TaskKind};
use crate::keys::{Key, ParamRef, column_label};
use crate::param::{Choice, PerCamera, list_words};
use crate::sampler::{Beam, per_camera_name, sweep_of};
use crate::schema::summary::{Condition, How};

/// Every condition of `c`, in the registry's order after the surface, the task and the
/// beliefs' source: each setting that differs from its default, each drawn key with its
/// distribution, each swept key with its values.
pub fn conditions(c: &Config) -> Vec<Condition> {
    let mut out = settings(c);
    let defaults = c.with_defaults();
    for key in Key::ALL {
        let Some(p) = key.param(c) else { continue };
        if by_camera(c, key, p) {
            for i in 0..c.cameras.len() {
                let name = per_camera_name(key, i);
                out.extend(condition(c, &name, key, Some(i), p.at(i), &defaults));
            }
        } else {
            out.extend(condition(c, key.name(), key, None, p, &defaults));
        }
    }
    out.extend(cones(c));
    out
}

/// Whether a per-camera key is said camera by camera: given as a list, or swept per camera.
fn by_camera(c: &Config, key: Key, p: ParamRef) -> bool {
    key.per_camera()
        && (matches!(p, ParamRef::PerCamera(PerCamera::Each(_)))
            || c.sweeps
                .iter()
                .any(|s| s.key.key == key && s.key.camera.is_some()))
}

/// The condition of one key (or one camera's value), or `None` at its default.
fn condition(
    c: &Config,
    name: &str,
    key: Key,
    camera: Option<usize>,
    p: ParamRef,
    defaults: &Config,
) -> Option<Condition> {
    let label = column_label(name);
    let (how, value) = if let Some(s) = sweep_of(c, key, camera) {
        (How::Swept, list_words(&s.values))
    } else if !p.is_fixed() {
        (How::Drawn, p.in_words())
    } else {
        let default = key
            .param(defaults)
            .and_then(|d| d.at(camera.unwrap_or(0)).fixed_value());
        if default.is_some() && default == p.fixed_value() {
            return None;
        }
        (How::Fixed, p.in_words())
    };
    let every = key.per_camera() && camera.is_none() && c.cameras.len() > 1;
    let value = if every && how != How::Swept {
        format!("{value} (each camera)")
    } else {
        value
    };
    Some(words(name, &label, how, value))
}

fn words(key: &str, label: &str, how: How, value: String) -> Condition {
    Condition {
        key: key.into(),
        label: label.into(),
        how,
        value,
    }
}

/// The settings that are not numbers: the surface's kind, a tracking task, calibration by
/// procedure, the stereo correction.
fn settings(c: &Config) -> Vec<Condition> {
    let mut out = vec![match &c.surface.kind {
        Choice::Fixed(k) => words("surface.kind", "surface", How::Fixed, k.name().into()),
        Choice::Choice(ks) => {
            let names: Vec<&str> = ks.iter().map(|k| k.name()).collect();
            words(
                "surface.kind",
                "surface",
                How::Drawn,
                format!("one of {}", names.join(", ")),
            )
        }
    }];
    if c.task.kind == TaskKind::Tracking {
        out.push(words("task.kind", "task", How::Fixed, "tracking".into()));
    }
    if c.calibration.method == CalibrationMethod::Estimate {
        out.push(words(
            "calibration.method",
            "beliefs",
            How::Fixed,
            "estimated by a simulated calibration".into(),
        ));
    }
    if let Gain::Adaptive(a) = &c.sim.gain {
        let value = format!(
            "adaptive: λ(0) = {}, λ(∞) = {}, λ'(0) = {}",
            a.at_zero, a.at_infinity, a.slope_at_zero
        );
        out.push(words("sim.gain", "gain λ", How::Fixed, value));
    }
    out.extend(lenses(c));
    if c.sensor.stereo_correction == StereoCorrection::Optimal {
        out.push(words(
            "sensor.stereo_correction",
            "stereo correction",
            How::Fixed,
            "optimal".into(),
        ));
    }
    out
}

/// Each camera's calibration file and lens distortion, where it has them.
fn lenses(c: &Config) -> Vec<Condition> {
    let mut out = Vec::new();
    for (i, cam) in c.cameras.iter().enumerate() {
        if let Some(file) = &cam.file {
            let (key, label) = (
                format!("camera[{i}].file"),
                format!("camera {i} calibration"),
            );
            out.push(words(&key, &label, How::Fixed, file.clone()));
        }
        let names = ["k1", "k2", "p1", "p2", "k3"];
        let terms: Vec<String> = (names.iter().zip(cam.distortion()))
            .filter(|(_, v)| *v != 0.0)
            .map(|(n, v)| format!("{n} = {v}"))
            .collect();
        if !terms.is_empty() {
            let (key, label) = (
                format!("camera[{i}].distortion"),
                format!("camera {i} lens"),
            );
            out.push(words(&key, &label, How::Fixed, terms.join(", ")));
        }
    }
    out
}

/// Start and target beams drawn on cones.
fn cones(c: &Config) -> Vec<Condition> {
    crate::sampler::cones(c)
        .into_iter()
        .filter_map(|cone| {
            let label = match cone.beam {
                Beam::Start => "start beam",
                Beam::Anchor => "target beam",
            };
            let cap = format!("uniform on the {}° cap around z_nom", cone.deg?);
            Some(words(cone.key, label, How::Drawn, cap))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::LoadedConfig;

    use crate::config::TEST_RIG as RIG;

    fn of(extra: &str) -> Vec<(String, How, String)> {
        let cfg = LoadedConfig::parse(&format!("{RIG}{extra}")).unwrap();
        conditions(&cfg.config)
            .into_iter()
            .map(|c| (c.key, c.how, c.value))
            .collect()
    }

    fn row(key: &str, how: How, value: &str) -> (String, How, String) {
        (key.into(), how, value.into())
    }

    #[test]
    fn defaults_are_left_out_and_the_rest_said_in_words() {
        // The surface and its distance have no default: they are said. Gain 10 is the default.
        // Registry order: the surface's sizes come after the beliefs.
        assert_eq!(
            of("[sim]\ngain = 10.0\n"),
            [
                row("surface.kind", How::Fixed, "plane"),
                row("surface.distance", How::Fixed, "30"),
            ]
        );
        let got = of("[sim]\ngain = 12\n[sensor]\npixel_noise_px = 0.5\n\
             [perturb]\ncamera_rotation_deg = { uniform = [0.0, 5.0] }\n\
             focal_scale = [0.0, { normal = { mean = 0.0, std = 0.01, clamp = [-0.02, 0.02] } }]\n\
             [[sweep]]\nkey = \"sim.steps\"\nvalues = [200, 400]\n");
        assert_eq!(
            got[1..],
            [
                row("sim.steps", How::Swept, "200, 400"),
                row("sim.gain", How::Fixed, "12"),
                row("sensor.pixel_noise_px", How::Fixed, "0.5"),
                row(
                    "perturb.camera_rotation_deg",
                    How::Drawn,
                    "uniform on [0, 5] (each camera)"
                ),
                row(
                    "perturb.focal_scale[1]",
                    How::Drawn,
                    "normal (mean 0, std 0.01) clamped to [-0.02, 0.02]"
                ),
                row("surface.distance", How::Fixed, "30"),
            ]
        );
    }

    #[test]
    fn gain_schedules_and_per_law_gains_are_said() {
        let got = of(
            "[sim]\ngain = { adaptive = { at_zero = 40.0, at_infinity = 4.0, slope_at_zero = 3.0 } }\n\
             [sim.gains]\ntrifocal = 12.0\n",
        );
        assert!(
            got.contains(&row(
                "sim.gain",
                How::Fixed,
                "adaptive: λ(0) = 40, λ(∞) = 4, λ'(0) = 3"
            )),
            "{got:?}"
        );
        assert!(
            got.contains(&row("sim.gains.trifocal", How::Fixed, "12")),
            "{got:?}"
        );
        let swept = of("[[sweep]]\nkey = \"sim.gains.epipolar\"\nvalues = [5.0, 20.0]\n");
        assert!(
            swept.contains(&row("sim.gains.epipolar", How::Swept, "5, 20")),
            "{swept:?}"
        );
        assert!(
            !swept.iter().any(|r| r.0 == "sim.gains.trifocal"),
            "{swept:?}"
        );
    }

    #[test]
    fn a_lens_is_said_with_its_coefficients() {
        let source = RIG.replacen(
            "resolution = [640, 480]",
            "resolution = [640, 480]\ndistortion = [-0.3, 0.1, 0.0, 0.0, 0.0]",
            1,
        );
        assert_ne!(source, RIG);
        let rows = |source: &str| -> Vec<_> {
            let cfg = LoadedConfig::parse(source).unwrap();
            (conditions(&cfg.config).into_iter())
                .map(|c| (c.key, c.how, c.value))
                .collect()
        };
        let got = rows(&source);
        assert!(
            got.contains(&row(
                "camera[0].distortion",
                How::Fixed,
                "k1 = -0.3, k2 = 0.1"
            )),
            "{got:?}"
        );
        let pinhole = rows(RIG);
        assert!(
            !pinhole.iter().any(|c| c.0.ends_with("distortion")),
            "{pinhole:?}"
        );
    }

    #[test]
    fn a_camera_swept_alone_and_cones_are_said_by_camera() {
        let got = of("[perturb]\ncamera_center_mm = 0.5\n\
             [scenario]\nstart_cone_deg = 6\n\
             [[sweep]]\nkey = \"perturb.camera_center_mm[1]\"\nvalues = [0.0, 1.0]\n");
        assert_eq!(
            got[1..],
            [
                row("perturb.camera_center_mm[0]", How::Fixed, "0.5"),
                row("perturb.camera_center_mm[1]", How::Swept, "0, 1"),
                row("surface.distance", How::Fixed, "30"),
                row(
                    "scenario.start_cone_deg",
                    How::Drawn,
                    "uniform on the 6° cap around z_nom"
                ),
            ]
        );
        let labels: Vec<String> = conditions(
            &LoadedConfig::parse(&format!("{RIG}[perturb]\ncamera_center_mm = [0.5, 0.0]\n"))
                .unwrap()
                .config,
        )
        .into_iter()
        .map(|c| c.label)
        .collect();
        assert_eq!(labels[1], "camera 0 centre error (mm)");
    }
}
