//! Intel MKL, loaded at run time with dlopen from the folder `scripts/setup_mkl.sh` fills (nothing
//! links against it), its sequential threading layer chosen once; cblas_sgemm and, where MKL has
//! it, the bf16 product cblas_gemm_bf16bf16f32. `SAFETHROW_BLAS=gemm` leaves it unloaded.
use super::{Operand, piece_bounds, split_rows, transposed};
use std::ffi::{CString, c_char, c_int, c_void};
use std::sync::OnceLock;

unsafe extern "C" {
    fn dlopen(filename: *const c_char, flag: c_int) -> *mut c_void;
    fn dlsym(handle: *mut c_void, symbol: *const c_char) -> *mut c_void;
}
const RTLD_LAZY: c_int = 1;
const RTLD_GLOBAL: c_int = 0x100;

const CBLAS_ROW_MAJOR: c_int = 101;
const CBLAS_NO_TRANS: c_int = 111;
const CBLAS_TRANS: c_int = 112;
const MKL_THREADING_SEQUENTIAL: c_int = 1;

type Sgemm = unsafe extern "C" fn(c_int, c_int, c_int, c_int, c_int, c_int, f32, *const f32, c_int, *const f32, c_int, f32, *mut f32, c_int);
type SetLayer = unsafe extern "C" fn(c_int) -> c_int;
/// cblas_gemm_bf16bf16f32: bf16 operands (MKL_BF16 = u16), f32 accumulation and result.
type GemmBf16 = unsafe extern "C" fn(c_int, c_int, c_int, c_int, c_int, c_int, f32, *const u16, c_int, *const u16, c_int, f32, *mut f32, c_int);

pub(super) struct Mkl {
    sgemm: Sgemm,
    gemm_bf16: Option<GemmBf16>,
}

// SAFETY: a function pointer into a loaded library that is never unloaded.
unsafe impl Send for Mkl {}
unsafe impl Sync for Mkl {}

static MKL: OnceLock<Option<Mkl>> = OnceLock::new();

/// MKL, loaded on first use; None where it is absent or refused.
pub(super) fn loaded() -> Option<&'static Mkl> {
    MKL.get_or_init(load_mkl).as_ref()
}

/// The folder setup_mkl.sh fills: SAFETHROW_MKL_DIR, else this checkout's .mkl/lib.
fn mkl_dir() -> std::path::PathBuf {
    std::env::var_os("SAFETHROW_MKL_DIR").map(Into::into).unwrap_or_else(|| std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(".mkl/lib"))
}

fn load_mkl() -> Option<Mkl> {
    if std::env::var("SAFETHROW_BLAS").is_ok_and(|v| v == "gemm") {
        return None;
    }
    let dir = mkl_dir();
    let rt = dir.join("libmkl_rt.so.3");
    if !rt.exists() {
        return None;
    }
    // The dispatcher finds its siblings (core, threading layer, CPU kernels) in its own folder.
    let path = CString::new(rt.to_string_lossy().as_bytes()).ok()?;
    // SAFETY: dlopen with a valid C string; a null result is handled. The symbols have these C
    // signatures (mkl_cblas.h, mkl_service.h).
    unsafe {
        let handle = dlopen(path.as_ptr(), RTLD_LAZY | RTLD_GLOBAL);
        if handle.is_null() {
            return None;
        }
        let layer = dlsym(handle, c"MKL_Set_Threading_Layer".as_ptr());
        let sgemm = dlsym(handle, c"cblas_sgemm".as_ptr());
        if layer.is_null() || sgemm.is_null() {
            return None;
        }
        std::mem::transmute::<*mut c_void, SetLayer>(layer)(MKL_THREADING_SEQUENTIAL);
        let bf16 = dlsym(handle, c"cblas_gemm_bf16bf16f32".as_ptr());
        let gemm_bf16 = (!bf16.is_null()).then(|| std::mem::transmute::<*mut c_void, GemmBf16>(bf16));
        Some(Mkl { sgemm: std::mem::transmute::<*mut c_void, Sgemm>(sgemm), gemm_bf16 })
    }
}

