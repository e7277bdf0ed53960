//! Matrix products for the fused dense layer: Intel MKL's cblas_sgemm when `scripts/setup_mkl.sh`
//! has put MKL into `.mkl/lib` (loaded at run time with dlopen, so nothing links against it),
//! otherwise the `gemm` kernels candle itself uses. `SAFETHROW_BLAS=gemm` forces the latter.
//! MKL runs its sequential layer and a large product is split here into one block of rows per
//! learner thread (rayon's pool, sized by `train.learner_threads`); gemm splits its own.
//!
//! Here: the dispatch, the row blocks and pieces, the learner's thread pool and the bf16
//! conversions; `mkl.rs` loads MKL and calls it; `record.rs` notes the products an update
//! makes, for `bench floor`.
mod mkl;
mod record;

pub use mkl::{Bf16Kernel, backend, bf16_kernel, has_bf16, product_bf16};
pub use record::{DirectConv, ProductShape, record, record_products};

/// One operand: its data and its (row, column) strides; one of the two must be 1.
#[derive(Clone, Copy)]
pub struct Operand<'a, T = f32> {
    pub data: &'a [T],
    pub rs: usize,
    pub cs: usize,
}

pub(crate) fn transposed<T>(op: &Operand<T>, inner: usize) -> bool {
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

/// dst (row stride `ldd`) = lhs · rhs, or += when `accumulate`; unrecorded; split into row blocks
/// over `threads` when large enough.
#[allow(clippy::too_many_arguments)]
pub fn product(dst: &mut [f32], ldd: usize, m: usize, n: usize, k: usize, lhs: Operand, rhs: Operand, accumulate: bool, threads: usize) {
    assert!(m == 0 || dst.len() >= (m - 1) * ldd + n, "matmul: destination too small");
    let Some(mkl) = mkl::loaded() else {
        return gemm_product(dst, ldd, m, n, k, lhs, rhs, accumulate, threads);
    };
    split_rows(dst, ldd, m, n, k, lhs, threads, |d, mr, l| mkl.product_in_pieces(d, ldd, mr, n, k, l, rhs, accumulate));
}

/// Products with a short inner dimension and an output far beyond L2 (the PFR networks' dense
/// layer after the convolutions: dx is 256 × 3872 and dW 3872 × 256, both from k = 256) are made
/// in pieces of about this many outputs, so each piece's output stays in L2. (A one-off timing on
/// the Zen 3 VM, not kept in the repo, had MKL faster in pieces; `bench floor` lists the pieces'
/// speed today, and `scripts/bench_ab.sh` measured it together with the direct convolutions.)
pub(crate) const OUTPUT_PIECE: usize = 32 * 1024;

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

/// `run(dst rows, row count, lhs rows)` on the whole product, or on one block of rows per thread
/// when it is large enough. Static blocks: the same rows go to the same thread every time, so
/// results do not depend on scheduling.
#[allow(clippy::too_many_arguments)]
pub(crate) fn split_rows<T: Sync>(dst: &mut [f32], ldd: usize, m: usize, n: usize, k: usize, lhs: Operand<T>, threads: usize, run: impl Fn(&mut [f32], usize, Operand<T>) + Sync) {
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
}
