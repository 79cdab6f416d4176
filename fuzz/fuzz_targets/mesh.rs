#![no_main]
// See gridtrace::selfcheck::mesh for what this target holds gridtrace to.
libfuzzer_sys::fuzz_target!(|data: &[u8]| gridtrace::selfcheck::mesh(data));
