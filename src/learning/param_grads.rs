//! Parameter gradients written by the fused ops straight into buffers that live across updates.
//! candle's backward adds every gradient an op returns into a fresh zero tensor: for the PFR
//! networks' 2.4 M parameters that is, on every update, a new allocation (page faults for the
//! large ones), a memset and an add pass per parameter. With a backward run through
//! `ParamGrads::backward`, a fused op that meets one of its parameters writes the gradient here
//! instead (its product's output, or added with β = 1 when a parameter is met twice) and hands
//! candle nothing for it. The values are the same: 0 + g is g.
//!
//! An optimizer may also step in the backward (`StepInBackward`): a gradient made in pieces
//! (`write_rows`: every f32 dense layer's weights, in one piece for the small ones and in ~31 for
//! the 1 M weights after the convolutions) is then stepped piece by piece as each is made, while
//! it is in cache, and never goes out to memory and back. Its buffer, zeroed by the product before
//! each piece is written (the first touch of 4 MB) and read again by the step, is not used at all.
//! The step is the same per element, so the bits are too.
//!
//! The buffers reach the ops through a `GradSink`, a value the parameter set owns and hands with
//! its live weights (`params::Weights`) to every op a forward builds from them; the optimizer
//! puts its buffers into the set's sink for the length of its backward (`backward_stepping`)
//! and takes them back after. An op built from detached weights, targets or snapshots carries
//! no sink and hands candle its gradients.
use super::{blas, tensor_storage};
use anyhow::Result;
use candle_core::backprop::GradStore;
use candle_core::{Tensor, TensorId};
use rayon::prelude::*;
use std::cell::RefCell;
use std::ops::Range;
use std::sync::{Arc, Mutex, MutexGuard};

/// What a layer's backward on slices returns: its input's gradient (when asked), and its
/// weights' and bias's for candle (None where they landed in the buffers or are not wanted).
pub type LayerGrads = (Option<Vec<f32>>, Option<Tensor>, Option<Tensor>);

/// An element-wise step θ, s₁, s₂ ← step(θ, s₁, s₂, g) over equal-length slices, which also
/// averages the stepped θ into a Polyak target when it is handed one.
pub type ElementStep = Arc<dyn Fn(&mut [f32], &mut [f32], &mut [f32], &[f32], Option<&mut [f32]>) + Send + Sync>;

/// An optimizer's element-wise step with two state values per element (Adam's moments), lent to
/// a backward so that it steps the parameters whose gradients come in pieces.
pub struct StepInBackward {
    pub step: ElementStep,
    /// Per parameter, in the set's order: its two state vectors.
    pub state: Vec<[Vec<f32>; 2]>,
    /// Per parameter, the Polyak target the step averages into, when this update averages.
    pub targets: Option<Vec<Tensor>>,
    /// Also copy each piece's gradient into the parameter's buffer (for `Adam::last_grads`: the
    /// fidelity test reads the gradients of the path training runs; the copy changes no step).
    pub record: bool,
}

/// One buffer per parameter of a `ParamSet`, in its order.
#[derive(Default)]
pub struct ParamGrads {
    ids: Vec<TensorId>,
    bufs: Vec<Vec<f32>>,
    /// Which buffers the current backward wrote (the others hold an older update's values).
    written: Vec<bool>,
    /// The optimizer's step while it is lent to the backward.
    stepping: Option<StepInBackward>,
    /// Which parameters the current backward stepped (their buffers stay unwritten).
    stepped: Vec<bool>,
}

/// Where the ops built from one parameter set's live weights put their gradients: the set's
/// optimizer's buffers while its backward runs, nothing otherwise (the ops then hand their
/// gradients to candle). Clones share the one slot.
#[derive(Clone, Default)]
pub struct GradSink(Arc<Mutex<Option<ParamGrads>>>);

impl GradSink {
    fn slot(&self) -> MutexGuard<'_, Option<ParamGrads>> {
        self.0.lock().unwrap_or_else(|e| e.into_inner())
    }
}

impl std::fmt::Debug for GradSink {
    /// Never waits: a sink printed from inside a write (the slot locked) shows as busy.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self.0.try_lock() {
            Ok(slot) if slot.is_some() => "GradSink(open)",
            Ok(_) => "GradSink(closed)",
            Err(_) => "GradSink(busy)",
        })
    }
}

