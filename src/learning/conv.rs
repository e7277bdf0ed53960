//! 3×3, stride-1, unpadded convolutions on NHWC images, each a fused pass with its own backward:
//! y = act(im2col(x)·W + b).
//!
//! candle's conv2d backward runs a nested-loop transposed convolution and always computes the
//! input gradient (toolchain notes: ~200 ms for the paper's two layers at batch 256), and an
//! im2col tensor in candle's graph costs, for the second layer at grid 15, 18 MB per pass plus a
//! zero-filled gradient of the same size and its sum. Here the columns never leave the op: the
//! batch is cut into blocks of images whose columns fit in the core's cache, built, multiplied and
//! dropped block by block (again in the backward, where they give dW, and their gradient goes
//! straight back onto the image by col2im). The blocks are shared statically over the learner's
//! threads, each with its own dW, summed in a fixed order, so results do not depend on scheduling.
//! Column layout: row (b, y, x) of the output, column (ky·3 + kx)·C + c.
//! With `bf16`, the images, weights and output gradients are rounded to bf16 once per pass and
//! the columns built from them, so every product reads bf16 operands (f32 accumulation).
//! In f32, where `conv_direct`'s kernels cover the layer (AVX2 + FMA, channels in whole
//! sixteens: PFR's second layer), they make all three products straight from the images and no
//! columns are built; the blocks, threads and ReLU mask stay as here.
//! The networks run it inside a `chain` (several layers as one node) through its passes on slices;
//! as a candle node of its own (the `CustomOp3` below) it serves only the tests, which check the
//! passes against candle's conv2d through autograd.
use super::blas::{self, Bf16Kernel, DirectConv, Operand, ProductShape, to_bf16, to_bf16_into};
pub use super::conv_direct::{K, out_side};
use super::conv_direct::{self, Geometry};
use super::tensor_storage::{candle_err, with_data};
use super::param_grads::{self, GradSink, LayerGrads};
use super::{scratch, vector_loops};
use candle_core::Tensor;
use std::ops::Range;

/// Column values per block of images: 128 K floats (512 KB) stay in a Zen 4 or recent Intel L2.
const BLOCK_FLOATS: usize = 128 * 1024;

/// im2col of `b` [H, W, C] images held in a slice, into `out` (overwritten): [B·Ho·Wo, 9·C].
pub fn im2col_into<T: Copy>(src: &[T], b: usize, h: usize, w: usize, c: usize, out: &mut Vec<T>) {
    let (ho, wo) = (out_side(h), out_side(w));
    out.clear();
    out.reserve(b * ho * wo * K * K * c);
    for n in 0..b {
        for y in 0..ho {
            for x in 0..wo {
                for ky in 0..K {
                    // The three pixels (y+ky, x..x+3) are adjacent in NHWC: one copy of 3·C values.
                    let s = ((n * h + y + ky) * w + x) * c;
                    out.extend_from_slice(&src[s..s + K * c]);
                }
            }
        }
    }
}

/// im2col of a [B, H, W, C] image: [B·Ho·Wo, 9·C].
pub fn im2col(src: &[f32], b: usize, h: usize, w: usize, c: usize) -> Vec<f32> {
    let mut out = Vec::new();
    im2col_into(src, b, h, w, c, &mut out);
    out
}

/// col2im: adds each column entry onto the pixel it was copied from (the adjoint of im2col).
pub fn col2im_add(cols: &[f32], b: usize, h: usize, w: usize, c: usize, out: &mut [f32]) {
    let (ho, wo) = (out_side(h), out_side(w));
    let row = K * K * c;
    for n in 0..b {
        for y in 0..ho {
            for x in 0..wo {
                let src = &cols[((n * ho + y) * wo + x) * row..][..row];
                for ky in 0..K {
                    let d = ((n * h + y + ky) * w + x) * c;
                    for (o, v) in out[d..d + K * c].iter_mut().zip(&src[ky * K * c..(ky + 1) * K * c]) {
                        *o += v;
                    }
                }
            }
        }
    }
}