impl Mkl {
    /// `mkl_product`, in pieces of columns (or rows, whichever side is longer) when k is at most 512
    /// and the output holds over 8 pieces' worth; equal pieces, so none is a thin remainder.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn product_in_pieces(&self, dst: &mut [f32], ldd: usize, m: usize, n: usize, k: usize, lhs: Operand, rhs: Operand, accumulate: bool) {
        let bounds = piece_bounds(m.max(n), m.min(n), k);
        if bounds.len() <= 2 {
            return self.product(dst, ldd, m, n, k, lhs, rhs, accumulate);
        }
        for piece in bounds.windows(2) {
            let (a, b) = (piece[0], piece[1]);
            if n >= m {
                self.product(&mut dst[a..], ldd, m, b - a, k, lhs, Operand { data: &rhs.data[a * rhs.cs..], ..rhs }, accumulate);
            } else {
                self.product(&mut dst[a * ldd..], ldd, b - a, n, k, Operand { data: &lhs.data[a * lhs.rs..], ..lhs }, rhs, accumulate);
            }
        }
    }

    /// dst (row stride `ldd`) = lhs · rhs (or += when `accumulate`) by cblas_sgemm, on this thread.
    #[allow(clippy::too_many_arguments)]
    fn product(&self, dst: &mut [f32], ldd: usize, m: usize, n: usize, k: usize, lhs: Operand, rhs: Operand, accumulate: bool) {
        // Row-major unless the row stride is 1 and the column stride spans a row (a vector has
        // both strides 1, and then its layout is whichever its length admits).
        let (ta, lda) = if !transposed(&lhs, k) { (CBLAS_NO_TRANS, lhs.rs) } else { (CBLAS_TRANS, lhs.cs.max(m)) };
        let (tb, ldb) = if !transposed(&rhs, n) { (CBLAS_NO_TRANS, rhs.rs) } else { (CBLAS_TRANS, rhs.cs.max(k)) };
        let beta = if accumulate { 1.0 } else { 0.0 };
        // SAFETY: row-major operands of the stated shapes and leading dimensions lie inside the
        // slices (the callers check the shapes), and dst does not alias them.
        unsafe {
            (self.sgemm)(CBLAS_ROW_MAJOR, ta, tb, m as c_int, n as c_int, k as c_int, 1.0, lhs.data.as_ptr(), lda.max(1) as c_int, rhs.data.as_ptr(), ldb.max(1) as c_int, beta, dst.as_mut_ptr(), ldd.max(1) as c_int);
        }
    }
}

/// Which implementation the dense layers use: "mkl" or "gemm".
pub fn backend() -> &'static str {
    if loaded().is_some() { "mkl" } else { "gemm" }
}

/// Whether MKL's bf16 product (bf16 operands, f32 accumulation) is loaded.
pub fn has_bf16() -> bool {
    loaded().is_some_and(|m| m.gemm_bf16.is_some())
}

/// MKL's bf16 product (bf16 operands, f32 accumulation), once found: the convolutions fetch it
/// before their threads start, so no product inside them can fail.
#[derive(Clone, Copy)]
pub struct Bf16Kernel(GemmBf16);

/// MKL's bf16 product (cblas_gemm_bf16bf16f32); an error when MKL or its bf16 product is absent.
pub fn bf16_kernel() -> anyhow::Result<Bf16Kernel> {
    match loaded().and_then(|m| m.gemm_bf16) {
        Some(gemm) => Ok(Bf16Kernel(gemm)),
        None => anyhow::bail!("bf16 products need MKL's cblas_gemm_bf16bf16f32 (scripts/setup_mkl.sh), and it is not loaded"),
    }
}

