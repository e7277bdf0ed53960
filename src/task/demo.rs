//! Kinesthetic demonstrations as UR's RTDE client records them (`rtde` package, `record.py` /
//! `csv_writer`): a header of output names with vector outputs expanded (`timestamp`,
//! `target_q_0..5`, `actual_q_0..5`, `actual_qd_*`, `actual_digital_output_bits`, …), one sample
//! per line, space-separated by default (comma and tab are detected too), extra columns ignored.
//! The joints come from `actual_q_*` (or `target_q_*`); the release from a gripper column, from one
//! bit of an integer output column, or from a time given by hand (`DemoFormat`, the config's `demo`
//! section). Lines starting with `#` are comments (the shipped demo says there that it was
//! synthesized). Timestamps are kept relative to the first sample (RTDE writes controller or Unix
//! time).
use super::demo_format::{DemoFormat, ReleaseSource};
use anyhow::{Context, Result, bail};
use rand::Rng;
use serde::Serialize;
use std::io::Write;
use std::path::Path;

#[derive(Debug, Clone, PartialEq)]
pub struct Demo {
    /// Seconds since the first sample.
    pub t: Vec<f64>,
    pub q: Vec<[f64; 6]>,
    /// 1 while the gripper holds the object, 0 once it has opened.
    pub gripper: Vec<f64>,
}

/// The field separator of a recording, detected from its header line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Delimiter {
    Comma,
    Tab,
    Space,
}

impl Delimiter {
    fn detect(header: &str) -> Self {
        if header.contains(',') {
            Delimiter::Comma
        } else if header.contains('\t') {
            Delimiter::Tab
        } else {
            Delimiter::Space
        }
    }

    fn split(self, line: &str) -> Vec<&str> {
        match self {
            Delimiter::Comma => line.split(',').map(str::trim).collect(),
            // RTDE's writer separates with one space; runs of blanks are tolerated.
            Delimiter::Tab | Delimiter::Space => line.split_whitespace().collect(),
        }
    }
}

/// What reading a recording found, for `safethrow demo kernel` to show.
#[derive(Debug, Clone, Serialize)]
pub struct ReadReport {
    pub delimiter: Delimiter,
    pub samples: usize,
    pub columns_found: usize,
    pub joint_columns: Vec<String>,
    pub release_from: String,
    /// Seconds after the first sample at which the gripper is first open.
    pub release_at: Option<f64>,
    pub duration: f64,
    /// The recording's first timestamp as written (shifted to 0 on reading).
    pub first_timestamp: f64,
}

const SHIPPED_HEADER: [&str; 8] =
    ["timestamp", "actual_q_0", "actual_q_1", "actual_q_2", "actual_q_3", "actual_q_4", "actual_q_5", "gripper"];

impl Demo {
    /// Reads a recording in the default layout (`actual_q`, a `gripper` column).
    pub fn read(path: &Path) -> Result<Self> {
        Ok(Self::read_with(path, &DemoFormat::default())?.0)
    }

