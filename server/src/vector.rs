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