impl ParamGrads {
    pub fn new(vars: &[candle_core::Var]) -> Self {
        let n = vars.len();
        Self { ids: vars.iter().map(|v| v.as_tensor().id()).collect(), bufs: vars.iter().map(|v| vec![0.0; v.elem_count()]).collect(), written: vec![false; n], stepping: None, stepped: vec![false; n] }
    }

    /// `loss.backward()`, with the gradients of these parameters that fused ops built with
    /// `sink` compute landing here; candle's store holds the rest (and none of what landed here).
    pub fn backward(&mut self, sink: &GradSink, loss: &Tensor) -> Result<GradStore> {
        self.backward_stepping(sink, loss, None).0
    }

    /// `backward`, with `stepping` lent to it: the parameters whose gradients come in pieces
    /// (`write_rows`) are stepped during it (`stepped`) and get no buffer. The step and its state
    /// come back whatever the backward's outcome.
    pub fn backward_stepping(&mut self, sink: &GradSink, loss: &Tensor, stepping: Option<StepInBackward>) -> (Result<GradStore>, Option<StepInBackward>) {
        let lent = stepping.is_some();
        {
            let mut slot = sink.slot();
            if slot.is_some() {
                return (Err(anyhow::anyhow!("a backward of these parameters is already running")), stepping);
            }
            self.written.fill(false);
            self.stepped.fill(false);
            self.stepping = stepping;
            *slot = Some(std::mem::take(self));
        }
        let result = loss.backward();
        let Some(back) = sink.slot().take() else {
            return (Err(anyhow::anyhow!("parameter gradients lost during backward")), None);
        };
        *self = back;
        let stepping = self.stepping.take();
        if lent && stepping.is_none() {
            return (Err(anyhow::anyhow!("the optimizer's state was lost during backward")), None);
        }
        (result.map_err(Into::into), stepping)
    }

    /// Whether the last backward stepped parameter `i` itself.
    pub fn stepped(&self, i: usize) -> bool {
        self.stepped.get(i).copied().unwrap_or(false)
    }

    /// The gradient of parameter `i` from the last backward, if a fused op wrote one.
    pub fn get(&self, i: usize) -> Option<&[f32]> {
        self.written.get(i).copied().unwrap_or(false).then(|| self.bufs[i].as_slice())
    }
}

/// For a fused op's backward: when the op's `sink` holds an optimizer's buffers (its backward
/// is running) and `w` is one of their parameters, runs `f(buffer, accumulate)`, which must
/// overwrite the buffer with the gradient (accumulate false) or add it in (true), and returns
/// true; else returns false and the op returns the gradient to candle as usual.
pub fn write(sink: Option<&GradSink>, w: &Tensor, f: impl FnOnce(&mut [f32], bool) -> candle_core::Result<()>) -> candle_core::Result<bool> {
    let Some(sink) = sink else { return Ok(false) };
    // The buffer is taken out while `f` runs, with the slot unlocked: a product waiting on the
    // learner pool may run another learner's update on this thread (work stealing), whose
    // backward opens its own sink.
    let taken = sink.slot().as_mut().and_then(|grads| {
        let i = grads.ids.iter().position(|id| *id == w.id())?;
        Some((i, std::mem::take(&mut grads.bufs[i]), grads.written[i], grads.stepped[i]))
    });
    let Some((i, mut buf, accumulate, stepped)) = taken else { return Ok(false) };
    let result = if stepped {
        Err(met_twice())
    } else if buf.len() == w.elem_count() {
        f(&mut buf, accumulate)
    } else {
        Err(candle_core::Error::Msg(format!("parameter gradient buffer of {} values for a tensor of {}", buf.len(), w.elem_count())))
    };
    {
        let mut slot = sink.slot();
        let grads = slot.as_mut().ok_or_else(lost)?;
        grads.bufs[i] = buf;
        grads.written[i] = result.is_ok();
    }
    result.map(|()| true)
}

fn lost() -> candle_core::Error {
    candle_core::Error::Msg("parameter gradients lost during backward".into())
}

/// A parameter stepped in the backward on one gradient cannot take another: none of the
/// networks reads one twice, and a network that did fails its first update (with that parameter
/// already stepped on its first gradient) instead of training on half its gradient.
fn met_twice() -> candle_core::Error {
    candle_core::Error::Msg("a parameter stepped in the backward met a second gradient (it must have one use)".into())
}

