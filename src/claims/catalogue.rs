//! The paper's claims, each quoted verbatim with its section, and the tests that decide it,
//! written before any run. The campaigns they read are the configs of `configs/claims/` (and
//! `configs/paper.toml`, `configs/robustness.toml`), compiled in so that `laservs claims` runs
//! anywhere.

use super::criterion::{At, Criterion, PairedOn, Side, Statistic};
use crate::model::{Law, Metric};

/// A campaign the claims read. `nominal` is not a campaign but the nominal simulation of
/// `configs/paper.toml` (one trial per law, recorded).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Campaign {
    pub name: &'static str,
    /// Where the config lives in the repository.
    pub path: &'static str,
    pub source: &'static str,
    /// Trials per point when `--trials` is not given (the config's own when `None`).
    pub trials: Option<u32>,
}

pub const NOMINAL: &str = "nominal";
/// Not a campaign: the compiled program, whose law functions' arithmetic is counted.
pub const PROGRAM: &str = "program";

pub const CAMPAIGNS: [Campaign; 11] = [
    Campaign {
        name: NOMINAL,
        path: "configs/paper.toml",
        source: include_str!("../../configs/paper.toml"),
        trials: None,
    },
    Campaign {
        name: "probes",
        path: "configs/claims/probes.toml",
        source: include_str!("../../configs/claims/probes.toml"),
        trials: None,
    },
    Campaign {
        name: "normal",
        path: "configs/claims/normal.toml",
        source: include_str!("../../configs/claims/normal.toml"),
        trials: None,
    },
    Campaign {
        name: "calibration",
        path: "configs/claims/calibration.toml",
        source: include_str!("../../configs/claims/calibration.toml"),
        trials: None,
    },
    Campaign {
        name: "calibration_optimal",
        path: "configs/claims/calibration_optimal.toml",
        source: include_str!("../../configs/claims/calibration_optimal.toml"),
        trials: None,
    },
    Campaign {
        name: "incoherent",
        path: "configs/claims/incoherent.toml",
        source: include_str!("../../configs/claims/incoherent.toml"),
        trials: None,
    },
    Campaign {
        name: "resolution",
        path: "configs/claims/resolution.toml",
        source: include_str!("../../configs/claims/resolution.toml"),
        trials: None,
    },
    Campaign {
        name: "resolution_optimal",
        path: "configs/claims/resolution_optimal.toml",
        source: include_str!("../../configs/claims/resolution_optimal.toml"),
        trials: None,
    },
    Campaign {
        name: "robustness",
        path: "configs/robustness.toml",
        source: include_str!("../../configs/robustness.toml"),
        trials: None,
    },
    Campaign {
        name: "basin",
        path: "configs/claims/basin.toml",
        source: include_str!("../../configs/claims/basin.toml"),
        trials: None,
    },
    Campaign {
        name: "latency",
        path: "configs/claims/latency.toml",
        source: include_str!("../../configs/claims/latency.toml"),
        trials: None,
    },
];