    pub fn read_with(path: &Path, format: &DemoFormat) -> Result<(Self, ReadReport)> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read demonstration {}", path.display()))?;
        Self::parse_with(&text, format).with_context(|| format!("demonstration {}", path.display()))
    }

    pub fn parse(text: &str) -> Result<Self> {
        Ok(Self::parse_with(text, &DemoFormat::default())?.0)
    }

    pub fn parse_with(text: &str, format: &DemoFormat) -> Result<(Self, ReadReport)> {
        format.release.validate()?;
        let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
        let (_, header_line) = lines.next().context("no header line")?;
        let delimiter = Delimiter::detect(header_line);
        let header = delimiter.split(header_line);
        let found = || {
            let shown: Vec<&str> = header.iter().take(12).copied().collect();
            format!("{}{}", shown.join(", "), if header.len() > 12 { format!(", … ({} in all)", header.len()) } else { String::new() })
        };
        let column = |name: &str| {
            header.iter().position(|h| *h == name).with_context(|| format!("missing column '{name}' (found: {})", found()))
        };
        let joint_columns: Vec<String> = (0..6).map(|k| format!("{}_{k}", format.joints.prefix())).collect();
        let t_col = column("timestamp")?;
        let q_cols: Vec<usize> = joint_columns.iter().map(|c| column(c)).collect::<Result<_>>()?;
        let release_col = format.release.column().map(&column).transpose()?;
        let mut demo = Demo { t: Vec::new(), q: Vec::new(), gripper: Vec::new() };
        let mut first_timestamp = f64::NAN;
        for (index, line) in lines {
            let row = index + 1;
            let fields = delimiter.split(line);
            let value = |c: usize, name: &str| -> Result<f64> {
                let field = fields.get(c).copied().with_context(|| format!("line {row}: no value for '{name}' ({} fields, header has {})", fields.len(), header.len()))?;
                let v: f64 = field.parse().with_context(|| format!("line {row}: '{name}' = '{field}' is not a number"))?;
                if !v.is_finite() {
                    bail!("line {row}: '{name}' is not finite");
                }
                Ok(v)
            };
            let raw_t = value(t_col, "timestamp")?;
            if demo.t.is_empty() {
                first_timestamp = raw_t;
            }
            let t = raw_t - first_timestamp;
            if let Some(&prev) = demo.t.last()
                && t <= prev {
                    bail!("line {row}: timestamps must increase ({raw_t} after {})", prev + first_timestamp);
                }
            let mut q = [0.0; 6];
            for (k, (&c, name)) in q_cols.iter().zip(&joint_columns).enumerate() {
                q[k] = value(c, name)?;
            }
            let closed = match (&format.release, release_col) {
                (ReleaseSource::Column { column, closed_when_high }, Some(c)) => (value(c, column)? > 0.5) == *closed_when_high,
                (ReleaseSource::Bit { column, bit, closed_when_high }, Some(c)) => {
                    let v = value(c, column)?;
                    if v < 0.0 || v.fract() != 0.0 || v > u64::MAX as f64 {
                        bail!("line {row}: '{column}' = {v} is not an unsigned integer, so it has no bit {bit}");
                    }
                    (((v as u64) >> bit) & 1 == 1) == *closed_when_high
                }
                (ReleaseSource::Time { seconds }, _) => t < *seconds,
                _ => unreachable!("a column source always has its column"),
            };
            demo.t.push(t);
            demo.q.push(q);
            demo.gripper.push(if closed { 1.0 } else { 0.0 });
        }
        if demo.t.len() < 20 {
            bail!("only {} samples; a demonstration needs at least 20", demo.t.len());
        }
        let duration = *demo.t.last().expect("at least 20 samples");
        if let ReleaseSource::Time { seconds } = format.release
            && seconds >= duration {
                bail!("the release time {seconds} s lies after the recording's end ({duration:.3} s after its first sample)");
            }
        let release_at = demo.gripper.iter().position(|&g| g < 0.5).map(|i| demo.t[i]);
        match release_at {
            None => bail!("no release in the recording: {} never shows the gripper open", format.release.describe()),
            Some(_) if demo.gripper[0] < 0.5 => bail!("{} shows the gripper open from the first sample: is the polarity right?", format.release.describe()),
            Some(_) => {}
        }
        let report = ReadReport {
            delimiter,
            samples: demo.t.len(),
            columns_found: header.len(),
            joint_columns,
            release_from: format.release.describe(),
            release_at,
            duration,
            first_timestamp,
        };
        Ok((demo, report))
    }

    pub fn write(&self, path: &Path, comment: &str) -> Result<()> {
        let mut out = Vec::new();
        for line in comment.lines() {
            writeln!(out, "# {line}")?;
        }
        writeln!(out, "{}", SHIPPED_HEADER.join(","))?;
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
    /// The demonstration shipped in configs/demos/throw_demo.csv: an underarm swing in which
    /// shoulder lift and elbow both raise the arm by 1 rad while the pan sweeps slightly, released
    /// at mid-swing, where the hand is fastest. Its releases are low (0.35–0.75 m) and rise at
    /// 25–60°, so obstacles cut the arcs in flight (mjcf/README.md, "Demonstration").
    pub fn shipped() -> Self {
        let w = -std::f64::consts::FRAC_PI_2;
        Self {
            start: [-0.1, 0.9, 0.5, w, w, w],
            end: [0.1, -0.1, -0.5, w, w, w],
            duration: 0.9,
            release: 0.45,
            rest: 0.3,
            rate_hz: 500.0,
        }
    }

    /// The first shipped demonstration, kept as configs/demos/overhand_high_release.csv: an
    /// overhand throw in which lift and elbow extend the arm, released 2.1 m high almost
    /// horizontally, so the object stays above every obstacle until its last ~20 % of travel.
    pub fn overhand() -> Self {
        let w = -std::f64::consts::FRAC_PI_2;
        Self { start: [-0.1, -2.0, -1.5, w, w, w], end: [0.1, -1.45, -0.55, w, w, w], duration: 0.75, release: 0.525, ..Self::shipped() }
    }

    /// A named preset (`demo synthesize --preset`).
    pub fn preset(name: &str) -> Result<Self> {
        match name {
            "underarm" => Ok(Self::shipped()),
            "overhand" => Ok(Self::overhand()),
            other => bail!("unknown demonstration preset '{other}': use underarm (shipped) or overhand"),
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

/// Recordings laid out as UR's RTDE `record.py` writes them, made from a synthesized motion.
#[cfg(test)]
mod rtde_layouts {
    use super::*;
    use crate::task::demo_format::JointSource;
    use rand::SeedableRng;

    /// `demo` written with RTDE's columns: Unix timestamps, target_q (5 mrad ahead of actual_q),
    /// actual_q, actual_qd, the TCP pose, digital output bits (bit 3 = gripper closed, bit 0
    /// always set), robot mode; `sep` between fields.
    fn rtde_text(demo: &Demo, sep: &str) -> String {
        let mut cols = vec!["timestamp".to_string()];
        for name in ["target_q", "actual_q", "actual_qd", "actual_TCP_pose"] {
            cols.extend((0..6).map(|k| format!("{name}_{k}")));
        }
        cols.extend(["actual_digital_output_bits".to_string(), "robot_mode".to_string()]);
        let mut out = cols.join(sep) + "\n";
        for i in 0..demo.t.len() {
            let mut row = vec![format!("{:.6}", 1_765_700_000.25 + demo.t[i])];
            row.extend(demo.q[i].iter().map(|q| format!("{:.7}", q + 0.005)));
            row.extend(demo.q[i].iter().map(|q| format!("{q:.7}")));
            row.extend((0..6).map(|_| "0.0".to_string()));
            row.extend((0..6).map(|k| format!("{:.4}", 0.1 * k as f64)));
            let bits = 1 + if demo.gripper[i] > 0.5 { 8 } else { 0 };
            row.extend([bits.to_string(), "7".to_string()]);
            out += &(row.join(sep) + "\n");
        }
        out
    }

    fn synth() -> Demo {
        SynthSpec::shipped().sample(0.0, 0.0, &mut rand_chacha::ChaCha8Rng::seed_from_u64(3))
    }

    fn release_at(d: &Demo) -> f64 {
        d.t[d.gripper.iter().position(|&g| g < 0.5).unwrap()]
    }

    #[test]
    fn space_separated_with_the_release_in_an_output_bit() {
        let made = synth();
        let format = DemoFormat { release: ReleaseSource::Bit { column: "actual_digital_output_bits".into(), bit: 3, closed_when_high: true }, ..Default::default() };
        let (d, read) = Demo::parse_with(&rtde_text(&made, " "), &format).unwrap();
        assert_eq!(read.delimiter, Delimiter::Space);
        assert_eq!((read.samples, read.columns_found), (made.t.len(), 27));
        assert_eq!(d.t[0], 0.0, "timestamps are taken relative to the first sample");
        assert!((d.t[10] - made.t[10]).abs() < 1e-6);
        assert!((d.q[300][2] - made.q[300][2]).abs() < 1e-6, "actual_q, not target_q");
        // Unix timestamps keep ~0.2 µs after the shift to the first sample.
        assert!((release_at(&d) - release_at(&made)).abs() < 1e-6);
        assert!((read.release_at.unwrap() - release_at(&made)).abs() < 1e-6);
    }

    #[test]
    fn tab_separated_setpoints_and_a_low_while_holding_signal() {
        let made = synth();
        // Bit 3 read with the opposite polarity is "low while holding" of an inverted signal:
        // the same recording read through an inverted column must give the same release.
        let text = rtde_text(&made, "\t").replace("actual_digital_output_bits", "gripper_open");
        let mut text_inverted = String::new();
        for (i, line) in text.lines().enumerate() {
            if i == 0 {
                text_inverted += line;
            } else {
                let mut f: Vec<String> = line.split('\t').map(str::to_string).collect();
                let bits: u64 = f[25].parse().unwrap();
                f[25] = if bits & 8 == 8 { "0".into() } else { "1".into() };
                text_inverted += &f.join("\t");
            }
            text_inverted += "\n";
        }
        let format = DemoFormat { joints: JointSource::TargetQ, release: ReleaseSource::Column { column: "gripper_open".into(), closed_when_high: false } };
        let (d, read) = Demo::parse_with(&text_inverted, &format).unwrap();
        assert_eq!(read.delimiter, Delimiter::Tab);
        assert!((d.q[300][2] - (made.q[300][2] + 0.005)).abs() < 1e-6, "target_q read");
        assert!((release_at(&d) - release_at(&made)).abs() < 1e-6);
    }

    #[test]
    fn comma_separated_with_the_release_given_as_a_time() {
        let made = synth();
        let at = release_at(&made);
        let format = DemoFormat { release: ReleaseSource::Time { seconds: at }, ..Default::default() };
        let (d, read) = Demo::parse_with(&rtde_text(&made, ","), &format).unwrap();
        assert_eq!(read.delimiter, Delimiter::Comma);
        // A time by hand lands on the first sample at or after it: within one 2 ms sample.
        assert!((release_at(&d) - at).abs() <= 0.002 + 1e-6, "{}", release_at(&d));
        // The kernel fitted from it is the one fitted from the shipped layout, to a sample or two
        // (motion detection on Unix timestamps sees the 0.2 µs rounding at its threshold).
        let (a, b) = (crate::task::kernel::Kernel::fit(&d).unwrap().demo, crate::task::kernel::Kernel::fit(&made).unwrap().demo);
        assert!((a.release_time - b.release_time).abs() <= 0.004 + 1e-6 && (a.duration - b.duration).abs() <= 0.004 + 1e-6, "{a:?} {b:?}");
        assert!((a.pan_start - b.pan_start).abs() < 1e-5 && (a.pan_end - b.pan_end).abs() < 1e-5, "{a:?} {b:?}");
    }

    #[test]
    fn unusable_recordings_say_what_is_wrong() {
        let made = synth();
        let err = |text: &str, format: &DemoFormat| format!("{:#}", Demo::parse_with(text, format).unwrap_err());
        let bits = |bit| DemoFormat { release: ReleaseSource::Bit { column: "actual_digital_output_bits".into(), bit, closed_when_high: true }, ..Default::default() };
        let text = rtde_text(&made, " ");
        // The default layout wants a gripper column: the error lists what the file has.
        let e = err(&text, &DemoFormat::default());
        assert!(e.contains("missing column 'gripper'") && e.contains("found: timestamp, target_q_0"), "{e}");
        // Bit 0 never changes: no release.
        let e = err(&text, &bits(0));
        assert!(e.contains("no release") && e.contains("bit 0 of 'actual_digital_output_bits'"), "{e}");
        // Wrong polarity: open from the start.
        let e = err(&text, &DemoFormat { release: ReleaseSource::Bit { column: "actual_digital_output_bits".into(), bit: 3, closed_when_high: false }, ..Default::default() });
        assert!(e.contains("polarity"), "{e}");
        assert!(err(&text, &bits(64)).contains("bit 64 is out of range"));
        // Timestamps going backwards: the line is named.
        let mut lines: Vec<&str> = text.lines().collect();
        lines.swap(40, 41);
        let e = err(&lines.join("\n"), &bits(3));
        assert!(e.contains("line 42: timestamps must increase"), "{e}");
        let e = err(&text, &DemoFormat { release: ReleaseSource::Time { seconds: 99.0 }, ..Default::default() });
        assert!(e.contains("after the recording's end"), "{e}");
        let e = format!("{}", serde_json::from_str::<DemoFormat>(r#"{"release": {"source": "bit", "column": "x", "bti": 3, "closed_when_high": true}}"#).unwrap_err());
        assert!(e.contains("bti"), "{e}");
    }
}
