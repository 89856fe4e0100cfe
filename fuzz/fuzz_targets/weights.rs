//! `cargo +nightly fuzz run weights`: see `l4kde::fuzz::weights`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| l4kde::fuzz::weights(data));
