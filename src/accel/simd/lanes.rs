//! One SIMD width's operations behind one trait, so an arithmetic kernel
//! (the triangle test, the box test) is written once and compiled for SSE
//! (four lanes, `__m128`) and AVX (eight, `__m256`).
//!
//! Every method is one intrinsic (or, where SSE2 lacks the instruction,
//! the one that gives the kernels the same result, as documented on the
//! method). The methods are `unsafe`: the caller must run on a CPU with the
//! width's instructions, SSE2 for four lanes (the x86-64 baseline) and AVX2
//! for eight.

use std::arch::x86_64::*;

/// One SIMD width's operations.
///
/// # Safety
/// Each method's caller must have the width's CPU features (see the
/// module), and a load's address must be aligned to the width's bytes.
#[allow(clippy::missing_safety_doc)]
pub trait Lanes: Copy {
    /// Lanes in one value.
    const WIDTH: usize;
    unsafe fn splat(v: f32) -> Self;
    /// An aligned load of `WIDTH` floats.
    unsafe fn load(p: *const f32) -> Self;
    unsafe fn add(self, b: Self) -> Self;
    unsafe fn sub(self, b: Self) -> Self;
    unsafe fn mul(self, b: Self) -> Self;
    unsafe fn div(self, b: Self) -> Self;
    unsafe fn and(self, b: Self) -> Self;
    /// `!self & b`, bit by bit.
    unsafe fn and_not(self, b: Self) -> Self;
    unsafe fn xor(self, b: Self) -> Self;
    /// `if self < b { self } else { b }` per lane (`minps`: the second
    /// operand when either is NaN).
    unsafe fn min(self, b: Self) -> Self;
    /// `if self > b { self } else { b }` per lane (`maxps`).
    unsafe fn max(self, b: Self) -> Self;
    /// The larger of the two as signed integers of the floats' bits
    /// (`vpmaxsd`). SSE2 has no such instruction and takes the float `max`
    /// instead, which the octant box test shows to give the same verdict
    /// (see `boxes::kernels::combine`).
    unsafe fn max_bits(self, b: Self) -> Self;
    /// The smaller as signed integers of the bits (`vpminsd`; SSE2: the
    /// float `min`, as for [`Lanes::max_bits`]).
    unsafe fn min_bits(self, b: Self) -> Self;
    /// `self > b` as signed integers of the floats' bits.
    unsafe fn gt_bits(self, b: Self) -> Self;
    /// `a != b`, true when either is NaN.
    unsafe fn ne(self, b: Self) -> Self;
    /// `a <= b`, false when either is NaN.
    unsafe fn le(self, b: Self) -> Self;
    /// `a < b`, false when either is NaN.
    unsafe fn lt(self, b: Self) -> Self;
    /// One bit per lane: the lane's sign bit.
    unsafe fn mask(self) -> u32;
    unsafe fn store(self, out: &mut [f32]);
}

