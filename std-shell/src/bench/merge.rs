//! Merging shards: the records folders of `l4kde bench --shard K/N` runs
//! joined into one records file, checked against the bench file, from
//! which [`super::outputs::write_report`] makes the tables, figures and
//! OMPL logs of an unsharded run.
//!
//! [`merge`] reads `DIR/runs.jsonl` of every folder and refuses, naming the
//! file and the line:
//!
//! * a line that is not a record (only an incomplete last line, left by a
//!   killed shard, is dropped, with a warning; its run is then missing);
//! * a record of a run the bench does not ask for (another bench file, or
//!   other `--planners`, `--selectors`, `--scenes`, `--seeds`, sweeps);
//! * a record made with other run settings, or with none recorded
//!   ([`RunRecord::settings_digest`]: another time limit, iteration
//!   budget, capacity, first-solution flag or scene file);
//! * a run recorded twice, in two folders or in one, naming both lines;
//! * two learned records of one system made with different networks or
//!   excess weights ([`super::identity::Selectors`]), naming the first.
//!
//! It also refuses a merge that misses runs of the bench (a shard that
//! failed or has not finished: resume it) unless told to accept one
//! ([`MergeOptions::allow_partial`]), and an output folder that is one of
//! the inputs. The merged records go to `OUT/runs.jsonl` in one write
//! ([`crate::atomic::write`]), in the order of the tables
//! ([`results::canonical_order`]), each line as its shard wrote it; an
//! existing file there is kept as `runs.jsonl.previous`, as a benchmark
//! keeps one.

use super::{planned_runs, Matrix, RUNS_FILE};
use crate::results::{self, RunKey, RunRecord};
use anyhow::{bail, Context, Result};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// What to merge.
#[derive(Clone, Debug, PartialEq)]
pub struct MergeOptions {
    /// The shards' output folders, each with a `runs.jsonl`.
    pub inputs: Vec<PathBuf>,
    /// The folder the merged `runs.jsonl` goes to.
    pub out: PathBuf,
    /// Merge even when runs of the bench are in none of the inputs.
    pub allow_partial: bool,
}

/// What [`merge`] did.
#[derive(Clone, Debug, PartialEq)]
pub struct MergeSummary {
    /// Each input's records file and the records taken from it.
    pub inputs: Vec<(PathBuf, usize)>,
    /// Runs the bench asks for.
    pub planned: usize,
    /// Records merged.
    pub merged: usize,
    /// Runs of the bench in none of the inputs (only with
    /// [`MergeOptions::allow_partial`]), in words, in bench order.
    pub missing: Vec<String>,
    /// The merged records file.
    pub records: PathBuf,
    /// Warnings for the user (dropped lines, a replaced file).
    pub warnings: Vec<String>,
}

impl MergeSummary {
    /// A few lines for the terminal.
    pub fn text(&self) -> String {
        let mut s = String::new();
        for w in &self.warnings {
            s.push_str(&format!("warning: {w}\n"));
        }
        for (path, n) in &self.inputs {
            s.push_str(&format!("{n} records from {}\n", path.display()));
        }
        s.push_str(&format!(
            "merged {} of the bench's {} runs into {}\n",
            self.merged,
            self.planned,
            self.records.display()
        ));
        s
    }

    /// The note a partial merge adds to the report, if it is partial.
    pub fn note(&self) -> Option<String> {
        partial_note(&self.missing, self.planned)
    }
}

fn partial_note(missing: &[String], planned: usize) -> Option<String> {
    let first = missing.first()?;
    Some(format!(
        "partial merge: {} of the bench's {planned} runs are in none of the merged folders (the first: {first}); resume the shards they belong to and merge again",
        missing.len()
    ))
}

