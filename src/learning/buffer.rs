//! The replay buffer: a ring of flat f32 rows (observation, action, reward, next observation,
//! done), overwriting the oldest once full, sampled uniformly with replacement as SB3 does.
use anyhow::{Result, ensure};
use candle_core::{Device, Tensor};
use rand::Rng;

pub struct ReplayBuffer {
    obs_dim: usize,
    act_dim: usize,
    capacity: usize,
    obs: Vec<f32>,
    next_obs: Vec<f32>,
    act: Vec<f32>,
    rew: Vec<f32>,
    done: Vec<f32>,
    /// Where the next transition goes.
    pos: usize,
    len: usize,
    /// Transitions ever added.
    pub added: u64,
}

/// One transition, borrowed.
pub struct Transition<'a> {
    pub obs: &'a [f32],
    pub act: &'a [f32],
    pub reward: f32,
    pub next_obs: &'a [f32],
    pub done: bool,
}

/// A sampled minibatch as tensors; `all_terminal` lets the losses skip the target networks.
pub struct Batch {
    pub obs: Tensor,
    pub act: Tensor,
    pub rew: Tensor,
    pub next_obs: Tensor,
    pub done: Tensor,
    pub all_terminal: bool,
}

impl ReplayBuffer {
    pub fn new(capacity: usize, obs_dim: usize, act_dim: usize) -> Result<Self> {
        ensure!(capacity > 0, "replay buffer capacity must be positive");
        Ok(Self {
            obs_dim,
            act_dim,
            capacity,
            obs: vec![0.0; capacity * obs_dim],
            next_obs: vec![0.0; capacity * obs_dim],
            act: vec![0.0; capacity * act_dim],
            rew: vec![0.0; capacity],
            done: vec![0.0; capacity],
            pos: 0,
            len: 0,
            added: 0,
        })
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    pub fn capacity(&self) -> usize {
        self.capacity
    }

    pub fn push(&mut self, t: &Transition) -> Result<()> {
        ensure!(t.obs.len() == self.obs_dim && t.next_obs.len() == self.obs_dim, "observation of {} values, buffer holds {}", t.obs.len(), self.obs_dim);
        ensure!(t.act.len() == self.act_dim, "action of {} values, buffer holds {}", t.act.len(), self.act_dim);
        let i = self.pos;
        self.obs[i * self.obs_dim..(i + 1) * self.obs_dim].copy_from_slice(t.obs);
        self.next_obs[i * self.obs_dim..(i + 1) * self.obs_dim].copy_from_slice(t.next_obs);
        self.act[i * self.act_dim..(i + 1) * self.act_dim].copy_from_slice(t.act);
        self.rew[i] = t.reward;
        self.done[i] = if t.done { 1.0 } else { 0.0 };
        self.pos = (self.pos + 1) % self.capacity;
        self.len = (self.len + 1).min(self.capacity);
        self.added += 1;
        Ok(())
    }

    /// The stored transition at slot i (0 ≤ i < len), in storage order.
    pub fn get(&self, i: usize) -> Transition<'_> {
        Transition {
            obs: &self.obs[i * self.obs_dim..(i + 1) * self.obs_dim],
            act: &self.act[i * self.act_dim..(i + 1) * self.act_dim],
            reward: self.rew[i],
            next_obs: &self.next_obs[i * self.obs_dim..(i + 1) * self.obs_dim],
            done: self.done[i] > 0.5,
        }
    }

    pub fn sample(&self, batch: usize, rng: &mut impl Rng) -> Result<Batch> {
        ensure!(!self.is_empty(), "cannot sample an empty replay buffer");
        let idx: Vec<usize> = (0..batch).map(|_| rng.gen_range(0..self.len)).collect();
        self.gather(&idx)
    }

    /// The rows `idx` as a batch.
    pub fn gather(&self, idx: &[usize]) -> Result<Batch> {
        let rows = |src: &[f32], w: usize| -> Vec<f32> { idx.iter().flat_map(|&i| src[i * w..(i + 1) * w].iter().copied()).collect() };
        let b = idx.len();
        let done = rows(&self.done, 1);
        let all_terminal = done.iter().all(|&d| d > 0.5);
        let dev = &Device::Cpu;
        Ok(Batch {
            obs: Tensor::from_vec(rows(&self.obs, self.obs_dim), (b, self.obs_dim), dev)?,
            act: Tensor::from_vec(rows(&self.act, self.act_dim), (b, self.act_dim), dev)?,
            rew: Tensor::from_vec(rows(&self.rew, 1), (b, 1), dev)?,
            next_obs: Tensor::from_vec(rows(&self.next_obs, self.obs_dim), (b, self.obs_dim), dev)?,
            done: Tensor::from_vec(done, (b, 1), dev)?,
            all_terminal,
        })
    }

