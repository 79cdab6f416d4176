//! Which compiled copy of a structure's hot loops runs.
//!
//! The BVH and the grids compile their walks more than once, for the
//! x86-64 baseline and for wider instruction sets, and pick the fastest
//! copy the CPU runs. Every copy returns the same hits and counts (the
//! tests hold them to it); only the speed differs. A [`Kernel`] names a
//! copy, so `bench --kernel` can set one against another on one CPU.

use std::fmt;
use std::str::FromStr;

/// A compiled copy of a structure's walks.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Kernel {
    /// Plain Rust, off x86-64.
    Scalar,
    /// SSE2, the x86-64 baseline: the BVH's 4-wide nodes, the grid's
    /// 4-triangle blocks.
    Sse,
    /// AVX2 with FMA and the bit-manipulation sets: the BVH's 8-wide nodes.
    Avx2,
    /// The AVX2 code compiled for AVX-512 F and VL (32 vector registers,
    /// compares into mask registers): the BVH's 8-wide nodes, the grid
    /// testing two blocks at once.
    Avx512,
}

impl Kernel {
    pub const ALL: [Kernel; 4] = [Kernel::Avx512, Kernel::Avx2, Kernel::Sse, Kernel::Scalar];

    pub fn name(self) -> &'static str {
        match self {
            Kernel::Scalar => "scalar",
            Kernel::Sse => "sse",
            Kernel::Avx2 => "avx2",
            Kernel::Avx512 => "avx512",
        }
    }

    /// Whether this CPU runs the copy.
    pub fn runs_here(self) -> bool {
        match self {
            Kernel::Scalar => cfg!(not(target_arch = "x86_64")),
            Kernel::Sse => cfg!(target_arch = "x86_64"),
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx2 => cpu_has_avx2_wide(),
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx512 => cpu_has_avx2_wide() && cpu_has_avx512(),
            #[cfg(not(target_arch = "x86_64"))]
            Kernel::Avx2 | Kernel::Avx512 => false,
        }
    }

    /// The copies of `offered` this CPU runs, fastest first.
    pub(crate) fn runnable(offered: &[Kernel]) -> Vec<Kernel> {
        Kernel::ALL
            .into_iter()
            .filter(|k| offered.contains(k) && k.runs_here())
            .collect()
    }
}

impl fmt::Display for Kernel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Kernel {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "scalar" => Ok(Kernel::Scalar),
            "sse" => Ok(Kernel::Sse),
            "avx2" => Ok(Kernel::Avx2),
            "avx512" => Ok(Kernel::Avx512),
            _ => Err(format!("unknown kernel `{s}`: use sse, avx2, avx512 or scalar")),
        }
    }
}

/// Whether the CPU runs the BVH's AVX2 copy of its 8-wide walks: AVX2 and
/// FMA, and the bit-manipulation sets the copy is also compiled with
/// (BMI1, BMI2, LZCNT, POPCNT; every Intel and AMD CPU with AVX2 has them).
#[cfg(target_arch = "x86_64")]
pub(crate) fn cpu_has_avx2_wide() -> bool {
    std::arch::is_x86_feature_detected!("avx2")
        && std::arch::is_x86_feature_detected!("fma")
        && std::arch::is_x86_feature_detected!("bmi1")
        && std::arch::is_x86_feature_detected!("bmi2")
        && std::arch::is_x86_feature_detected!("lzcnt")
        && std::arch::is_x86_feature_detected!("popcnt")
}

/// Whether the CPU runs the AVX-512 copies of the hot loops (F and VL: the
/// 256-bit operations in EVEX encoding, with 32 vector registers).
#[cfg(target_arch = "x86_64")]
pub(crate) fn cpu_has_avx512() -> bool {
    std::arch::is_x86_feature_detected!("avx2")
        && std::arch::is_x86_feature_detected!("avx512f")
        && std::arch::is_x86_feature_detected!("avx512vl")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_read_back() {
        for k in Kernel::ALL {
            assert_eq!(k.name().parse::<Kernel>(), Ok(k));
        }
        assert!("avx3".parse::<Kernel>().unwrap_err().contains("avx3"));
    }

    #[test]
    fn the_baseline_always_runs() {
        let base = if cfg!(target_arch = "x86_64") {
            Kernel::Sse
        } else {
            Kernel::Scalar
        };
        assert!(base.runs_here());
        assert_eq!(Kernel::runnable(&Kernel::ALL).last(), Some(&base));
    }
}
