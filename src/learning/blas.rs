//! Matrix products for the fused dense layer: Intel MKL's cblas_sgemm when `scripts/setup_mkl.sh`
//! has put MKL into `.mkl/lib` (loaded at run time with dlopen, so nothing links against it),
//! otherwise the `gemm` kernels candle itself uses. `SAFETHROW_BLAS=gemm` forces the latter.
//! MKL runs its sequential layer and a large product is split here into one block of rows per
//! learner thread (rayon's pool, sized by `train.learner_threads`); gemm splits its own.
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Mutex, OnceLock};
use std::ffi::{CString, c_char, c_int, c_void};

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

struct Mkl {
    sgemm: Sgemm,
    gemm_bf16: Option<GemmBf16>,
}

// SAFETY: a function pointer into a loaded library that is never unloaded.
unsafe impl Send for Mkl {}
unsafe impl Sync for Mkl {}

static MKL: OnceLock<Option<Mkl>> = OnceLock::new();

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

/// Which implementation the dense layers use: "mkl" or "gemm".
pub fn backend() -> &'static str {
    if MKL.get_or_init(load_mkl).is_some() { "mkl" } else { "gemm" }
}

/// One operand: its data and its (row, column) strides; one of the two must be 1.
#[derive(Clone, Copy)]
pub struct Operand<'a, T = f32> {
    pub data: &'a [T],
    pub rs: usize,
    pub cs: usize,
}

/// The shape and operand layout of one product, as `bench floor` replays it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
pub struct ProductShape {
    pub m: usize,
    pub n: usize,
    pub k: usize,
    /// Whether each operand is stored transposed (column-major).
    pub lhs_transposed: bool,
    pub rhs_transposed: bool,
    /// 1: made whole, split over the learner's threads by `product`. More: made in this many
    /// equal pieces along m (or, with lhs transposed, along k, accumulating), shared statically
    /// over the threads, one thread each (the convolutions' cache-sized blocks).
    pub pieces: usize,
    /// Made by `conv_direct`'s kernel instead (then `pieces` is what the im2col path would use).
    pub direct: Option<DirectConv>,
}

/// A convolution product made by the direct kernel: on [h, w, c] images, in one static share
/// of the images per thread.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
pub struct DirectConv {
    pub h: usize,
    pub w: usize,
    pub c: usize,
    pub threads: usize,
}

impl ProductShape {
    pub fn flops(&self) -> f64 {
        2.0 * (self.m * self.n * self.k) as f64
    }
}

/// Products noted while `record_products` runs, from any thread (an update runs on the learner's
/// pool, not on its caller).
static RECORDED: Mutex<Option<Vec<ProductShape>>> = Mutex::new(None);
/// Whether a recording runs: read on every product, so an ordinary update never takes the lock.
static RECORDING: AtomicBool = AtomicBool::new(false);

fn recorded() -> std::sync::MutexGuard<'static, Option<Vec<ProductShape>>> {
    RECORDED.lock().unwrap_or_else(|e| e.into_inner())
}

/// Runs `f` and returns, with its result, every product made meanwhile, in order. One recording
/// at a time per process (`bench floor`).
pub fn record_products<R>(f: impl FnOnce() -> R) -> (R, Vec<ProductShape>) {
    *recorded() = Some(Vec::new());
    RECORDING.store(true, Ordering::SeqCst);
    let out = f();
    RECORDING.store(false, Ordering::SeqCst);
    (out, recorded().take().unwrap_or_default())
}

fn transposed<T>(op: &Operand<T>, inner: usize) -> bool {
    !(op.cs == 1 && op.rs >= inner)
}

/// The learner's thread count (rayon's global pool, which `train.learner_threads` sizes).
pub fn threads() -> usize {
    candle_core::utils::get_num_threads()
}

/// Gives the learner's arithmetic `n` threads: rayon's global pool (our products and
/// convolutions), its threads flushing subnormals like the learner's own. candle's element-wise
/// pool stays at the calling thread alone: its spinning workers took the cores the products
/// needed (SAC-PFR15 on 2 threads: 73 ms per update with it, 60 without).
///
/// # Safety
/// Call before any other thread of this process exists (it sets environment variables).
pub unsafe fn set_learner_threads(n: usize) {
    // SAFETY: the caller guarantees no other thread reads the environment meanwhile.
    unsafe {
        std::env::set_var("RAYON_NUM_THREADS", n.max(1).to_string());
        std::env::set_var("CANDLE_NUM_THREADS", "1");
    }
    // Fails only if the pool already exists (a second call in one process): then it stays.
    let _ = rayon::ThreadPoolBuilder::new().num_threads(n.max(1)).start_handler(|_| super::denormals::flush_denormals_on_this_thread()).build_global();
}