/// A fused 3×3 convolution over flattened NHWC images: x [B, h·w·c], W [9c, out], b [out] →
/// y [B, ho·wo·out].
#[derive(Debug, Clone, Copy)]
pub struct Conv3x3 {
    pub h: usize,
    pub w: usize,
    pub c: usize,
    pub relu: bool,
    pub threads: usize,
    pub bf16: bool,
}

/// Splits `b` images into one contiguous range per thread (static, so reproducible).
pub fn thread_ranges(b: usize, threads: usize) -> Vec<Range<usize>> {
    let t = threads.clamp(1, b.max(1));
    (0..t).map(|i| i * b / t..(i + 1) * b / t).collect()
}

impl Conv3x3 {
    fn out_row(&self, o: usize) -> usize {
        out_side(self.h) * out_side(self.w) * o
    }

    fn in_row(&self) -> usize {
        self.h * self.w * self.c
    }

    /// Images per block, and whether the batch is worth splitting over threads.
    fn plan(&self, b: usize, o: usize) -> (usize, usize) {
        let cols_per_image = out_side(self.h) * out_side(self.w) * K * K * self.c;
        let per_block = (BLOCK_FLOATS / cols_per_image).max(1);
        let flops = 2 * b * cols_per_image * o;
        (per_block, if flops > 4_000_000 { self.threads } else { 1 })
    }

    /// The direct kernels' geometry when they make this layer's f32 products, else None (bf16,
    /// or a CPU or shape they do not cover).
    fn direct(&self, o: usize) -> Option<Geometry> {
        let g = Geometry { h: self.h, w: self.w, c: self.c, o };
        (!self.bf16 && g.supported()).then_some(g)
    }

    /// Notes the whole-batch products for `bench floor`, one each (the forward's, dW's, dx's),
    /// with the number of blocks the im2col path makes them in, and whether the direct kernels
    /// make them instead.
    fn record(&self, b: usize, o: usize, [fwd, dw, dx]: [bool; 3]) {
        let (m, k) = (b * out_side(self.h) * out_side(self.w), K * K * self.c);
        let (per_block, threads) = self.plan(b, o);
        let ranges = thread_ranges(b, threads);
        let pieces = ranges.iter().map(|r| r.len().div_ceil(per_block)).sum();
        let direct = self.direct(o).map(|_| DirectConv { h: self.h, w: self.w, c: self.c, threads: ranges.len() });
        let shapes = [(m, o, k, false, false), (k, o, m, true, false), (m, k, o, false, true)];
        for ((m, n, k, lhs_transposed, rhs_transposed), _) in shapes.into_iter().zip([fwd, dw, dx]).filter(|(_, on)| *on) {
            blas::record(ProductShape { m, n, k, lhs_transposed, rhs_transposed, pieces, direct });
        }
    }
}

/// The layer as a candle node of its own, for the tests (see the module comment).
#[cfg(test)]
mod node {
    use super::{Conv3x3, K};
    use crate::learning::tensor_storage::{slice as f32_slice, with_data};
    use candle_core::{CpuStorage, CustomOp3, Layout, Shape, Tensor};

    impl CustomOp3 for Conv3x3 {
        fn name(&self) -> &'static str {
            "conv3x3"
        }

        fn cpu_fwd(&self, xs: &CpuStorage, xl: &Layout, ws: &CpuStorage, wl: &Layout, bs: &CpuStorage, bl: &Layout) -> candle_core::Result<(CpuStorage, Shape)> {
            let (&[b, row], &[k, o]) = (xl.dims(), wl.dims()) else { candle_core::bail!("conv3x3: x must be [B, h·w·c] and W [9c, out]") };
            if row != self.in_row() || k != K * K * self.c || bl.dims() != [o] {
                candle_core::bail!("conv3x3 on {}×{}×{}: x {:?}, W {:?}, b {:?} do not fit", self.h, self.w, self.c, xl.dims(), wl.dims(), bl.dims());
            }
            let y = self.forward_slices(f32_slice(xs, xl, "x")?, f32_slice(ws, wl, "W")?, f32_slice(bs, bl, "b")?, b, o)?;
            Ok((CpuStorage::F32(y), Shape::from((b, self.out_row(o)))))
        }

