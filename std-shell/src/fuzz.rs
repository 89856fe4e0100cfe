//! Fuzz targets: every reader of outside data, as a function of raw bytes
//! that must never panic, whatever the bytes.
//!
//! | target | reader | what else it exercises |
//! |--------|--------|------------------------|
//! | [`scene`] | [`Scene::parse`] (TOML, every field check, the core's constructors) | the error's `Display`, [`Scene::problem`] |
//! | [`bench_file`] | [`Matrix::parse`] | — |
//! | [`weights`] | [`Mlp::parse`] (`.l4w`: header, checksum, shapes, postcard payload) for each system | inference on edge inputs; the same bytes with a *repaired* checksum, so that mutations reach the payload checks |
//! | [`fn@golden`] | [`golden::parse`] and [`golden::verify`] | the cases; a repaired checksum too |
//! | [`fn@dataset`] | [`dataset::parse`] (the CSV reader) | [`train::featurize`] for each system whose header it has |
//! | [`records`] | [`results::read_records`] (the bench's JSON Lines) | [`results::cells`], the Markdown and CSV tables |
//!
//! Two harnesses drive them. `fuzz/` (its own workspace) wraps each in a
//! cargo-fuzz (libFuzzer) target for long campaigns on a nightly
//! toolchain (`cargo +nightly fuzz run scene`); `std-shell/tests/fuzz.rs`
//! runs each on stable in every `cargo test`, over the shipped seed corpus
//! (`fuzz/corpus/<target>/`) and a bounded number of seeded mutations of
//! it, and can run a long campaign too (`L4KDE_FUZZ_ITERATIONS`). Any
//! input that ever made a target panic is kept in `fuzz/regressions/`,
//! which the stable harness replays every time.

use crate::bench::Matrix;
use crate::dataset::{self, Labeled};
use crate::results;
use crate::scene::Scene;
use crate::train;
use l4kde_core::nn::features::{FeatureKind, MAX_FEATURES};
use l4kde_core::nn::format::{trailer, CHECKSUM_LEN};
use l4kde_core::nn::{golden, FeatureVec, Mlp};
use l4kde_core::system::dubins::DubinsCar;
use l4kde_core::system::pendulum::DoublePendulum;
use l4kde_core::system::trailer::Trailer;
use l4kde_core::system::System;
use std::path::Path;

/// A fuzz target: raw bytes in, nothing out, never a panic.
pub type Target = fn(&[u8]);

/// Every target by name (the names of `fuzz/fuzz_targets/*.rs` and of the
/// corpus folders).
pub const TARGETS: &[(&str, Target)] = &[
    ("scene", scene),
    ("bench_file", bench_file),
    ("weights", weights),
    ("golden", golden),
    ("dataset", dataset),
    ("records", records),
];

/// The bytes as text, if they are UTF-8 (every text reader first reads
/// the file as a `String`, which refuses anything else).
fn text(data: &[u8]) -> Option<&str> {
    std::str::from_utf8(data).ok()
}

/// The same bytes with their checksum trailer recomputed, so that a
/// mutated file gets past the checksum to the decoder.
fn with_repaired_checksum(data: &[u8]) -> Option<Vec<u8>> {
    let body = data.get(..data.len().checked_sub(CHECKSUM_LEN)?)?;
    let mut fixed = body.to_vec();
    fixed.extend_from_slice(&trailer(body));
    Some(fixed)
}

/// A scene file: parsed, validated, and on success turned into a problem.
pub fn scene(data: &[u8]) {
    let Some(src) = text(data) else { return };
    match Scene::parse(src, "fuzz.toml") {
        Ok(s) => {
            let _ = s.problem().map(|_| ());
        }
        Err(e) => {
            let _ = e.to_string();
        }
    }
}

/// A bench file.
pub fn bench_file(data: &[u8]) {
    let Some(src) = text(data) else { return };
    if let Err(e) = Matrix::parse(src, "fuzz.toml", Path::new("")) {
        let _ = e.to_string();
    }
}

