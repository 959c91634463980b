//! Where one trial's values come from: the config's fixed numbers, a sweep point's overrides,
//! and draws of the config's distributions from the trial's counter-based generator.
//!
//! Every key has its own Philox stream, a hash of its recorded name, so adding, removing or
//! reordering keys does not change the draws of the others. The streams and the table column
//! each draw goes to are worked out once per campaign ([`DrawPlan`]); preparing a trial then
//! hashes no name, formats no string and allocates nothing.

use crate::config::{Config, LoadedConfig, PathKind, SurfaceKind, TaskKind};
use crate::cpu::rng::NoiseKey;
use crate::keys::{Key, SweepKey};
use crate::param::{Choice, IntParam, Param, PerCamera, key_stream, key_words_in};
use crate::scenario::MAX_CAMERAS;
use crate::schema::columns::{DrawColumn, DrawKind};
use crate::stats::normal_cdf;

/// A value a trial drew (or had set by a sweep), under its config key.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Drawn {
    Number(f64),
    Name(&'static str),
}

impl Drawn {
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Drawn::Number(v) => Some(*v),
            Drawn::Name(_) => None,
        }
    }
}

impl std::fmt::Display for Drawn {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Drawn::Number(v) => write!(f, "{v}"),
            Drawn::Name(s) => f.write_str(s),
        }
    }
}

/// Random words a trial uses that are not a config value: the random directions of the
/// perturbations and the attempts on the start and target cones.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Aux {
    /// The axis of camera `i`'s rotation error.
    RotationAxis(usize),
    /// The direction of camera `i`'s centre error.
    CenterDirection(usize),
    /// The image direction of camera `i`'s principal-point offset.
    PrincipalPointDirection(usize),
    /// The image direction of camera `i`'s given-target offset (`task.target_noise_px`).
    TargetNoiseDirection(usize),
    /// The axis about which the estimated plane's normal is tilted.
    NormalAxis,
    /// The start beam on its cone (one draw per attempt).
    Start,
    /// The target beam (or the circle's centre) on its cone.
    Anchor,
    /// A draw of the calibration procedure (`crate::calibration`), indexed by its pose.
    Calibration(crate::calibration::Draw),
}

/// A drawn beam whose components are recorded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Beam {
    Start,
    Anchor,
}

/// A key's stream, the table column its value goes to (if it is recorded), and the input of
/// a Saltelli design it belongs to (if there is one).
#[derive(Clone, Copy, Debug, Default)]
struct Slot {
    stream: u32,
    column: Option<u16>,
    input: Option<u8>,
}

/// Where each draw of one trial comes from. A plain trial draws everything with one key. A run
/// of a Saltelli design (`campaign::sobol`) has two draw sets, `a` and `b` (the base sample's
/// two independent sets of draws), and takes input i from `b` where bit i of `from_b` is set.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Mix {
    pub a: NoiseKey,
    pub b: NoiseKey,
    pub from_b: u64,
}

impl Mix {
    /// Every draw from `noise`.
    pub fn single(noise: NoiseKey) -> Mix {
        Mix {
            a: noise,
            b: noise,
            from_b: 0,
        }
    }

    fn of(&self, input: Option<u8>) -> NoiseKey {
        match input {
            Some(i) if self.from_b >> i & 1 == 1 => self.b,
            _ => self.a,
        }
    }
}

/// The draws of a campaign at one sweep point: every key's stream and column, and the point's
/// overrides. Built once per point; shared by every trial.
#[derive(Clone, Debug)]
pub struct DrawPlan {
    keys: [[Slot; MAX_CAMERAS]; Key::ALL.len()],
    /// Per key and camera (a key drawn once per trial uses camera 0's).
    overrides: [[Option<f64>; MAX_CAMERAS]; Key::ALL.len()],
    surface_kind: Slot,
    /// Streams of the random directions, per camera, and of the plane tilt's axis.
    rotation_axis: [u32; MAX_CAMERAS],
    center_direction: [u32; MAX_CAMERAS],
    principal_point_direction: [u32; MAX_CAMERAS],
    target_noise_direction: [u32; MAX_CAMERAS],
    normal_axis: u32,
    /// The cones' streams and the column of each beam's x component (y, z follow).
    start: Slot,
    anchor: Slot,
    columns: Vec<DrawColumn>,
    /// The Saltelli input of the per-step noise (pixel and encoder), if any; the calibration's
    /// draws go with it.
    noise_input: Option<u8>,
    /// The calibration procedure's streams, in `calibration::Draw::ALL` order.
    calibration: [u32; crate::calibration::Draw::ALL.len()],
    /// The columns of the calibration's diagnostics (`method = "estimate"`): the used poses,
    /// then per camera its residual, F error and inverse condition number.
    diagnostics: Option<u16>,
}