macro_rules! lanes_impl {
    ($t:ty, $w:expr, $set1:ident, $load:ident, $add:ident, $sub:ident, $mul:ident, $div:ident, $and:ident,
     $andnot:ident, $xor:ident, $min:ident, $max:ident, $max_bits:ident, $min_bits:ident, $gt_bits:ident,
     $cmp:ident, $movemask:ident, $storeu:ident) => {
        impl Lanes for $t {
            const WIDTH: usize = $w;
            #[inline(always)]
            unsafe fn splat(v: f32) -> Self {
                unsafe { $set1(v) }
            }
            #[inline(always)]
            unsafe fn load(p: *const f32) -> Self {
                unsafe { $load(p) }
            }
            #[inline(always)]
            unsafe fn add(self, b: Self) -> Self {
                unsafe { $add(self, b) }
            }
            #[inline(always)]
            unsafe fn sub(self, b: Self) -> Self {
                unsafe { $sub(self, b) }
            }
            #[inline(always)]
            unsafe fn mul(self, b: Self) -> Self {
                unsafe { $mul(self, b) }
            }
            #[inline(always)]
            unsafe fn div(self, b: Self) -> Self {
                unsafe { $div(self, b) }
            }
            #[inline(always)]
            unsafe fn and(self, b: Self) -> Self {
                unsafe { $and(self, b) }
            }
            #[inline(always)]
            unsafe fn and_not(self, b: Self) -> Self {
                unsafe { $andnot(self, b) }
            }
            #[inline(always)]
            unsafe fn xor(self, b: Self) -> Self {
                unsafe { $xor(self, b) }
            }
            #[inline(always)]
            unsafe fn min(self, b: Self) -> Self {
                unsafe { $min(self, b) }
            }
            #[inline(always)]
            unsafe fn max(self, b: Self) -> Self {
                unsafe { $max(self, b) }
            }
            #[inline(always)]
            unsafe fn max_bits(self, b: Self) -> Self {
                unsafe { $max_bits(self, b) }
            }
            #[inline(always)]
            unsafe fn min_bits(self, b: Self) -> Self {
                unsafe { $min_bits(self, b) }
            }
            #[inline(always)]
            unsafe fn gt_bits(self, b: Self) -> Self {
                unsafe { $gt_bits(self, b) }
            }
            #[inline(always)]
            unsafe fn ne(self, b: Self) -> Self {
                unsafe { $cmp::<_CMP_NEQ_UQ>(self, b) }
            }
            #[inline(always)]
            unsafe fn le(self, b: Self) -> Self {
                unsafe { $cmp::<_CMP_LE_OQ>(self, b) }
            }
            #[inline(always)]
            unsafe fn lt(self, b: Self) -> Self {
                unsafe { $cmp::<_CMP_LT_OQ>(self, b) }
            }
            #[inline(always)]
            unsafe fn mask(self) -> u32 {
                unsafe { $movemask(self) as u32 }
            }
            #[inline(always)]
            unsafe fn store(self, out: &mut [f32]) {
                assert!(out.len() >= $w);
                unsafe { $storeu(out.as_mut_ptr(), self) }
            }
        }
    };
}

/// SSE's compares by predicate, as AVX's `_mm256_cmp_ps` takes them
/// (with AVX, `_mm_cmp_ps`; without, the SSE instruction of the same
/// predicate).
#[inline(always)]
unsafe fn sse_cmp<const P: i32>(a: __m128, b: __m128) -> __m128 {
    unsafe {
        match P {
            _CMP_NEQ_UQ => _mm_cmpneq_ps(a, b),
            _CMP_LE_OQ => _mm_cmple_ps(a, b),
            _CMP_LT_OQ => _mm_cmplt_ps(a, b),
            _ => unreachable!("predicate not used by the kernels"),
        }
    }
}

#[inline(always)]
unsafe fn sse_gt_bits(a: __m128, b: __m128) -> __m128 {
    unsafe { _mm_castsi128_ps(_mm_cmpgt_epi32(_mm_castps_si128(a), _mm_castps_si128(b))) }
}

#[inline(always)]
unsafe fn avx_max_bits(a: __m256, b: __m256) -> __m256 {
    unsafe { _mm256_castsi256_ps(_mm256_max_epi32(_mm256_castps_si256(a), _mm256_castps_si256(b))) }
}

#[inline(always)]
unsafe fn avx_min_bits(a: __m256, b: __m256) -> __m256 {
    unsafe { _mm256_castsi256_ps(_mm256_min_epi32(_mm256_castps_si256(a), _mm256_castps_si256(b))) }
}

#[inline(always)]
unsafe fn avx_gt_bits(a: __m256, b: __m256) -> __m256 {
    unsafe { _mm256_castsi256_ps(_mm256_cmpgt_epi32(_mm256_castps_si256(a), _mm256_castps_si256(b))) }
}

lanes_impl!(
    __m128,
    4,
    _mm_set1_ps,
    _mm_load_ps,
    _mm_add_ps,
    _mm_sub_ps,
    _mm_mul_ps,
    _mm_div_ps,
    _mm_and_ps,
    _mm_andnot_ps,
    _mm_xor_ps,
    _mm_min_ps,
    _mm_max_ps,
    _mm_max_ps,
    _mm_min_ps,
    sse_gt_bits,
    sse_cmp,
    _mm_movemask_ps,
    _mm_storeu_ps
);
lanes_impl!(
    __m256,
    8,
    _mm256_set1_ps,
    _mm256_load_ps,
    _mm256_add_ps,
    _mm256_sub_ps,
    _mm256_mul_ps,
    _mm256_div_ps,
    _mm256_and_ps,
    _mm256_andnot_ps,
    _mm256_xor_ps,
    _mm256_min_ps,
    _mm256_max_ps,
    avx_max_bits,
    avx_min_bits,
    avx_gt_bits,
    _mm256_cmp_ps,
    _mm256_movemask_ps,
    _mm256_storeu_ps
);