/// What `make` is handed for a piece: its output (overwrite, or add into when the bool says
/// so), which rows of the parameter it holds, and how many threads its product may use.
pub type MakePiece<'a> = dyn Fn(&mut [f32], Range<usize>, bool, usize) -> candle_core::Result<()> + Sync + 'a;

/// For a fused op that makes `w`'s gradient (rows of `row_len` values) in pieces of rows, from
/// `bounds[p]` to `bounds[p + 1]` (`blas::piece_bounds`): when the op's `sink` holds an
/// optimizer's buffers and `w` is one of their parameters, runs `make` on every piece (several
/// at once on the learner's threads) and returns true; else returns false, as `write`. With an
/// optimizer lent to the backward, each piece lands in a small buffer of this thread's and is
/// stepped at once; without, it lands in the parameter's buffer.
pub fn write_rows(sink: Option<&GradSink>, w: &Tensor, row_len: usize, bounds: &[usize], make: &MakePiece) -> candle_core::Result<bool> {
    let Some(sink) = sink else { return Ok(false) };
    let taken = sink.slot().as_mut().and_then(|grads| {
        let i = grads.ids.iter().position(|id| *id == w.id())?;
        let record = grads.stepping.as_ref().is_some_and(|s| s.record);
        let lent = grads.stepping.as_mut().map(|s| (s.step.clone(), std::mem::take(&mut s.state[i]), s.targets.as_ref().and_then(|t| t.get(i).cloned())));
        Some((i, std::mem::take(&mut grads.bufs[i]), grads.written[i] || grads.stepped[i], lent, record))
    });
    let Some((i, mut buf, met, mut lent, record)) = taken else { return Ok(false) };
    let n = w.elem_count();
    let result = if bounds.first() != Some(&0) || bounds.last().map(|b| b * row_len) != Some(n) || bounds.windows(2).any(|b| b[0] > b[1]) {
        Err(candle_core::Error::Msg(format!("gradient pieces {bounds:?} of {row_len}-value rows for a tensor of {n}")))
    } else {
        match &mut lent {
            Some(_) if met => Err(met_twice()),
            Some(_) if record && buf.len() != n => Err(candle_core::Error::Msg(format!("parameter gradient buffer of {} values for a tensor of {n}", buf.len()))),
            Some((step, [s1, s2], target)) if s1.len() == n && s2.len() == n && target.as_ref().is_none_or(|t| t.elem_count() == n) => {
                let copies = record.then(|| split(&mut buf, row_len, bounds));
                step_pieces(w, target.as_ref(), row_len, bounds, step, [s1, s2], copies, make)
            }
            Some(_) => Err(candle_core::Error::Msg(format!("optimizer state of the wrong size for a tensor of {n}"))),
            None if buf.len() == n => over_pieces(split(&mut buf, row_len, bounds), bounds, |rows, dst, threads| make(dst, rows, met, threads)),
            None => Err(candle_core::Error::Msg(format!("parameter gradient buffer of {} values for a tensor of {n}", buf.len()))),
        }
    };
    {
        let mut slot = sink.slot();
        let grads = slot.as_mut().ok_or_else(lost)?;
        grads.bufs[i] = buf;
        let stepped = lent.is_some();
        if let (Some((_, state, _)), Some(s)) = (lent, grads.stepping.as_mut()) {
            s.state[i] = state;
        }
        let done = if stepped { &mut grads.stepped } else { &mut grads.written };
        done[i] |= result.is_ok();
        if stepped && record {
            grads.written[i] |= result.is_ok();
        }
    }
    result.map(|()| true)
}

