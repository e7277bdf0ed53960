//! Mixed precision for the learner's largest products: bf16 operands, f32 accumulation, f32
//! master weights, Adam moments and losses (as autocast does it elsewhere). Only layers whose
//! product at the batch's size is large use it: on small ones the conversions cost more than the
//! bf16 kernels save, and EPR's networks have none that large.
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Precision {
    #[default]
    F32,
    Bf16,
    /// bf16's rounding on a CPU without bf16 instructions (MKL converts the operands itself):
    /// slower than f32, for checking what bf16 does to learning where no such CPU is at hand.
    #[serde(rename = "bf16_emulated")]
    #[value(name = "bf16_emulated")]
    Bf16Emulated,
}

impl Precision {
    pub fn is_f32(&self) -> bool {
        *self == Precision::F32
    }

    pub fn name(self) -> &'static str {
        match self {
            Precision::F32 => "f32",
            Precision::Bf16 => "bf16",
            Precision::Bf16Emulated => "bf16_emulated",
        }
    }

    /// Whether a layer whose forward product takes `flops` runs from bf16 operands.
    pub fn bf16_for(self, flops: usize) -> bool {
        self != Precision::F32 && flops >= BF16_MIN_FLOPS
    }
}

/// Forward products below this many FLOPs stay f32. At batch 256 the PFR encoder's second
/// convolution (285 M at grid 15) and its dense layer (507 M) are above it; its first
/// convolution (12 M) and every 256-wide MLP layer (34 M) are below.
pub const BF16_MIN_FLOPS: usize = 64_000_000;

/// The bf16 instructions this CPU has: AMX tiles (AMX-BF16) or AVX-512 dot products
/// (AVX512-BF16); empty when it has neither.
pub fn cpu_bf16_instructions() -> Vec<&'static str> {
    let mut found = Vec::new();
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::__cpuid_count;
        // Leaf 7 exists when the highest basic leaf is at least 7.
        if __cpuid_count(0, 0).eax >= 7 {
            let l7 = __cpuid_count(7, 0);
            if l7.edx & (1 << 22) != 0 {
                found.push("AMX-BF16");
            }
            if l7.eax >= 1 && __cpuid_count(7, 1).eax & (1 << 5) != 0 {
                found.push("AVX512-BF16");
            }
        }
    }
    found
}

/// Ok where bf16 training can pay: MKL's bf16 product is loaded and the CPU has bf16
/// instructions (without them MKL converts to f32 itself, slower than f32 from the start).
pub fn bf16_supported() -> anyhow::Result<()> {
    check(Precision::Bf16)
}

/// Whether `precision` can run here: f32 always; either bf16 needs MKL's bf16 product, and
/// "bf16" a CPU with bf16 instructions too.
pub fn check(precision: Precision) -> anyhow::Result<()> {
    if precision == Precision::F32 {
        return Ok(());
    }
    let name = precision.name();
    if !super::blas::has_bf16() {
        anyhow::bail!("learner.precision \"{name}\" needs MKL's bf16 product (cblas_gemm_bf16bf16f32), which is not loaded: run scripts/setup_mkl.sh, or use \"f32\"");
    }
    if precision == Precision::Bf16 && cpu_bf16_instructions().is_empty() {
        anyhow::bail!("learner.precision \"bf16\" is refused on this CPU: it has neither AMX-BF16 nor AVX512-BF16 instructions, so MKL would emulate bf16 more slowly than f32; use \"f32\" (or \"bf16_emulated\" to study bf16's rounding, slowly)");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_large_products_use_bf16() {
        assert!(!Precision::F32.bf16_for(usize::MAX));
        for p in [Precision::Bf16, Precision::Bf16Emulated] {
            assert!(p.bf16_for(BF16_MIN_FLOPS) && !p.bf16_for(BF16_MIN_FLOPS - 1));
        }
    }

    /// Emulated bf16 needs only MKL's bf16 product.
    #[test]
    fn emulated_bf16_needs_only_mkl() {
        assert_eq!(check(Precision::Bf16Emulated).is_ok(), super::super::blas::has_bf16());
        assert!(check(Precision::F32).is_ok());
    }

    /// The refusal follows from what this machine has, and names the reason.
    #[test]
    fn bf16_is_refused_exactly_where_it_cannot_pay() {
        let can = super::super::blas::has_bf16() && !cpu_bf16_instructions().is_empty();
        match bf16_supported() {
            Ok(()) => assert!(can),
            Err(e) => {
                assert!(!can);
                let msg = e.to_string();
                assert!(msg.contains("learner.precision") && !msg.contains('\n'), "{msg}");
            }
        }
    }
}