/// Inputs that probe a network's clamps: zero, huge, tiny, NaN, infinite.
fn probe_inputs() -> [FeatureVec; 5] {
    let fill = |v: f32| [v; MAX_FEATURES];
    [
        fill(0.0),
        fill(1e30),
        fill(-1e-30),
        fill(f32::NAN),
        fill(f32::NEG_INFINITY),
    ]
}

fn weights_for(bytes: &[u8]) {
    for system in [DubinsCar::NAME, Trailer::NAME, DoublePendulum::NAME] {
        match Mlp::parse(bytes, system) {
            Ok(mlp) => {
                let inputs = probe_inputs();
                for x in &inputs {
                    let acc = mlp.accumulator(x);
                    let _ = mlp.cost_of(acc);
                }
                let mut out = [0.0f32; 5];
                mlp.predict_batch(&inputs, &mut out);
            }
            Err(e) => {
                let _ = e.to_string();
            }
        }
    }
}

/// A weights file (`.l4w`), as given and with a repaired checksum.
pub fn weights(data: &[u8]) {
    weights_for(data);
    if let Some(fixed) = with_repaired_checksum(data) {
        weights_for(&fixed);
    }
}

fn golden_for(bytes: &[u8]) {
    match golden::parse(bytes) {
        Ok(r) => {
            let _ = golden::cases(&r).count();
        }
        Err(e) => {
            let _ = e.to_string();
        }
    }
    for mlp in embedded_networks() {
        if let Err(e) = golden::verify(mlp, bytes) {
            let _ = e.to_string();
        }
    }
}

/// The compiled-in networks, parsed once (parsing them for every input
/// would make the golden target a hundred times slower).
fn embedded_networks() -> &'static [Mlp<'static>] {
    static NETWORKS: std::sync::OnceLock<Vec<Mlp<'static>>> = std::sync::OnceLock::new();
    NETWORKS.get_or_init(|| {
        #[cfg(feature = "embedded-weights")]
        {
            [
                l4kde_core::nn::embedded::dubins(),
                l4kde_core::nn::embedded::trailer(),
                l4kde_core::nn::embedded::pendulum(),
            ]
            .into_iter()
            .flatten()
            .collect()
        }
        #[cfg(not(feature = "embedded-weights"))]
        {
            Vec::new()
        }
    })
}

/// A golden-vector file, as given and with a repaired checksum; verified
/// against each compiled-in network.
pub fn golden(data: &[u8]) {
    golden_for(data);
    if let Some(fixed) = with_repaired_checksum(data) {
        golden_for(&fixed);
    }
}

fn featurize_as<S: Labeled>(table: &dataset::Table) {
    if table.is_for::<S>() {
        for kind in [FeatureKind::Raw, FeatureKind::Canonical] {
            let _ = train::featurize::<S>(table, kind);
        }
    }
}

/// A dataset CSV file, and on success its features for the system it is of.
pub fn dataset(data: &[u8]) {
    let Some(src) = text(data) else { return };
    match dataset::parse("fuzz.csv", src) {
        Ok(table) => {
            let _ = table.costs();
            featurize_as::<DubinsCar>(&table);
            featurize_as::<Trailer>(&table);
            featurize_as::<DoublePendulum>(&table);
        }
        Err(e) => {
            let _ = e.to_string();
        }
    }
}

/// A benchmark records file (JSON Lines), and on success its tables.
pub fn records(data: &[u8]) {
    match results::read_records(data, "fuzz.jsonl") {
        Ok(read) => {
            let _ = read.torn_warning("fuzz.jsonl");
            let rs = results::latest_by_key(read.records());
            let cells = results::cells(&rs);
            let _ = results::markdown_table(&cells);
            let _ = results::csv_table(&cells);
            for r in &rs {
                let _ = (r.group(), r.config());
            }
        }
        Err(e) => {
            let _ = format!("{e:#}");
        }
    }
}
