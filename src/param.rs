//! Config values that are either a number or a distribution to draw from, once per trial:
//! `{ uniform = [a, b] }`, `{ normal = { mean = m, std = s, clamp = [a, b] } }`,
//! `{ lognormal = { mu = m, sigma = s } }`, `{ choice = [v1, v2, ...] }`.

use crate::cpu::rng::{NoiseKey, philox4x32_10};
use nalgebra::Vector3;
use serde::de::{self, Deserializer, MapAccess, SeqAccess, Visitor};
use serde::{Deserialize, Serialize};
use std::fmt;

/// A real-valued config key.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum Param {
    Fixed(f64),
    Uniform(f64, f64),
    Normal {
        mean: f64,
        std: f64,
        clamp: Option<(f64, f64)>,
    },
    LogNormal {
        mu: f64,
        sigma: f64,
    },
    Choice(Vec<f64>),
}

impl Param {
    pub fn is_fixed(&self) -> bool {
        matches!(self, Param::Fixed(_))
    }

    /// The value or distribution in words: `2`, `uniform on [0, 5]`,
    /// `normal (mean 0, std 1) clamped to [-2, 2]`, `lognormal (mu 0, sigma 0.5)`,
    /// `one of 1, 2, 4`.
    pub fn in_words(&self) -> String {
        match self {
            Param::Fixed(v) => format!("{v}"),
            Param::Uniform(a, b) => format!("uniform on [{a}, {b}]"),
            Param::Normal { mean, std, clamp } => {
                let clamp = clamp.map_or(String::new(), |(a, b)| format!(" clamped to [{a}, {b}]"));
                format!("normal (mean {mean}, std {std}){clamp}")
            }
            Param::LogNormal { mu, sigma } => format!("lognormal (mu {mu}, sigma {sigma})"),
            Param::Choice(v) => format!("one of {}", list_words(v)),
        }
    }

    /// The smallest closed interval that holds every value the parameter can take. A normal's
    /// tails end at `mean ± Z_MAX·std` ([`z_max`]): no draw of the generator lies beyond.
    pub fn support(&self) -> (f64, f64) {
        match self {
            Param::Fixed(v) => (*v, *v),
            Param::Uniform(a, b) => (a.min(*b), a.max(*b)),
            Param::Normal { mean, std, clamp } => {
                let (lo, hi) = (mean - std * z_max(), mean + std * z_max());
                match clamp {
                    Some((a, b)) => (lo.clamp(*a, *b), hi.clamp(*a, *b)),
                    None => (lo, hi),
                }
            }
            Param::LogNormal { mu, sigma } => {
                ((mu - sigma * z_max()).exp(), (mu + sigma * z_max()).exp())
            }
            Param::Choice(v) => v
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
                    (lo.min(*x), hi.max(*x))
                }),
        }
    }

    /// Why some draw of the parameter would not be a finite number (its numbers are finite:
    /// the config refuses any other), or `None`.
    pub fn overflow(&self) -> Option<String> {
        let z = z_max();
        match self {
            Param::Uniform(a, b) if a.is_finite() && b.is_finite() && !(b - a).is_finite() => Some(
                format!("uniform = [{a:e}, {b:e}]: its width overflows; draws would be infinite"),
            ),
            Param::Normal { mean, std, clamp } if mean.is_finite() && std.is_finite() => {
                let (lo, hi) = (mean - std * z, mean + std * z);
                let clamped = clamp.is_some_and(|(a, b)| a.is_finite() && b.is_finite());
                let finite = clamped || (lo.is_finite() && hi.is_finite());
                (!finite).then(|| {
                    format!(
                        "normal mean {mean:e} ± {z:.3} × std {std:e} overflows; draws could be infinite"
                    )
                })
            }
            Param::LogNormal { mu, sigma }
                if mu.is_finite() && sigma.is_finite() && !(mu + sigma * z).exp().is_finite() =>
            {
                Some(format!(
                    "lognormal exp(mu + {z:.3} × sigma) = exp({:e}) overflows; draws could be infinite",
                    mu + sigma * z
                ))
            }
            _ => None,
        }
    }

    /// The value for one trial from its random words (only the distributions use them).
    pub fn sample(&self, w: [u32; 4]) -> f64 {
        match self {
            Param::Fixed(v) => *v,
            Param::Uniform(a, b) => a + (b - a) * unit_interval(w[0], w[1]),
            Param::Normal { mean, std, clamp } => {
                let x = mean + std * standard_normal(w);
                clamp.map_or(x, |(a, b)| x.clamp(a, b))
            }
            Param::LogNormal { mu, sigma } => (mu + sigma * standard_normal(w)).exp(),
            Param::Choice(v) => v[choice_index(w[0], w[1], v.len())],
        }
    }
}

