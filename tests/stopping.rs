//! Stopping early never loses a picture: SIGINT and SIGTERM end a render
//! within a second, leave an existing output untouched and no temporary
//! file; `-time_limit` stops with exit code 3, writing the unfinished image
//! only with `-write_partial`.

mod common;

use common::*;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// A render that takes tens of seconds on two cores.
const SLOW: &[&str] = &["demo", "-output", "out.png", "-jittered_samples", "900", "-quiet"];

fn leftovers(dir: &std::path::Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp"))
        .collect()
}

#[test]
fn signals_stop_within_a_second_and_keep_the_old_output() {
    for signal in ["-INT", "-TERM"] {
        let dir = scratch_dir("signal");
        std::fs::write(dir.join("out.png"), b"the old picture").unwrap();
        let mut child = Command::new(env!("CARGO_BIN_EXE_gridtrace"))
            .args(SLOW)
            .current_dir(&dir)
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(800));
        let sent = Instant::now();
        let status = Command::new("kill")
            .args([signal, &child.id().to_string()])
            .status()
            .unwrap();
        assert!(status.success());
        let code = child.wait().unwrap().code();
        let took = sent.elapsed();
        assert_eq!(code, Some(130), "{signal}");
        assert!(
            took < Duration::from_secs(1),
            "{signal}: stopped {took:?} after the signal"
        );
        assert_eq!(
            std::fs::read(dir.join("out.png")).unwrap(),
            b"the old picture",
            "{signal}"
        );
        assert!(leftovers(&dir).is_empty(), "{signal}: {:?}", leftovers(&dir));
    }
}

#[test]
fn time_limit_stops_and_writes_only_when_asked() {
    let dir = scratch_dir("time-limit");
    let mut args = SLOW.to_vec();
    args.extend(["-time_limit", "0.5"]);
    let started = Instant::now();
    let out = gridtrace(&args, &dir);
    assert_eq!(out.status.code(), Some(3), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(started.elapsed() < Duration::from_secs(5), "{:?}", started.elapsed());
    assert!(String::from_utf8_lossy(&out.stderr).contains("the time limit ran out"));
    assert!(!dir.join("out.png").exists());
    args.push("-write_partial");
    let out = gridtrace(&args, &dir);
    assert_eq!(out.status.code(), Some(3));
    let size = gridtrace::image::read_rgb8(&dir.join("out.png")).unwrap();
    assert_eq!((size.0, size.1), (512, 384));
    assert!(leftovers(&dir).is_empty());
}

/// Where the image goes: `-` is PNG on standard output (the statistics
/// then go to stderr); a read-only folder and a folder given as the
/// output are refused before rendering, exit 2, with the path named.
#[test]
fn outputs_to_stdout_and_unwritable_places() {
    let dir = scratch_dir("outputs");
    let out = gridtrace(&["demo", "-size", "32", "24", "-output", "-"], &dir);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(out.stdout.starts_with(b"\x89PNG\r\n\x1a\n"), "not a PNG on stdout");
    assert!(String::from_utf8_lossy(&out.stderr).contains("RAY TRACING STATISTICS"));
    let decoded = image_size(&out.stdout);
    assert_eq!(decoded, (32, 24));

    std::fs::create_dir(dir.join("folder")).unwrap();
    let out = gridtrace(&["demo", "-output", "folder"], &dir);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("folder"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );

    let locked = dir.join("locked");
    std::fs::create_dir(&locked).unwrap();
    let mut perms = std::fs::metadata(&locked).unwrap().permissions();
    std::os::unix::fs::PermissionsExt::set_mode(&mut perms, 0o555);
    std::fs::set_permissions(&locked, perms).unwrap();
    // Root writes anywhere; the refusal is only checkable for other users.
    let writable = std::fs::File::create(locked.join("probe")).is_ok();
    let out = gridtrace(&["demo", "-size", "8", "8", "-output", "locked/o.png"], &dir);
    if writable {
        assert!(out.status.success());
    } else {
        assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
        assert!(String::from_utf8_lossy(&out.stderr).contains("cannot write in folder"));
    }
}

fn image_size(png: &[u8]) -> (u32, u32) {
    // The IHDR chunk follows the 8-byte signature and the chunk header.
    let be = |b: &[u8]| u32::from_be_bytes([b[0], b[1], b[2], b[3]]);
    (be(&png[16..20]), be(&png[20..24]))
}