/// θ, s₁ and s₂ stepped piece by piece, each on its gradient as soon as `make` has made it (and
/// averaged into `target` when there is one; copied into `copies`, the gradient's pieces, when
/// it is recorded).
#[allow(clippy::too_many_arguments)]
fn step_pieces(w: &Tensor, target: Option<&Tensor>, row_len: usize, bounds: &[usize], step: &ElementStep, [s1, s2]: [&mut Vec<f32>; 2], copies: Option<Vec<&mut [f32]>>, make: &MakePiece) -> candle_core::Result<()> {
    let mut copies = copies.map(Vec::into_iter);
    let mut on = move |theta: &mut [f32], target: Option<&mut [f32]>| {
        let mut state = split(s1, row_len, bounds).into_iter().zip(split(s2, row_len, bounds));
        let mut targets = target.map(|t| split(t, row_len, bounds).into_iter());
        let pieces: Vec<_> = split(theta, row_len, bounds).into_iter().map(|t| (t, state.next(), targets.as_mut().and_then(Iterator::next), copies.as_mut().and_then(Iterator::next))).collect();
        over_pieces(pieces, bounds, |rows, (t, s, a, copy), threads| {
            let Some((s1, s2)) = s else { candle_core::bail!("optimizer state pieces missing") };
            let mut g = PIECE.with(RefCell::take);
            if g.len() < t.len() {
                g.resize(t.len(), 0.0);
            }
            let g_piece = &mut g[..t.len()];
            // β = 0: the product overwrites whatever an earlier piece left.
            let made = make(g_piece, rows, false, threads);
            if made.is_ok() {
                if let Some(copy) = copy {
                    copy.copy_from_slice(g_piece);
                }
                step(t, s1, s2, g_piece, a);
            }
            PIECE.with(|p| p.replace(g));
            made
        })
    };
    let mut result = Ok(());
    let rewritten = match target {
        Some(target) => tensor_storage::rewrite(w, |theta| {
            let inner = tensor_storage::rewrite(target, |a| result = on(theta, Some(a)));
            if let Err(e) = inner {
                result = Err(tensor_storage::candle_err(e));
            }
        }),
        None => tensor_storage::rewrite(w, |theta| result = on(theta, None)),
    };
    rewritten.map_err(tensor_storage::candle_err)?;
    result
}

thread_local! {
    /// The buffer a piece's gradient is made in before it is stepped (a few hundred KB, in L2).
    static PIECE: RefCell<Vec<f32>> = const { RefCell::new(Vec::new()) };
}

/// `v` cut where `bounds` (in rows of `row_len`) says.
fn split<'a>(mut v: &'a mut [f32], row_len: usize, bounds: &[usize]) -> Vec<&'a mut [f32]> {
    bounds
        .windows(2)
        .map(|b| {
            let (piece, rest) = std::mem::take(&mut v).split_at_mut((b[1] - b[0]) * row_len);
            v = rest;
            piece
        })
        .collect()
}

/// `run(rows, piece, threads)` on every piece: one at a time with all the learner's threads when
/// there is a single piece or a single thread, else the pieces spread over the threads, one
/// thread each.
fn over_pieces<T: Send>(pieces: Vec<T>, bounds: &[usize], run: impl Fn(Range<usize>, T, usize) -> candle_core::Result<()> + Sync) -> candle_core::Result<()> {
    let threads = blas::threads();
    let rows = |p: usize| bounds[p]..bounds[p + 1];
    if pieces.len() > 1 && threads > 1 {
        pieces.into_par_iter().enumerate().try_for_each(|(p, piece)| run(rows(p), piece, 1))
    } else {
        pieces.into_iter().enumerate().try_for_each(|(p, piece)| run(rows(p), piece, threads))
    }
}

