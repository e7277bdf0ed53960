//! 3×3, stride-1, unpadded convolutions as im2col + one matmul, on NHWC images.
//!
//! candle's conv2d backward runs a nested-loop transposed convolution and always computes the
//! input gradient, even for the raw image (toolchain notes: ~200 ms for the paper's two layers at
//! batch 256). Here the first layer's columns come straight from the data (the image needs no
//! gradient), and the second layer's im2col is a custom op whose backward is the matching col2im.
//! Column layout: row (b, y, x) of the output, column (ky·3 + kx)·C + c.
use candle_core::{CpuStorage, CustomOp1, Layout, Shape, Tensor};

pub const K: usize = 3;

/// Output side of one valid 3×3 convolution.
pub fn out_side(side: usize) -> usize {
    side + 1 - K
}

/// im2col of a [B, H, W, C] image held in a slice: [B·Ho·Wo, 9·C].
pub fn im2col(src: &[f32], b: usize, h: usize, w: usize, c: usize) -> Vec<f32> {
    let (ho, wo) = (out_side(h), out_side(w));
    // Filled by appending, in output order: no zero-initialisation pass over the (large) result.
    let mut out = Vec::with_capacity(b * ho * wo * K * K * c);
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
    out
}

/// col2im: sums each column entry back onto the pixel it was copied from (the adjoint of im2col).
pub fn col2im(cols: &[f32], b: usize, h: usize, w: usize, c: usize) -> Vec<f32> {
    let (ho, wo) = (out_side(h), out_side(w));
    let row = K * K * c;
    let mut out = vec![0.0f32; b * h * w * c];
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
    out
}

fn contiguous_f32<'a>(storage: &'a CpuStorage, layout: &Layout) -> candle_core::Result<&'a [f32]> {
    let CpuStorage::F32(v) = storage else { candle_core::bail!("im2col expects f32") };
    let Some((start, end)) = layout.contiguous_offsets() else { candle_core::bail!("im2col expects a contiguous tensor") };
    Ok(&v[start..end])
}

/// im2col on a [B, H, W, C] tensor, differentiable.
pub struct Im2Col;

impl CustomOp1 for Im2Col {
    fn name(&self) -> &'static str {
        "im2col3x3"
    }

    fn cpu_fwd(&self, storage: &CpuStorage, layout: &Layout) -> candle_core::Result<(CpuStorage, Shape)> {
        let &[b, h, w, c] = layout.dims() else { candle_core::bail!("im2col expects [B, H, W, C], got {:?}", layout.dims()) };
        let cols = im2col(contiguous_f32(storage, layout)?, b, h, w, c);
        Ok((CpuStorage::F32(cols), Shape::from((b * out_side(h) * out_side(w), K * K * c))))
    }

    fn bwd(&self, arg: &Tensor, _res: &Tensor, grad_res: &Tensor) -> candle_core::Result<Option<Tensor>> {
        let &[b, h, w, c] = arg.dims() else { candle_core::bail!("im2col backward: bad input shape") };
        Ok(Some(grad_res.contiguous()?.apply_op1_no_bwd(&Col2Im { b, h, w, c })?))
    }
}

struct Col2Im {
    b: usize,
    h: usize,
    w: usize,
    c: usize,
}

impl CustomOp1 for Col2Im {
    fn name(&self) -> &'static str {
        "col2im3x3"
    }

    fn cpu_fwd(&self, storage: &CpuStorage, layout: &Layout) -> candle_core::Result<(CpuStorage, Shape)> {
        let img = col2im(contiguous_f32(storage, layout)?, self.b, self.h, self.w, self.c);
        Ok((CpuStorage::F32(img), Shape::from((self.b, self.h, self.w, self.c))))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{Device, Var};

    fn ramp(n: usize) -> Vec<f32> {
        (0..n).map(|i| ((i * 37 % 11) as f32 - 5.0) / 7.0).collect()
    }

    /// The im2col convolution equals candle's conv2d (NCHW, OIHW weights) on the same numbers.
    #[test]
    fn matches_candle_conv2d() -> candle_core::Result<()> {
        let (b, h, w, c, o) = (2, 6, 5, 3, 4);
        let img = ramp(b * h * w * c);
        let wt = ramp(K * K * c * o).iter().map(|v| v * 0.3).collect::<Vec<_>>(); // [(ky,kx,c), o]
        let cols = Tensor::from_vec(im2col(&img, b, h, w, c), (b * 4 * 3, K * K * c), &Device::Cpu)?;
        let ours = cols.matmul(&Tensor::from_vec(wt.clone(), (K * K * c, o), &Device::Cpu)?)?.reshape((b, 4, 3, o))?;
        let nchw = Tensor::from_vec(img, (b, h, w, c), &Device::Cpu)?.permute((0, 3, 1, 2))?.contiguous()?;
        let oihw = Tensor::from_vec(wt, (K, K, c, o), &Device::Cpu)?.permute((3, 2, 0, 1))?.contiguous()?;
        let theirs = nchw.conv2d(&oihw, 0, 1, 1, 1)?.permute((0, 2, 3, 1))?;
        let diff = (ours - theirs)?.abs()?.flatten_all()?.max(0)?.to_scalar::<f32>()?;
        assert!(diff < 1e-5, "max difference {diff}");
        Ok(())
    }

    /// The custom backward equals the gradient of an explicit (differentiable) gather.
    #[test]
    fn backward_is_the_adjoint() -> candle_core::Result<()> {
        let (b, h, w, c) = (2, 5, 4, 2);
        let x = Var::from_vec(ramp(b * h * w * c), (b, h, w, c), &Device::Cpu)?;
        let cols = x.as_tensor().apply_op1(Im2Col)?;
        let weights = Tensor::from_vec(ramp(cols.elem_count()), cols.shape(), &Device::Cpu)?;
        let grads = (cols * &weights)?.sum_all()?.backward()?;
        let ours = grads.get(x.as_tensor()).expect("gradient").flatten_all()?.to_vec1::<f32>()?;
        // d/dx Σ cols·w = col2im(w) by definition; check it pointwise by brute force.
        let wv = weights.flatten_all()?.to_vec1::<f32>()?;
        let mut expect = vec![0.0f32; b * h * w * c];
        let (ho, wo) = (out_side(h), out_side(w));
        for n in 0..b {
            for y in 0..ho {
                for xx in 0..wo {
                    for ky in 0..K {
                        for kx in 0..K {
                            for ch in 0..c {
                                let col = ((n * ho + y) * wo + xx) * K * K * c + (ky * K + kx) * c + ch;
                                expect[((n * h + y + ky) * w + xx + kx) * c + ch] += wv[col];
                            }
                        }
                    }
                }
            }
        }
        for (a, e) in ours.iter().zip(&expect) {
            assert!((a - e).abs() < 1e-5);
        }
        Ok(())
    }
}
