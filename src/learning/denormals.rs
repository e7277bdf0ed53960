//! Flush-to-zero for the learner thread. Adam's second moments of rarely-active weights decay
//! towards the subnormal range, where every sqrt and division takes a microcode assist (a
//! profile of a PFR run showed Adam at a quarter of the update). Values that small are zero for
//! learning purposes. MXCSR is per thread, so the thread that updates calls this.
pub fn flush_denormals_on_this_thread() {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: sets the FTZ (bit 15) and DAZ (bit 6) flags of this thread's SSE control register;
    // it changes only how subnormal floats are rounded.
    #[allow(deprecated)]
    unsafe {
        use std::arch::x86_64::{_mm_getcsr, _mm_setcsr};
        _mm_setcsr(_mm_getcsr() | 0x8040);
    }
}
