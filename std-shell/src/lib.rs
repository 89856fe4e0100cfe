//! # l4kde
//!
//! The std shell around [`l4kde_core`]: scene files, the planning CLI,
//! datasets, training, quantisation, benchmarks and pictures.
//!
//! * [`atomic`]: crash-safe output files (a temporary file renamed into
//!   place; whole-line appends);
//! * [`scene`]: TOML scene files → a validated core problem, with errors
//!   that name the file, the line and the field;
//! * [`run`]: one planning run (planner and selector chosen by name, a
//!   wall-clock monitor), returning a [`report::PlanResult`];
//! * [`report`]: the JSON result of a run;
//! * [`render`]: SVG and PNG pictures of a run;
//! * [`params`]: setting serde parameter structs by field name;
//! * [`dataset`]: labelled transition pairs, their sampling and CSV format;
//! * [`train`]: training the transition-cost network (a linfa algorithm);
//! * [`quantise`], [`golden`], [`mlp`]: int8 quantisation, golden vectors,
//!   the float network;
//! * [`evaluate`]: a network against the exact cost, on held-out pairs and
//!   on real planner queries;
//! * [`fuzz`]: the fuzz targets, one per reader of outside data;
//! * [`analysis`]: same-run ratios of L4KDE against the standard selector,
//!   anytime throughput and cost-over-time figures, from bench records;
//! * [`bench`](mod@bench) runs benchmarks (bench files, parallel runs, resumable
//!   records), and [`results`] makes the paper's tables and figures from them.

#![deny(missing_docs)]

pub mod analysis;
pub mod atomic;
pub mod bench;
pub mod charts;
pub mod dataset;
pub mod equalise;
pub mod evaluate;
pub mod fuzz;
pub mod golden;
pub mod label_fit;
pub mod mlp;
pub mod params;
pub mod plot;
pub mod quantise;
pub mod render;
pub mod report;
pub mod results;
pub mod run;
pub mod scene;
pub mod train;
