//! The `[surface]` table: which keys each surface kind takes, and the trial's surface drawn
//! from them.

use crate::config::{ConfigError, LoadedConfig, SurfaceConfig, SurfaceKind};
use crate::cpu::surface::{Motion, Shape, Surface, SurfaceError};
use crate::keys::Key;
use crate::param::Param;
use crate::sampler::Sampler;
use nalgebra::Vector3;

type Result<T> = std::result::Result<T, ConfigError>;

/// The keys each surface kind takes.
fn surface_keys(kind: SurfaceKind) -> &'static [&'static str] {
    match kind {
        SurfaceKind::Plane => &["normal", "distance"],
        SurfaceKind::Sphere => &["center", "radius"],
        SurfaceKind::Cylinder => &["point", "axis", "radius"],
        SurfaceKind::Bumps => &["normal", "distance", "amplitude", "wavelength"],
    }
}

/// Every key the surface kinds of the config need is given, and no other.
pub(super) fn surface_keys_given(cfg: &LoadedConfig, sc: &SurfaceConfig) -> Result<()> {
    let kinds = sc.kind.options();
    let what = || {
        let names: Vec<&str> = kinds.iter().map(|k| k.name()).collect();
        if kinds.len() == 1 {
            format!("kind = \"{}\"", names[0])
        } else {
            format!("kinds {}", names.join(", "))
        }
    };
    let given: [(&str, bool); 8] = [
        ("normal", sc.normal.is_some()),
        ("distance", sc.distance.is_some()),
        ("center", sc.center.is_some()),
        ("radius", sc.radius.is_some()),
        ("point", sc.point.is_some()),
        ("axis", sc.axis.is_some()),
        ("amplitude", sc.amplitude.is_some()),
        ("wavelength", sc.wavelength.is_some()),
    ];
    for (name, present) in given {
        let key = || format!("surface.{name}");
        let mut users = kinds
            .iter()
            .filter(|k| surface_keys(**k).contains(&name))
            .map(|k| k.name());
        let first_user = users.next();
        if present && first_user.is_none() {
            let takes: Vec<&str> = kinds
                .iter()
                .flat_map(|k| surface_keys(*k).iter().copied())
                .collect();
            return Err(cfg.error(
                &key(),
                format!("is not a key of {} (it takes {})", what(), takes.join(", ")),
            ));
        }
        if let (false, Some(user)) = (present, first_user) {
            return Err(cfg.error(&key(), format!("is required for kind = \"{user}\"")));
        }
    }
    Ok(())
}

/// The trial's surface: its kind and values drawn, its motion finite.
pub(super) fn surface(
    cfg: &LoadedConfig,
    sc: &SurfaceConfig,
    sampler: &mut Sampler,
) -> Result<Surface> {
    let kind = sampler.surface_kind(&sc.kind);
    let v = |a: Option<[f64; 3]>| Vector3::from(a.unwrap_or_default());
    let mut f = |key: Key, p: &Option<Param>| p.as_ref().map_or(0.0, |p| sampler.value(key, p));
    let shape = match kind {
        SurfaceKind::Plane => Shape::plane(v(sc.normal), f(Key::SurfaceDistance, &sc.distance)),
        SurfaceKind::Sphere => Shape::sphere(v(sc.center), f(Key::SurfaceRadius, &sc.radius)),
        SurfaceKind::Cylinder => {
            Shape::cylinder(v(sc.point), v(sc.axis), f(Key::SurfaceRadius, &sc.radius))
        }
        SurfaceKind::Bumps => {
            let distance = f(Key::SurfaceDistance, &sc.distance);
            let amplitude = f(Key::SurfaceAmplitude, &sc.amplitude);
            Shape::bumps(
                v(sc.normal),
                distance,
                amplitude,
                f(Key::SurfaceWavelength, &sc.wavelength),
            )
        }
    };
    let shape = shape.map_err(|e| surface_error(cfg, kind, e))?;
    let motion = match &sc.motion {
        None => Motion::default(),
        Some(m) => Motion {
            amplitude: sampler.value(Key::MotionAmplitude, &m.amplitude),
            frequency: sampler.value(Key::MotionFrequency, &m.frequency),
            phase: sampler.value(Key::MotionPhase, &m.phase),
        },
    };
    if !(motion.amplitude.is_finite() && motion.frequency.is_finite() && motion.phase.is_finite()) {
        return Err(cfg.error(
            "surface.motion",
            "amplitude, frequency and phase must be finite",
        ));
    }
    Surface::new(shape, motion).map_err(|e| surface_error(cfg, kind, e))
}

