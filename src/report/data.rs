//! What a report is built from: `summary.json`, the settle times of the trial table and the
//! trajectories of `trajectories.mcap`, all read from a campaign's directory.

use super::step::StepMessage;
use serde_json::Value;

/// One recorded trial, as stored in (and read back from) `trajectories.mcap`.
#[derive(Clone, Debug, PartialEq)]
pub struct Recording {
    pub point: usize,
    pub trial: u32,
    pub controller: String,
    /// Why it was recorded: `first` (one of the first `campaign.record` trials of its point),
    /// `worst` (its controller's worst trial at that point), or both.
    pub reasons: Vec<String>,
    pub steps: Vec<StepMessage>,
}

impl Recording {
    /// `/p<point>/trial_<trial, 6 digits>/<controller>`.
    pub fn topic(&self) -> String {
        topic(self.point, self.trial, &self.controller)
    }

    pub fn is_worst(&self) -> bool {
        self.reasons.iter().any(|r| r == "worst")
    }
}

pub fn topic(point: usize, trial: u32, controller: &str) -> String {
    format!("/p{point}/trial_{trial:06}/{controller}")
}

/// Order statistics a settle-time CDF steps at, at most: its line has 2 K + 2 vertices.
pub const CDF_STEPS: usize = 499;

/// The settle times of one controller at one sweep point, as the CDF figure draws them.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SettleTimes {
    /// Trials run (converged or not).
    pub trials: u64,
    /// Converged trials.
    pub converged: u64,
    /// Converged trials with a finite settle time (m).
    pub settled: u64,
    /// The K = min(m, [`CDF_STEPS`]) order statistics the CDF steps at: with the finite settle
    /// times sorted, the j-th smallest for j = ⌈i m / K⌉, i = 1..=K (every one when m ≤ K).
    pub steps: Vec<f64>,
}

impl SettleTimes {
    /// Steps at order statistics j = ⌈i m / K⌉, i = 1..=K, of m settled times.
    pub fn positions(settled: u64) -> impl Iterator<Item = u64> {
        let k = settled.min(CDF_STEPS as u64);
        (1..=k).map(move |i| (i * settled).div_ceil(k))
    }

    /// From the settle times of the converged trials (`times`, in any order) of `trials`.
    pub fn of(times: &[f64], trials: u64) -> SettleTimes {
        let mut sorted: Vec<f64> = times.iter().copied().filter(|t| t.is_finite()).collect();
        sorted.sort_by(f64::total_cmp);
        let m = sorted.len() as u64;
        SettleTimes {
            trials,
            converged: times.len() as u64,
            settled: m,
            steps: SettleTimes::positions(m)
                .map(|j| sorted[j as usize - 1])
                .collect(),
        }
    }
}

/// Everything the plots are drawn from, and what the page takes besides the typed summary.
#[derive(Clone, Debug)]
pub struct ReportData {
    /// `summary.json` as written by the campaign, as JSON, for the plots (the page reads the
    /// typed summary).
    pub summary: Value,
    /// In the order they are stored: point, then trial, then controller.
    pub recordings: Vec<Recording>,
    /// `settle[point][c]`, `c` indexing `summary["controllers"]`.
    pub settle: Vec<Vec<SettleTimes>>,
    /// Width and height of each camera's image, px.
    pub image_sizes: Vec<[f64; 2]>,
    /// Each point's settling tolerance, px, where it is one number (`None` where it is drawn,
    /// or unknown to a recording written before it was kept).
    pub tolerance_px: Vec<Option<f64>>,
    /// The trial table's file name (`trials.parquet` or `trials.csv`), for the page's links.
    pub table: String,
}

impl ReportData {
    pub fn controllers(&self) -> Vec<String> {
        self.summary["controllers"]
            .as_array()
            .into_iter()
            .flatten()
            .filter_map(|c| c.as_str().map(str::to_string))
            .collect()
    }

    /// The earlier controller that `controller` is identical to on every trial (the summary's
    /// `paired[].identical`) at point `p`, or at every point when `p` is `None`: its series
    /// is drawn under that one's, and its legend says so.
    pub fn identical_to(&self, p: Option<usize>, controller: &str) -> Option<String> {
        let points: Vec<&Value> = match p {
            Some(p) => self.points().get(p).into_iter().collect(),
            None => self.points().iter().collect(),
        };
        if points.is_empty() {
            return None;
        }
        let controllers = self.controllers();
        let at = controllers.iter().position(|c| c == controller)?;
        controllers[..at]
            .iter()
            .find(|earlier| {
                points.iter().all(|point| {
                    point["paired"].as_array().is_some_and(|pairs| {
                        pairs.iter().any(|q| {
                            q["identical"] == Value::Bool(true)
                                && ((q["a"] == earlier.as_str() && q["b"] == controller)
                                    || (q["b"] == earlier.as_str() && q["a"] == controller))
                        })
                    })
                })
            })
            .cloned()
    }

    /// `controller`'s name in a legend: `alternate ≡ standard` when it is identical to an
    /// earlier one ([`ReportData::identical_to`]).
    pub fn legend_name(&self, p: Option<usize>, controller: &str) -> String {
        match self.identical_to(p, controller) {
            Some(earlier) => format!("{controller} ≡ {earlier}"),
            None => controller.to_string(),
        }
    }

    /// The legend name of a line drawn once for `controller` and every later controller
    /// identical to it (at point `p`, or at every point): `standard ≡ alternate`; `None` when
    /// `controller` is itself identical to an earlier one (its line is that one's).
    pub fn drawn_once_name(&self, p: Option<usize>, controller: &str) -> Option<String> {
        if self.identical_to(p, controller).is_some() {
            return None;
        }
        let mut names = vec![controller.to_string()];
        names.extend(
            self.controllers()
                .into_iter()
                .filter(|c| self.identical_to(p, c).as_deref() == Some(controller)),
        );
        Some(names.join(" ≡ "))
    }

    pub fn points(&self) -> &[Value] {
        self.summary["points"].as_array().map_or(&[], Vec::as_slice)
    }

    /// The swept keys, in sweep order (the order of each point's `sweep` object).
    pub fn sweep_keys(&self) -> Vec<String> {
        self.points()
            .first()
            .and_then(|p| p["sweep"].as_object())
            .map_or_else(Vec::new, |m| m.keys().cloned().collect())
    }
}
