//! The WGSL program: the files of `shaders/`, one per CPU module (plus one of two files for
//! `cpu::rng`'s `mulhilo`, see [`Integers`]), concatenated at compile time (WGSL has no
//! includes; declarations may come in any order, so a plain concatenation is a valid module).

/// The files shared by every variant, in the order they are joined.
pub const FILES: [(&str, &str); 9] = [
    ("layout.wgsl", include_str!("../../shaders/layout.wgsl")),
    ("rng.wgsl", include_str!("../../shaders/rng.wgsl")),
    ("camera.wgsl", include_str!("../../shaders/camera.wgsl")),
    ("surface.wgsl", include_str!("../../shaders/surface.wgsl")),
    ("mirror.wgsl", include_str!("../../shaders/mirror.wgsl")),
    ("laws.wgsl", include_str!("../../shaders/laws.wgsl")),
    ("target.wgsl", include_str!("../../shaders/target.wgsl")),
    ("metrics.wgsl", include_str!("../../shaders/metrics.wgsl")),
    ("trial.wgsl", include_str!("../../shaders/trial.wgsl")),
];

/// How the generator's `mulhilo` gets the high word of a 32 x 32-bit product. 64-bit
/// integers (wgpu's `SHADER_INT64`) make the whole trial loop about 20 % faster on lavapipe;
/// devices without them use 16-bit halves. Both give the same integers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Integers {
    Int64,
    Int32,
}

impl Integers {
    /// The best the device was opened with.
    pub fn of(device: &wgpu::Device) -> Integers {
        if device.features().contains(wgpu::Features::SHADER_INT64) {
            Integers::Int64
        } else {
            Integers::Int32
        }
    }

    /// (file, source) of its `mulhilo`.
    pub fn file(self) -> (&'static str, &'static str) {
        match self {
            Integers::Int64 => (
                "rng_int64.wgsl",
                include_str!("../../shaders/rng_int64.wgsl"),
            ),
            Integers::Int32 => (
                "rng_int32.wgsl",
                include_str!("../../shaders/rng_int32.wgsl"),
            ),
        }
    }
}

/// (file, source) of the program for `integers`, in the order they are joined: the
/// `mulhilo` file right after `rng.wgsl`.
pub fn files(integers: Integers) -> Vec<(&'static str, &'static str)> {
    let mut files = FILES.to_vec();
    files.insert(2, integers.file());
    files
}

/// The whole program, with a comment before each file so that a line of the module can be
/// traced back to its file (see [`locate`]).
pub fn source(integers: Integers) -> String {
    let mut s = String::new();
    for (name, text) in files(integers) {
        s.push_str(&format!("// ---- {name}\n"));
        s.push_str(text);
        if !text.ends_with('\n') {
            s.push('\n');
        }
    }
    s
}

