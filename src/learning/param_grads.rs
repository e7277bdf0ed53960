//! Parameter gradients written by the fused ops straight into buffers that live across updates.
//! candle's backward adds every gradient an op returns into a fresh zero tensor: for the PFR
//! networks' 2.4 M parameters that is, on every update, a new allocation (page faults for the
//! large ones), a memset and an add pass per parameter. With a backward run through
//! `ParamGrads::backward`, a fused op that meets one of its parameters writes the gradient here
//! instead (its product's output, or added with β = 1 when a parameter is met twice) and hands
//! candle nothing for it. The values are the same: 0 + g is g.
use anyhow::{Context, Result};
use candle_core::backprop::GradStore;
use candle_core::{Tensor, TensorId};
use std::cell::RefCell;

/// What a layer's backward on slices returns: its input's gradient (when asked), and its
/// weights' and bias's for candle (None where they landed in the buffers or are not wanted).
pub type LayerGrads = (Option<Vec<f32>>, Option<Tensor>, Option<Tensor>);

/// One buffer per parameter of a `ParamSet`, in its order.
#[derive(Default)]
pub struct ParamGrads {
    ids: Vec<TensorId>,
    bufs: Vec<Vec<f32>>,
    /// Which buffers the current backward wrote (the others hold an older update's values).
    written: Vec<bool>,
}

thread_local! {
    /// The buffers of the backward running on this thread, if it was started by `backward`.
    static ACTIVE: RefCell<Option<ParamGrads>> = const { RefCell::new(None) };
}

impl ParamGrads {
    pub fn new(vars: &[candle_core::Var]) -> Self {
        Self { ids: vars.iter().map(|v| v.as_tensor().id()).collect(), bufs: vars.iter().map(|v| vec![0.0; v.elem_count()]).collect(), written: vec![false; vars.len()] }
    }

    /// `loss.backward()`, with the gradients of these parameters that fused ops compute landing
    /// here; candle's store holds the rest (and none of what landed here).
    pub fn backward(&mut self, loss: &Tensor) -> Result<GradStore> {
        self.written.fill(false);
        let previous = ACTIVE.with(|a| a.borrow_mut().replace(std::mem::take(self)));
        let result = loss.backward();
        *self = ACTIVE.with(|a| std::mem::replace(&mut *a.borrow_mut(), previous)).context("parameter gradients lost during backward")?;
        Ok(result?)
    }

    /// The gradient of parameter `i` from the last backward, if a fused op wrote one.
    pub fn get(&self, i: usize) -> Option<&[f32]> {
        self.written.get(i).copied().unwrap_or(false).then(|| self.bufs[i].as_slice())
    }
}

/// For a fused op's backward: when a `ParamGrads::backward` is running on this thread and `w` is
/// one of its parameters, runs `f(buffer, accumulate)`, which must overwrite the buffer with the
/// gradient (accumulate false) or add it in (true), and returns true; else returns false and the
/// op returns the gradient to candle as usual.
pub fn write(w: &Tensor, f: impl FnOnce(&mut [f32], bool) -> candle_core::Result<()>) -> candle_core::Result<bool> {
    // The buffer is taken out while `f` runs: a product waiting on the learner pool may run
    // another learner's update on this thread (work stealing), whose backward installs its own
    // buffers and puts these back before `f` resumes.
    let taken = ACTIVE.with(|a| {
        let mut active = a.borrow_mut();
        let grads = active.as_mut()?;
        let i = grads.ids.iter().position(|id| *id == w.id())?;
        Some((i, std::mem::take(&mut grads.bufs[i]), grads.written[i]))
    });
    let Some((i, mut buf, accumulate)) = taken else { return Ok(false) };
    let result = if buf.len() == w.elem_count() {
        f(&mut buf, accumulate)
    } else {
        Err(candle_core::Error::Msg(format!("parameter gradient buffer of {} values for a tensor of {}", buf.len(), w.elem_count())))
    };
    ACTIVE.with(|a| {
        let mut active = a.borrow_mut();
        let grads = active.as_mut().ok_or_else(|| candle_core::Error::Msg("parameter gradients lost during backward".into()))?;
        grads.bufs[i] = buf;
        grads.written[i] = result.is_ok();
        Ok::<_, candle_core::Error>(())
    })?;
    result.map(|()| true)
}