impl Bf16Kernel {
    /// `product` from bf16 operands.
    #[allow(clippy::too_many_arguments)]
    pub fn product(self, dst: &mut [f32], ldd: usize, m: usize, n: usize, k: usize, lhs: Operand<u16>, rhs: Operand<u16>, accumulate: bool, threads: usize) {
        assert!(m == 0 || dst.len() >= (m - 1) * ldd + n, "matmul: destination too small");
        split_rows(dst, ldd, m, n, k, lhs, threads, |d, mr, l| {
            let (ta, lda) = if !transposed(&l, k) { (CBLAS_NO_TRANS, l.rs) } else { (CBLAS_TRANS, l.cs.max(mr)) };
            let (tb, ldb) = if !transposed(&rhs, n) { (CBLAS_NO_TRANS, rhs.rs) } else { (CBLAS_TRANS, rhs.cs.max(k)) };
            let beta = if accumulate { 1.0 } else { 0.0 };
            // SAFETY: as in mkl_product, with u16 (MKL_BF16) operands.
            unsafe { (self.0)(CBLAS_ROW_MAJOR, ta, tb, mr as c_int, n as c_int, k as c_int, 1.0, l.data.as_ptr(), lda.max(1) as c_int, rhs.data.as_ptr(), ldb.max(1) as c_int, beta, d.as_mut_ptr(), ldd.max(1) as c_int) };
        });
    }
}

/// `product` with bf16 operands and f32 accumulation; an error when MKL's bf16 product is absent.
#[allow(clippy::too_many_arguments)]
pub fn product_bf16(dst: &mut [f32], ldd: usize, m: usize, n: usize, k: usize, lhs: Operand<u16>, rhs: Operand<u16>, accumulate: bool, threads: usize) -> anyhow::Result<()> {
    bf16_kernel()?.product(dst, ldd, m, n, k, lhs, rhs, accumulate, threads);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use super::super::{product, to_bf16};

    /// bf16 rounds to nearest even; MKL's bf16 product (where loaded) equals the f32 product of
    /// the rounded operands up to f32 accumulation order.
    #[test]
    fn bf16_rounding_and_products() {
        // 1 + 2^-8 is halfway between bf16 neighbours 1 and 1 + 2^-7: ties go to the even one (1).
        let x = [1.0f32, 1.0 + 1.0 / 256.0, 1.0 + 3.0 / 256.0, -2.5, f32::INFINITY];
        let r: Vec<f32> = to_bf16(&x).iter().map(|&h| f32::from_bits((h as u32) << 16)).collect();
        assert_eq!(r, [1.0, 1.0, 1.0 + 4.0 / 256.0, -2.5, f32::INFINITY]);
        assert!(f32::from_bits((to_bf16(&[f32::NAN])[0] as u32) << 16).is_nan());
        if !has_bf16() {
            eprintln!("MKL's bf16 product is not loaded: product check skipped");
            return;
        }
        let (m, n, k) = (40, 30, 50);
        let a: Vec<f32> = (0..m * k).map(|i| ((i * 7) % 13) as f32 / 13.0 - 0.5).collect();
        let b: Vec<f32> = (0..k * n).map(|i| ((i * 5) % 11) as f32 / 11.0 - 0.5).collect();
        let round = |v: &[f32]| -> Vec<f32> { to_bf16(v).iter().map(|&h| f32::from_bits((h as u32) << 16)).collect() };
        let (ar, br) = (round(&a), round(&b));
        let mut want = vec![0.0f32; m * n];
        product(&mut want, n, m, n, k, Operand { data: &ar, rs: k, cs: 1 }, Operand { data: &br, rs: n, cs: 1 }, false, 1);
        let (a16, b16) = (to_bf16(&a), to_bf16(&b));
        let mut got = vec![0.0f32; m * n];
        product_bf16(&mut got, n, m, n, k, Operand { data: &a16, rs: k, cs: 1 }, Operand { data: &b16, rs: n, cs: 1 }, false, 1).unwrap();
        let worst = got.iter().zip(&want).map(|(g, w)| (g - w).abs()).fold(0.0f32, f32::max);
        assert!(worst < 1e-4, "bf16 product differs from the rounded f32 product by {worst}");
    }
}
