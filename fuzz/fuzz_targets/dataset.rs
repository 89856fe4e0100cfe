//! `cargo +nightly fuzz run dataset`: see `l4kde::fuzz::dataset`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| l4kde::fuzz::dataset(data));