        fn bwd(&self, x: &Tensor, w: &Tensor, bias: &Tensor, res: &Tensor, grad: &Tensor) -> candle_core::Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
            let (dx, dw, db) = with_data(x, |xv| with_data(res, |yv| with_data(grad, |gv| self.backward_slices(xv, w, bias, yv, gv, x.track_op(), None))))?;
            let dx = dx.map(|dx| Tensor::from_vec(dx, x.dims(), x.device())).transpose()?;
            Ok((dx, dw, db))
        }
    }
}

type WeightGrads = (Vec<f32>, Vec<f32>);

/// A pass's operands rounded to bf16 once, with the kernel that reads them.
struct Half {
    kernel: Bf16Kernel,
    x: Vec<u16>,
    w: Vec<u16>,
}

impl Conv3x3 {
    /// y = act(conv(x, W) + b) for `b` images and `o` output channels, [B, h'·w'·o].
    pub fn forward_slices(&self, x: &[f32], wt: &[f32], bias: &[f32], b: usize, o: usize) -> candle_core::Result<Vec<f32>> {
        let (row, k) = (self.in_row(), K * K * self.c);
        if x.len() != b * row || wt.len() != k * o || bias.len() != o {
            candle_core::bail!("conv3x3 on {}×{}×{}: {} image values for {b} images, {} weights and {} biases for {o} channels", self.h, self.w, self.c, x.len(), wt.len(), bias.len());
        }
        self.record(b, o, [true, false, false]);
        let (per_block, threads) = self.plan(b, o);
        let out_row = self.out_row(o);
        // Every value is written below (the kernels', or a product's with β = 0, then the bias).
        let mut y = scratch::take(b * out_row);
        let ranges = thread_ranges(b, threads);
        let half = self.half(x, wt).map_err(candle_err)?;
        let direct = self.direct(o);
        let run = |_: usize, range: Range<usize>, y: &mut [f32]| {
            if let Some(g) = &direct {
                return conv_direct::forward(g, range.len(), &x[range.start * row..range.end * row], wt, bias, self.relu, y);
            }
            let (mut cols, mut cols16) = (Vec::new(), Vec::new());
            for (j, n0) in range.clone().step_by(per_block).enumerate() {
                let nb = per_block.min(range.end - n0);
                let yb = &mut y[j * per_block * out_row..][..nb * out_row];
                let rows = nb * out_row / o;
                let images = n0 * row..(n0 + nb) * row;
                match &half {
                    Some(h) => {
                        im2col_into(&h.x[images], nb, self.h, self.w, self.c, &mut cols16);
                        h.kernel.product(yb, o, rows, o, k, Operand { data: &cols16, rs: k, cs: 1 }, Operand { data: &h.w, rs: o, cs: 1 }, false, 1);
                    }
                    None => {
                        im2col_into(&x[images], nb, self.h, self.w, self.c, &mut cols);
                        blas::product(yb, o, rows, o, k, Operand { data: &cols, rs: k, cs: 1 }, Operand { data: wt, rs: o, cs: 1 }, false, 1);
                    }
                }
                vector_loops::run(|| yb.chunks_exact_mut(o).for_each(|r| vector_loops::add_bias(r, bias, self.relu)));
            }
        };
        split_run(&mut y, out_row, &ranges, run);
        Ok(y)
    }