/// The input of a Saltelli design each random source of a trial belongs to (`None`: no input,
/// drawn from the first set).
#[derive(Clone, Debug, PartialEq)]
pub struct InputMap {
    pub keys: [[Option<u8>; MAX_CAMERAS]; Key::ALL.len()],
    pub surface_kind: Option<u8>,
    pub start: Option<u8>,
    pub anchor: Option<u8>,
    pub noise: Option<u8>,
}

impl Default for InputMap {
    fn default() -> Self {
        InputMap {
            keys: [[None; MAX_CAMERAS]; Key::ALL.len()],
            surface_kind: None,
            start: None,
            anchor: None,
            noise: None,
        }
    }
}

/// The sweep that sets `key` for `camera`: a sweep of the whole key, or of that camera's
/// value (`camera` = `None`, the key as a whole, matches a sweep of the whole key only).
pub fn sweep_of(
    c: &Config,
    key: Key,
    camera: Option<usize>,
) -> Option<&crate::config::SweepConfig> {
    c.sweeps
        .iter()
        .find(|s| s.key.key == key && s.key.camera.is_none_or(|j| Some(j) == camera))
}

/// Whether a sweep sets camera `i`'s value of `key` (all of them, or that camera's).
pub fn swept(c: &Config, key: Key, i: usize) -> bool {
    sweep_of(c, key, Some(i)).is_some()
}

/// `key[i]`: the recorded name of a per-camera key's draw for camera `i`.
pub fn per_camera_name(key: Key, camera: usize) -> String {
    format!("{}[{camera}]", key.name())
}

/// The anchor beam's key: the circle's centre for a circular tracking path, else the target.
pub fn anchor_key(c: &Config) -> &'static str {
    if c.task.kind == TaskKind::Tracking && c.task.path == Some(PathKind::Circle) {
        "task.center"
    } else {
        "task.target"
    }
}

/// A beam that may be drawn on a cone (`scenario.start_cone_deg`, `target_cone_deg`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cone {
    pub beam: Beam,
    /// The cone's key.
    pub key: &'static str,
    /// The beam's key, its table columns' prefix (`task.start` for `task.start.x`, ...).
    pub beam_key: &'static str,
    /// The half-angle, deg, where the beam is drawn on the cone.
    pub deg: Option<f64>,
}

/// The start's and the anchor's cones, drawn or not, in that order.
pub fn cones(c: &Config) -> [Cone; 2] {
    let s = &c.scenario;
    [
        Cone {
            beam: Beam::Start,
            key: "scenario.start_cone_deg",
            beam_key: "task.start",
            deg: s.start_cone_deg,
        },
        Cone {
            beam: Beam::Anchor,
            key: "scenario.target_cone_deg",
            beam_key: anchor_key(c),
            deg: s.target_cone_deg,
        },
    ]
}

impl DrawPlan {
    /// Every stream, and no column: draws that are not recorded (tests of a single stage).
    pub fn unrecorded() -> DrawPlan {
        let slot = |name: &str| Slot {
            stream: key_stream(name),
            column: None,
            input: None,
        };
        let mut keys = [[Slot::default(); MAX_CAMERAS]; Key::ALL.len()];
        for key in Key::ALL {
            keys[key as usize] = std::array::from_fn(|i| {
                if key.per_camera() {
                    slot(&per_camera_name(key, i))
                } else {
                    slot(key.name())
                }
            });
        }
        // `key[i].what`: the stream of camera i's random direction for `key`.
        let per_camera = |key: Key, what: &str| {
            std::array::from_fn(|i| key_stream(&format!("{}.{what}", per_camera_name(key, i))))
        };
        DrawPlan {
            keys,
            overrides: [[None; MAX_CAMERAS]; Key::ALL.len()],
            surface_kind: slot("surface.kind"),
            rotation_axis: per_camera(Key::CameraRotationDeg, "axis"),
            center_direction: per_camera(Key::CameraCenterMm, "direction"),
            principal_point_direction: per_camera(Key::PrincipalPointPx, "direction"),
            // docs/model.md names it `task.target_noise_px[i].dir`.
            target_noise_direction: per_camera(Key::TargetNoisePx, "dir"),
            normal_axis: key_stream("perturb.normal_deg.axis"),
            start: slot("task.start"),
            anchor: slot("task.target"),
            columns: Vec::new(),
            noise_input: None,
            calibration: crate::calibration::Draw::ALL.map(|d| key_stream(d.name())),
            diagnostics: None,
        }
    }

