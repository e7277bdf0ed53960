//! Element-wise loops at the CPU's full vector width. The build targets baseline x86-64, so a
//! plain loop compiles to 4-lane SSE; Adam's step, Polyak's average and the layers' bias, ReLU
//! and sum passes touch every parameter or activation of every update, and on an AVX2 CPU a
//! second copy compiled for it runs them on 8 lanes (Adam's square root and division
//! included). `run` picks that copy at run time. In an update these passes wait mostly on
//! memory, so the gain there is smaller than the lanes suggest.
//!
//! The results are the same bits either way: Rust never fuses a multiply and an add unless
//! asked (`mul_add`), and +, −, ×, ÷, √ and max round the same at any width.

/// Whether this CPU has AVX2 and FMA (std caches the answer after the first check).
pub fn avx2_fma() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Runs `f`, compiled for AVX2 + FMA where the CPU has them. `f` should be a small closure
/// around `#[inline(always)]` loops, so that its body is compiled inside the AVX2 copy; the
/// loops it calls through anything not inlined keep the baseline width.
#[inline(always)]
pub fn run<R>(f: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    if avx2_fma() {
        // SAFETY: the CPU has the features the copy is compiled for (checked just above).
        return unsafe { on_avx2(f) };
    }
    f()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn on_avx2<R>(f: impl FnOnce() -> R) -> R {
    f()
}

/// `dst[i] += src[i]`.
#[inline(always)]
pub fn add_assign(dst: &mut [f32], src: &[f32]) {
    for (d, v) in dst.iter_mut().zip(src) {
        *d += v;
    }
}

/// row ← row + b, then max(·, 0) with `relu`.
#[inline(always)]
pub fn add_bias(row: &mut [f32], b: &[f32], relu: bool) {
    for (v, bias) in row.iter_mut().zip(b) {
        *v = if relu { (*v + bias).max(0.0) } else { *v + bias };
    }
}

/// ReLU's backward, appended to `dst`: the gradient g where the layer's output y was positive,
/// else 0. A select, not a branch: this loop runs over every activation of every update.
#[inline(always)]
pub fn relu_masked_into(dst: &mut Vec<f32>, g: &[f32], y: &[f32]) {
    dst.extend(g.iter().zip(y).map(|(gv, yv)| if *yv > 0.0 { *gv } else { 0.0 }));
}
