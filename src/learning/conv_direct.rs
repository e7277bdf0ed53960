//! Direct 3×3 convolution kernels (AVX2 + FMA) for the f32 convolutions: the products of
//! `conv`'s im2col path, read straight from the NHWC images instead of from a column matrix.
//!
//! Why: the second PFR convolution's products (30976 × 144 · 144 × 32 at grid 15) are long and
//! thin; MKL made them at 71–80 GFLOP/s on a quiet Zen 3 and 48–74 under load, and only after
//! we had paid for the columns (im2col, and col2im in the backward). Their weights (144 × 32
//! floats, 18 KB) fit in the L1 cache, so a register tile that broadcasts image values and
//! streams weight rows keeps both FMA units busy without packing anything (77–93 GFLOP/s there).
//!
//! Tiles: 6 output pixels × 16 channels (12 accumulators) for the forward and dx, 6 weight rows ×
//! 16 channels for dW. Every pixel of a tile has its own patch pointer, so tiles run across
//! rows and images. Sums run in a fixed order, so results do not depend on threads.
//! Column order as `conv`: k = (ky·3 + kx)·C + c.

/// The kernel side of every convolution here (3×3, stride 1, no padding).
pub const K: usize = 3;

/// Output side of one valid 3×3 convolution.
pub fn out_side(side: usize) -> usize {
    side + 1 - K
}

/// A valid 3×3 convolution of [h, w, c] images into o channels.
#[derive(Debug, Clone, Copy)]
pub struct Geometry {
    pub h: usize,
    pub w: usize,
    pub c: usize,
    pub o: usize,
}

/// Output pixels per register tile, and channels (two 8-float vectors).
const MR: usize = 6;
const NR: usize = 16;

impl Geometry {
    fn in_image(&self) -> usize {
        self.h * self.w * self.c
    }

    fn pixels(&self) -> usize {
        out_side(self.h) * out_side(self.w)
    }

    fn k(&self) -> usize {
        K * K * self.c
    }

    /// Offset of each column entry k from its patch's first value.
    fn offsets(&self) -> Vec<usize> {
        let mut offs = Vec::with_capacity(self.k());
        for ky in 0..K {
            for j in 0..K * self.c {
                offs.push(ky * self.w * self.c + j);
            }
        }
        offs
    }

    /// First value of output pixel q's patch (q counts pixels over all the images).
    fn base(&self, q: usize) -> usize {
        let (n, r) = (q / self.pixels(), q % self.pixels());
        let wo = out_side(self.w);
        n * self.in_image() + ((r / wo) * self.w + r % wo) * self.c
    }

    /// Whether these kernels run here for this layer: an x86-64 CPU with AVX2 and FMA, and input
    /// and output channels in whole tiles of 16 (a dx tile is 16 consecutive columns, written
    /// back as one run of the image, and 9c columns are whole dW tiles of 6). The first PFR layer
    /// (one input channel, 9 columns) is left to im2col and BLAS, which ran it faster when timed.
    pub fn supported(&self) -> bool {
        super::vector_loops::avx2_fma() && self.o.is_multiple_of(NR) && self.c.is_multiple_of(NR) && self.h >= K && self.w >= K
    }
}

/// Checks slice lengths before the kernels read without bounds checks.
fn check(what: &str, len: usize, need: usize) {
    assert!(len >= need, "conv_direct: {what} holds {len} values, needs {need}");
}

/// y = act(conv(x, W) + b) for `images` [h, w, c] images in x: y [images·ho·wo, o].
pub fn forward(g: &Geometry, images: usize, x: &[f32], w: &[f32], bias: &[f32], relu: bool, y: &mut [f32]) {
    assert!(g.supported(), "conv_direct::forward on {g:?}: not supported here");
    check("x", x.len(), images * g.in_image());
    check("W", w.len(), g.k() * g.o);
    check("b", bias.len(), g.o);
    check("y", y.len(), images * g.pixels() * g.o);
    #[cfg(target_arch = "x86_64")]
    // SAFETY: AVX2 and FMA are present (`supported`); every index the kernel forms lies within the
    // lengths checked above (patches of valid pixels, rows of W, rows of y).
    unsafe {
        avx2::forward(g, images, x, w, bias, relu, y)
    }
}