/// A surface's refusal as the config error of the key that caused it.
fn surface_error(cfg: &LoadedConfig, kind: SurfaceKind, e: SurfaceError) -> ConfigError {
    match e {
        SurfaceError::ZeroVector => {
            let key = if kind == SurfaceKind::Cylinder { "surface.axis" } else { "surface.normal" };
            cfg.error(key, "must be a non-zero vector")
        }
        SurfaceError::NonPositiveRadius => cfg.error("surface.radius", "must be positive"),
        SurfaceError::NonPositiveWavelength => cfg.error("surface.wavelength", "must be positive"),
        SurfaceError::NormalAlongX => cfg.error(
            "surface.normal",
            "bumps need a normal that is not along the R0 x axis (their pattern axes start from x)",
        ),
        SurfaceError::NoMotionDirection => cfg.error(
            "surface.motion",
            "this surface has no reference direction for motion (its centre or axis passes through the pivot)",
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::TEST_RIG;
    use crate::cpu::rng::NoiseKey;
    use crate::cpu::surface::Plane;
    use crate::sampler::DrawPlan;

    const PLANE: &str = "[surface]\nkind = \"plane\"\nnormal = [0.0, 0.0, 1.0]\ndistance = 30.0\n";

    /// TEST_RIG with its `[surface]` table replaced by `table`.
    fn rig_with_surface(table: &str) -> LoadedConfig {
        assert!(TEST_RIG.contains(PLANE));
        LoadedConfig::parse(&TEST_RIG.replacen(PLANE, table, 1)).unwrap()
    }

    /// The keys checked, then trial 0's surface.
    fn resolved(table: &str) -> Result<Surface> {
        let cfg = rig_with_surface(table);
        surface_keys_given(&cfg, &cfg.config.surface)?;
        let plan = DrawPlan::new(&cfg);
        let mut row = plan.row();
        let noise = NoiseKey { seed: 0, trial: 0 };
        let mut sampler = Sampler::new(noise, &plan, &mut row);
        surface(&cfg, &cfg.config.surface, &mut sampler)
    }

    #[test]
    fn each_kind_resolves_to_the_shape_it_names() {
        let s =
            resolved("[surface]\nkind = \"sphere\"\ncenter = [0.0, 0.0, 40.0]\nradius = 12.5\n");
        assert_eq!(
            s.unwrap().shape,
            Shape::Sphere {
                center: Vector3::new(0.0, 0.0, 40.0),
                radius: 12.5
            }
        );
        // The normal is made unit: (0, 0, 2) / 2.
        let s =
            resolved("[surface]\nkind = \"plane\"\nnormal = [0.0, 0.0, 2.0]\ndistance = 25.0\n");
        assert_eq!(
            s.unwrap().shape,
            Shape::Plane(Plane {
                normal: Vector3::z(),
                distance: 25.0
            })
        );
        let s = resolved(
            "[surface]\nkind = \"cylinder\"\npoint = [0.0, 0.0, 40.0]\naxis = [0.0, 3.0, 0.0]\nradius = 10.0\n",
        );
        assert_eq!(
            s.unwrap().shape,
            Shape::Cylinder {
                point: Vector3::new(0.0, 0.0, 40.0),
                axis: Vector3::y(),
                radius: 10.0
            }
        );
    }

    #[test]
    fn a_missing_or_foreign_key_is_named() {
        let e = resolved("[surface]\nkind = \"sphere\"\ncenter = [0.0, 0.0, 40.0]\n").unwrap_err();
        assert_eq!(e.key, "surface.radius");
        assert_eq!(e.message, "is required for kind = \"sphere\"");
        let e = resolved(&format!("{PLANE}radius = 3.0\n")).unwrap_err();
        assert_eq!(e.key, "surface.radius");
        assert_eq!(
            e.message,
            "is not a key of kind = \"plane\" (it takes normal, distance)"
        );
    }

    #[test]
    fn bad_values_name_their_key() {
        let e = resolved(
            "[surface]\nkind = \"cylinder\"\npoint = [0.0, 0.0, 40.0]\naxis = [0.0, 0.0, 0.0]\nradius = 10.0\n",
        )
        .unwrap_err();
        assert_eq!(
            (e.key.as_str(), e.message.as_str()),
            ("surface.axis", "must be a non-zero vector")
        );
        let e =
            resolved("[surface]\nkind = \"sphere\"\ncenter = [0.0, 0.0, 40.0]\nradius = -1.0\n")
                .unwrap_err();
        assert_eq!(
            (e.key.as_str(), e.message.as_str()),
            ("surface.radius", "must be positive")
        );
    }
}