/// `write` for a gradient already computed.
pub fn write_slice(sink: Option<&GradSink>, w: &Tensor, g: &[f32]) -> candle_core::Result<bool> {
    write(sink, w, |dst, accumulate| {
        if accumulate {
            super::vector_loops::run(|| super::vector_loops::add_assign(dst, g));
        } else {
            dst.copy_from_slice(g);
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use anyhow::Context;
    use crate::learning::chain::{ChainOp, Layer};
    use crate::learning::dense::LinearOp;
    use candle_core::{Device, Var};

    fn ramp(n: usize, s: f32) -> Vec<f32> {
        (0..n).map(|i| ((i * 37 % 11) as f32 - 5.0) * s).collect()
    }

    /// One dense layer as the networks build it: a chain of one, with its parameters' sink.
    fn dense(x: &Tensor, w: &Var, b: &Var, relu: bool, sink: &GradSink) -> candle_core::Result<Tensor> {
        x.apply_op3(w.as_tensor(), b.as_tensor(), ChainOp::new(vec![Layer::Dense(LinearOp { relu, bf16: false })], Vec::new(), Some(sink.clone()))?)
    }

    /// Through the buffers, a fused layer's weights get the gradient candle's store gives them
    /// (bit for bit), a weight used twice gets both uses summed, and the store keeps only what
    /// no fused op wrote here (the input's gradient).
    #[test]
    fn buffers_receive_what_the_store_would() -> Result<()> {
        let dev = &Device::Cpu;
        let x = Var::from_vec(ramp(6 * 5, 0.1), (6, 5), dev)?;
        let w = Var::from_vec(ramp(5 * 5, 0.07), (5, 5), dev)?;
        let b = Var::from_vec(ramp(5, 0.2), 5, dev)?;
        let op = LinearOp { relu: true, bf16: false };
        // Twice through the same layer: W and b are met twice.
        let plain = {
            let h = x.as_tensor().apply_op3(w.as_tensor(), b.as_tensor(), op)?;
            (h.apply_op3(w.as_tensor(), b.as_tensor(), op)? * 0.5)?.sqr()?.sum_all()?.backward()?
        };
        let sink = GradSink::default();
        let loss = (dense(&dense(x.as_tensor(), &w, &b, true, &sink)?, &w, &b, true, &sink)? * 0.5)?.sqr()?.sum_all()?;
        let mut grads = ParamGrads::new(&[w.clone(), b.clone()]);
        let store = grads.backward(&sink, &loss)?;
        for (i, v) in [&w, &b].into_iter().enumerate() {
            let want = plain.get(v.as_tensor()).context("plain gradient")?.flatten_all()?.to_vec1::<f32>()?;
            assert_eq!(grads.get(i).context("buffer written")?, want.as_slice(), "parameter {i}");
            assert!(store.get(v.as_tensor()).is_none(), "parameter {i} also in candle's store");
        }
        let dx = |s: &GradStore| s.get(x.as_tensor()).map(|t| t.flatten_all().and_then(|t| t.to_vec1::<f32>()));
        assert_eq!(dx(&store).transpose()?, dx(&plain).transpose()?);
        // Outside `backward` the sink holds nothing, and an op without one never captures.
        assert!(!write_slice(Some(&sink), w.as_tensor(), &[0.0; 25])?);
        assert!(!write_slice(None, w.as_tensor(), &[0.0; 25])?);
        Ok(())
    }

    /// A whole backward of other parameters run while a write is under way (as a stolen update
    /// does while a product waits on the pool) lands in its own sink's buffers and leaves the
    /// outer one to finish its write; a second backward into a sink already open is refused.
    #[test]
    fn a_backward_nested_in_a_write_keeps_both_apart() -> Result<()> {
        let dev = &Device::Cpu;
        let (outer_w, inner_w) = (Var::from_vec(vec![1.0f32; 4], (2, 2), dev)?, Var::from_vec(ramp(4, 0.3), (2, 2), dev)?);
        let b = Var::from_vec(vec![0.0f32; 2], 2, dev)?;
        let x = Tensor::from_vec(ramp(6, 0.5), (3, 2), dev)?;
        let inner_sink = GradSink::default();
        let inner_loss = dense(&x, &inner_w, &b, false, &inner_sink)?.sum_all()?;
        let want = x.apply_op3(inner_w.as_tensor(), b.as_tensor(), LinearOp { relu: false, bf16: false })?.sum_all()?.backward()?;
        let want = want.get(inner_w.as_tensor()).context("plain gradient")?.flatten_all()?.to_vec1::<f32>()?;
        let mut inner = ParamGrads::new(std::slice::from_ref(&inner_w));
        let outer_sink = GradSink::default();
        *outer_sink.slot() = Some(ParamGrads::new(std::slice::from_ref(&outer_w)));
        let mut again = ParamGrads::new(std::slice::from_ref(&outer_w));
        let wrote = write(Some(&outer_sink), outer_w.as_tensor(), |dst, _| {
            inner.backward(&inner_sink, &inner_loss).map_err(|e| candle_core::Error::Msg(e.to_string()))?;
            let refused = again.backward(&outer_sink, &inner_loss).err().map(|e| e.to_string()).unwrap_or_default();
            assert!(refused.contains("already running"), "{refused}");
            dst.fill(7.0);
            Ok(())
        })?;
        let outer = outer_sink.slot().take().context("outer buffers")?;
        assert!(wrote);
        assert_eq!(outer.get(0).context("outer written")?, [7.0; 4]);
        assert_eq!(inner.get(0).context("inner written")?, want.as_slice());
        Ok(())
    }
}