/// `write` for a gradient already computed.
pub fn write_slice(w: &Tensor, g: &[f32]) -> candle_core::Result<bool> {
    write(w, |dst, accumulate| {
        if accumulate {
            super::wide::run(|| super::wide::add_assign(dst, g));
        } else {
            dst.copy_from_slice(g);
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learning::fused::LinearOp;
    use candle_core::{Device, Var};

    fn ramp(n: usize, s: f32) -> Vec<f32> {
        (0..n).map(|i| ((i * 37 % 11) as f32 - 5.0) * s).collect()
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
        let loss = |x: &Tensor| -> candle_core::Result<Tensor> {
            let h = x.apply_op3(w.as_tensor(), b.as_tensor(), op)?;
            (h.apply_op3(w.as_tensor(), b.as_tensor(), op)? * 0.5)?.sqr()?.sum_all()
        };
        let plain = loss(x.as_tensor())?.backward()?;
        let mut grads = ParamGrads::new(&[w.clone(), b.clone()]);
        let store = grads.backward(&loss(x.as_tensor())?)?;
        for (i, v) in [&w, &b].into_iter().enumerate() {
            let want = plain.get(v.as_tensor()).context("plain gradient")?.flatten_all()?.to_vec1::<f32>()?;
            assert_eq!(grads.get(i).context("buffer written")?, want.as_slice(), "parameter {i}");
            assert!(store.get(v.as_tensor()).is_none(), "parameter {i} also in candle's store");
        }
        let dx = |s: &GradStore| s.get(x.as_tensor()).map(|t| t.flatten_all().and_then(|t| t.to_vec1::<f32>()));
        assert_eq!(dx(&store).transpose()?, dx(&plain).transpose()?);
        // Outside `backward` nothing is captured.
        assert!(!write_slice(w.as_tensor(), &[0.0; 25])?);
        Ok(())
    }

    /// A whole backward of other parameters run on this thread while a write is under way (as a
    /// stolen update does while a product waits on the pool) lands in its own buffers and leaves
    /// the outer one to finish its write.
    #[test]
    fn a_backward_nested_in_a_write_keeps_both_apart() -> Result<()> {
        let dev = &Device::Cpu;
        let (outer_w, inner_w) = (Var::from_vec(vec![1.0f32; 4], (2, 2), dev)?, Var::from_vec(ramp(4, 0.3), (2, 2), dev)?);
        let b = Var::from_vec(vec![0.0f32; 2], 2, dev)?;
        let x = Tensor::from_vec(ramp(6, 0.5), (3, 2), dev)?;
        let inner_loss = x.apply_op3(inner_w.as_tensor(), b.as_tensor(), LinearOp { relu: false, bf16: false })?.sum_all()?;
        let want = inner_loss.backward()?.get(inner_w.as_tensor()).context("plain gradient")?.flatten_all()?.to_vec1::<f32>()?;
        let mut inner = ParamGrads::new(std::slice::from_ref(&inner_w));
        ACTIVE.with(|a| *a.borrow_mut() = Some(ParamGrads::new(std::slice::from_ref(&outer_w))));
        let wrote = write(outer_w.as_tensor(), |dst, _| {
            inner.backward(&inner_loss).map_err(|e| candle_core::Error::Msg(e.to_string()))?;
            dst.fill(7.0);
            Ok(())
        })?;
        let outer = ACTIVE.with(|a| a.borrow_mut().take()).context("outer buffers")?;
        assert!(wrote);
        assert_eq!(outer.get(0).context("outer written")?, [7.0; 4]);
        assert_eq!(inner.get(0).context("inner written")?, want.as_slice());
        Ok(())
    }
}