/// A uniform number in [0, 1) with 53 random bits.
pub fn unit_interval(a: u32, b: u32) -> f64 {
    let bits = (u64::from(a >> 5) << 26) | u64::from(b >> 6);
    bits as f64 * (1.0 / 9_007_199_254_740_992.0)
}

/// A unit direction uniform on the spherical cap of half-angle `cone_deg` around z_nom.
pub fn cap_direction(w: [u32; 4], cone_deg: f64) -> Vector3<f64> {
    let cos_max = cone_deg.to_radians().cos();
    let cos_t = 1.0 - unit_interval(w[0], w[1]) * (1.0 - cos_max);
    let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
    let phi = std::f64::consts::TAU * unit_interval(w[2], w[3]);
    Vector3::new(sin_t * phi.cos(), sin_t * phi.sin(), cos_t)
}

/// A uniform number in (0, 1) with 53 random bits.
fn open_unit_interval(a: u32, b: u32) -> f64 {
    let bits = (u64::from(a >> 5) << 26) | u64::from(b >> 6);
    (bits as f64 + 0.5) * (1.0 / 9_007_199_254_740_992.0)
}

/// The largest |z| that [`standard_normal`] can return: the radius of Box-Muller on the
/// smallest open uniform, 2^-54 (about 8.65).
pub fn z_max() -> f64 {
    (-2.0 * open_unit_interval(0, 0).ln()).sqrt()
}

/// One standard normal number from four words (Box-Muller on two 53-bit uniforms).
pub fn standard_normal(w: [u32; 4]) -> f64 {
    let r = (-2.0 * open_unit_interval(w[0], w[1]).ln()).sqrt();
    r * (std::f64::consts::TAU * unit_interval(w[2], w[3])).cos()
}

fn choice_index(a: u32, b: u32, len: usize) -> usize {
    ((unit_interval(a, b) * len as f64) as usize).min(len - 1)
}

/// An integer config key: a number or `{ choice = [...] }`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum IntParam {
    Fixed(u32),
    Choice(Vec<u32>),
}

/// `1, 2, 4`: numbers as they read back.
pub fn list_words<T: fmt::Display>(v: &[T]) -> String {
    v.iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join(", ")
}

impl IntParam {
    pub fn is_fixed(&self) -> bool {
        matches!(self, IntParam::Fixed(_))
    }

    /// The value or choice in words, as [`Param::in_words`].
    pub fn in_words(&self) -> String {
        match self {
            IntParam::Fixed(v) => v.to_string(),
            IntParam::Choice(v) => format!("one of {}", list_words(v)),
        }
    }

    pub fn support(&self) -> (u32, u32) {
        match self {
            IntParam::Fixed(v) => (*v, *v),
            IntParam::Choice(v) => (
                v.iter().copied().min().unwrap_or(0),
                v.iter().copied().max().unwrap_or(0),
            ),
        }
    }

    pub fn sample(&self, w: [u32; 4]) -> u32 {
        match self {
            IntParam::Fixed(v) => *v,
            IntParam::Choice(v) => v[choice_index(w[0], w[1], v.len())],
        }
    }
}

/// A string config key with a fixed set of names: a name or `{ choice = ["a", "b"] }`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum Choice<T> {
    Fixed(T),
    Choice(Vec<T>),
}

impl<T: Copy> Choice<T> {
    pub fn options(&self) -> Vec<T> {
        match self {
            Choice::Fixed(v) => vec![*v],
            Choice::Choice(v) => v.clone(),
        }
    }