    /// The draws of `cfg` with no sweep override. Columns: the surface kind when it is a
    /// choice; every key given as a distribution or swept (per camera for the camera
    /// perturbations), in the registry's order; the components of beams drawn on cones.
    pub fn new(cfg: &LoadedConfig) -> DrawPlan {
        let c = &cfg.config;
        let mut plan = DrawPlan::unrecorded();
        plan.anchor.stream = key_stream(anchor_key(c));
        let columns = &mut plan.columns;
        let mut column = |name: String, kind: DrawKind| {
            columns.push(DrawColumn { name, kind });
            Some((columns.len() - 1) as u16)
        };
        if let Choice::Choice(_) = c.surface.kind {
            plan.surface_kind.column = column("surface.kind".into(), DrawKind::Name);
        }
        let cameras = c.cameras.len().min(MAX_CAMERAS);
        for key in Key::ALL {
            let Some(p) = key.param(c) else { continue };
            let recorded = |i: usize| !p.at(i).is_fixed() || swept(c, key, i);
            let slots = &mut plan.keys[key as usize];
            if key.per_camera() {
                for (i, slot) in slots.iter_mut().enumerate().take(cameras) {
                    if recorded(i) {
                        slot.column = column(per_camera_name(key, i), DrawKind::Number);
                    }
                }
            } else if recorded(0) {
                slots[0].column = column(key.name().into(), DrawKind::Number);
            }
        }
        // Three columns; the slot holds the first.
        let mut beam = |name: &str| {
            let [x, _, _] =
                ["x", "y", "z"].map(|a| column(format!("{name}.{a}"), DrawKind::Number));
            x
        };
        if c.scenario.start_cone_deg.is_some() {
            plan.start.column = beam("task.start");
        }
        if c.scenario.target_cone_deg.is_some() {
            plan.anchor.column = beam(anchor_key(c));
        }
        if c.calibration.estimates() {
            let first: Vec<Option<u16>> = crate::calibration::diagnostic_columns(cameras)
                .into_iter()
                .map(|n| column(n, DrawKind::Output))
                .collect();
            plan.diagnostics = first[0];
        }
        plan
    }

    /// This plan at a sweep point: `point`'s values replace the config's for their keys.
    /// The keys were checked against the registry when the plan was made.
    pub fn at(&self, point: &[(SweepKey, f64)]) -> DrawPlan {
        let mut plan = self.clone();
        for (swept, v) in point {
            let cameras = &mut plan.overrides[swept.key as usize];
            match swept.camera {
                Some(i) => cameras[i] = Some(*v),
                None => *cameras = [Some(*v); MAX_CAMERAS],
            }
        }
        plan
    }

    /// Assigns the inputs of a Saltelli design (`campaign::sobol`). A key's random direction
    /// (a rotation axis, an offset direction) goes with its key, a beam's cone attempts with
    /// its components.
    pub fn assign_inputs(&mut self, map: &InputMap) {
        for (slots, inputs) in self.keys.iter_mut().zip(&map.keys) {
            for (slot, input) in slots.iter_mut().zip(inputs) {
                slot.input = *input;
            }
        }
        self.surface_kind.input = map.surface_kind;
        self.start.input = map.start;
        self.anchor.input = map.anchor;
        self.noise_input = map.noise;
    }

    /// The table's draw columns, in order.
    pub fn columns(&self) -> &[DrawColumn] {
        &self.columns
    }

    /// The draws of one trial as (name, value), in column order, from its row.
    pub fn named(&self, row: &[Option<Drawn>]) -> Vec<(String, Drawn)> {
        self.columns
            .iter()
            .zip(row)
            .filter_map(|(c, v)| v.map(|v| (c.name.clone(), v)))
            .collect()
    }

    /// A row for one trial's draws, every column empty.
    pub fn row(&self) -> Vec<Option<Drawn>> {
        vec![None; self.columns.len()]
    }
}

