#![no_main]
// See gridtrace::selfcheck::render_all for what this target holds gridtrace to.
libfuzzer_sys::fuzz_target!(|data: &[u8]| gridtrace::selfcheck::render_all(data));