/// The file and 1-based line of a 1-based line of [`source`]`(integers)`.
pub fn locate(integers: Integers, line: usize) -> Option<(&'static str, usize)> {
    let mut first = 1;
    for (name, text) in files(integers) {
        let len = text.lines().count();
        let start = first + 1;
        if line >= start && line < start + len {
            return Some((name, line - start + 1));
        }
        first = start + len;
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    /// naga parses and validates the whole program, in both variants: a WGSL error fails
    /// `cargo test` with its file and line.
    #[test]
    fn program_validates() {
        for (integers, capabilities) in [
            (Integers::Int32, naga::valid::Capabilities::empty()),
            (Integers::Int64, naga::valid::Capabilities::SHADER_INT64),
        ] {
            let src = source(integers);
            let module = naga::front::wgsl::parse_str(&src).unwrap_or_else(|e| {
                let line = e
                    .location(&src)
                    .map(|l| l.line_number as usize)
                    .unwrap_or(0);
                panic!(
                    "{} at {:?}\n{}",
                    e.message(),
                    locate(integers, line),
                    e.emit_to_string(&src)
                )
            });
            let mut validator =
                naga::valid::Validator::new(naga::valid::ValidationFlags::all(), capabilities);
            if let Err(e) = validator.validate(&module) {
                panic!("{integers:?}: {}", e.emit_to_string(&src));
            }
            let entries: Vec<&str> = module
                .entry_points
                .iter()
                .map(|e| e.name.as_str())
                .collect();
            assert!(
                entries.contains(&"run_trials") && entries.contains(&"rng_test"),
                "{entries:?}"
            );
        }
    }

    /// The 32-bit variant needs no 64-bit integers: a device without them can run it.
    #[test]
    fn int32_program_needs_no_int64() {
        let src = source(Integers::Int32);
        assert!(!src.contains("u64") && !src.contains("i64"));
        let module = naga::front::wgsl::parse_str(&source(Integers::Int64)).unwrap();
        let mut validator = naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::empty(),
        );
        assert!(
            validator.validate(&module).is_err(),
            "the 64-bit variant should need SHADER_INT64"
        );
    }

    /// The codes the WGSL side uses for laws, failures, streams and kinds are the Rust ones.
    #[test]
    fn shared_constants_match() {
        use crate::cpu::rng::Stream;
        use crate::model::{Failure, Law};
        let module = naga::front::wgsl::parse_str(&source(Integers::Int32)).unwrap();
        let value = |name: &str| -> u32 {
            let (_, c) = module
                .constants
                .iter()
                .find(|(_, c)| c.name.as_deref() == Some(name))
                .unwrap_or_else(|| panic!("no const {name}"));
            match module.global_expressions[c.init] {
                naga::Expression::Literal(naga::Literal::U32(v)) => v,
                ref e => panic!("{name} = {e:?}"),
            }
        };
        for law in Law::ALL {
            let name = format!("LAW_{}", law.name().replace('-', "_").to_uppercase());
            assert_eq!(value(&name), law as u32, "{name}");
        }
        for f in Failure::ALL {
            let name = format!("FAILURE_{}", f.name().to_uppercase());
            assert_eq!(value(&name), f as u32, "{name}");
        }
        for m in crate::model::Metric::ALL {
            let name = format!("METRIC_{}", m.name().to_uppercase());
            assert_eq!(value(&name), m as u32, "{name}");
        }
        assert_eq!(value("STREAM_PIXEL_NOISE"), Stream::PixelNoise as u32);
        assert_eq!(value("STREAM_ENCODER_NOISE"), Stream::EncoderNoise as u32);
        assert_eq!(
            value("MAX_LATENCY_FRAMES"),
            crate::scenario::MAX_LATENCY_FRAMES
        );
        use crate::gpu::layout::*;
        let kinds = [
            ("SURFACE_PLANE", SURFACE_PLANE),
            ("SURFACE_SPHERE", SURFACE_SPHERE),
            ("SURFACE_CYLINDER", SURFACE_CYLINDER),
            ("SURFACE_BUMPS", SURFACE_BUMPS),
            ("TARGET_FIXED", TARGET_FIXED),
            ("TARGET_CIRCLE", TARGET_CIRCLE),
            ("TARGET_LINE", TARGET_LINE),
        ];
        for (name, kind) in kinds {
            assert_eq!(value(name), kind, "{name}");
        }
    }

    #[test]
    fn lines_map_back_to_files() {
        for integers in [Integers::Int32, Integers::Int64] {
            let src = source(integers);
            let mut found = 0;
            for (i, line) in src.lines().enumerate() {
                if line.contains("fn philox4x32_10(") || line.contains("fn mulhilo(") {
                    let (file, at) = locate(integers, i + 1).unwrap();
                    let want = if line.contains("mulhilo") {
                        integers.file().0
                    } else {
                        "rng.wgsl"
                    };
                    assert_eq!(file, want);
                    let text = files(integers)
                        .into_iter()
                        .find(|(name, _)| *name == file)
                        .unwrap()
                        .1;
                    assert_eq!(text.lines().nth(at - 1).unwrap(), line);
                    found += 1;
                }
            }
            assert_eq!(found, 2, "{integers:?}");
        }
    }
}