/// dW += Σ_q patch(q)ᵀ·g(q) and db += Σ_q g(q) over the images' output pixels; `grad` is
/// [images·ho·wo, o] (already through the activation's derivative).
pub fn weight_grad(g: &Geometry, images: usize, x: &[f32], grad: &[f32], dw: &mut [f32], db: &mut [f32]) {
    assert!(g.supported(), "conv_direct::weight_grad on {g:?}: not supported here");
    check("x", x.len(), images * g.in_image());
    check("grad", grad.len(), images * g.pixels() * g.o);
    check("dW", dw.len(), g.k() * g.o);
    check("db", db.len(), g.o);
    #[cfg(target_arch = "x86_64")]
    // SAFETY: as `forward`.
    unsafe {
        avx2::weight_grad(g, images, x, grad, dw)
    }
    super::blas::add_row_sums(db, &grad[..images * g.pixels() * g.o]);
}

/// dx(patch(q)) += g(q)·Wᵀ over the images' output pixels; `wt` is W transposed, [o, 9c].
pub fn input_grad(g: &Geometry, images: usize, grad: &[f32], wt: &[f32], dx: &mut [f32]) {
    assert!(g.supported(), "conv_direct::input_grad on {g:?}: not supported here");
    check("grad", grad.len(), images * g.pixels() * g.o);
    check("Wᵀ", wt.len(), g.k() * g.o);
    check("dx", dx.len(), images * g.in_image());
    #[cfg(target_arch = "x86_64")]
    // SAFETY: as `forward`.
    unsafe {
        avx2::input_grad(g, images, grad, wt, dx)
    }
}

/// W [k, o] transposed to [o, k], for `input_grad`.
pub fn transpose(w: &[f32], k: usize, o: usize) -> Vec<f32> {
    let mut t = vec![0.0f32; k * o];
    for (i, row) in w.chunks_exact(o).enumerate() {
        for (j, v) in row.iter().enumerate() {
            t[j * k + i] = *v;
        }
    }
    t
}

/// Raw-pointer kernel code throughout: the public functions above check every length first.
#[cfg(target_arch = "x86_64")]
#[allow(unsafe_op_in_unsafe_fn)]
mod avx2 {
    use super::{Geometry, MR, NR};
    use std::arch::x86_64::*;

    /// dst[0..16] += a tile row's two accumulators.
    #[inline(always)]
    unsafe fn add_into(dst: *mut f32, acc: &[__m256; 2]) {
        _mm256_storeu_ps(dst, _mm256_add_ps(_mm256_loadu_ps(dst), acc[0]));
        _mm256_storeu_ps(dst.add(8), _mm256_add_ps(_mm256_loadu_ps(dst.add(8)), acc[1]));
    }

    /// Patch starts of MR consecutive output pixels from q.
    fn bases<const R: usize>(g: &Geometry, q: usize) -> [usize; R] {
        std::array::from_fn(|i| g.base(q + i))
    }

    #[target_feature(enable = "avx2,fma")]
    pub unsafe fn forward(g: &Geometry, images: usize, x: &[f32], w: &[f32], bias: &[f32], relu: bool, y: &mut [f32]) {
        let offs = g.offsets();
        let total = images * g.pixels();
        let mut q = 0;
        while q + MR <= total {
            forward_tile::<MR>(g, &offs, bases(g, q), q, x, w, bias, relu, y);
            q += MR;
        }
        for q in q..total {
            forward_tile::<1>(g, &offs, bases(g, q), q, x, w, bias, relu, y);
        }
    }

