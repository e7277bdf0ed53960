//! `safethrow bench floor`: the arithmetic floor of one learner update. One real update is run
//! with every matrix product it makes recorded (shape, operand layout and the pieces it is made
//! in, `blas::record_products`); each distinct product is then timed alone, made the same way on
//! the same backend and thread count, best of many calls, and the floor is the sum over the
//! update's products. Beside it, the measured update (`bench learner`'s loop), so the ratio
//! says how far the rest of the update (element-wise ops, allocation, im2col copies, Adam, and
//! the products' cold caches) keeps it from the products alone. The products and the update
//! are timed in alternating rounds, as this VM's speed drifts by 10 % and more over a minute.
use super::bench_learner::{LearnerBench, LearnerTimer, random_terminal_buffer};
use crate::config::Config;
use crate::learning::agent::Agent;
use crate::learning::blas::{self, DirectConv, Operand, ProductShape, record_products};
use crate::learning::conv::{K, out_side, thread_ranges};
use crate::learning::conv_direct::{self, Geometry};
use crate::learning::net_spec::InputSpec;
use anyhow::Result;
use rand::{Rng, SeedableRng};
use serde::Serialize;
use std::collections::BTreeMap;
use std::time::Instant;

/// Each product is timed for at least this long (s) in each round, best call kept.
const TIME_PER_PRODUCT: f64 = 0.05;
/// Rounds of timing every product and then the update (`seconds / ROUNDS` each).
const ROUNDS: usize = 3;

#[derive(Debug, Clone, Serialize)]
pub struct ProductTime {
    pub shape: ProductShape,
    /// How many times two consecutive updates make this product (TD3 and DDPG-with-delay step
    /// the actor only every other update, so one update is half of two).
    pub count: usize,
    pub best_ms: f64,
    pub gflop_per_s: f64,
    /// The same product from bf16 operands (MKL's bf16 product; None where it is absent).
    pub best_bf16_ms: Option<f64>,
    /// Where the direct convolution kernel makes it: the same product through BLAS, made as the
    /// im2col path would (in its pieces), for comparison.
    pub blas_ms: Option<f64>,
}

#[derive(Debug, Clone, Serialize)]
pub struct FloorReport {
    pub algo: &'static str,
    pub input: InputSpec,
    pub batch_size: usize,
    pub blas: &'static str,
    pub threads: usize,
    pub products_per_update: usize,
    pub gflop_per_update: f64,
    /// Σ count × best time: the update if it were nothing but its products.
    pub floor_ms: f64,
    /// The same with every product from bf16 operands (MKL only): what mixed precision could reach.
    pub floor_bf16_ms: Option<f64>,
    /// The update's mean over the run, over the floor.
    pub measured_ms: f64,
    pub measured_over_floor: f64,
    /// Its fastest window over the floor: best time against best times.
    pub best_window_over_floor: f64,
    pub products: Vec<ProductTime>,
    pub learner: LearnerBench,
}

/// The products of one update on a random terminal batch (what training sees).
pub fn products_of_one_update(cfg: &Config, input: InputSpec) -> Result<Vec<ProductShape>> {
    let act_dim = 4;
    let mut agent = Agent::new(&cfg.learner, input, act_dim, 0)?;
    let batch_size = cfg.learner.batch_size();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
    let batch = random_terminal_buffer(input, act_dim, batch_size, &mut rng)?.sample(batch_size, &mut rng)?;
    // The first update may take paths later ones skip (TD3's delayed actor): record the second
    // and third, which together cover every path of a steady-state pair of updates, and halve.
    agent.update(&batch)?;
    let (r, mut shapes) = record_products(|| -> Result<()> {
        agent.update(&batch)?;
        agent.update(&batch)?;
        Ok(())
    });
    r?;
    shapes.sort();
    Ok(shapes)
}

/// Best time of `once` (ms), called for at least `TIME_PER_PRODUCT` after one warm-up call.
fn best_ms(mut once: impl FnMut() -> Result<()>) -> Result<f64> {
    once()?;
    let start = Instant::now();
    let mut best = f64::INFINITY;
    while start.elapsed().as_secs_f64() < TIME_PER_PRODUCT {
        let t = Instant::now();
        once()?;
        best = best.min(t.elapsed().as_secs_f64());
    }
    Ok(best * 1e3)
}