/// One test of a claim: what it checks, in words, and how.
#[derive(Clone, Debug, PartialEq)]
pub struct Test {
    pub says: String,
    pub criterion: Criterion,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Claim {
    pub id: u32,
    pub title: &'static str,
    /// Verbatim from the paper.
    pub quote: &'static str,
    pub section: &'static str,
    pub tests: Vec<Test>,
    /// What the verdict means and what it leaves out.
    pub note: &'static str,
}

fn at(pairs: &[(&str, f64)]) -> At {
    pairs.iter().map(|(k, v)| (k.to_string(), *v)).collect()
}

const MAIN: [Law; 4] = [Law::Standard, Law::Alternate, Law::Epipolar, Law::Trifocal];

fn bound(
    campaign: &str,
    point: At,
    law: Law,
    statistic: Statistic,
    side: Side,
    value: f64,
) -> Criterion {
    Criterion::Bound {
        campaign: campaign.into(),
        at: point,
        law,
        statistic,
        side,
        value,
    }
}

/// Nearer the intended point: the final spot's distance from it on the surface.
const NEARER_INTENDED: PairedOn = PairedOn::Metric {
    metric: Metric::FinalErrorMm,
    lower_is_better: true,
};

fn paired(campaign: &str, point: At, better: Law, worse: Law, on: PairedOn) -> Criterion {
    Criterion::Paired {
        campaign: campaign.into(),
        against: None,
        at: point,
        better,
        worse,
        on,
    }
}

/// The nominal point of `probes` and the point where `key` alone is probed.
fn probe(law: Law, key: &str, value: f64, identical: bool) -> Test {
    const KEYS: [&str; 3] = [
        "perturb.normal_deg",
        "perturb.distance_scale",
        "sensor.encoder_noise_rad",
    ];
    let from = at(&KEYS.map(|k| (k, 0.0)));
    let to = at(&KEYS.map(|k| (k, if k == key { value } else { 0.0 })));
    Test {
        says: format!(
            "{law}'s trials are {} with `{key}` = {value} and with it 0",
            if identical {
                "identical"
            } else {
                "not all identical"
            }
        ),
        criterion: Criterion::Identical {
            campaign: "probes".into(),
            law,
            from,
            to,
            identical,
        },
    }
}

/// The tolerance against which "straight" is judged: far below a pixel, where the standard
/// law's bow is 0.0000 px (docs/model.md, "Reference numbers").
pub const STRAIGHT_PX: f64 = 0.05;
/// The fit of ln e against t that counts as exponential.
pub const EXPONENTIAL_R2: f64 = 0.99;

pub fn claims() -> Vec<Claim> {
    let all_laws = Law::PAPER;
    vec![
        Claim {
            id: 1,
            title: "Exponential convergence",
            quote: "These control laws show, as expected, exponential convergence in simulation validation.",
            section: "Abstract (and Section 4)",
            tests: all_laws
                .iter()
                .flat_map(|&law| {
                    [
                        Test {
                            says: format!("{law}'s error decays: ln e falls with t"),
                            criterion: bound(NOMINAL, vec![], law, Statistic::DecayRatePerS, Side::Above, 0.0),
                        },
                        Test {
                            says: format!("{law}'s decay is exponential: R² of ln e against t above {EXPONENTIAL_R2}"),
                            criterion: bound(NOMINAL, vec![], law, Statistic::DecayR2, Side::Above, EXPONENTIAL_R2),
                        },
                    ]
                })
                .collect(),
            note: "The nominal simulation (configs/paper.toml, exact calibration, no noise), every law as corrected and as printed. The decay is the run until the error first reaches the tolerance (0.5 px), or the whole run; its rate is compared with λ = 10/s in the numbers.",
        },
        Claim {
            id: 2,
            title: "No matrix inversion, no estimate of the 3D scene",
            quote: "Using the associated epipolar or trifocal geometry, two control laws are derived without any matrix inversion nor estimation of the 3D scene. It is shown that the more geometry is used, the simpler the control gets.",
            section: "Abstract",
            tests: [Law::Epipolar, Law::Trifocal]
                .iter()
                .flat_map(|&law| {
                    [
                        probe(law, "perturb.normal_deg", 3.0, true),
                        probe(law, "perturb.distance_scale", 0.05, true),
                    ]
                })
                .chain([(Law::Epipolar, Law::Standard), (Law::Trifocal, Law::Epipolar)].map(
                    |(law, than)| Test {
                        says: format!("{law}'s law function does less arithmetic than {than}'s"),
                        criterion: bound(
                            PROGRAM,
                            vec![],
                            law,
                            Statistic::OperationRatio { than },
                            Side::Below,
                            1.0,
                        ),
                    },
                ))
                .collect(),
            note: "The 3D scene a law could estimate is the plane (normal and distance): a law that never reads it gives bitwise the same trials when it is wrong. The arithmetic is counted in the compiled WGSL (naga): each law function's operators and built-in math calls, its callees' included (src/claims/operations.rs). Timings are reported by the benchmarks, never asserted.",
        },
        Claim {
            id: 3,
            title: "Epipolar geometry needs no surface normal",
            quote: "Indeed, using epipolar geometry allows for relieving us from estimating the normal to the surface, which is needed by the \"plain\" visual servoing control law.",
            section: "5 Discussion",
            tests: vec![
                probe(Law::Epipolar, "perturb.normal_deg", 3.0, true),
                probe(Law::Standard, "perturb.normal_deg", 3.0, false),
                Test {
                    says: "with the normal 45° wrong, epipolar succeeds more often than standard".into(),
                    criterion: paired("normal", at(&[("perturb.normal_deg", 45.0)]), Law::Epipolar, Law::Standard, PairedOn::Success),
                },
                Test {
                    says: "standard needs the normal: with it 45° wrong, its success falls below 99 %".into(),
                    criterion: bound("normal", at(&[("perturb.normal_deg", 45.0)]), Law::Standard, Statistic::SuccessRate, Side::Below, 0.99),
                },
            ],
            note: "The first two tests are the implementation (the epipolar law never reads the normal, the standard law does); the last two ask whether the standard law needs it, on the reference plane and a sphere with noise (configs/claims/normal.toml).",
        },
        Claim {
            id: 4,
            title: "Only weak calibration",
            quote: "it only requires weak calibration (*Fl* and *Fr*) of the system;",
            section: "3.3 Advantages",
            tests: [(8.0, 0.3), (8.0, 1.0)]
                .iter()
                .map(|&(points, noise)| Test {
                    says: format!("calibrated from {points} poses with {noise} px detection noise, trifocal succeeds more often than standard"),
                    criterion: paired(
                        "calibration",
                        at(&[("calibration.points", points), ("calibration.pixel_noise_px", noise)]),
                        Law::Trifocal,
                        Law::Standard,
                        PairedOn::Success,
                    ),
                })
                .collect(),
            note: "Every belief comes from a simulated lab calibration (configs/claims/calibration.toml); the trifocal law uses only its F̂ᵢ, the others the poses, intrinsics and the fitted plane decomposed from the same data. At the minimum of 8 poses the calibration is weak.",
        },
        Claim {
            id: 5,
            title: "No proprioceptive sensing",
            quote: "it does not need any proprioceptive sensing of the micro-mirror configuration;",
            section: "3.3 Advantages",
            tests: vec![
                probe(Law::Trifocal, "sensor.encoder_noise_rad", 0.001, true),
                probe(Law::Standard, "sensor.encoder_noise_rad", 0.001, false),
                probe(Law::Epipolar, "sensor.encoder_noise_rad", 0.001, false),
            ],
            note: "Encoder noise of 1 mrad: the trifocal law's trials are bitwise those without it, the laws that read the encoder change.",
        },
        Claim {
            id: 6,
            title: "Targets given in the pair of images",
            quote: "The definition of the desired trajectory in the pair of images makes it more reliable as far as its coherence with the surface geometry is concerned.",
            section: "5 Discussion",
            tests: [2.0, 5.0]
                .iter()
                .map(|&s| Test {
                    says: format!("with each image's target {s} px off, trifocal ends nearer the intended point than standard"),
                    criterion: paired(
                        "incoherent",
                        at(&[("task.target_noise_px", s)]),
                        Law::Trifocal,
                        Law::Standard,
                        NEARER_INTENDED,
                    ),
                })
                .collect(),
            note: "Incoherent targets (configs/claims/incoherent.toml): each camera's given target moved by an offset in a random direction. The monocular laws reach camera 0's given target; the trifocal law settles on the beam that both given targets' epipolar lines define. The test compares the distance on the surface from the final spot to the intended point (final_error_mm, the model's intended error) over the trials both laws end without failure.",
        },
        Claim {
            id: 7,
            title: "A pair of images increases resolution",
            quote: "The use of a pair of images should also increase the resolution of the spot positioning, namely by using the optimal stereoscopic point detection proposed by Hartley and Zissermann [Hartley and Zisserman, 2000].",
            section: "5 Discussion",
            tests: [0.3, 1.0]
                .iter()
                .map(|&sigma| Test {
                    says: format!("with {sigma} px of pixel noise, trifocal with the optimal correction ends nearer the intended point than without it"),
                    criterion: Criterion::Paired {
                        campaign: "resolution_optimal".into(),
                        against: Some("resolution".into()),
                        at: at(&[("sensor.pixel_noise_px", sigma)]),
                        better: Law::Trifocal,
                        worse: Law::Trifocal,
                        on: NEARER_INTENDED,
                    },
                })
                .chain([1.0].iter().map(|&sigma| Test {
                    says: format!("with {sigma} px of pixel noise, trifocal with the optimal correction ends nearer the intended point than standard with one image"),
                    criterion: paired(
                        "resolution_optimal",
                        at(&[("sensor.pixel_noise_px", sigma)]),
                        Law::Trifocal,
                        Law::Standard,
                        NEARER_INTENDED,
                    ),
                }))
                .collect(),
            note: "configs/claims/resolution.toml and resolution_optimal.toml: the same trials (same seed) without and with the optimal stereo correction of each measured pair (Hartley-Sturm, `sensor.stereo_correction = \"optimal\"`), every belief exact, pixel noise 0.3 and 1 px. The distance on the surface from the final spot to the intended point (final_error_mm) over the trials both end without failure.",
        },
        Claim {
            id: 8,
            title: "More robust control",
            quote: "It is thus expected to allow for a simple automated calibration procedure and for an increase of the control robustness, which are key issues in the transfer of automation into actual clinical devices.",
            section: "5 Discussion",
            tests: [Law::Epipolar, Law::Trifocal]
                .iter()
                .map(|&law| Test {
                    says: format!("under every class of error, {law} succeeds more often than standard"),
                    criterion: paired("robustness", vec![], law, Law::Standard, PairedOn::Success),
                })
                .chain([0.3, 1.0].iter().map(|&noise| Test {
                    says: format!("calibrated by procedure from 8 poses ({noise} px detection noise), with the stereo correction, trifocal succeeds more often than standard"),
                    criterion: paired(
                        "calibration_optimal",
                        at(&[("calibration.points", 8.0), ("calibration.pixel_noise_px", noise)]),
                        Law::Trifocal,
                        Law::Standard,
                        PairedOn::Success,
                    ),
                }))
                .collect(),
            note: "configs/robustness.toml: rotation errors lognormal with median 7.4°, centre, focal, principal point, normal and distance errors, pixel noise, encoder noise, latency, plane and sphere (perturbed beliefs); and calibration by procedure from the minimum of 8 poses with the optimal stereo correction on (configs/claims/calibration_optimal.toml), as the paper's discussion expects the two together to bring.",
        },
        Claim {
            id: 9,
            title: "Straight image paths",
            quote: "It can be noticed that both image trajectories are straight (perfect decoupling) and that without knowledge on the scene structure.",
            section: "4.3 Use of trifocal constraint",
            tests: vec![
                Test {
                    says: format!("alternate's path in camera 0 is straight (bow below {STRAIGHT_PX} px)"),
                    criterion: bound(NOMINAL, vec![], Law::Alternate, Statistic::StraightnessPx { camera: 0 }, Side::Below, STRAIGHT_PX),
                },
                Test {
                    says: format!("trifocal's path in camera 0 is straight (bow below {STRAIGHT_PX} px)"),
                    criterion: bound(NOMINAL, vec![], Law::Trifocal, Statistic::StraightnessPx { camera: 0 }, Side::Below, STRAIGHT_PX),
                },
                Test {
                    says: format!("trifocal's path in camera 1 is straight (bow below {STRAIGHT_PX} px)"),
                    criterion: bound(NOMINAL, vec![], Law::Trifocal, Statistic::StraightnessPx { camera: 1 }, Side::Below, STRAIGHT_PX),
                },
                Test {
                    says: format!("epipolar's decoupling is lost: its path in camera 0 bows by more than {STRAIGHT_PX} px"),
                    criterion: bound(NOMINAL, vec![], Law::Epipolar, Statistic::StraightnessPx { camera: 0 }, Side::Above, STRAIGHT_PX),
                },
            ],
            note: "The nominal simulation. Sections 4.1 and 4.2 say the alternate law's path is a straight line and the epipolar law's \"perfect decoupling is lost\"; 4.3 says both of the trifocal law's are straight. Straight means a bow far below a pixel, as the alternate law's is (0.0000 px); a bow of under 1 px on a 221 px path looks straight in a figure.",
        },
        Claim {
            id: 10,
            title: "The alternate law is a better solution",
            quote: "This control law has been tested and shows a convergence to the desired position (global minimum) despite a non-straight trajectory (see Fig. 3). The reason for this is that the numerical pseudoinversion does not take into account geometry. Therefore, a better solution is as follows.",
            section: "2.1.1 Standard derivation",
            tests: vec![
                Test {
                    says: "under every class of error, alternate succeeds more often than standard".into(),
                    criterion: paired("robustness", vec![], Law::Alternate, Law::Standard, PairedOn::Success),
                },
                Test {
                    says: format!("standard's nominal path is not straight (bow above {STRAIGHT_PX} px), as Fig. 3 shows"),
                    criterion: bound(NOMINAL, vec![], Law::Standard, Statistic::StraightnessPx { camera: 0 }, Side::Above, STRAIGHT_PX),
                },
            ],
            note: "Both laws invert the same estimated map from ż to ṗ, whose kernel is span(ẑ); the pseudo-inverse picks the solution perpendicular to ẑ, which is the alternate law's (docs/model.md, \"Corrections\"). So they are one law written two ways, for every estimate.",
        },
        Claim {
            id: 11,
            title: "Global stability",
            quote: "it is so simple that global proof of stability seems into reach.",
            section: "3.3 Advantages",
            tests: MAIN
                .iter()
                .map(|&law| Test {
                    says: format!("{law} converges from every start to every target over the whole mirror range (success above 99 %)"),
                    criterion: bound("basin", vec![], law, Statistic::SuccessRate, Side::Above, 0.99),
                })
                .collect(),
            note: "Starts and targets drawn over the whole mirror range (30° cones), every belief exact, no noise (configs/claims/basin.toml). The claim is the trifocal law's; the other laws are tested beside it.",
        },
        Claim {
            id: 12,
            title: "High-speed visual servoing",
            quote: "As a consequence, laser surgery implies high bandwidth sensing devices and control laws, namely high-speed visual servoing.",
            section: "1.1 Application context",
            tests: MAIN
                .iter()
                .map(|&law| Test {
                    says: format!("{law} still succeeds in more than 99 % of trials when it sees the spot 10 ms late"),
                    criterion: bound("latency", at(&[("sensor.latency_frames", 10.0)]), law, Statistic::SuccessRate, Side::Above, 0.99),
                })
                .collect(),
            note: "A requirement rather than a claim about the laws: how much latency each law tolerates at λ = 10/s and 1 kHz (configs/claims/latency.toml sweeps 0 to 30 frames).",
        },
    ]
}

/// The campaign of `name`.
pub fn campaign(name: &str) -> Option<&'static Campaign> {
    CAMPAIGNS.iter().find(|c| c.name == name)
}

