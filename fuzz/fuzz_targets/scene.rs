#![no_main]
// See gridtrace::selfcheck::scene for what this target holds gridtrace to.
libfuzzer_sys::fuzz_target!(|data: &[u8]| gridtrace::selfcheck::scene(data));
