//! The products an update makes, noted while `record_products` runs (`bench floor` replays them
//! alone to find the arithmetic floor).
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};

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

#[cfg(test)]
mod tests {
    use super::*;
    use super::super::{Operand, matmul};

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
}
