//! The memory budget: what a render is about to allocate for its image,
//! the samples it keeps, its grid and its meshes is checked against a
//! limit before the allocation, so that a small file or a flag cannot make
//! the program take the machine's memory (and the system kill it, or
//! others). The default is half the machine's physical memory;
//! `-max_memory` sets another.

use crate::error::{Error, Result};
use std::sync::atomic::{AtomicU64, Ordering};

/// The limit set by `-max_memory`; 0 while unset.
static LIMIT: AtomicU64 = AtomicU64::new(0);

/// Sets the budget for the rest of the process.
pub fn set_limit(bytes: u64) {
    LIMIT.store(bytes.max(1), Ordering::Relaxed);
}

/// The budget in bytes: `-max_memory`'s, or half the physical memory.
pub fn limit() -> u64 {
    match LIMIT.load(Ordering::Relaxed) {
        0 => default_limit(),
        set => set,
    }
}

/// Half the physical memory (8 GiB where the system does not say).
pub fn default_limit() -> u64 {
    #[cfg(unix)]
    {
        // SAFETY: sysconf only reads system configuration.
        let (pages, page) = unsafe { (libc::sysconf(libc::_SC_PHYS_PAGES), libc::sysconf(libc::_SC_PAGESIZE)) };
        if pages > 0 && page > 0 {
            return pages as u64 * page as u64 / 2;
        }
    }
    8 << 30
}

/// Refuses, before it is made, an allocation of `bytes` that would pass
/// the budget; `what` names it ("a 65535x65535 image").
pub fn check(what: impl FnOnce() -> String, bytes: u64) -> Result<()> {
    check_against(what, bytes, limit())
}

fn check_against(what: impl FnOnce() -> String, bytes: u64, limit: u64) -> Result<()> {
    if bytes <= limit {
        return Ok(());
    }
    let (mut need, mut have) = (size_text(bytes), size_text(limit));
    if need == have {
        // Rounded alike: the bytes say which is larger.
        (need, have) = (format!("{bytes} bytes"), format!("{limit} bytes"));
    }
    Err(Error::Invalid(format!(
        "{} would need {need} of memory, more than the budget of {have} (-max_memory raises it)",
        what()
    )))
}

/// A size for people: `512 MB`, `3.2 GB`.
pub fn size_text(bytes: u64) -> String {
    const UNITS: [&str; 5] = ["bytes", "kB", "MB", "GB", "TB"];
    let mut v = bytes as f64;
    let mut unit = 0;
    while v >= 1000.0 && unit + 1 < UNITS.len() {
        v /= 1000.0;
        unit += 1;
    }
    match unit {
        0 => format!("{bytes} bytes"),
        _ if v < 10.0 => format!("{v:.1} {}", UNITS[unit]),
        _ => format!("{v:.0} {}", UNITS[unit]),
    }
}

/// A size as `-max_memory` takes it: bytes, or a number with `K`, `M`, `G`
/// or `T` (powers of 1024), e.g. `512M`, `1.5G`.
pub fn parse_size(text: &str) -> Option<u64> {
    let t = text.trim();
    let (number, scale) = match t.char_indices().last()? {
        (i, 'k' | 'K') => (&t[..i], 1u64 << 10),
        (i, 'm' | 'M') => (&t[..i], 1 << 20),
        (i, 'g' | 'G') => (&t[..i], 1 << 30),
        (i, 't' | 'T') => (&t[..i], 1 << 40),
        _ => (t, 1),
    };
    let v: f64 = number.parse().ok()?;
    (v.is_finite() && v > 0.0 && v * (scale as f64) < 1.8e19).then_some((v * scale as f64) as u64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_read_and_print() {
        assert_eq!(parse_size("512M"), Some(512 << 20));
        assert_eq!(parse_size("1.5G"), Some(3 << 29));
        assert_eq!(parse_size("1000"), Some(1000));
        assert_eq!(parse_size("0"), None);
        assert_eq!(parse_size("lots"), None);
        assert_eq!(parse_size("-1G"), None);
        assert_eq!(size_text(999), "999 bytes");
        assert_eq!(size_text(137_438_953_472), "137 GB");
        assert_eq!(size_text(3_200_000), "3.2 MB");
        assert!(default_limit() >= 1 << 20);
        let e = check_against(|| "x".into(), 1_000_400, 1_000_000)
            .unwrap_err()
            .to_string();
        assert!(e.contains("1000400 bytes") && e.contains("1000000 bytes"), "{e}");
        assert!(check_against(|| "x".into(), 1_000_000, 1_000_000).is_ok());
    }
}
