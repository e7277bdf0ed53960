//! Reading and rewriting a tensor's f32 storage where it lies: Adam's step and the Polyak
//! average touch every parameter on every update (2.4 M of them for the PFR networks), and as
//! tensor ops each would copy them out, allocate results and copy them back.
use anyhow::Result;
use candle_core::{CpuStorage, InplaceOp1, Layout, Storage, Tensor};
use std::sync::Mutex;

/// An error of ours in candle's terms (custom ops return candle's errors).
pub fn candle_err(e: anyhow::Error) -> candle_core::Error {
    candle_core::Error::Msg(e.to_string())
}

/// The f32 data of a contiguous storage (`what` names it in the error).
pub fn slice<'a>(s: &'a CpuStorage, l: &Layout, what: &str) -> candle_core::Result<&'a [f32]> {
    let CpuStorage::F32(v) = s else { candle_core::bail!("{what} must be f32") };
    let Some((a, b)) = l.contiguous_offsets() else { candle_core::bail!("{what} must be contiguous") };
    Ok(&v[a..b])
}

/// Runs `f` on the f32 data of a CPU tensor, without copying it if it is contiguous (for the
/// custom ops' backward passes, which speak candle's errors).
pub fn with_data<R>(t: &Tensor, f: impl FnOnce(&[f32]) -> candle_core::Result<R>) -> candle_core::Result<R> {
    let t = t.contiguous()?;
    let (storage, layout) = t.storage_and_layout();
    let Storage::Cpu(s) = &*storage else { candle_core::bail!("expected a tensor on the CPU") };
    f(slice(s, layout, "tensor")?)
}

/// `with_data` for an `f` that cannot fail.
pub fn read<R>(t: &Tensor, f: impl FnOnce(&[f32]) -> R) -> Result<R> {
    Ok(with_data(t, |v| Ok(f(v)))?)
}

struct Rewrite<F>(Mutex<Option<F>>);

impl<F: FnOnce(&mut [f32])> InplaceOp1 for Rewrite<F> {
    fn name(&self) -> &'static str {
        "rewrite_in_place"
    }

    fn cpu_fwd(&self, storage: &mut CpuStorage, layout: &Layout) -> candle_core::Result<()> {
        let CpuStorage::F32(v) = storage else { candle_core::bail!("expected an f32 tensor") };
        let Some((a, b)) = layout.contiguous_offsets() else { candle_core::bail!("expected a contiguous tensor") };
        if let Some(f) = self.0.lock().unwrap_or_else(|e| e.into_inner()).take() {
            f(&mut v[a..b]);
        }
        Ok(())
    }
}

/// Runs `f` on the f32 data of a contiguous CPU tensor, in place: every tensor sharing its
/// storage (a var's detached views) sees the change, as with `Var::set`.
pub fn rewrite(t: &Tensor, f: impl FnOnce(&mut [f32])) -> Result<()> {
    Ok(t.inplace_op1(&Rewrite(Mutex::new(Some(f))))?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{Device, Var};

    #[test]
    fn rewrites_reach_the_var_and_its_views() -> Result<()> {
        let var = Var::from_vec(vec![1.0f32, 2.0, 3.0], 3, &Device::Cpu)?;
        let view = var.as_detached_tensor();
        rewrite(var.as_tensor(), |v| v.iter_mut().for_each(|x| *x *= 10.0))?;
        assert_eq!(view.to_vec1::<f32>()?, [10.0, 20.0, 30.0]);
        assert_eq!(read(var.as_tensor(), |v| v.iter().sum::<f32>())?, 60.0);
        Ok(())
    }
}