/// Runs `f` on one of the learner pool's threads when it has several, so the thread running the
/// serial part of an update is one of those that share its products (no third thread spinning
/// beside the simulation workers); inline when it has one.
pub fn on_learner_pool<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    if threads() > 1 { rayon::scope(|_| f()) } else { f() }
}

/// Below this many FLOPs a product runs on one thread: splitting costs more than it saves.
const PARALLEL_FLOPS: usize = 4_000_000;

/// dst[m×n] (row-major, overwritten, or added into when `accumulate`) = lhs[m×k] · rhs[k×n], on
/// the learner's threads.
pub fn matmul(dst: &mut [f32], m: usize, n: usize, k: usize, lhs: Operand, rhs: Operand, accumulate: bool) {
    record_matmul(m, n, k, &lhs, &rhs);
    product(dst, n, m, n, k, lhs, rhs, accumulate, threads());
}

/// Notes the product `matmul` would make, for a caller making it in its own pieces.
pub fn record_matmul(m: usize, n: usize, k: usize, lhs: &Operand, rhs: &Operand) {
    record(ProductShape { m, n, k, lhs_transposed: transposed(lhs, k), rhs_transposed: transposed(rhs, n), pieces: 1, direct: None });
}

/// Notes a product for `record_products` (ops that make a product in pieces note it once, with
/// the number of pieces).
pub fn record(shape: ProductShape) {
    if !RECORDING.load(Ordering::Relaxed) {
        return;
    }
    if let Some(v) = recorded().as_mut() {
        v.push(shape);
    }
}

/// dst (row stride `ldd`) = lhs · rhs, or += when `accumulate`; unrecorded; split into row blocks
/// over `threads` when large enough.
#[allow(clippy::too_many_arguments)]
pub fn product(dst: &mut [f32], ldd: usize, m: usize, n: usize, k: usize, lhs: Operand, rhs: Operand, accumulate: bool, threads: usize) {
    assert!(m == 0 || dst.len() >= (m - 1) * ldd + n, "matmul: destination too small");
    let Some(mkl) = MKL.get_or_init(load_mkl) else {
        return gemm_product(dst, ldd, m, n, k, lhs, rhs, accumulate, threads);
    };
    split_rows(dst, ldd, m, n, k, lhs, threads, |d, mr, l| mkl_in_pieces(mkl, d, ldd, mr, n, k, l, rhs, accumulate));
}

/// Products with a short inner dimension and an output far beyond L2 (the PFR networks' dense
/// layer after the convolutions: dx is 256 × 3872 and dW 3872 × 256, both from k = 256) are made
/// in pieces of about this many outputs, so each piece's output stays in L2. (A one-off timing on
/// the Zen 3 VM, not kept in the repo, had MKL faster in pieces; `bench floor` lists the pieces'
/// speed today, and `scripts/bench_ab.sh` measured it together with the direct convolutions.)
const OUTPUT_PIECE: usize = 32 * 1024;

/// Where the pieces of a product's output begin and end along its longer side (`long`; `short`
/// the other): several equal pieces of about `OUTPUT_PIECE` outputs when k is at most 512 and
/// the output holds over 8 pieces' worth, else one (`[0, long]`).
pub fn piece_bounds(long: usize, short: usize, k: usize) -> Vec<usize> {
    if k > 512 || long * short <= 8 * OUTPUT_PIECE {
        return vec![0, long];
    }
    let pieces = long.div_ceil((OUTPUT_PIECE / short.max(1)).max(16));
    (0..=pieces).map(|p| p * long / pieces).collect()
}