/// Merges the records of `options.inputs` into `options.out/runs.jsonl`
/// after checking them against `matrix` (see the module docs).
pub fn merge(matrix: &Matrix, options: &MergeOptions) -> Result<MergeSummary> {
    if options.inputs.is_empty() {
        bail!("--merge: no shard folders given");
    }
    let planned = planned_runs(matrix)?;
    let by_key: BTreeMap<&RunKey, usize> = planned
        .iter()
        .enumerate()
        .map(|(i, p)| (&p.key, i))
        .collect();
    let bench = &matrix.source;

    // The output folder must not be an input, nor an input listed twice.
    let out_real = std::fs::canonicalize(&options.out).ok();
    let mut seen_dirs: Vec<(PathBuf, &Path)> = Vec::new();
    for dir in &options.inputs {
        let real = std::fs::canonicalize(dir)
            .with_context(|| format!("--merge: cannot open the shard folder {}", dir.display()))?;
        if out_real.as_ref() == Some(&real) {
            bail!(
                "--merge: the output folder {} is also a folder to merge; merge into a folder of its own",
                options.out.display()
            );
        }
        if let Some((_, first)) = seen_dirs.iter().find(|(r, _)| *r == real) {
            bail!(
                "--merge: {} and {} are the same folder",
                first.display(),
                dir.display()
            );
        }
        seen_dirs.push((real, dir));
    }

    let mut warnings = Vec::new();
    let mut inputs = Vec::new();
    // Where each run was found: its file and line.
    let mut found: Vec<Option<(String, usize)>> = vec![None; planned.len()];
    let mut merged: Vec<(RunRecord, String)> = Vec::new();
    let mut selectors = super::identity::Selectors::default();
    for dir in &options.inputs {
        let path = dir.join(RUNS_FILE);
        if !path.is_file() {
            bail!(
                "--merge: {} has no {RUNS_FILE} (is it the --out folder of a shard?)",
                dir.display()
            );
        }
        let name = path.display().to_string();
        let read = results::load_records(&path)?;
        warnings.extend(read.torn_warning(&name));
        let mut taken = 0;
        for l in read.lines {
            let at = format!("{name}:{}", l.line);
            let r = &l.record;
            let Some(&i) = by_key.get(&r.key()) else {
                bail!(
                    "{at}: the record of {} is not a run of {bench}: the shard ran another bench file or other options (planners, selectors, scenes, seeds, sweeps)",
                    super::describe(r)
                );
            };
            let want = &planned[i].settings;
            match r.settings_digest.as_deref() {
                Some(d) if d == want => {}
                Some(d) => bail!(
                    "{at}: the record of {} was made with other run settings than {bench} (settings digest {d}, not {want}): another time limit, iteration budget, capacity, first_solution or scene file",
                    super::describe(r)
                ),
                None => bail!(
                    "{at}: the record of {} has no settings digest (it was written by an older l4kde), so it cannot be checked against {bench}; make it again",
                    super::describe(r)
                ),
            }
            if let Some((file, line)) = &found[i] {
                bail!(
                    "{at}: {} is recorded twice: also at {file}:{line}; every run must be in one shard only (were the shards run with different N, or one folder resumed with another --shard?)",
                    super::describe(r)
                );
            }
            if let Some(why) = selectors.check(r, &at) {
                bail!("{at}: {why}");
            }
            found[i] = Some((name.clone(), l.line));
            merged.push((l.record, l.text));
            taken += 1;
        }
        inputs.push((path, taken));
    }

    let missing: Vec<String> = planned
        .iter()
        .zip(&found)
        .filter(|(_, f)| f.is_none())
        .map(|(p, _)| p.label.clone())
        .collect();
    if !missing.is_empty() && !options.allow_partial {
        let first: Vec<&str> = missing.iter().take(3).map(String::as_str).collect();
        bail!(
            "--merge: {} of the {} runs of {bench} are in none of the merged folders (e.g. {}); resume the shards that did not finish (the same command with --resume) and merge again, or pass --allow-partial",
            missing.len(),
            planned.len(),
            first.join("; ")
        );
    }

    let unchecked = super::identity::unidentified(merged.iter().map(|(r, _)| r));
    if unchecked > 0 {
        warnings.push(format!(
            "{unchecked} merged learned records carry no network and excess weight (written before records kept them), so they could not be checked against the others"
        ));
    }
    merged.sort_by(|a, b| results::canonical_order(&a.0, &b.0));
    let mut text = String::new();
    for (_, line) in &merged {
        text.push_str(line);
        text.push('\n');
    }
    std::fs::create_dir_all(&options.out)
        .with_context(|| format!("creating {}", options.out.display()))?;
    let records = options.out.join(RUNS_FILE);
    if std::fs::metadata(&records).is_ok_and(|m| m.len() > 0) {
        let old = records.with_extension("jsonl.previous");
        std::fs::rename(&records, &old)
            .with_context(|| format!("moving {} aside", records.display()))?;
        warnings.push(format!(
            "{} existed: kept as {}",
            records.display(),
            old.display()
        ));
    }
    crate::atomic::write(&records, &text)
        .with_context(|| format!("writing {}", records.display()))?;
    if let Some(note) = partial_note(&missing, planned.len()) {
        warnings.push(note);
    }
    Ok(MergeSummary {
        inputs,
        planned: planned.len(),
        merged: merged.len(),
        missing,
        records,
        warnings,
    })
}