    pub fn sample(&self, w: [u32; 4]) -> T {
        match self {
            Choice::Fixed(v) => *v,
            Choice::Choice(v) => v[choice_index(w[0], w[1], v.len())],
        }
    }
}

/// The random words of the `j`-th draw of config key `key` in trial `trial`. Each key has its
/// own stream (a hash of its name), so adding, removing or reordering keys does not change
/// the draws of the others, and every controller and sweep point sees the same draws.
pub fn key_words(noise: NoiseKey, key: &str, j: u32) -> [u32; 4] {
    key_words_in(noise, key_stream(key), j)
}

/// [`key_words`] with the key's stream already computed (see `sampler::DrawPlan`).
#[inline]
pub fn key_words_in(noise: NoiseKey, stream: u32, j: u32) -> [u32; 4] {
    philox4x32_10(
        [j, stream, noise.trial, 0],
        [noise.seed as u32, (noise.seed >> 32) as u32],
    )
}

/// FNV-1a of the key name with the top bit set, so that key streams never meet the per-step
/// streams of `cpu::rng::Stream`.
pub fn key_stream(key: &str) -> u32 {
    let mut h: u32 = 0x811c_9dc5;
    for b in key.bytes() {
        h ^= u32::from(b);
        h = h.wrapping_mul(0x0100_0193);
    }
    h | 0x8000_0000
}

// --- Deserialisation, with errors that say what was expected -----------------------------

const DIST_HELP: &str = "a number, { uniform = [a, b] }, { normal = { mean = m, std = s, clamp = [a, b] } }, { lognormal = { mu = m, sigma = s } } or { choice = [...] }";

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct NormalSpec {
    #[serde(default)]
    mean: f64,
    std: f64,
    clamp: Option<[f64; 2]>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct LogNormalSpec {
    mu: f64,
    sigma: f64,
}

/// Reads a [`Param`]: a number or a one-kind table.
struct ParamVisitor;

impl<'de> Visitor<'de> for ParamVisitor {
    type Value = Param;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str(DIST_HELP)
    }
    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Param, E> {
        Ok(Param::Fixed(v))
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Param, E> {
        Ok(Param::Fixed(v as f64))
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Param, E> {
        Ok(Param::Fixed(v as f64))
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Param, A::Error> {
        let Some(name) = map.next_key::<String>()? else {
            return Err(de::Error::custom(format!(
                "an empty table; expected {DIST_HELP}"
            )));
        };
        distribution_named(&name, map)
    }
}

/// The distribution of a one-kind table whose kind, `name`, is read: its value, and no
/// other key after it.
pub fn distribution_named<'de, A: MapAccess<'de>>(
    name: &str,
    mut map: A,
) -> Result<Param, A::Error> {
    {
        let p = match name {
            "uniform" => {
                let [a, b] = map.next_value::<[f64; 2]>()?;
                if !(a <= b) {
                    return Err(de::Error::custom(format!(
                        "uniform = [{a}, {b}] needs a <= b"
                    )));
                }
                Param::Uniform(a, b)
            }
            "normal" => {
                let s = map.next_value::<NormalSpec>()?;
                if !(s.std >= 0.0) {
                    return Err(de::Error::custom(format!(
                        "normal std must be >= 0, got {}",
                        s.std
                    )));
                }
                let clamp = match s.clamp {
                    Some([a, b]) if !(a <= b) => {
                        return Err(de::Error::custom(format!(
                            "clamp = [{a}, {b}] needs a <= b"
                        )));
                    }
                    c => c.map(|[a, b]| (a, b)),
                };
                Param::Normal {
                    mean: s.mean,
                    std: s.std,
                    clamp,
                }
            }
            "lognormal" => {
                let s = map.next_value::<LogNormalSpec>()?;
                if !(s.sigma >= 0.0) {
                    return Err(de::Error::custom(format!(
                        "lognormal sigma must be >= 0, got {}",
                        s.sigma
                    )));
                }
                Param::LogNormal {
                    mu: s.mu,
                    sigma: s.sigma,
                }
            }
            "choice" => {
                let v = map.next_value::<Vec<f64>>()?;
                if v.is_empty() {
                    return Err(de::Error::custom("choice needs at least one value"));
                }
                Param::Choice(v)
            }
            other => {
                return Err(de::Error::custom(format!(
                    "unknown distribution `{other}`; expected {DIST_HELP}"
                )));
            }
        };
        if let Some(extra) = map.next_key::<String>()? {
            return Err(de::Error::custom(format!(
                "`{extra}` after `{name}`: a distribution has exactly one kind"
            )));
        }
        if let Some(why) = p.overflow() {
            return Err(de::Error::custom(why));
        }
        Ok(p)
    }
}

impl<'de> Deserialize<'de> for Param {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(ParamVisitor)
    }
}

/// The value of a per-camera key: one for every camera (a number or a distribution), or a
/// list of one per camera, `[camera0, camera1]`, each a number or a distribution.
#[derive(Clone, Debug, PartialEq)]
pub enum PerCamera {
    All(Param),
    Each(Vec<Param>),
}

impl PerCamera {
    /// Camera `i`'s value. A list shorter than the cameras is refused before any trial; its
    /// last value stands for the cameras it does not reach.
    pub fn of(&self, i: usize) -> &Param {
        match self {
            PerCamera::All(p) => p,
            PerCamera::Each(v) => &v[i.min(v.len() - 1)],
        }
    }

    /// Every value it gives, camera by camera (one for [`PerCamera::All`]).
    pub fn values(&self) -> &[Param] {
        match self {
            PerCamera::All(p) => std::slice::from_ref(p),
            PerCamera::Each(v) => v,
        }
    }

    pub fn is_fixed(&self) -> bool {
        self.values().iter().all(Param::is_fixed)
    }

    /// The smallest closed interval holding every value of every camera.
    pub fn support(&self) -> (f64, f64) {
        self.values()
            .iter()
            .map(Param::support)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), (a, b)| {
                (lo.min(a), hi.max(b))
            })
    }
}

