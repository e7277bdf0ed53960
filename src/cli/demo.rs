use super::{print_json, say};
use crate::config::Config;
use crate::task::action_box::ActionBox;
use crate::task::demo::{Demo, SynthSpec};
use crate::task::demo_format::ReleaseSource;
use crate::task::kernel::Kernel;
use anyhow::{Context, Result};
use rand::SeedableRng;
use serde_json::json;
use std::path::PathBuf;

#[derive(clap::Subcommand, Debug)]
pub enum What {
    /// Write the synthesized demonstration that configs/demos/ ships (500 Hz, RTDE columns).
    Synthesize {
        #[arg(long, default_value = "configs/demos/throw_demo.csv")]
        out: PathBuf,
        /// Joint noise (rad, standard deviation) to add, as a real recording has.
        #[arg(long, default_value_t = 0.0)]
        noise: f64,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// The motion to start from: underarm (shipped in configs/demos/throw_demo.csv) or
        /// overhand (configs/demos/overhand_high_release.csv).
        #[arg(long, default_value = "underarm")]
        preset: String,
        /// Start pose (6 comma-separated joint angles, rad) instead of the shipped one.
        #[arg(long, allow_hyphen_values = true)]
        start: Option<String>,
        /// End pose (6 comma-separated joint angles, rad) instead of the shipped one.
        #[arg(long, allow_hyphen_values = true)]
        end: Option<String>,
        /// Motion duration (s) and release time into the motion (s).
        #[arg(long)]
        duration: Option<f64>,
        #[arg(long)]
        release: Option<f64>,
    },
    /// Fit the kernel from the configured demonstration (a UR RTDE recording) and show what was
    /// read, the kernel and the action box. The options override the config's `demo` section.
    Kernel {
        /// The recording (default: the config's demo_file).
        #[arg(long)]
        file: Option<PathBuf>,
        /// Joint columns: actual_q (measured) or target_q (setpoints).
        #[arg(long, value_enum)]
        joints: Option<crate::task::demo_format::JointSource>,
        /// The release from this column (a gripper signal, high while holding unless
        /// --release-low-while-holding) ...
        #[arg(long, conflicts_with = "release_time")]
        release_column: Option<String>,
        /// ... or from this bit of that column (e.g. actual_digital_output_bits) ...
        #[arg(long, requires = "release_column")]
        release_bit: Option<u32>,
        #[arg(long)]
        release_low_while_holding: bool,
        /// ... or at this time (s after the first sample), known from notes.
        #[arg(long)]
        release_time: Option<f64>,
        #[arg(long)]
        json: bool,
    },
}

pub fn run(cfg: Config, what: What) -> Result<()> {
    match what {
        What::Synthesize { out, noise, seed, preset, start, end, duration, release } => {
            let mut spec = SynthSpec::preset(&preset)?;
            if let Some(s) = start {
                spec.start = parse_pose(&s)?;
            }
            if let Some(s) = end {
                spec.end = parse_pose(&s)?;
            }
            spec.duration = duration.unwrap_or(spec.duration);
            spec.release = release.unwrap_or(spec.release);
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let demo = spec.sample(noise, 0.0, &mut rng);
            let comment = format!(
                "SYNTHESIZED, not recorded: a kinesthetic demonstration cannot be recorded here.\n\
                 Made by `safethrow demo synthesize` (minimum-jerk move, {} s, release at {} s into the motion,\n\
                 {} s of rest before and after, {} Hz, noise {noise} rad). Columns as a UR RTDE recording\n\
                 (timestamp, actual_q_0..5 in rad, UR joint order) plus the gripper (1 closed, 0 open).",
                spec.duration, spec.release, spec.rest, spec.rate_hz
            );
            demo.write(&out, &comment)?;
            say!("wrote {} ({} samples)", out.display(), demo.t.len())?;
            Ok(())
        }
        What::Kernel { file, joints, release_column, release_bit, release_low_while_holding, release_time, json } => {
            let mut format = cfg.demo.clone();
            if let Some(j) = joints {
                format.joints = j;
            }
            let closed_when_high = !release_low_while_holding;
            if let Some(column) = release_column {
                format.release = match release_bit {
                    Some(bit) => ReleaseSource::Bit { column, bit, closed_when_high },
                    None => ReleaseSource::Column { column, closed_when_high },
                };
            } else if let Some(seconds) = release_time {
                format.release = ReleaseSource::Time { seconds };
            } else if release_low_while_holding {
                anyhow::bail!("--release-low-while-holding needs --release-column");
            }
            let path = Config::locate(&file.unwrap_or(cfg.demo_file.clone()));
            let (demo, read) = Demo::read_with(&path, &format)?;
            let kernel = Kernel::fit(&demo).with_context(|| format!("fitting the kernel from {}", path.display()))?;
            let action_box = ActionBox::new(&kernel, &cfg.action_box)?;
            let corners = [[-1.0; 4], [1.0; 4]].map(|a| action_box.params(&a));
            let [lo, hi] = corners;
            let (lo, hi) = (lo?, hi?);
            let v = json!({ "file": path, "read": read, "format": format, "demo": kernel.demo, "box_low": lo, "box_high": hi, "action_box": cfg.action_box });
            if json {
                print_json(&v)
            } else {
                say!("{}", serde_json::to_string_pretty(&v)?)?;
                Ok(())
            }
        }
    }
}

fn parse_pose(s: &str) -> Result<[f64; 6]> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>().map_err(|_| anyhow::anyhow!("pose component '{p}' is not a number")))
        .collect::<Result<_>>()?;
    v.try_into().map_err(|v: Vec<f64>| anyhow::anyhow!("a pose needs 6 joint angles, got {}", v.len()))
}
