//! `cargo +nightly fuzz run scene`: see `l4kde::fuzz::scene`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| l4kde::fuzz::scene(data));
