//! `cargo +nightly fuzz run golden`: see `l4kde::fuzz::golden`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| l4kde::fuzz::golden(data));