/// `mkl_product`, in pieces of columns (or rows, whichever side is longer) when k is at most 512
/// and the output holds over 8 pieces' worth; equal pieces, so none is a thin remainder.
#[allow(clippy::too_many_arguments)]
fn mkl_in_pieces(mkl: &Mkl, dst: &mut [f32], ldd: usize, m: usize, n: usize, k: usize, lhs: Operand, rhs: Operand, accumulate: bool) {
    let bounds = piece_bounds(m.max(n), m.min(n), k);
    if bounds.len() <= 2 {
        return mkl_product(mkl, dst, ldd, m, n, k, lhs, rhs, accumulate);
    }
    for piece in bounds.windows(2) {
        let (a, b) = (piece[0], piece[1]);
        if n >= m {
            mkl_product(mkl, &mut dst[a..], ldd, m, b - a, k, lhs, Operand { data: &rhs.data[a * rhs.cs..], ..rhs }, accumulate);
        } else {
            mkl_product(mkl, &mut dst[a * ldd..], ldd, b - a, n, k, Operand { data: &lhs.data[a * lhs.rs..], ..lhs }, rhs, accumulate);
        }
    }
}

/// `run(dst rows, row count, lhs rows)` on the whole product, or on one block of rows per thread
/// when it is large enough. Static blocks: the same rows go to the same thread every time, so
/// results do not depend on scheduling.
#[allow(clippy::too_many_arguments)]
fn split_rows<T: Sync>(dst: &mut [f32], ldd: usize, m: usize, n: usize, k: usize, lhs: Operand<T>, threads: usize, run: impl Fn(&mut [f32], usize, Operand<T>) + Sync) {
    let blocks = if 2 * m * n * k > PARALLEL_FLOPS { threads.min(m / 16).max(1) } else { 1 };
    if blocks == 1 {
        return run(dst, m, lhs);
    }
    let rows = m.div_ceil(blocks);
    rayon::scope(|s| {
        let mut rest = dst;
        for i0 in (0..m).step_by(rows) {
            let mr = rows.min(m - i0);
            let (mine, tail) = rest.split_at_mut((mr * ldd).min(rest.len()));
            rest = tail;
            let lhs = Operand { data: &lhs.data[i0 * lhs.rs..], ..lhs };
            let run = &run;
            s.spawn(move |_| run(mine, mr, lhs));
        }
    });
}

/// dst += the sum of the rows of `rows` (row length dst.len()): a bias gradient from the output
/// gradient's rows.
pub fn add_row_sums(dst: &mut [f32], rows: &[f32]) {
    super::vector_loops::run(|| rows.chunks_exact(dst.len()).for_each(|row| super::vector_loops::add_assign(dst, row)));
}

/// f32 to bf16, rounding to nearest even (NaN stays NaN).
pub fn to_bf16(x: &[f32]) -> Vec<u16> {
    let mut out = Vec::new();
    to_bf16_into(x, &mut out);
    out
}

/// `to_bf16` into a reused buffer (overwritten).
pub fn to_bf16_into(x: &[f32], out: &mut Vec<u16>) {
    out.clear();
    out.extend(x.iter().map(|v| {
        let b = v.to_bits();
        if v.is_nan() { ((b >> 16) | 0x40) as u16 } else { ((b + 0x7fff + ((b >> 16) & 1)) >> 16) as u16 }
    }));
}

/// `matmul`, or with `bf16` from bf16 copies of both operands (f32 accumulation); adding into
/// dst when `accumulate`.
#[allow(clippy::too_many_arguments)]
pub fn matmul_in(bf16: bool, dst: &mut [f32], m: usize, n: usize, k: usize, lhs: Operand, rhs: Operand, accumulate: bool) -> anyhow::Result<()> {
    if !bf16 {
        matmul(dst, m, n, k, lhs, rhs, accumulate);
        return Ok(());
    }
    record(ProductShape { m, n, k, lhs_transposed: transposed(&lhs, k), rhs_transposed: transposed(&rhs, n), pieces: 1, direct: None });
    let (l, r) = (to_bf16(lhs.data), to_bf16(rhs.data));
    product_bf16(dst, n, m, n, k, Operand { data: &l, rs: lhs.rs, cs: lhs.cs }, Operand { data: &r, rs: rhs.rs, cs: rhs.cs }, accumulate, threads())
}

/// Whether MKL's bf16 product (bf16 operands, f32 accumulation) is loaded.
pub fn has_bf16() -> bool {
    MKL.get_or_init(load_mkl).as_ref().is_some_and(|m| m.gemm_bf16.is_some())
}