    /// The backward from the images x, the output y and its gradient: dx when `want_dx`; dW and
    /// db when `w` tracks gradients, into the update's buffers when `sink` holds them (then
    /// None), else as tensors for candle.
    #[allow(clippy::too_many_arguments)]
    pub fn backward_slices(&self, xv: &[f32], w: &Tensor, bias: &Tensor, yv: &[f32], gv: &[f32], want_dx: bool, sink: Option<&GradSink>) -> candle_core::Result<LayerGrads> {
        let (k, o) = w.dims2()?;
        let b = xv.len() / self.in_row();
        if xv.len() != b * self.in_row() || k != K * K * self.c || yv.len() != b * self.out_row(o) || gv.len() != yv.len() {
            candle_core::bail!("conv3x3 backward on {}×{}×{}: {} image values, W {k} × {o}, {} outputs and {} gradients", self.h, self.w, self.c, xv.len(), yv.len(), gv.len());
        }
        let want_dw = w.track_op();
        if !want_dw && !want_dx {
            return Ok((None, None, None));
        }
        self.record(b, o, [false, want_dw, want_dx]);
        let (dx, dw) = with_data(w, |wv| {
            let half = self.half(if want_dw { xv } else { &[] }, wv).map_err(candle_err)?;
            Ok(self.backward(xv, wv, yv, gv, (b, k, o), want_dw, want_dx, half.as_ref()))
        })?;
        let Some((dw, db)) = dw else { return Ok((dx, None, None)) };
        // Into the update's gradient buffers when one runs (see `param_grads`).
        let dev = w.device();
        let dw = if param_grads::write_slice(sink, w, &dw)? { None } else { Some(Tensor::from_vec(dw, (k, o), dev)?) };
        let db = if param_grads::write_slice(sink, bias, &db)? { None } else { Some(Tensor::from_vec(db, o, dev)?) };
        Ok((dx, dw, db))
    }

    /// The images and weights in bf16 when this layer runs in bf16 (an error where MKL's bf16
    /// product is absent), else None.
    fn half(&self, x: &[f32], w: &[f32]) -> anyhow::Result<Option<Half>> {
        if !self.bf16 {
            return Ok(None);
        }
        Ok(Some(Half { kernel: blas::bf16_kernel()?, x: to_bf16(x), w: to_bf16(w) }))
    }

