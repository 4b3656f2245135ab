//! Loops over whole state and voltage vectors (the integration updates, the divergence scans),
//! compiled twice: for the baseline x86-64 processor (SSE2, two f64 per instruction) and for
//! AVX2 (four), the second picked at run time where the processor has it (the answer is cached
//! by the standard library).
//!
//! Both versions perform the same IEEE operations in the same order, so they give the same
//! results to the bit: Rust never contracts `a * b + c` into a fused multiply-add on its own, and
//! these loops have no reductions whose order the vector width could change (the scans are
//! boolean).

/// Defines `fn NAME(args) -> R { body }` so that `body` is compiled for the baseline processor
/// and, on x86-64, once more with AVX2 enabled, which is called when the processor has it.
/// `body` must not depend on the processor (no intrinsics, no `mul_add`).
macro_rules! multiversion {
    ($(#[$meta:meta])* $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? $body:block) => {
        $(#[$meta])*
        $vis fn $name($($arg: $ty),*) $(-> $ret)? {
            #[inline(always)]
            fn kernel($($arg: $ty),*) $(-> $ret)? $body
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx2")]
                unsafe fn avx2($($arg: $ty),*) $(-> $ret)? {
                    kernel($($arg),*)
                }
                if std::arch::is_x86_feature_detected!("avx2") {
                    // SAFETY: the processor has AVX2, the only requirement of `avx2`.
                    return unsafe { avx2($($arg),*) };
                }
            }
            kernel($($arg),*)
        }
    };
}
pub(crate) use multiversion;

/// Bytes of one complex number (`c64`: two f64, the real part first). The vector kernels of the
/// network solution keep positions in complex vectors as byte offsets (16 × index), which they
/// add to the vector's address as they are: no shift per index.
pub(crate) const C64_BYTES: u32 = 16;

/// Four complex numbers at byte offsets in a complex vector, as two AVX registers of their real
/// and imaginary parts, lane l from offset l: how the load corrections and the triangular solves
/// read and write the network vectors.
#[cfg(target_arch = "x86_64")]
pub(crate) mod complex_lanes {
    use std::arch::x86_64::*;

    /// (real parts, imaginary parts) of the complex numbers at `base + at[l]`.
    ///
    /// # Safety
    /// The processor must have AVX; every `base + at[l]` points to a complex number (two f64).
    #[target_feature(enable = "avx")]
    #[inline]
    pub(crate) unsafe fn load(base: *const u8, at: &[u32; 4]) -> (__m256d, __m256d) {
        // SAFETY: the caller's guarantee.
        unsafe {
            let value = |k: usize| _mm_loadu_pd(base.add(at[k] as usize) as *const f64);
            // [v0.re, v0.im, v2.re, v2.im] and [v1, v3]; their unpacklo is [v0.re, v1.re, v2.re, v3.re].
            let (a, b) = (_mm256_set_m128d(value(2), value(0)), _mm256_set_m128d(value(3), value(1)));
            (_mm256_unpacklo_pd(a, b), _mm256_unpackhi_pd(a, b))
        }
    }

    /// Stores lane l of (`re`, `im`) as the complex number at `base + at[l]` (an offset that comes
    /// twice must have the same value in both lanes).
    ///
    /// # Safety
    /// As [`load`], with `base` writable.
    #[target_feature(enable = "avx")]
    #[inline]
    pub(crate) unsafe fn store(base: *mut u8, at: &[u32; 4], re: __m256d, im: __m256d) {
        // SAFETY: the caller's guarantee.
        unsafe {
            let (a, b) = (_mm256_unpacklo_pd(re, im), _mm256_unpackhi_pd(re, im)); // [v0, v2], [v1, v3]
            let to = |k: usize| base.add(at[k] as usize) as *mut f64;
            _mm_storeu_pd(to(0), _mm256_castpd256_pd128(a));
            _mm_storeu_pd(to(2), _mm256_extractf128_pd::<1>(a));
            _mm_storeu_pd(to(1), _mm256_castpd256_pd128(b));
            _mm_storeu_pd(to(3), _mm256_extractf128_pd::<1>(b));
        }
    }
}

#[cfg(test)]
mod tests {
    multiversion! {
        /// A test kernel: the same loop as the integration updates.
        fn axpy(y: &mut [f64], x: &[f64], a: f64) {
            for (y, &x) in y.iter_mut().zip(x) {
                *y += a * x;
            }
        }
    }

    #[test]
    fn both_versions_give_the_plain_loop_bit_for_bit() {
        let x: Vec<f64> = (0..1003).map(|k| (k as f64 * 0.37).sin() * 1e3_f64.powi(k % 5 - 2)).collect();
        let mut y: Vec<f64> = (0..1003).map(|k| (k as f64 * 1.3).cos()).collect();
        let mut expected = y.clone();
        for (e, &x) in expected.iter_mut().zip(&x) {
            *e += 0.1 * x;
        }
        axpy(&mut y, &x, 0.1);
        assert!(y.iter().zip(&expected).all(|(a, b)| a.to_bits() == b.to_bits()));
    }
}