/// Best time of one product of this shape and layout (ms), made as the learner makes it: by the
/// direct convolution kernel, whole, or in its pieces shared over the threads; with `bf16`, from
/// bf16 operands (f32 accumulation; the bf16 convolutions go through im2col and MKL).
pub fn time_product(shape: &ProductShape, bf16: bool) -> Result<f64> {
    match shape.direct {
        Some(conv) if !bf16 => time_direct(shape, conv),
        _ => time_blas_product(shape, bf16),
    }
}

/// The direct kernel's pass for this product (forward, dW with the left operand transposed, dx
/// with the right one), on random images, one static share of them per thread.
fn time_direct(shape: &ProductShape, conv: DirectConv) -> Result<f64> {
    let DirectConv { h, w, c, threads } = conv;
    let (dw_pass, dx_pass) = (shape.lhs_transposed, shape.rhs_transposed);
    let (pixels, o) = if dw_pass { (shape.k, shape.n) } else if dx_pass { (shape.m, shape.k) } else { (shape.m, shape.n) };
    let geo = Geometry { h, w, c, o };
    let per_image = out_side(h) * out_side(w);
    let (images, k) = (pixels / per_image, K * K * c);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let mut random = |n: usize| -> Vec<f32> { (0..n).map(|_| rng.gen_range(-1.0..1.0)).collect() };
    let (x, wt, bias, grad) = (random(images * h * w * c), random(k * o), random(o), random(pixels * o));
    let shares = thread_ranges(images, threads);
    let mut outs: Vec<Vec<f32>> = shares.iter().map(|r| vec![0.0f32; if dx_pass { r.len() * h * w * c } else if dw_pass { k * o } else { r.len() * per_image * o }]).collect();
    let mut db = vec![vec![0.0f32; o]; threads];
    let t = best_ms(|| {
        rayon::scope(|s| {
            for ((r, out), db) in shares.iter().zip(&mut outs).zip(&mut db) {
                let (x, grad) = (&x[r.start * h * w * c..r.end * h * w * c], &grad[r.start * per_image * o..r.end * per_image * o]);
                let (geo, wt, bias, n) = (&geo, &wt, &bias, r.len());
                s.spawn(move |_| match (dw_pass, dx_pass) {
                    (true, _) => conv_direct::weight_grad(geo, n, x, grad, out, db),
                    (_, true) => conv_direct::input_grad(geo, n, grad, wt, out),
                    _ => conv_direct::forward(geo, n, x, wt, bias, true, out),
                });
            }
        });
        Ok(())
    })?;
    std::hint::black_box(&outs);
    Ok(t)
}