    /// dx (when wanted) and (dW, db) (when wanted) from the input, weights, output and the
    /// output's gradient; from bf16 operands when `half` holds them.
    #[allow(clippy::too_many_arguments)]
    fn backward(&self, xv: &[f32], wv: &[f32], yv: &[f32], g: &[f32], (b, k, o): (usize, usize, usize), want_dw: bool, want_dx: bool, half: Option<&Half>) -> (Option<Vec<f32>>, Option<WeightGrads>) {
        let row = self.in_row();
        let (per_block, threads) = self.plan(b, o);
        let out_row = self.out_row(o);
        let ranges = thread_ranges(b, threads);
        let mut dx = if want_dx { vec![0.0f32; b * row] } else { Vec::new() };
        let partials = std::sync::Mutex::new(vec![(Vec::new(), Vec::new()); ranges.len()]);
        // The direct kernels where they cover a product (f32 on AVX2 + FMA), else im2col + BLAS.
        let direct = self.direct(o);
        let w_transposed = direct.filter(|_| want_dx).map(|_| conv_direct::transpose(wv, k, o)).unwrap_or_default();
        let run = |slot: usize, range: Range<usize>, dx: &mut [f32]| {
            let (mut cols, mut gm, mut cols16, mut gm16) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
            let mut dcols = vec![0.0f32; if want_dx && direct.is_none() { per_block * out_row / o * k } else { 0 }];
            let (mut dw, mut db) = (vec![0.0f32; if want_dw { k * o } else { 0 }], vec![0.0f32; if want_dw { o } else { 0 }]);
            for (j, n0) in range.clone().step_by(per_block).enumerate() {
                let nb = per_block.min(range.end - n0);
                let rows = nb * out_row / o;
                let span = n0 * out_row..(n0 + nb) * out_row;
                gm.clear();
                if self.relu {
                    vector_loops::run(|| vector_loops::relu_masked_into(&mut gm, &g[span.clone()], &yv[span]));
                } else {
                    gm.extend_from_slice(&g[span]);
                }
                if half.is_some() {
                    to_bf16_into(&gm, &mut gm16);
                }
                let images = n0 * row..(n0 + nb) * row;
                if let (Some(geo), true) = (&direct, want_dw) {
                    conv_direct::weight_grad(geo, nb, &xv[images.clone()], &gm, &mut dw, &mut db);
                } else if want_dw {
                    // dW += colsᵀ·g: colsᵀ(i, r) = cols[r·k + i].
                    match half {
                        Some(h) => {
                            im2col_into(&h.x[images.clone()], nb, self.h, self.w, self.c, &mut cols16);
                            h.kernel.product(&mut dw, o, k, o, rows, Operand { data: &cols16, rs: 1, cs: k }, Operand { data: &gm16, rs: o, cs: 1 }, true, 1);
                        }
                        None => {
                            im2col_into(&xv[images.clone()], nb, self.h, self.w, self.c, &mut cols);
                            blas::product(&mut dw, o, k, o, rows, Operand { data: &cols, rs: 1, cs: k }, Operand { data: &gm, rs: o, cs: 1 }, true, 1);
                        }
                    }
                    blas::add_row_sums(&mut db, &gm);
                }
                let dx_block = &mut dx[if want_dx { j * per_block * row..(j * per_block + nb) * row } else { 0..0 }];
                if let (Some(geo), true) = (&direct, want_dx) {
                    conv_direct::input_grad(geo, nb, &gm, &w_transposed, dx_block);
                } else if want_dx {
                    // dcols = g·Wᵀ, then back onto the images they came from.
                    match half {
                        Some(h) => h.kernel.product(&mut dcols, k, rows, k, o, Operand { data: &gm16, rs: o, cs: 1 }, Operand { data: &h.w, rs: 1, cs: o }, false, 1),
                        None => blas::product(&mut dcols, k, rows, k, o, Operand { data: &gm, rs: o, cs: 1 }, Operand { data: wv, rs: 1, cs: o }, false, 1),
                    }
                    col2im_add(&dcols[..rows * k], nb, self.h, self.w, self.c, dx_block);
                }
            }
            partials.lock().unwrap_or_else(|e| e.into_inner())[slot] = (dw, db);
        };
        split_run(&mut dx, if want_dx { row } else { 0 }, &ranges, run);
        if !want_dw {
            return (want_dx.then_some(dx), None);
        }
        // Sum the threads' partial gradients in thread order.
        let partials = partials.into_inner().unwrap_or_else(|e| e.into_inner());
        let (mut dw, mut db) = (vec![0.0f32; k * o], vec![0.0f32; o]);
        for (pw, pb) in &partials {
            vector_loops::run(|| {
                vector_loops::add_assign(&mut dw, pw);
                vector_loops::add_assign(&mut db, pb);
            });
        }
        (want_dx.then_some(dx), Some((dw, db)))
    }
}

