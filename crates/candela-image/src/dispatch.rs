//! Run-time choice between a portable and an AVX2 build of the same loop.

/// Defines a function twice, portable and compiled for AVX2 (8 f32 lanes instead of
/// SSE2's 4), behind an entry that picks one by run-time CPU detection. The arithmetic is
/// identical (no FMA contraction), so results do not depend on the CPU. Used for the
/// pixel loops of the codecs and of tone mapping.
#[macro_export]
macro_rules! cpu_dispatch {
    ($(#[$doc:meta])* $vis:vis fn $name:ident $(<const $c:ident: usize>)? ($($arg:ident: $ty:ty),*) $(-> $ret:ty)? $body:block) => {
        $(#[$doc])*
        $vis fn $name $(<const $c: usize>)? ($($arg: $ty),*) $(-> $ret)? {
            #[inline(always)]
            fn kernel $(<const $c: usize>)? ($($arg: $ty),*) $(-> $ret)? $body
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx2")]
            unsafe fn kernel_avx2 $(<const $c: usize>)? ($($arg: $ty),*) $(-> $ret)? {
                kernel $(::<$c>)? ($($arg),*)
            }
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU supports the feature the function is compiled for.
                return unsafe { kernel_avx2 $(::<$c>)? ($($arg),*) };
            }
            kernel $(::<$c>)? ($($arg),*)
        }
    };
}
