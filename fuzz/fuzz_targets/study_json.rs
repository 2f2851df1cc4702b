#![no_main]
//! Fuzzes `fuzzy_irl_fuzz::study_json` (its doc says what it checks).
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| fuzzy_irl_fuzz::study_json(data));