/// Runs `f(i, range i, dst's rows for it)` for each image range, each on its own thread when
/// there are several. `row` is dst's length per image (0: dst is unused).
fn split_run(dst: &mut [f32], row: usize, ranges: &[Range<usize>], f: impl Fn(usize, Range<usize>, &mut [f32]) + Sync) {
    if ranges.len() == 1 {
        return f(0, ranges[0].clone(), dst);
    }
    rayon::scope(|s| {
        let mut rest = dst;
        for (i, r) in ranges.iter().enumerate() {
            let (mine, tail) = rest.split_at_mut(r.len() * row);
            rest = tail;
            let f = &f;
            s.spawn(move |_| f(i, r.clone(), mine));
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{Device, Var};

    fn ramp(n: usize, s: f32) -> Vec<f32> {
        (0..n).map(|i| ((i * 37 % 11) as f32 - 5.0) * s).collect()
    }

    fn max_diff(a: &Tensor, b: &Tensor) -> candle_core::Result<f32> {
        (a - b)?.abs()?.flatten_all()?.max(0)?.to_scalar::<f32>()
    }

    /// Values and all three gradients equal candle's conv2d + bias + ReLU (NCHW, OIHW weights),
    /// on one thread and split over two, in blocks of several images: through im2col and BLAS
    /// (4 input channels) and through the direct kernels (16, where the CPU has them).
    #[test]
    fn matches_candle_conv2d_and_its_gradients() -> candle_core::Result<()> {
        // 24 images: blocks of 11 and 21 images, 9 and 9.3 MFLOP (above the threshold for threads).
        for (b, h, w, c, o) in [(24, 20, 19, 4, 16), (24, 9, 8, 16, 32)] {
            let op = Conv3x3 { h, w, c, relu: true, threads: 1, bf16: false };
            assert_eq!(op.direct(o).is_some(), c == 16 && Geometry { h, w, c, o }.supported(), "{c} channels: wrong path");
            matches_candle_conv2d_on(b, h, w, c, o)?;
        }
        Ok(())
    }

    fn matches_candle_conv2d_on(b: usize, h: usize, w: usize, c: usize, o: usize) -> candle_core::Result<()> {
        let dev = &Device::Cpu;
        let (ho, wo) = (out_side(h), out_side(w));
        let x = Var::from_vec(ramp(b * h * w * c, 0.14), (b, h * w * c), dev)?;
        let wt = Var::from_vec(ramp(K * K * c * o, 0.04), (K * K * c, o), dev)?; // [(ky,kx,c), o]
        let bias = Var::from_vec(ramp(o, 0.05), o, dev)?;
        let weights = Tensor::from_vec(ramp(b * ho * wo * o, 0.3), (b, ho * wo * o), dev)?;
        let nchw = x.as_tensor().reshape((b, h, w, c))?.permute((0, 3, 1, 2))?;
        let oihw = wt.as_tensor().reshape((K, K, c, o))?.permute((3, 2, 0, 1))?;
        let theirs = nchw.conv2d(&oihw, 0, 1, 1, 1)?.broadcast_add(&bias.as_tensor().reshape((1, o, 1, 1))?)?.relu()?;
        let theirs = theirs.permute((0, 2, 3, 1))?.reshape((b, ho * wo * o))?;
        let g2 = (&theirs * &weights)?.sum_all()?.backward()?;
        for threads in [1, 2] {
            let op = Conv3x3 { h, w, c, relu: true, threads, bf16: false };
            assert!(op.plan(b, o).1 == threads && op.plan(b, o).0 < b, "the test must exercise threads and blocks");
            let ours = x.as_tensor().apply_op3(wt.as_tensor(), bias.as_tensor(), op)?;
            assert!(max_diff(&ours, &theirs)? < 1e-5, "{c} channels, {threads} threads: values differ");
            let g1 = (&ours * &weights)?.sum_all()?.backward()?;
            for v in [&x, &wt, &bias] {
                let d = max_diff(g1.get(v.as_tensor()).expect("grad"), g2.get(v.as_tensor()).expect("grad"))?;
                assert!(d < 1e-4, "{c} channels, {threads} threads: gradient differs by {d}");
            }
        }
        Ok(())
    }

    /// With bf16 operands, values and all gradients stay within the bound rounding both operands
    /// of each product implies (see `dense`'s test: (2u + u² + 2k·2⁻²⁴(1+u)²) times the product
    /// of the absolute values, which is this op on |x|, |W| and |g| in f32), and differ from f32.
    #[test]
    fn bf16_stays_within_its_rounding_bound() -> candle_core::Result<()> {
        if !blas::has_bf16() {
            eprintln!("MKL's bf16 product is not loaded: bf16 convolution check skipped");
            return Ok(());
        }
        let dev = &Device::Cpu;
        let (b, h, w, c, o) = (24, 20, 19, 4, 16);
        let (ho, wo) = (out_side(h), out_side(w));
        let x = Var::from_vec(ramp(b * h * w * c, 0.141), (b, h * w * c), dev)?;
        let wt = Var::from_vec(ramp(K * K * c * o, 0.0437), (K * K * c, o), dev)?;
        let bias = Var::from_vec(ramp(o, 0.05), o, dev)?;
        let g = Tensor::from_vec(ramp(b * ho * wo * o, 0.31), (b, ho * wo * o), dev)?;
        let run = |x: &Tensor, wt: &Tensor, bias: &Tensor, g: &Tensor, bf16: bool| -> candle_core::Result<[Tensor; 3]> {
            let (xv, wv, bv) = (Var::from_tensor(x)?, Var::from_tensor(wt)?, Var::from_tensor(bias)?);
            let y = xv.as_tensor().apply_op3(wv.as_tensor(), bv.as_tensor(), Conv3x3 { h, w, c, relu: false, threads: 2, bf16 })?;
            let grads = (&y * g)?.sum_all()?.backward()?;
            let grad = |v: &Var| grads.get(v.as_tensor()).cloned().expect("grad");
            Ok([y, grad(&xv), grad(&wv)])
        };
        let f32s = run(x.as_tensor(), wt.as_tensor(), bias.as_tensor(), &g, false)?;
        let bf16s = run(x.as_tensor(), wt.as_tensor(), bias.as_tensor(), &g, true)?;
        let abs = run(&x.as_tensor().abs()?, &wt.as_tensor().abs()?, &bias.as_tensor().zeros_like()?, &g.abs()?, false)?;
        let u = 2f32.powi(-8);
        let factor = |k: usize| 2.0 * u + u * u + 2.0 * k as f32 * 2f32.powi(-24) * (1.0 + u).powi(2);
        // Inner lengths: 9c for y; o plus the 9 col2im additions for dx; every output pixel for dW.
        for (i, (what, k)) in [("y", K * K * c), ("dx", o + K * K), ("dW", b * ho * wo)].into_iter().enumerate() {
            let moved = (&bf16s[i] - &f32s[i])?.abs()?;
            let excess = (&moved - (&abs[i] * factor(k) as f64)?)?.flatten_all()?.max(0)?.to_scalar::<f32>()?;
            assert!(excess <= 0.0, "{what}: beyond the bf16 rounding bound by {excess}");
            assert!(moved.flatten_all()?.max(0)?.to_scalar::<f32>()? > 0.0, "{what}: identical to f32, so bf16 was not used");
        }
        Ok(())
    }

    /// Data inputs get no gradient, detached weights none either.
    #[test]
    fn skips_gradients_nobody_needs() -> candle_core::Result<()> {
        let dev = &Device::Cpu;
        let (h, w, c, o) = (5, 5, 2, 4);
        let x = Var::from_vec(ramp(2 * h * w * c, 0.1), (2, h * w * c), dev)?;
        let wt = Var::from_vec(ramp(K * K * c * o, 0.1), (K * K * c, o), dev)?;
        let bias = Var::from_vec(ramp(o, 0.1), o, dev)?;
        let op = Conv3x3 { h, w, c, relu: false, threads: 1, bf16: false };
        let g = x.as_tensor().detach().apply_op3(wt.as_tensor(), bias.as_tensor(), op)?.sum_all()?.backward()?;
        assert!(g.get(wt.as_tensor()).is_some() && g.get(x.as_tensor()).is_none());
        let g = x.as_tensor().apply_op3(&wt.as_detached_tensor(), &bias.as_detached_tensor(), op)?.sum_all()?.backward()?;
        assert!(g.get(x.as_tensor()).is_some() && g.get(wt.as_tensor()).is_none());
        Ok(())
    }

    /// col2im is im2col's adjoint: ⟨im2col(x), y⟩ = ⟨x, col2im(y)⟩.
    #[test]
    fn col2im_is_the_adjoint_of_im2col() {
        let (b, h, w, c) = (2, 5, 4, 3);
        let x = ramp(b * h * w * c, 0.3);
        let cols = im2col(&x, b, h, w, c);
        let y = ramp(cols.len(), 0.7).iter().map(|v| v + 0.1).collect::<Vec<_>>();
        let mut back = vec![0.0f32; x.len()];
        col2im_add(&y, b, h, w, c, &mut back);
        let lhs: f64 = cols.iter().zip(&y).map(|(a, b)| (a * b) as f64).sum();
        let rhs: f64 = x.iter().zip(&back).map(|(a, b)| (a * b) as f64).sum();
        assert!((lhs - rhs).abs() < 1e-3 * lhs.abs().max(1.0), "{lhs} vs {rhs}");
    }
}