/// One random input of a trial in rare-event estimation (`crate::campaign::rare`): a drawn
/// key's value for one camera, the surface kind, or the `j`-th words of an auxiliary draw.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Input {
    Key(Key, usize),
    SurfaceKind,
    Aux(Aux, u32),
}

impl Input {
    /// Standard normals it takes: one for a value (through its distribution's inverse CDF),
    /// four for a draw's four words (each `⌊Φ(z) 2³²⌋`).
    pub fn width(self) -> usize {
        match self {
            Input::Aux(..) => 4,
            _ => 1,
        }
    }
}

/// Where each input of a trial sits in a vector of standard normals: the inputs in the order
/// trials first asked for them ([`Sampler::recording`] finds them).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct InputLayout {
    at: std::collections::HashMap<Input, usize>,
    order: Vec<Input>,
    dim: usize,
}

impl InputLayout {
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The inputs in the order of the vector.
    pub fn inputs(&self) -> &[Input] {
        &self.order
    }

    fn get(&self, input: Input) -> Option<usize> {
        self.at.get(&input).copied()
    }

    fn add(&mut self, input: Input) {
        if !self.at.contains_key(&input) {
            self.at.insert(input, self.dim);
            self.order.push(input);
            self.dim += input.width();
        }
    }
}

/// Where one trial's random numbers come from.
#[derive(Clone, Copy)]
enum Source<'a> {
    /// Philox words, from one or two draw sets (a Saltelli design).
    Words(Mix),
    /// Standard normals laid out by `layout`; inputs it lacks and the per-step noise come from
    /// the words of `rest`.
    Normals {
        layout: &'a InputLayout,
        z: &'a [f64],
        rest: NoiseKey,
    },
    /// The words of `rest`, every input asked for added to the layout.
    Recording {
        layout: &'a std::cell::RefCell<InputLayout>,
        rest: NoiseKey,
    },
}

/// A value drawn through its distribution's inverse CDF from a standard normal `z`: the normal
/// as `mean + std z` (a clamp an atom at its bound), the lognormal as `exp(mu + sigma z)`, the
/// uniform and the choices through `u = Φ(z)`.
pub fn value_of_normal(p: &Param, z: f64) -> f64 {
    match p {
        Param::Fixed(v) => *v,
        Param::Uniform(a, b) => a + (b - a) * normal_cdf(z),
        Param::Normal { mean, std, clamp } => {
            let x = mean + std * z;
            clamp.map_or(x, |(a, b)| x.clamp(a, b))
        }
        Param::LogNormal { mu, sigma } => (mu + sigma * z).exp(),
        Param::Choice(v) => v[index_of_normal(z, v.len())],
    }
}

/// The index of one of `len` equally likely choices from a standard normal.
pub fn index_of_normal(z: f64, len: usize) -> usize {
    ((normal_cdf(z) * len as f64) as usize).min(len - 1)
}

/// Four random words from four standard normals, each `⌊Φ(z) 2³²⌋`: uniform words, so every
/// use of a draw's words keeps its distribution.
pub fn words_of_normals(z: &[f64]) -> [u32; 4] {
    std::array::from_fn(|i| (normal_cdf(z[i]) * 4_294_967_296.0).min(4_294_967_295.0) as u32)
}

/// One trial's draws: values come from the plan's overrides, the config, or the trial's
/// generator, and drawn or overridden values are written to `row` (one cell per column).
pub struct Sampler<'a> {
    /// The key of the per-step noise (the scenario's).
    pub noise: NoiseKey,
    /// The trial's index in the campaign's table (for messages).
    pub trial: u32,
    source: Source<'a>,
    plan: &'a DrawPlan,
    row: &'a mut [Option<Drawn>],
    /// Per [`Beam`], the draws its cone took before one was admissible (0: not drawn on a
    /// cone), and the beam taken: what a pilot of the conditioned draws counts.
    pub cones: [ConeDraw; 2],
}

/// What the rejection loop of one cone did in one trial.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ConeDraw {
    pub attempts: u32,
    pub beam: Option<nalgebra::Vector3<f64>>,
}

impl<'a> Sampler<'a> {
    /// A sampler writing into `row`, which must have one cell per column of `plan` and be
    /// empty.
    pub fn new(noise: NoiseKey, plan: &'a DrawPlan, row: &'a mut [Option<Drawn>]) -> Self {
        Self::mixed(noise.trial, Mix::single(noise), plan, row)
    }