/// The campaigns a criterion reads: its own, and the one it compares against.
pub fn campaigns_of(c: &Criterion) -> Vec<&str> {
    let against = match c {
        Criterion::Paired {
            against: Some(a), ..
        } => Some(a.as_str()),
        _ => None,
    };
    campaign_of(c).into_iter().chain(against).collect()
}

/// The campaign a criterion reads, if any.
pub fn campaign_of(c: &Criterion) -> Option<&str> {
    match c {
        Criterion::Identical { campaign, .. }
        | Criterion::Paired { campaign, .. }
        | Criterion::Bound { campaign, .. } => Some(campaign),
        Criterion::Pending { .. } => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_criterion_names_a_campaign_that_exists_and_each_campaign_is_read() {
        let claims = claims();
        let read: Vec<&str> = claims
            .iter()
            .flat_map(|c| c.tests.iter().flat_map(|t| campaigns_of(&t.criterion)))
            .collect();
        for name in &read {
            assert!(campaign(name).is_some() || *name == PROGRAM, "{name}");
        }
        for c in CAMPAIGNS {
            assert!(
                read.contains(&c.name),
                "{} is run but no claim reads it",
                c.name
            );
        }
        let ids: Vec<u32> = claims.iter().map(|c| c.id).collect();
        assert_eq!(ids, (1..=12).collect::<Vec<_>>());
    }
}
