//! Kinesthetic demonstrations in the column layout of a UR RTDE recording:
//! `timestamp, actual_q_0 … actual_q_5, gripper` (gripper: 1 closed, 0 open). Lines starting
//! with `#` are comments (the shipped demo says there that it was synthesized).
use anyhow::{Context, Result, bail};
use rand::Rng;
use std::io::Write;
use std::path::Path;

#[derive(Debug, Clone, PartialEq)]
pub struct Demo {
    pub t: Vec<f64>,
    pub q: Vec<[f64; 6]>,
    pub gripper: Vec<f64>,
}

const HEADER: [&str; 8] =
    ["timestamp", "actual_q_0", "actual_q_1", "actual_q_2", "actual_q_3", "actual_q_4", "actual_q_5", "gripper"];

impl Demo {
    pub fn read(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read demonstration {}", path.display()))?;
        Self::parse(&text).with_context(|| format!("demonstration {}", path.display()))
    }

    pub fn parse(text: &str) -> Result<Self> {
        let mut reader = csv::ReaderBuilder::new().comment(Some(b'#')).trim(csv::Trim::All).from_reader(text.as_bytes());
        let header = reader.headers().context("no header line")?.clone();
        let column = |name: &str| {
            header.iter().position(|h| h == name).with_context(|| format!("missing column '{name}'"))
        };
        let cols: Vec<usize> = HEADER.iter().map(|h| column(h)).collect::<Result<_>>()?;
        let mut demo = Demo { t: Vec::new(), q: Vec::new(), gripper: Vec::new() };
        for (line, record) in reader.records().enumerate() {
            let record = record.with_context(|| format!("row {}", line + 2))?;
            let value = |c: usize| -> Result<f64> {
                let field = record.get(cols[c]).unwrap_or("");
                let v: f64 = field.parse().with_context(|| format!("row {}: '{field}' is not a number", line + 2))?;
                if !v.is_finite() {
                    bail!("row {}: {} is not finite", line + 2, HEADER[c]);
                }
                Ok(v)
            };
            let t = value(0)?;
            if let Some(&prev) = demo.t.last()
                && t <= prev {
                    bail!("row {}: timestamps must increase ({t} after {prev})", line + 2);
                }
            demo.t.push(t);
            demo.q.push([value(1)?, value(2)?, value(3)?, value(4)?, value(5)?, value(6)?]);
            demo.gripper.push(value(7)?);
        }
        if demo.t.len() < 20 {
            bail!("only {} samples; a demonstration needs at least 20", demo.t.len());
        }
        Ok(demo)
    }

    pub fn write(&self, path: &Path, comment: &str) -> Result<()> {
        let mut out = Vec::new();
        for line in comment.lines() {
            writeln!(out, "# {line}")?;
        }
        writeln!(out, "{}", HEADER.join(","))?;
        for i in 0..self.t.len() {
            let q = &self.q[i];
            writeln!(
                out,
                "{:.6},{:.7},{:.7},{:.7},{:.7},{:.7},{:.7},{}",
                self.t[i], q[0], q[1], q[2], q[3], q[4], q[5], self.gripper[i]
            )?;
        }
        std::fs::write(path, out).with_context(|| format!("cannot write {}", path.display()))
    }
}

/// How the synthesized demonstration is made: a minimum-jerk move from `start` to `end` over
/// `duration` seconds, the gripper opening at `release` seconds after the motion starts, with
/// `rest` seconds of stillness before and after (as a person holds the arm before and after).
#[derive(Debug, Clone)]
pub struct SynthSpec {
    pub start: [f64; 6],
    pub end: [f64; 6],
    pub duration: f64,
    pub release: f64,
    pub rest: f64,
    pub rate_hz: f64,
}

impl SynthSpec {
    /// The demonstration shipped in configs/demos/: an overhand throw in which shoulder lift and
    /// elbow extend the arm while the pan sweeps slightly.
    pub fn shipped() -> Self {
        let w = -std::f64::consts::FRAC_PI_2;
        Self {
            start: [-0.1, -2.0, -1.5, w, w, w],
            end: [0.1, -1.45, -0.55, w, w, w],
            duration: 0.75,
            release: 0.525,
            rest: 0.3,
            rate_hz: 500.0,
        }
    }

    /// Minimum-jerk phase s(τ) = 10τ³ − 15τ⁴ + 6τ⁵.
    pub fn phase(tau: f64) -> f64 {
        let t = tau.clamp(0.0, 1.0);
        t * t * t * (10.0 - 15.0 * t + 6.0 * t * t)
    }

    /// Samples the demonstration. `noise` adds Gaussian-like joint noise of that standard deviation
    /// (rad); `drop` removes each sample with that probability (RTDE packets get lost).
    pub fn sample(&self, noise: f64, drop: f64, rng: &mut impl Rng) -> Demo {
        let n = ((2.0 * self.rest + self.duration) * self.rate_hz).round() as usize + 1;
        let mut demo = Demo { t: Vec::new(), q: Vec::new(), gripper: Vec::new() };
        for i in 0..n {
            if i > 0 && i + 1 < n && rng.r#gen::<f64>() < drop {
                continue;
            }
            let t = i as f64 / self.rate_hz;
            let s = Self::phase((t - self.rest) / self.duration);
            let q = std::array::from_fn(|k| {
                // Sum of uniforms: cheap, bounded, close enough to Gaussian for sensor noise.
                let n: f64 = (0..4).map(|_| rng.r#gen::<f64>() - 0.5).sum::<f64>() * (3.0f64).sqrt();
                self.start[k] + (self.end[k] - self.start[k]) * s + noise * n
            });
            demo.t.push(t);
            demo.q.push(q);
            demo.gripper.push(if t - self.rest < self.release { 1.0 } else { 0.0 });
        }
        demo
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn write_then_read_round_trips() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let demo = SynthSpec::shipped().sample(0.0, 0.0, &mut rng);
        let dir = std::env::temp_dir().join(format!("safethrow-demo-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("d.csv");
        demo.write(&path, "synthesized\nfor a test").unwrap();
        let back = Demo::read(&path).unwrap();
        assert_eq!(back.t.len(), demo.t.len());
        assert!((back.q[300][2] - demo.q[300][2]).abs() < 1e-6);
    }

    #[test]
    fn corrupt_demo_names_the_problem() {
        let err = Demo::parse("timestamp,actual_q_0\n0,1\n").unwrap_err();
        assert!(format!("{err:#}").contains("missing column 'actual_q_1'"), "{err:#}");
        let mut text = String::from("timestamp,actual_q_0,actual_q_1,actual_q_2,actual_q_3,actual_q_4,actual_q_5,gripper\n");
        text.push_str("0,1,2,3,4,5,6,1\n0.002,1,2,x,4,5,6,1\n");
        let err = Demo::parse(&text).unwrap_err();
        assert!(format!("{err:#}").contains("'x' is not a number"), "{err:#}");
    }
}