    /// Output pixels q..q+R, all channels.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    unsafe fn forward_tile<const R: usize>(g: &Geometry, offs: &[usize], bases: [usize; R], q: usize, x: &[f32], w: &[f32], bias: &[f32], relu: bool, y: &mut [f32]) {
        let (xp, o) = (x.as_ptr(), g.o);
        for n0 in (0..o).step_by(NR) {
            let mut acc = [[_mm256_setzero_ps(); 2]; R];
            let wp = w.as_ptr().add(n0);
            for (k, &off) in offs.iter().enumerate() {
                let (w0, w1) = (_mm256_loadu_ps(wp.add(k * o)), _mm256_loadu_ps(wp.add(k * o + 8)));
                for i in 0..R {
                    let a = _mm256_broadcast_ss(&*xp.add(bases[i] + off));
                    acc[i][0] = _mm256_fmadd_ps(a, w0, acc[i][0]);
                    acc[i][1] = _mm256_fmadd_ps(a, w1, acc[i][1]);
                }
            }
            let (b0, b1) = (_mm256_loadu_ps(bias.as_ptr().add(n0)), _mm256_loadu_ps(bias.as_ptr().add(n0 + 8)));
            let zero = _mm256_setzero_ps();
            for (i, acc) in acc.iter().enumerate() {
                let (mut v0, mut v1) = (_mm256_add_ps(acc[0], b0), _mm256_add_ps(acc[1], b1));
                if relu {
                    (v0, v1) = (_mm256_max_ps(v0, zero), _mm256_max_ps(v1, zero));
                }
                let dst = y.as_mut_ptr().add((q + i) * o + n0);
                _mm256_storeu_ps(dst, v0);
                _mm256_storeu_ps(dst.add(8), v1);
            }
        }
    }

    /// One image at a time, so its patches and gradient rows (26 KB for PFR-15's second layer)
    /// stay in L1 while every tile of dW passes over them.
    #[target_feature(enable = "avx2,fma")]
    pub unsafe fn weight_grad(g: &Geometry, images: usize, x: &[f32], grad: &[f32], dw: &mut [f32]) {
        let offs = g.offsets();
        let p = g.pixels();
        let img_bases: Vec<usize> = (0..p).map(|q| g.base(q)).collect();
        for n in 0..images {
            let xi = &x[n * g.in_image()..];
            let gi = &grad[n * p * g.o..(n + 1) * p * g.o];
            // 9c columns with c a multiple of 16 are whole tiles of 6 (`supported`).
            for k0 in (0..offs.len()).step_by(MR) {
                weight_tile(g, &img_bases, &offs[k0..k0 + MR], k0, xi, gi, dw);
            }
        }
    }

    /// Rows k0..k0+MR of dW (column entries at `offs` of every patch), all channels.
    #[inline(always)]
    unsafe fn weight_tile(g: &Geometry, img_bases: &[usize], offs: &[usize], k0: usize, x: &[f32], grad: &[f32], dw: &mut [f32]) {
        let (xp, o) = (x.as_ptr(), g.o);
        let offs: [usize; MR] = std::array::from_fn(|i| offs[i]);
        for n0 in (0..o).step_by(NR) {
            let mut acc = [[_mm256_setzero_ps(); 2]; MR];
            for (q, &base) in img_bases.iter().enumerate() {
                let gp = grad.as_ptr().add(q * o + n0);
                let (g0, g1) = (_mm256_loadu_ps(gp), _mm256_loadu_ps(gp.add(8)));
                for i in 0..MR {
                    let a = _mm256_broadcast_ss(&*xp.add(base + offs[i]));
                    acc[i][0] = _mm256_fmadd_ps(a, g0, acc[i][0]);
                    acc[i][1] = _mm256_fmadd_ps(a, g1, acc[i][1]);
                }
            }
            for (i, acc) in acc.iter().enumerate() {
                add_into(dw.as_mut_ptr().add((k0 + i) * o + n0), acc);
            }
        }
    }

    #[target_feature(enable = "avx2,fma")]
    pub unsafe fn input_grad(g: &Geometry, images: usize, grad: &[f32], wt: &[f32], dx: &mut [f32]) {
        let offs = g.offsets();
        let total = images * g.pixels();
        let mut q = 0;
        while q + MR <= total {
            input_tile::<MR>(g, &offs, bases(g, q), q, grad, wt, dx);
            q += MR;
        }
        for q in q..total {
            input_tile::<1>(g, &offs, bases(g, q), q, grad, wt, dx);
        }
    }

    /// Output pixels q..q+R: their gradient times Wᵀ, added onto their patches 16 columns at a
    /// time (16 consecutive columns are one run of the image when c is a multiple of 16).
    #[inline(always)]
    unsafe fn input_tile<const R: usize>(g: &Geometry, offs: &[usize], bases: [usize; R], q: usize, grad: &[f32], wt: &[f32], dx: &mut [f32]) {
        let (o, k) = (g.o, offs.len());
        let gp = grad.as_ptr();
        for k0 in (0..k).step_by(NR) {
            let mut acc = [[_mm256_setzero_ps(); 2]; R];
            let wp = wt.as_ptr().add(k0);
            for j in 0..o {
                let (w0, w1) = (_mm256_loadu_ps(wp.add(j * k)), _mm256_loadu_ps(wp.add(j * k + 8)));
                for i in 0..R {
                    let a = _mm256_broadcast_ss(&*gp.add((q + i) * o + j));
                    acc[i][0] = _mm256_fmadd_ps(a, w0, acc[i][0]);
                    acc[i][1] = _mm256_fmadd_ps(a, w1, acc[i][1]);
                }
            }
            for (i, acc) in acc.iter().enumerate() {
                add_into(dx.as_mut_ptr().add(bases[i] + offs[k0]), acc);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learning::blas::{self, Operand};
    use crate::learning::conv::{col2im_add, im2col};

    fn ramp(n: usize, s: f32) -> Vec<f32> {
        (0..n).map(|i| ((i * 37 % 11) as f32 - 5.0) * s).collect()
    }

    fn close(a: &[f32], b: &[f32], what: &str) {
        assert_eq!(a.len(), b.len(), "{what}: lengths");
        let worst = a.iter().zip(b).map(|(x, y)| (x - y).abs() / (1.0 + y.abs())).fold(0.0, f32::max);
        assert!(worst < 1e-5, "{what}: differs from im2col by {worst} (relative)");
    }

    /// Each kernel against the im2col products it replaces, on a shape with tile remainders
    /// (pixels, weight rows) and tiles that cross image rows and images.
    #[test]
    fn kernels_equal_the_im2col_products() {
        let geo = Geometry { h: 7, w: 7, c: 16, o: 32 };
        if !geo.supported() {
            eprintln!("no AVX2 + FMA here: direct convolution check skipped");
            return;
        }
        let (b, k, o) = (3, geo.k(), geo.o);
        let rows = b * geo.pixels();
        assert!(!rows.is_multiple_of(MR), "the test must leave a remainder of pixels");
        let (x, w, bias) = (ramp(b * geo.in_image(), 0.13), ramp(k * o, 0.07), ramp(o, 0.2));
        let cols = im2col(&x, b, geo.h, geo.w, geo.c);
        let mut want = vec![0.0f32; rows * o];
        blas::product(&mut want, o, rows, o, k, Operand { data: &cols, rs: k, cs: 1 }, Operand { data: &w, rs: o, cs: 1 }, false, 1);
        for (r, v) in want.iter_mut().enumerate() {
            *v = (*v + bias[r % o]).max(0.0);
        }
        let mut y = vec![0.0f32; rows * o];
        forward(&geo, b, &x, &w, &bias, true, &mut y);
        close(&y, &want, "y");

        let grad = ramp(rows * o, 0.11);
        let mut want_dw = vec![0.5f32; k * o];
        blas::product(&mut want_dw, o, k, o, rows, Operand { data: &cols, rs: 1, cs: k }, Operand { data: &grad, rs: o, cs: 1 }, true, 1);
        let (mut dw, mut db) = (vec![0.5f32; k * o], vec![0.25f32; o]);
        weight_grad(&geo, b, &x, &grad, &mut dw, &mut db);
        close(&dw, &want_dw, "dW");
        let want_db: Vec<f32> = (0..o).map(|j| 0.25 + (0..rows).map(|r| grad[r * o + j]).sum::<f32>()).collect();
        close(&db, &want_db, "db");

        let mut dcols = vec![0.0f32; rows * k];
        blas::product(&mut dcols, k, rows, k, o, Operand { data: &grad, rs: o, cs: 1 }, Operand { data: &w, rs: 1, cs: o }, false, 1);
        let mut want_dx = vec![0.0f32; x.len()];
        col2im_add(&dcols, b, geo.h, geo.w, geo.c, &mut want_dx);
        let mut dx = vec![0.0f32; x.len()];
        input_grad(&geo, b, &grad, &transpose(&w, k, o), &mut dx);
        close(&dx, &want_dx, "dx");
    }
}