    /// Trial `trial` of a design whose draws come from `mix`.
    pub fn mixed(trial: u32, mix: Mix, plan: &'a DrawPlan, row: &'a mut [Option<Drawn>]) -> Self {
        debug_assert_eq!(row.len(), plan.columns.len());
        Self {
            noise: mix.of(plan.noise_input),
            trial,
            source: Source::Words(mix),
            plan,
            row,
            cones: [ConeDraw::default(); 2],
        }
    }

    /// A trial whose inputs are the standard normals `z` laid out by `layout`; the per-step
    /// noise and any input the layout lacks come from `rest`.
    pub fn normals(
        layout: &'a InputLayout,
        z: &'a [f64],
        rest: NoiseKey,
        plan: &'a DrawPlan,
        row: &'a mut [Option<Drawn>],
    ) -> Self {
        let mut s = Self::new(rest, plan, row);
        s.source = Source::Normals { layout, z, rest };
        s
    }

    /// A trial drawn from `rest` that adds every input it asks for to `layout`.
    pub fn recording(
        layout: &'a std::cell::RefCell<InputLayout>,
        rest: NoiseKey,
        plan: &'a DrawPlan,
        row: &'a mut [Option<Drawn>],
    ) -> Self {
        let mut s = Self::new(rest, plan, row);
        s.source = Source::Recording { layout, rest };
        s
    }

    /// Draws on a cone a trial may take: one where its inputs are normals (a beam outside the
    /// admissible set makes the trial inadmissible, not drawn again).
    pub fn cone_attempts(&self, most: u32) -> u32 {
        match self.source {
            Source::Words(_) => most,
            Source::Normals { .. } | Source::Recording { .. } => 1,
        }
    }