/// MKL's bf16 product (bf16 operands, f32 accumulation), once found: the convolutions fetch it
/// before their threads start, so no product inside them can fail.
#[derive(Clone, Copy)]
pub struct Bf16Kernel(GemmBf16);

/// MKL's bf16 product (cblas_gemm_bf16bf16f32); an error when MKL or its bf16 product is absent.
pub fn bf16_kernel() -> anyhow::Result<Bf16Kernel> {
    match MKL.get_or_init(load_mkl).as_ref().and_then(|m| m.gemm_bf16) {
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

#[allow(clippy::too_many_arguments)]
fn mkl_product(mkl: &Mkl, dst: &mut [f32], ldd: usize, m: usize, n: usize, k: usize, lhs: Operand, rhs: Operand, accumulate: bool) {
    // Row-major unless the row stride is 1 and the column stride spans a row (a vector has
    // both strides 1, and then its layout is whichever its length admits).
    let (ta, lda) = if !transposed(&lhs, k) { (CBLAS_NO_TRANS, lhs.rs) } else { (CBLAS_TRANS, lhs.cs.max(m)) };
    let (tb, ldb) = if !transposed(&rhs, n) { (CBLAS_NO_TRANS, rhs.rs) } else { (CBLAS_TRANS, rhs.cs.max(k)) };
    let beta = if accumulate { 1.0 } else { 0.0 };
    // SAFETY: row-major operands of the stated shapes and leading dimensions lie inside the
    // slices (the callers check the shapes), and dst does not alias them.
    unsafe {
        (mkl.sgemm)(CBLAS_ROW_MAJOR, ta, tb, m as c_int, n as c_int, k as c_int, 1.0, lhs.data.as_ptr(), lda.max(1) as c_int, rhs.data.as_ptr(), ldb.max(1) as c_int, beta, dst.as_mut_ptr(), ldd.max(1) as c_int);
    }
}

#[allow(clippy::too_many_arguments)]
fn gemm_product(dst: &mut [f32], ldd: usize, m: usize, n: usize, k: usize, lhs: Operand, rhs: Operand, accumulate: bool, threads: usize) {
    let par = if threads > 1 && 2 * m * n * k > PARALLEL_FLOPS { gemm::Parallelism::Rayon(threads) } else { gemm::Parallelism::None };
    // SAFETY: as above; gemm reads element (i, j) at i·rs + j·cs and computes
    // dst = alpha·dst + beta·lhs·rhs, reading dst only when asked to.
    unsafe {
        gemm::gemm(
            m, n, k,
            dst.as_mut_ptr(), 1, ldd as isize, accumulate,
            lhs.data.as_ptr(), lhs.cs as isize, lhs.rs as isize,
            rhs.data.as_ptr(), rhs.cs as isize, rhs.rs as isize,
            1.0, 1.0, false, false, false, par,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A recording sees the products made while it runs (other tests may add theirs: they share
    /// the process), and products after it go nowhere.
    #[test]
    fn recordings_see_their_products() {
        let (a, b) = (vec![1.0f32; 3 * 11], vec![1.0f32; 11 * 2]);
        let mut out = vec![0.0; 6];
        let mul = |out: &mut [f32]| matmul(out, 3, 2, 11, Operand { data: &a, rs: 11, cs: 1 }, Operand { data: &b, rs: 2, cs: 1 }, false);
        let ((), shapes) = record_products(|| mul(&mut out));
        let mine = ProductShape { m: 3, n: 2, k: 11, lhs_transposed: false, rhs_transposed: false, pieces: 1, direct: None };
        assert!(shapes.contains(&mine), "{shapes:?}");
        mul(&mut out);
        assert!(recorded().is_none() && !RECORDING.load(Ordering::Relaxed));
        assert_eq!(out, vec![11.0; 6]);
    }

    /// Outputs long enough to be made in pieces (`mkl_in_pieces`, along columns and along rows),
    /// with either operand transposed and accumulating, match a naive loop exactly (small
    /// integers and halves: every sum is exact in f32).
    #[test]
    fn long_outputs_in_pieces_match_naive_loops() {
        let k = 8;
        for (m, n) in [(40, 7001), (7001, 40)] {
            assert!(m * n > 8 * OUTPUT_PIECE, "the test must take the pieces path");
            let a: Vec<f32> = (0..m * k).map(|i| (i % 7) as f32 - 3.0).collect();
            let b: Vec<f32> = (0..k * n).map(|i| (i % 5) as f32 * 0.5).collect();
            for (ta, tb) in [(false, false), (true, false), (false, true), (true, true)] {
                let lhs = if ta { Operand { data: &a, rs: 1, cs: m } } else { Operand { data: &a, rs: k, cs: 1 } };
                let rhs = if tb { Operand { data: &b, rs: 1, cs: k } } else { Operand { data: &b, rs: n, cs: 1 } };
                let at = |i: usize, l: usize| if ta { a[l * m + i] } else { a[i * k + l] };
                let bt = |l: usize, j: usize| if tb { b[j * k + l] } else { b[l * n + j] };
                let mut out = vec![1.0f32; m * n];
                product(&mut out, n, m, n, k, lhs, rhs, true, 1);
                let want: Vec<f32> = (0..m * n).map(|ij| 1.0 + (0..k).map(|l| at(ij / n, l) * bt(l, ij % n)).sum::<f32>()).collect();
                assert!(out == want, "{m}×{n}, transposed {ta}/{tb}: differs from the naive loop");
            }
        }
    }

    /// Whichever backend is active, products with transposed operands match a naive loop.
    #[test]
    fn products_match_naive_loops() {
        let (m, n, k) = (5, 4, 7);
        let a: Vec<f32> = (0..m * k).map(|i| (i % 7) as f32 - 3.0).collect();
        let b: Vec<f32> = (0..k * n).map(|i| (i % 5) as f32 * 0.5).collect();
        let naive = |at: &dyn Fn(usize, usize) -> f32, bt: &dyn Fn(usize, usize) -> f32| -> Vec<f32> {
            (0..m * n).map(|ij| (0..k).map(|l| at(ij / n, l) * bt(l, ij % n)).sum()).collect()
        };
        // a as m×k row-major, and as the transpose of a k×m row-major matrix.
        let mut out = vec![0.0; m * n];
        matmul(&mut out, m, n, k, Operand { data: &a, rs: k, cs: 1 }, Operand { data: &b, rs: n, cs: 1 }, false);
        assert_eq!(out, naive(&|i, l| a[i * k + l], &|l, j| b[l * n + j]));
        matmul(&mut out, m, n, k, Operand { data: &a, rs: 1, cs: m }, Operand { data: &b, rs: 1, cs: k }, false);
        assert_eq!(out, naive(&|i, l| a[l * m + i], &|l, j| b[j * k + l]));
        // A column vector times a row: both strides of each operand are 1.
        let mut outer = vec![0.0; m * n];
        matmul(&mut outer, m, n, 1, Operand { data: &a[..m], rs: 1, cs: 1 }, Operand { data: &b[..n], rs: 1, cs: 1 }, false);
        assert_eq!(outer, (0..m * n).map(|ij| a[ij / n] * b[ij % n]).collect::<Vec<_>>());
        eprintln!("blas backend: {}", backend());
    }

    /// Split over threads and accumulating, a product equals one thread's (and a naive loop's).
    #[test]
    fn split_and_accumulated_products_match() {
        let (m, n, k) = (200, 100, 120); // 4.8 MFLOP: above the splitting threshold
        let a: Vec<f32> = (0..m * k).map(|i| ((i * 7) % 13) as f32 - 6.0).collect();
        let b: Vec<f32> = (0..k * n).map(|i| ((i * 5) % 11) as f32 * 0.25).collect();
        let start: Vec<f32> = (0..m * n).map(|i| (i % 3) as f32).collect();
        let naive: Vec<f32> = (0..m * n).map(|ij| start[ij] + (0..k).map(|l| a[(ij / n) * k + l] * b[l * n + ij % n]).sum::<f32>()).collect();
        for threads in [1, 2, 3] {
            let mut out = start.clone();
            product(&mut out, n, m, n, k, Operand { data: &a, rs: k, cs: 1 }, Operand { data: &b, rs: n, cs: 1 }, true, threads);
            assert_eq!(out, naive, "{threads} threads");
        }
    }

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