/// `time_product` through BLAS.
fn time_blas_product(shape: &ProductShape, bf16: bool) -> Result<f64> {
    let ProductShape { m, n, k, lhs_transposed, rhs_transposed, pieces, .. } = *shape;
    // One piece's shape: m is cut, or k when the left operand is transposed (dW, accumulated).
    let (pm, pk) = if pieces <= 1 { (m, k) } else if lhs_transposed { (m, k.div_ceil(pieces)) } else { (m.div_ceil(pieces), k) };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let a: Vec<f32> = (0..pm * pk).map(|_| rng.gen_range(-1.0..1.0)).collect();
    let b: Vec<f32> = (0..pk * n).map(|_| rng.gen_range(-1.0..1.0)).collect();
    let (a16, b16) = if bf16 { (blas::to_bf16(&a), blas::to_bf16(&b)) } else { (Vec::new(), Vec::new()) };
    let layout = |t: bool, rows: usize, cols: usize| if t { (1, rows) } else { (cols, 1) };
    let ((ars, acs), (brs, bcs)) = (layout(lhs_transposed, pm, pk), layout(rhs_transposed, pk, n));
    let threads = blas::threads().clamp(1, pieces.max(1));
    let mut dsts = vec![vec![0.0f32; pm * n]; threads];
    // One piece (or the whole product) on `threads` threads, accumulating for dW.
    let piece = |dst: &mut [f32], rows: usize, threads: usize| -> Result<()> {
        let acc = pieces > 1 && lhs_transposed;
        if bf16 {
            blas::product_bf16(dst, n, rows, n, pk, Operand { data: &a16, rs: ars, cs: acs }, Operand { data: &b16, rs: brs, cs: bcs }, acc, threads)
        } else {
            blas::product(dst, n, rows, n, pk, Operand { data: &a, rs: ars, cs: acs }, Operand { data: &b, rs: brs, cs: bcs }, acc, threads);
            Ok(())
        }
    };
    let once = || -> Result<()> {
        if pieces <= 1 {
            return piece(&mut dsts[0], m, blas::threads());
        }
        // Static shares, as the convolution gives each thread its images.
        let results = std::sync::Mutex::new(Vec::<Result<()>>::new());
        rayon::scope(|s| {
            for (t, dst) in dsts.iter_mut().enumerate() {
                let mine = (t + 1) * pieces / threads - t * pieces / threads;
                let (piece, results) = (&piece, &results);
                s.spawn(move |_| {
                    let r = (0..mine).try_for_each(|_| piece(dst, pm, 1));
                    results.lock().unwrap_or_else(|e| e.into_inner()).push(r);
                });
            }
        });
        results.into_inner().unwrap_or_else(|e| e.into_inner()).into_iter().collect()
    };
    let t = best_ms(once)?;
    std::hint::black_box(&dsts);
    Ok(t)
}

pub fn bench_floor(cfg: &Config, input: InputSpec, threads: usize, seconds: f64) -> Result<FloorReport> {
    crate::learning::denormals::flush_denormals_on_this_thread();
    let shapes = products_of_one_update(cfg, input)?;
    let mut counts: BTreeMap<ProductShape, usize> = BTreeMap::new();
    for s in &shapes {
        *counts.entry(*s).or_default() += 1;
    }
    let mut products: Vec<ProductTime> = counts
        .into_iter()
        .map(|(shape, count)| ProductTime { shape, count, best_ms: f64::INFINITY, gflop_per_s: 0.0, best_bf16_ms: None, blas_ms: None })
        .collect();
    // The machine's speed drifts over tens of seconds: rounds of every product, then the
    // update, sample both over the same span, and each product keeps its best call.
    let mut learner = LearnerTimer::new(cfg, input)?;
    let min = |a: Option<f64>, b: f64| Some(a.map_or(b, |a| a.min(b)));
    for _ in 0..ROUNDS {
        for p in &mut products {
            p.best_ms = p.best_ms.min(time_product(&p.shape, false)?);
            if blas::has_bf16() {
                p.best_bf16_ms = min(p.best_bf16_ms, time_product(&p.shape, true)?);
            }
            if p.shape.direct.is_some() {
                p.blas_ms = min(p.blas_ms, time_blas_product(&p.shape, false)?);
            }
        }
        learner.run(seconds / ROUNDS as f64)?;
    }
    for p in &mut products {
        p.gflop_per_s = p.shape.flops() / (p.best_ms * 1e6);
    }
    let learner = learner.report(threads);
    // Two updates were recorded: the per-update floor and FLOPs are half their sums.
    let floor_ms = products.iter().map(|p| p.count as f64 * p.best_ms).sum::<f64>() / 2.0;
    let floor_bf16_ms = products.iter().map(|p| p.best_bf16_ms.map(|t| p.count as f64 * t)).sum::<Option<f64>>().map(|t| t / 2.0);
    let gflop_per_update = products.iter().map(|p| p.count as f64 * p.shape.flops()).sum::<f64>() / 2.0 / 1e9;
    Ok(FloorReport {
        algo: cfg.learner.algo.name(),
        input,
        batch_size: cfg.learner.batch_size(),
        blas: crate::learning::blas::backend(),
        threads,
        products_per_update: shapes.len() / 2,
        gflop_per_update,
        floor_ms,
        floor_bf16_ms,
        measured_ms: learner.ms_per_update,
        measured_over_floor: learner.ms_per_update / floor_ms,
        best_window_over_floor: learner.best_window_ms / floor_ms,
        products,
        learner,
    })
}