    /// The standard normals of `input`, where the source has them.
    fn normals_of(&self, input: Input) -> Option<&'a [f64]> {
        match self.source {
            Source::Normals { layout, z, .. } => {
                layout.get(input).map(|i| &z[i..i + input.width()])
            }
            Source::Recording { layout, .. } => {
                layout.borrow_mut().add(input);
                None
            }
            Source::Words(_) => None,
        }
    }

    /// The draw set of a Saltelli input (or the rest of a trial on normals).
    fn key_of(&self, input: Option<u8>) -> NoiseKey {
        match self.source {
            Source::Words(mix) => mix.of(input),
            Source::Normals { rest, .. } | Source::Recording { rest, .. } => rest,
        }
    }

    fn put(&mut self, column: Option<u16>, v: Drawn) {
        if let Some(c) = column {
            self.row[usize::from(c)] = Some(v);
        }
    }

    fn real(&mut self, key: Key, camera: usize, p: &Param) -> f64 {
        let slot = self.plan.keys[key as usize][camera];
        let v = match self.plan.overrides[key as usize][camera] {
            Some(v) => v,
            None if p.is_fixed() => return p.sample([0; 4]),
            None => match self.normals_of(Input::Key(key, camera)) {
                Some(z) => value_of_normal(p, z[0]),
                None => p.sample(key_words_in(self.key_of(slot.input), slot.stream, 0)),
            },
        };
        self.put(slot.column, Drawn::Number(v));
        v
    }

    /// The value of a real key that is drawn once per trial.
    pub fn value(&mut self, key: Key, p: &Param) -> f64 {
        debug_assert!(!key.per_camera());
        self.real(key, 0, p)
    }

    /// A key drawn separately for each camera, recorded as `key[camera]`.
    pub fn per_camera(&mut self, key: Key, camera: usize, p: &PerCamera) -> f64 {
        debug_assert!(key.per_camera());
        self.real(key, camera, p.of(camera))
    }

    pub fn int(&mut self, key: Key, p: &IntParam) -> u32 {
        let slot = self.plan.keys[key as usize][0];
        let v = match self.plan.overrides[key as usize][0] {
            // Sweep values of integer keys are checked to be integers before any work.
            Some(v) => v as u32,
            None if p.is_fixed() => return p.sample([0; 4]),
            None => match (self.normals_of(Input::Key(key, 0)), p) {
                (Some(z), IntParam::Choice(v)) => v[index_of_normal(z[0], v.len())],
                _ => p.sample(key_words_in(self.key_of(slot.input), slot.stream, 0)),
            },
        };
        self.put(slot.column, Drawn::Number(f64::from(v)));
        v
    }

    /// The trial's surface kind (recorded when the config gives a choice).
    pub fn surface_kind(&mut self, c: &Choice<SurfaceKind>) -> SurfaceKind {
        let slot = self.plan.surface_kind;
        let v = match (c, self.normals_of(Input::SurfaceKind)) {
            (Choice::Choice(v), Some(z)) => v[index_of_normal(z[0], v.len())],
            _ => c.sample(key_words_in(self.key_of(slot.input), slot.stream, 0)),
        };
        self.put(slot.column, Drawn::Name(v.name()));
        v
    }

    /// The `j`-th words of a draw that is not a config value.
    pub fn words(&self, aux: Aux, j: u32) -> [u32; 4] {
        let p = self.plan;
        // A random direction belongs to the input of its key.
        let key = |k: Key, i: usize| p.keys[k as usize][i].input;
        let (stream, input) = match aux {
            Aux::RotationAxis(i) => (p.rotation_axis[i], key(Key::CameraRotationDeg, i)),
            Aux::CenterDirection(i) => (p.center_direction[i], key(Key::CameraCenterMm, i)),
            Aux::PrincipalPointDirection(i) => (
                p.principal_point_direction[i],
                key(Key::PrincipalPointPx, i),
            ),
            Aux::TargetNoiseDirection(i) => {
                (p.target_noise_direction[i], key(Key::TargetNoisePx, i))
            }
            Aux::NormalAxis => (p.normal_axis, key(Key::NormalDeg, 0)),
            Aux::Start => (p.start.stream, p.start.input),
            Aux::Anchor => (p.anchor.stream, p.anchor.input),
            Aux::Calibration(d) => (p.calibration[d as usize], p.noise_input),
        };
        match self.normals_of(Input::Aux(aux, j)) {
            Some(z) => words_of_normals(z),
            None => key_words_in(self.key_of(input), stream, j),
        }
    }

    /// Records the calibration's diagnostics (absent where a camera's F̂ was not estimated).
    pub fn record_diagnostics(&mut self, d: &crate::calibration::Diagnostics, cameras: usize) {
        let Some(first) = self.plan.diagnostics else {
            return;
        };
        self.put(Some(first), Drawn::Number(f64::from(d.poses_used)));
        let per_camera = crate::calibration::DIAGNOSTICS.len() - 1;
        for (i, cam) in d.cameras.iter().take(cameras).enumerate() {
            if let Some(c) = cam {
                let at = first + 1 + (per_camera * i) as u16;
                for (k, v) in c.values().into_iter().enumerate() {
                    self.put(Some(at + k as u16), Drawn::Number(v));
                }
            }
        }
    }

    /// Records the components of a beam drawn on a cone.
    pub fn record_beam(&mut self, beam: Beam, z: &nalgebra::Vector3<f64>) {
        self.cones[beam as usize].beam = Some(*z);
        let slot = match beam {
            Beam::Start => self.plan.start,
            Beam::Anchor => self.plan.anchor,
        };
        if let Some(first) = slot.column {
            for (a, v) in z.iter().enumerate() {
                self.put(Some(first + a as u16), Drawn::Number(*v));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::TEST_RIG;
    use crate::param::key_words;

    fn plan(extra: &str) -> DrawPlan {
        DrawPlan::new(&LoadedConfig::parse(&format!("{TEST_RIG}{extra}")).unwrap())
    }

    #[test]
    fn fixed_values_are_not_recorded_and_distributions_are() {
        let plan = plan("[sensor]\npixel_noise_px = { uniform = [0.0, 1.0] }\n");
        let names: Vec<_> = plan.columns().iter().map(|c| c.name.as_str()).collect();
        assert_eq!(names, ["sensor.pixel_noise_px"]);
        let mut row = plan.row();
        let noise = NoiseKey { seed: 1, trial: 0 };
        let mut s = Sampler::new(noise, &plan, &mut row);
        assert_eq!(s.value(Key::SimGain, &Param::Fixed(10.0)), 10.0);
        let p = Param::Uniform(0.0, 1.0);
        let v = s.value(Key::SensorPixelNoisePx, &p);
        // The stream is the hash of the key's name, as docs/model.md's draw keys say.
        assert_eq!(v, p.sample(key_words(noise, "sensor.pixel_noise_px", 0)));
        assert_eq!(row, [Some(Drawn::Number(v))]);
    }

    #[test]
    fn overrides_win_and_are_recorded() {
        let plan = plan(
            "[perturb]\nfocal_scale = 0.0\n[[sweep]]\nkey = \"perturb.focal_scale\"\nvalues = [0.05]\n",
        );
        let names: Vec<_> = plan.columns().iter().map(|c| c.name.as_str()).collect();
        assert_eq!(names, ["perturb.focal_scale[0]", "perturb.focal_scale[1]"]);
        let at = plan.at(&[(SweepKey::whole(Key::FocalScale), 0.05)]);
        let mut row = at.row();
        let mut s = Sampler::new(NoiseKey { seed: 1, trial: 0 }, &at, &mut row);
        let p = PerCamera::All(Param::Normal {
            mean: 0.0,
            std: 1.0,
            clamp: None,
        });
        assert_eq!(s.per_camera(Key::FocalScale, 1, &p), 0.05);
        assert_eq!(
            at.named(&row),
            [("perturb.focal_scale[1]".into(), Drawn::Number(0.05))]
        );
    }

    #[test]
    fn a_sweep_of_one_camera_overrides_that_camera_only() {
        let plan = plan(
            "[perturb]\nfocal_scale = [0.0, { uniform = [0.0, 0.01] }]\n[[sweep]]\nkey = \"perturb.focal_scale[0]\"\nvalues = [0.05]\n",
        );
        let names: Vec<_> = plan.columns().iter().map(|c| c.name.as_str()).collect();
        assert_eq!(names, ["perturb.focal_scale[0]", "perturb.focal_scale[1]"]);
        let key = SweepKey {
            key: Key::FocalScale,
            camera: Some(0),
        };
        let at = plan.at(&[(key, 0.05)]);
        let mut row = at.row();
        let noise = NoiseKey { seed: 1, trial: 0 };
        let mut s = Sampler::new(noise, &at, &mut row);
        let p = PerCamera::Each(vec![Param::Fixed(0.0), Param::Uniform(0.0, 0.01)]);
        assert_eq!(s.per_camera(Key::FocalScale, 0, &p), 0.05);
        let drawn = Param::Uniform(0.0, 0.01).sample(key_words(noise, "perturb.focal_scale[1]", 0));
        assert_eq!(s.per_camera(Key::FocalScale, 1, &p), drawn);
    }

    #[test]
    fn per_camera_draws_are_independent_and_keyed_by_name() {
        let plan = plan("[perturb]\nfocal_scale = { uniform = [0.0, 1.0] }\n");
        let p = Param::Uniform(0.0, 1.0);
        let all = PerCamera::All(p.clone());
        let noise = NoiseKey { seed: 9, trial: 4 };
        let mut row = plan.row();
        let mut a = Sampler::new(noise, &plan, &mut row);
        let (a0, a1) = (
            a.per_camera(Key::FocalScale, 0, &all),
            a.per_camera(Key::FocalScale, 1, &all),
        );
        assert_ne!(a0, a1);
        assert_eq!(a1, p.sample(key_words(noise, "perturb.focal_scale[1]", 0)));
        let mut row = plan.row();
        let mut b = Sampler::new(noise, &plan, &mut row);
        // Asking in another order gives the same values.
        assert_eq!(b.per_camera(Key::FocalScale, 1, &all), a1);
        assert_eq!(b.per_camera(Key::FocalScale, 0, &all), a0);
    }

    #[test]
    fn aux_streams_are_the_hashes_of_their_names() {
        let plan = plan("");
        let noise = NoiseKey { seed: 3, trial: 7 };
        let mut row = plan.row();
        let s = Sampler::new(noise, &plan, &mut row);
        let cases = [
            (Aux::RotationAxis(1), "perturb.camera_rotation_deg[1].axis"),
            (
                Aux::CenterDirection(0),
                "perturb.camera_center_mm[0].direction",
            ),
            (
                Aux::PrincipalPointDirection(1),
                "perturb.principal_point_px[1].direction",
            ),
            (Aux::NormalAxis, "perturb.normal_deg.axis"),
            (Aux::Start, "task.start"),
            (Aux::Anchor, "task.target"),
        ];
        for (aux, name) in cases {
            assert_eq!(s.words(aux, 5), key_words(noise, name, 5), "{name}");
        }
    }
}
