//! `cargo +nightly fuzz run bench_file`: see `l4kde::fuzz::bench_file`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| l4kde::fuzz::bench_file(data));
