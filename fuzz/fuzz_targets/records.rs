//! `cargo +nightly fuzz run records`: see `l4kde::fuzz::records`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| l4kde::fuzz::records(data));
