//! Which learned selector made a record: its network and excess weight.
//!
//! A learned run's trees depend on the network the selector scored with
//! and on its excess weight (`LearnedScorer::set_excess_weight`), neither
//! of which is in a run's key or its settings digest: they come with the
//! build. Every learned record therefore carries both
//! ([`RunRecord::network`], [`RunRecord::excess_weight`]), and
//!
//! * `l4kde bench --resume` refuses a records file with a learned record
//!   made with another network or weight than the one this build plans
//!   with ([`ThisBuild`]): the resumed tables would mix two selectors
//!   under one name;
//! * merging shards refuses two learned records of one system made with
//!   different ones ([`Selectors`]): the shards were made by different
//!   builds.
//!
//! Records written before the fields existed carry neither and cannot be
//! checked: they are kept, and the caller warns how many there are
//! ([`unidentified`]).

use crate::results::RunRecord;
use std::collections::{BTreeMap, BTreeSet};

/// The learned selector of a record: network id and excess weight.
#[derive(Clone, Debug, PartialEq)]
pub struct LearnedSelector {
    /// The network's id ([`crate::run::network_id`]).
    pub network: String,
    /// Its excess weight.
    pub excess_weight: f32,
}

impl core::fmt::Display for LearnedSelector {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(
            f,
            "network {}, excess weight {}",
            self.network, self.excess_weight
        )
    }
}

/// The learned selector that made `r`: `None` for another selector, a
/// record of no run (`N/A`), or one written before records kept it.
pub fn of_record(r: &RunRecord) -> Option<LearnedSelector> {
    if r.selector != "learned" || !r.is_run() {
        return None;
    }
    Some(LearnedSelector {
        network: r.network.clone()?,
        excess_weight: r.excess_weight? as f32,
    })
}

/// This build's learned selector for each of a bench's systems
/// ([`crate::run::default_learned`]), looked up once: a resumed records
/// file is checked record by record against it.
#[derive(Debug, Default)]
pub struct ThisBuild {
    by_system: BTreeMap<String, Option<LearnedSelector>>,
}

impl ThisBuild {
    /// The learned selector this build plans `systems` with.
    pub fn for_systems<'a>(systems: impl IntoIterator<Item = &'a str>) -> Self {
        let systems: BTreeSet<&str> = systems.into_iter().collect();
        let by_system = systems
            .into_iter()
            .map(|system| {
                let ours = crate::run::default_learned(system).map(|(network, excess_weight)| {
                    LearnedSelector {
                        network,
                        excess_weight,
                    }
                });
                (system.to_string(), ours)
            })
            .collect();
        ThisBuild { by_system }
    }

    /// Why `r` cannot be resumed by this build, if it cannot: a learned
    /// run made with another network or excess weight than this build's
    /// for its system, or for a system this build has no network for.
    pub fn refuses(&self, r: &RunRecord) -> Option<String> {
        let made = of_record(r)?;
        match self.by_system.get(&r.system).and_then(Option::as_ref) {
            Some(ours) if *ours == made => None,
            Some(ours) => Some(format!(
                "the record of {} was made with another learned selector ({made}) than this build's ({ours}): its trees are another selector's; resume with the build that made it, or start afresh without --resume",
                super::describe(r)
            )),
            None => Some(format!(
                "the record of {} was made with a learned selector ({made}), but this build has no network for system `{}`; resume with the build that made it",
                super::describe(r),
                r.system
            )),
        }
    }
}

/// Learned records that do not name their selector, its network or its
/// weight missing (written before records kept them): they cannot be
/// checked.
pub fn unidentified<'a>(records: impl IntoIterator<Item = &'a RunRecord>) -> usize {
    records
        .into_iter()
        .filter(|r| r.selector == "learned" && r.is_run() && of_record(r).is_none())
        .count()
}

/// The learned selector seen first for each system, and where, for
/// checking that records to be merged were made with one.
#[derive(Debug, Default)]
pub struct Selectors {
    first: BTreeMap<String, (LearnedSelector, String)>,
}

impl Selectors {
    /// Notes `r`, found at `at` (`file:line`); the reason to refuse it if
    /// a learned record of its system seen before was made with another
    /// selector.
    pub fn check(&mut self, r: &RunRecord, at: &str) -> Option<String> {
        let made = of_record(r)?;
        match self.first.get(&r.system) {
            Some((seen, _)) if *seen == made => None,
            Some((seen, where_seen)) => Some(format!(
                "the record of {} was made with another learned selector ({made}) than the record at {where_seen} ({seen}): the shards were made by different builds; make them again with one",
                super::describe(r)
            )),
            None => {
                self.first
                    .insert(r.system.clone(), (made, at.to_string()));
                None
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn learned(system: &str, network: Option<&str>, weight: Option<f64>) -> RunRecord {
        RunRecord {
            scene: "s".into(),
            system: system.into(),
            planner: "rrt".into(),
            selector: "learned".into(),
            seed: 1,
            status: "solved".into(),
            network: network.map(str::to_string),
            excess_weight: weight,
            ..RunRecord::default()
        }
    }

    #[test]
    fn a_learned_record_of_another_network_or_weight_is_not_this_builds() {
        let Some((network, weight)) = crate::run::default_learned("dubins") else {
            // A build without its networks has nothing to compare with.
            return;
        };
        let w = f64::from(weight);
        let build = ThisBuild::for_systems(["dubins"]);
        let against_build = |r: &RunRecord| build.refuses(r);
        assert_eq!(
            against_build(&learned("dubins", Some(&network), Some(w))),
            None
        );
        let other = against_build(&learned("dubins", Some("0123456789abcdef"), Some(w)))
            .expect("another network is refused");
        assert!(
            other.contains("network 0123456789abcdef") && other.contains(&network),
            "{other}"
        );
        let heavier = against_build(&learned("dubins", Some(&network), Some(w + 0.5)))
            .expect("another weight is refused");
        assert!(heavier.contains("excess weight"), "{heavier}");
        // Without the fields (older records) or for another selector: no check.
        assert_eq!(against_build(&learned("dubins", None, None)), None);
        let mut euclidean = learned("dubins", Some("0123456789abcdef"), Some(w));
        euclidean.selector = "euclidean".into();
        assert_eq!(against_build(&euclidean), None);
        let half = learned("dubins", Some(&network), None);
        assert_eq!(against_build(&half), None);
        assert_eq!(
            unidentified([&learned("dubins", None, None), &euclidean, &half]),
            2
        );
        // The trailer's shipped weight is its own, not the car's.
        if let Some((_, trailer_weight)) = crate::run::default_learned("trailer") {
            assert!(trailer_weight < 1.0);
        }
    }

    #[test]
    fn merged_records_of_one_system_must_share_their_selector() {
        let mut seen = Selectors::default();
        let a = learned("dubins", Some("00000000000000aa"), Some(1.0));
        assert_eq!(seen.check(&a, "a:1"), None);
        assert_eq!(seen.check(&a, "a:2"), None);
        // Another system keeps its own.
        let t = learned("trailer", Some("00000000000000bb"), Some(0.1));
        assert_eq!(seen.check(&t, "a:3"), None);
        let b = learned("dubins", Some("00000000000000aa"), Some(0.5));
        let why = seen.check(&b, "b:1").expect("another weight is refused");
        assert!(
            why.contains("at a:1") && why.contains("excess weight 0.5"),
            "{why}"
        );
        let c = learned("dubins", Some("00000000000000cc"), Some(1.0));
        assert!(seen.check(&c, "b:2").is_some());
        assert_eq!(seen.check(&learned("dubins", None, None), "b:3"), None);
    }
}
