//! Which beliefs each law reads, measured (`laservs::internal::claims::reads`), against a table written by
//! hand from the paper's equations (docs/model.md, "The laws"), not from the code:
//!
//! | law | pose R̂, Ĉ | intrinsics K̂ | lens D̂ | plane n̂, δ̂ | encoder ẑ |
//! |---|---|---|---|---|---|
//! | standard (9)-(11), alternate (13)-(15) | yes | yes | yes | yes | yes |
//! | standard-desired, standard-mean (L at the target; docs/model.md 7, 8) | yes | yes | yes | yes (L*) | yes (ω = ½ ẑ × ż) |
//! | epipolar (16)-(27) and as printed | yes (Ê = [Ĉ]x R̂) | yes | yes | no: "relieving us from estimating the normal" | yes |
//! | trifocal (28)-(37) and as printed | yes, through F̂ᵢ | yes, through F̂ᵢ | yes | no | no: "no proprioceptive sensing" |
//!
//! The lens column is not the paper's (its cameras are pinholes): every law reads a measurement
//! only after undistorting it with K̂ and D̂ (docs/model.md, "Lens distortion").
//!
//! The paper rig, start and target on 8° cones, no noise; 100 trials per law and probe.

mod common;

use laservs::internal::claims::reads::{PROBES, measure, same_trajectory};
use laservs::internal::cpu::trial::run_trial;
use laservs::internal::model::Law;

const TRIALS: u32 = 100;

fn rig() -> laservs::internal::config::LoadedConfig {
    common::load(&common::paper_on_cones(&common::paper_with_every_law()))
}

/// The hand table: does `law` read the belief that `key` perturbs?
fn paper_says(law: Law, key: &str) -> bool {
    let plane = matches!(key, "perturb.normal_deg" | "perturb.distance_scale");
    let encoder = key == "sensor.encoder_noise_rad";
    match law {
        Law::Standard | Law::Alternate | Law::StandardDesired | Law::StandardMean => true,
        Law::Epipolar | Law::EpipolarPrinted => !plane,
        Law::Trifocal | Law::TrifocalPrinted => !plane && !encoder,
    }
}

#[test]
fn each_law_reads_exactly_the_beliefs_its_equations_name() {
    let reads = measure(&rig(), &PROBES, TRIALS).unwrap();
    assert_eq!(reads.laws, Law::ALL.to_vec());
    let mut table = String::new();
    for (l, law) in reads.laws.iter().enumerate() {
        for (p, probe) in reads.probes.iter().enumerate() {
            let n = reads.changed[l][p];
            table += &format!(
                "{:<18} {:<30} {n:>3}/{TRIALS}\n",
                law.name(),
                probe.key.name()
            );
        }
    }
    eprintln!("{table}");
    for (l, &law) in reads.laws.iter().enumerate() {
        for (p, probe) in reads.probes.iter().enumerate() {
            let n = reads.changed[l][p];
            if paper_says(law, probe.key.name()) {
                // A belief a law reads changes every trial (a converging law's whole path).
                assert_eq!(
                    n,
                    TRIALS,
                    "{} should read {}\n{table}",
                    law.name(),
                    probe.key.name()
                );
            } else {
                assert_eq!(
                    n,
                    0,
                    "{} should not read {}\n{table}",
                    law.name(),
                    probe.key.name()
                );
            }
        }
    }
    assert_eq!(
        reads.reads(Law::Trifocal, "sensor.encoder_noise_rad"),
        Some(false)
    );
    assert_eq!(
        reads.reads(Law::Epipolar, "perturb.normal_deg"),
        Some(false)
    );
    assert_eq!(reads.reads(Law::Standard, "perturb.normal_deg"), Some(true));
}

/// The comparison sees a single bit: a trajectory with one step's beam moved by one unit in the
/// last place differs, and the same one does not.
#[test]
fn one_bit_of_one_step_is_a_changed_trajectory() {
    let sc = common::scenario(&common::paper_source());
    let mut a = Vec::new();
    run_trial(&sc, Law::Trifocal, &mut a);
    let mut b = a.clone();
    assert!(same_trajectory(&a, &b));
    let k = b.len() / 2;
    b[k].z.x = f64::from_bits(b[k].z.x.to_bits() + 1);
    assert!(!same_trajectory(&a, &b));
    let mut c = a.clone();
    c.pop();
    assert!(!same_trajectory(&a, &c));
}