    /// Contents for a checkpoint: (obs, act, rew, next_obs, done, [pos, len, added]).
    pub fn to_tensors(&self) -> Result<Vec<(&'static str, Tensor)>> {
        let dev = &Device::Cpu;
        let n = self.len;
        Ok(vec![
            ("buffer.obs", Tensor::from_slice(&self.obs[..n * self.obs_dim], (n, self.obs_dim), dev)?),
            ("buffer.next_obs", Tensor::from_slice(&self.next_obs[..n * self.obs_dim], (n, self.obs_dim), dev)?),
            ("buffer.act", Tensor::from_slice(&self.act[..n * self.act_dim], (n, self.act_dim), dev)?),
            ("buffer.rew", Tensor::from_slice(&self.rew[..n], n, dev)?),
            ("buffer.done", Tensor::from_slice(&self.done[..n], n, dev)?),
            // u64 counters as f64 keep every integer below 2^53 exact.
            ("buffer.counters", Tensor::new(&[self.pos as f64, self.len as f64, self.added as f64], dev)?),
        ])
    }

    pub fn from_tensors(capacity: usize, obs_dim: usize, act_dim: usize, get: impl Fn(&str) -> Result<Tensor>) -> Result<Self> {
        let mut b = Self::new(capacity, obs_dim, act_dim)?;
        let c = get("buffer.counters")?.to_vec1::<f64>()?;
        ensure!(c.len() == 3, "buffer counters malformed");
        let (pos, len) = (c[0] as usize, c[1] as usize);
        ensure!(len <= capacity && pos < capacity, "saved buffer ({len} rows) does not fit capacity {capacity}");
        let flat = |name: &str, w: usize| -> Result<Vec<f32>> {
            let v = get(name)?.flatten_all()?.to_vec1::<f32>()?;
            ensure!(v.len() == len * w, "{name} has {} values, expected {}", v.len(), len * w);
            Ok(v)
        };
        b.obs[..len * obs_dim].copy_from_slice(&flat("buffer.obs", obs_dim)?);
        b.next_obs[..len * obs_dim].copy_from_slice(&flat("buffer.next_obs", obs_dim)?);
        b.act[..len * act_dim].copy_from_slice(&flat("buffer.act", act_dim)?);
        b.rew[..len].copy_from_slice(&flat("buffer.rew", 1)?);
        b.done[..len].copy_from_slice(&flat("buffer.done", 1)?);
        b.pos = pos;
        b.len = len;
        b.added = c[2] as u64;
        Ok(b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn push(b: &mut ReplayBuffer, k: f32) {
        let o = [k, k + 0.5];
        b.push(&Transition { obs: &o, act: &[k], reward: k, next_obs: &o, done: true }).unwrap();
    }

    #[test]
    fn wraps_around_overwriting_the_oldest() {
        let mut b = ReplayBuffer::new(3, 2, 1).unwrap();
        for k in 0..5 {
            push(&mut b, k as f32);
        }
        assert_eq!(b.len(), 3);
        assert_eq!(b.added, 5);
        // Slots: 0 ← 3, 1 ← 4, 2 ← 2 (the oldest survivor).
        let rewards: Vec<f32> = (0..3).map(|i| b.get(i).reward).collect();
        assert_eq!(rewards, vec![3.0, 4.0, 2.0]);
        assert_eq!(b.get(1).obs, &[4.0, 4.5]);
        let batch = b.gather(&[2, 0]).unwrap();
        assert_eq!(batch.rew.flatten_all().unwrap().to_vec1::<f32>().unwrap(), vec![2.0, 3.0]);
        assert!(batch.all_terminal);
    }

    #[test]
    fn rejects_wrong_widths() {
        let mut b = ReplayBuffer::new(3, 2, 1).unwrap();
        let err = b.push(&Transition { obs: &[1.0], act: &[0.0], reward: 0.0, next_obs: &[1.0], done: true }).unwrap_err();
        assert!(err.to_string().contains("observation"));
    }

    #[test]
    fn checkpoint_round_trip() {
        let mut b = ReplayBuffer::new(4, 2, 1).unwrap();
        for k in 0..6 {
            push(&mut b, k as f32);
        }
        let saved: std::collections::HashMap<_, _> = b.to_tensors().unwrap().into_iter().collect();
        let r = ReplayBuffer::from_tensors(4, 2, 1, |n| Ok(saved[n].clone())).unwrap();
        assert_eq!((r.len(), r.pos, r.added), (b.len(), b.pos, b.added));
        for i in 0..4 {
            assert_eq!(r.get(i).obs, b.get(i).obs);
            assert_eq!(r.get(i).reward, b.get(i).reward);
        }
    }
}