impl From<Param> for PerCamera {
    fn from(p: Param) -> Self {
        PerCamera::All(p)
    }
}

impl<'de> Deserialize<'de> for PerCamera {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = PerCamera;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                write!(f, "{DIST_HELP}, or a list of one per camera")
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<PerCamera, E> {
                ParamVisitor.visit_f64(v).map(PerCamera::All)
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<PerCamera, E> {
                ParamVisitor.visit_i64(v).map(PerCamera::All)
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<PerCamera, E> {
                ParamVisitor.visit_u64(v).map(PerCamera::All)
            }
            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<PerCamera, A::Error> {
                ParamVisitor.visit_map(map).map(PerCamera::All)
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<PerCamera, A::Error> {
                let mut v = Vec::new();
                while let Some(p) = seq.next_element::<Param>()? {
                    v.push(p);
                }
                if v.is_empty() {
                    return Err(de::Error::custom(
                        "an empty list; give one value per camera",
                    ));
                }
                Ok(PerCamera::Each(v))
            }
        }
        d.deserialize_any(V)
    }
}

impl<'de> Deserialize<'de> for IntParam {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = IntParam;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a non-negative integer or { choice = [n1, n2, ...] }")
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<IntParam, E> {
                u32::try_from(v)
                    .map(IntParam::Fixed)
                    .map_err(|_| E::custom(format!("expected a non-negative integer, got {v}")))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<IntParam, E> {
                u32::try_from(v)
                    .map(IntParam::Fixed)
                    .map_err(|_| E::custom(format!("{v} is too large")))
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<IntParam, A::Error> {
                match map.next_key::<String>()?.as_deref() {
                    Some("choice") => {
                        let v = map.next_value::<Vec<u32>>()?;
                        if v.is_empty() {
                            return Err(de::Error::custom("choice needs at least one value"));
                        }
                        if let Some(extra) = map.next_key::<String>()? {
                            return Err(de::Error::custom(format!("`{extra}` after `choice`")));
                        }
                        Ok(IntParam::Choice(v))
                    }
                    Some(other) => Err(de::Error::custom(format!(
                        "an integer key takes a number or {{ choice = [...] }}, not `{other}`"
                    ))),
                    None => Err(de::Error::custom(
                        "an empty table; expected a number or { choice = [...] }",
                    )),
                }
            }
        }
        d.deserialize_any(V)
    }
}

impl<'de, T: Deserialize<'de>> Deserialize<'de> for Choice<T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V<T>(std::marker::PhantomData<T>);
        impl<'de, T: Deserialize<'de>> Visitor<'de> for V<T> {
            type Value = Choice<T>;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a name or { choice = [\"a\", \"b\", ...] }")
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<Choice<T>, E> {
                T::deserialize(de::value::StrDeserializer::new(v)).map(Choice::Fixed)
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Choice<T>, A::Error> {
                match map.next_key::<String>()?.as_deref() {
                    Some("choice") => {
                        let v = map.next_value::<Vec<T>>()?;
                        if v.is_empty() {
                            return Err(de::Error::custom("choice needs at least one value"));
                        }
                        Ok(Choice::Choice(v))
                    }
                    Some(other) => Err(de::Error::custom(format!(
                        "expected {{ choice = [...] }}, not `{other}`"
                    ))),
                    None => Err(de::Error::custom(
                        "an empty table; expected { choice = [...] }",
                    )),
                }
            }
            fn visit_seq<A: SeqAccess<'de>>(self, _: A) -> Result<Choice<T>, A::Error> {
                Err(de::Error::custom(
                    "a list; write { choice = [...] } to draw one of several",
                ))
            }
        }
        d.deserialize_any(V(std::marker::PhantomData))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Deserialize, Debug)]
    struct Doc {
        x: Param,
    }

    fn parse(s: &str) -> Result<Param, toml::de::Error> {
        toml::from_str::<Doc>(&format!("x = {s}")).map(|d| d.x)
    }

    /// The message of `s`'s parse error.
    fn parse_error(s: &str) -> String {
        parse(s).expect_err(s).to_string()
    }

    #[derive(Deserialize, Debug)]
    struct Cameras {
        x: PerCamera,
    }

    fn cameras(s: &str) -> Result<PerCamera, toml::de::Error> {
        toml::from_str::<Cameras>(&format!("x = {s}")).map(|d| d.x)
    }

    #[test]
    fn a_per_camera_value_is_one_for_all_or_a_list_of_one_each() {
        let all = cameras("2.5").unwrap();
        assert_eq!(all, PerCamera::All(Param::Fixed(2.5)));
        assert_eq!(
            (all.of(0), all.of(1)),
            (&Param::Fixed(2.5), &Param::Fixed(2.5))
        );
        let each = cameras("[2, { uniform = [0.0, 1.0] }]").unwrap();
        assert_eq!(each.of(0), &Param::Fixed(2.0));
        assert_eq!(each.of(1), &Param::Uniform(0.0, 1.0));
        assert!(!each.is_fixed() && cameras("[1.0, 3.0]").unwrap().is_fixed());
        assert_eq!(each.support(), (0.0, 2.0));
        assert_eq!(
            cameras("{ normal = { mean = 1.0, std = 0.0 } }").unwrap(),
            PerCamera::All(parse("{ normal = { mean = 1.0, std = 0.0 } }").unwrap())
        );
        let e = cameras("[]").unwrap_err().to_string();
        assert!(e.contains("one value per camera"), "{e}");
        let e = cameras("[1.0, { uniform = [2.0, 1.0] }]")
            .unwrap_err()
            .to_string();
        assert!(e.contains("needs a <= b"), "{e}");
        let e = cameras("\"x\"").unwrap_err().to_string();
        assert!(e.contains("a list of one per camera"), "{e}");
    }

    #[test]
    fn every_form_parses() {
        assert_eq!(parse("3").unwrap(), Param::Fixed(3.0));
        assert_eq!(parse("2.5").unwrap(), Param::Fixed(2.5));
        assert_eq!(
            parse("{ uniform = [0.0, 0.5] }").unwrap(),
            Param::Uniform(0.0, 0.5)
        );
        assert_eq!(
            parse("{ normal = { std = 1.0 } }").unwrap(),
            Param::Normal {
                mean: 0.0,
                std: 1.0,
                clamp: None
            }
        );
        assert_eq!(
            parse("{ normal = { mean = 2, std = 1.0, clamp = [0, 3] } }").unwrap(),
            Param::Normal {
                mean: 2.0,
                std: 1.0,
                clamp: Some((0.0, 3.0))
            }
        );
        assert_eq!(
            parse("{ lognormal = { mu = 0, sigma = 0.1 } }").unwrap(),
            Param::LogNormal {
                mu: 0.0,
                sigma: 0.1
            }
        );
        assert_eq!(
            parse("{ choice = [1, 2.5] }").unwrap(),
            Param::Choice(vec![1.0, 2.5])
        );
    }

    #[test]
    fn bad_forms_say_what_is_wrong() {
        assert!(parse_error("{ gaussian = 1 }").contains("unknown distribution `gaussian`"));
        assert!(parse_error("{ uniform = [2, 1] }").contains("a <= b"));
        assert!(parse_error("{ normal = { std = -1 } }").contains("std must be >= 0"));
        assert!(parse_error("{ normal = { sd = 1 } }").contains("unknown field `sd`"));
        assert!(parse_error("{ choice = [] }").contains("at least one"));
        assert!(parse_error("{ uniform = [0, 1], choice = [1] }").contains("exactly one kind"));
        assert!(parse_error("\"three\"").contains("a number"));
    }

    #[test]
    fn supports() {
        assert_eq!(Param::Uniform(-1.0, 2.0).support(), (-1.0, 2.0));
        // Box-Muller's largest radius, sqrt(-2 ln 2^-54) = sqrt(108 ln 2), by hand.
        let z = (108.0 * std::f64::consts::LN_2).sqrt();
        assert!((z_max() - z).abs() < 1e-12 && (8.65..8.66).contains(&z));
        // It is reached: the smallest uniform with cos 0.
        assert_eq!(standard_normal([0, 0, 0, 0]), z_max());
        let normal = |mean, std, clamp| Param::Normal { mean, std, clamp };
        let (lo, hi) = normal(1.0, 0.05, None).support();
        assert!((lo - (1.0 - 0.05 * z)).abs() < 1e-12 && (hi - (1.0 + 0.05 * z)).abs() < 1e-12);
        assert_eq!(normal(0.0, 1.0, Some((0.0, 1.0))).support(), (0.0, 1.0));
        // A clamp wider than the tails does not widen them; one beside them pins every draw.
        assert_eq!(
            normal(0.0, 0.1, Some((-5.0, 5.0))).support(),
            (-0.1 * z_max(), 0.1 * z_max())
        );
        assert_eq!(
            normal(0.0, 1.0, Some((100.0, 200.0))).support(),
            (100.0, 100.0)
        );
        assert_eq!(Param::Choice(vec![3.0, -1.0, 2.0]).support(), (-1.0, 3.0));
        let (lo, hi) = Param::LogNormal {
            mu: 0.0,
            sigma: 1.0,
        }
        .support();
        assert!((lo - (-z).exp()).abs() < 1e-15 && (hi / z.exp() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn distributions_whose_draws_overflow_are_refused() {
        for (text, why) in [
            ("{ uniform = [-1e308, 1e308] }", "width overflows"),
            ("{ lognormal = { mu = 1e308, sigma = 1 } }", "overflows"),
            ("{ lognormal = { mu = 705, sigma = 1 } }", "overflows"),
            ("{ normal = { mean = 1e308, std = 1e308 } }", "overflows"),
        ] {
            let e = parse_error(text);
            assert!(e.contains(why), "{text}: {e}");
        }
        // Near the edge but finite, or bounded by a clamp: accepted.
        for text in [
            "{ uniform = [-8e307, 8e307] }",
            "{ lognormal = { mu = 690, sigma = 1 } }",
            "{ normal = { mean = 1e308, std = 1e308, clamp = [0, 1] } }",
        ] {
            assert!(parse(text).is_ok(), "{text}");
        }
    }

    /// Moments of each distribution over 20 000 trials of the project's generator.
    #[test]
    fn samples_follow_their_distributions() {
        let n = 20_000u32;
        let draws = |p: &Param| -> Vec<f64> {
            (0..n)
                .map(|trial| p.sample(key_words(NoiseKey { seed: 3, trial }, "k", 0)))
                .collect()
        };
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        let var = |v: &[f64]| {
            let m = mean(v);
            v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / v.len() as f64
        };
        let u = draws(&Param::Uniform(2.0, 4.0));
        assert!(u.iter().all(|x| (2.0..4.0).contains(x)));
        assert!((mean(&u) - 3.0).abs() < 0.02 && (var(&u) - 1.0 / 3.0).abs() < 0.01);
        let g = draws(&Param::Normal {
            mean: 1.0,
            std: 2.0,
            clamp: None,
        });
        assert!((mean(&g) - 1.0).abs() < 0.05 && (var(&g) - 4.0).abs() < 0.15);
        let c = draws(&Param::Normal {
            mean: 0.0,
            std: 1.0,
            clamp: Some((-0.5, 0.5)),
        });
        assert!(c.iter().all(|x| (-0.5..=0.5).contains(x)));
        // Clamped mass at each end: P(Z > 0.5) = 0.3085.
        let at_top = c.iter().filter(|x| **x == 0.5).count() as f64 / f64::from(n);
        assert!((at_top - 0.3085).abs() < 0.015, "{at_top}");
        let l = draws(&Param::LogNormal {
            mu: 0.0,
            sigma: 0.5,
        });
        // E[X] = exp(σ²/2) = 1.1331.
        assert!((mean(&l) - 1.1331).abs() < 0.015);
        let k = draws(&Param::Choice(vec![1.0, 2.0, 3.0, 4.0]));
        for v in [1.0, 2.0, 3.0, 4.0] {
            let f = k.iter().filter(|x| **x == v).count() as f64 / f64::from(n);
            assert!((f - 0.25).abs() < 0.015);
        }
    }

    #[test]
    fn key_streams_differ_and_avoid_step_streams() {
        assert_ne!(
            key_stream("perturb.focal_scale[0]"),
            key_stream("perturb.focal_scale[1]")
        );
        assert!(key_stream("a") >= 0x8000_0000);
        let k = NoiseKey { seed: 1, trial: 2 };
        assert_ne!(key_words(k, "a", 0), key_words(k, "b", 0));
        assert_eq!(key_words(k, "a", 0), key_words(k, "a", 0));
    }

    #[test]
    fn unit_interval_bounds() {
        assert_eq!(unit_interval(0, 0), 0.0);
        assert!(unit_interval(u32::MAX, u32::MAX) < 1.0);
        assert!(open_unit_interval(0, 0) > 0.0);
    }

    #[test]
    fn a_cap_direction_spans_the_axis_to_the_cone_edge() {
        // u = 0 gives cos t = 1: the axis itself, whatever phi.
        assert_eq!(cap_direction([0, 0, 7, 9], 10.0), Vector3::z());
        // u = 1 - 2^-53 (the largest) gives cos t = cos 10 deg to 1e-17, at phi = 0 in the x-z
        // plane: (sin 10 deg, 0, cos 10 deg) = (0.173648177666930, 0, 0.984807753012208).
        let edge = cap_direction([u32::MAX, u32::MAX, 0, 0], 10.0);
        let expected = Vector3::new(0.173_648_177_666_930, 0.0, 0.984_807_753_012_208);
        assert!((edge - expected).norm() < 1e-9, "{edge}");
        assert!((edge.angle(&Vector3::z()) - 10f64.to_radians()).abs() < 1e-9);
    }

    #[test]
    fn a_cap_direction_turns_about_the_axis_with_its_second_pair_of_words() {
        // Words (2^31, 0) are the uniform 2^52 / 2^53 = 0.5: phi = pi, the edge at -x.
        let w = [u32::MAX, u32::MAX, 1 << 31, 0];
        let turned = cap_direction(w, 30.0);
        let expected = Vector3::new(-0.5, 0.0, 0.75f64.sqrt());
        assert!((turned - expected).norm() < 1e-9, "{turned}");
        assert!((turned.norm() - 1.0).abs() < 1e-15);
    }
}
