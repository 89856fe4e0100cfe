//! Prints, on the host, the result lines of the compiled-in demo runs and
//! of the golden-vector check, exactly as the QEMU firmware in
//! `tests/firmware` prints them.
//!
//! ```text
//! cargo run --release -p l4kde-core --example demo_digest
//! ```
//!
//! Each run plans in a [`DemoStorage`], the storage the firmware has, so
//! host and board grow the same trees and must print the same digests.

use l4kde_core::demo::{golden_check, run_demo, DemoStorage, DEMO_RUNS};
use std::process::ExitCode;

fn main() -> ExitCode {
    let mut storage = Box::new(DemoStorage::new());
    let golden = golden_check();
    for line in &golden {
        println!("{line}");
    }
    if golden.iter().any(|line| line.result.is_err()) {
        return ExitCode::FAILURE;
    }
    for run in &DEMO_RUNS {
        match run_demo(run, &mut storage) {
            Ok(result) => println!("{result}"),
            Err(e) => {
                eprintln!("demo_digest: {e}");
                return ExitCode::FAILURE;
            }
        }
    }
    ExitCode::SUCCESS
}
