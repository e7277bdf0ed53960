use super::{print_json, say};
use crate::config::Config;
use crate::experiments::bench::{Workload, bench_env, read_workload};
use crate::experiments::fidelity::compare_timesteps;
use crate::task::objects::ObjectKind;
use anyhow::{Result, bail};

#[derive(clap::Args, Debug)]
pub struct LearnerArgs {
    #[arg(long, value_enum, default_value = "sac")]
    algo: crate::learning::hyperparams::Algo,
    #[arg(long, value_enum, default_value = "epr")]
    repr: crate::pipeline::settings::Repr,
    #[arg(long, default_value_t = 15)]
    grid: usize,
    /// EPR obstacle count (sets the input width).
    #[arg(long, default_value_t = 3)]
    obstacles: usize,
    /// Threads for the matrix arithmetic (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// The large products' operands (learner.precision).
    #[arg(long, value_enum, default_value = "f32")]
    precision: crate::learning::precision::Precision,
    #[arg(long, default_value_t = 10.0)]
    seconds: f64,
    #[arg(long)]
    json: bool,
}

/// The config, input layout and thread count a learner benchmark runs with.
fn learner_setup(mut cfg: Config, args: &LearnerArgs) -> Result<(Config, crate::learning::net_spec::InputSpec, usize)> {
    cfg.learner.algo = args.algo;
    cfg.learner.precision = args.precision;
    cfg.pfr.grid = args.grid;
    cfg.validate()?;
    if !(args.seconds > 0.0) {
        bail!("--seconds must be positive");
    }
    let threads = args.threads.unwrap_or_else(crate::pipeline::settings::default_workers).max(1);
    // SAFETY: set before any other thread of this process exists.
    unsafe { crate::learning::blas::set_learner_threads(threads) };
    let obstacles = crate::pipeline::settings::Obstacles::Fixed(args.obstacles);
    let input = crate::pipeline::learner_task::input_spec(&cfg, args.repr, obstacles)?;
    Ok((cfg, input, threads))
}

#[derive(clap::Subcommand, Debug)]
pub enum What {
    /// Throws per second of the environment.
    Env {
        #[arg(long, default_value_t = 1)]
        workers: usize,
        #[arg(long, default_value_t = 10.0)]
        seconds: f64,
        #[arg(long, default_value = "milk")]
        object: String,
        #[arg(long, default_value_t = 3)]
        obstacles: usize,
        /// Throw these (scene seed, action) pairs instead of random ones for --seconds: a CSV
        /// with a header and `scene_seed,a0,a1,a2,a3` rows (scripts/bench_python.py writes one).
        #[arg(long)]
        workload: Option<std::path::PathBuf>,
        #[arg(long)]
        json: bool,
    },
    /// Learner updates per second on synthetic batches of the real shapes.
    Learner(LearnerArgs),
    /// The arithmetic floor of one update: its matrix products, each timed alone, summed; and
    /// the measured update beside it.
    Floor(LearnerArgs),
    /// bf16 against f32 on the same batches of real throws: per-update losses and gradient
    /// norms, from the f32 learner's state each update and along bf16's own weights.
    Precision {
        #[arg(long, value_enum, default_value = "sac")]
        algo: crate::learning::hyperparams::Algo,
        #[arg(long, value_enum, default_value = "pfr")]
        repr: crate::pipeline::settings::Repr,
        #[arg(long, default_value_t = 15)]
        grid: usize,
        /// 0..=8, or `mixed` (PFR only).
        #[arg(long, default_value = "mixed")]
        obstacles: crate::pipeline::settings::Obstacles,
        #[arg(long, default_value_t = 1000)]
        updates: u64,
        /// Real throws in the buffer the batches come from.
        #[arg(long, default_value_t = 4096)]
        transitions: usize,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Threads for the matrix arithmetic (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Write every update's row here.
        #[arg(long)]
        csv: Option<std::path::PathBuf>,
        #[arg(long)]
        json: bool,
    },
    /// Impacts: objects dropped and thrown onto the basket floor and the floor, and real random
    /// throws, against penetration, rest, settling and rebound targets.
    Drop {
        /// Objects to test (comma-separated).
        #[arg(long, default_value = "milk,banana,coke_can,sneaker")]
        objects: String,
        /// Real random throws per object (0 obstacles).
        #[arg(long, default_value_t = 500)]
        episodes: usize,
        #[arg(long, default_value_t = 70_000)]
        seed: u64,
        /// Also print every drop (JSON only).
        #[arg(long)]
        all: bool,
        #[arg(long)]
        json: bool,
    },
    /// Where obstacles cut the arcs: random throws at random scenes, each first obstacle contact
    /// located as a fraction of the same throw's obstacle-free arc.
    Arcs {
        #[arg(long, default_value_t = 3)]
        obstacles: usize,
        #[arg(long, default_value_t = 400)]
        scenes: usize,
        #[arg(long, default_value_t = 50_000)]
        seed: u64,
        #[arg(long, default_value = "milk")]
        object: String,
        /// Threads (default: all cores).
        #[arg(long)]
        workers: Option<usize>,
        #[arg(long)]
        json: bool,
    },
    /// The fast path against the full simulation: the same seeded (scene, action) pairs both ways, per object and obstacle count; verdicts, final positions and every disagreement
    FastPath {
        #[arg(long, default_value_t = 2000)]
        pairs: usize,
        /// Comma-separated objects.
        #[arg(long, default_value = "milk,banana,coke_can,sneaker")]
        objects: String,
        /// Comma-separated obstacle counts.
        #[arg(long, default_value = "0,3,5")]
        obstacles: String,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        #[arg(long, default_value_t = 1)]
        workers: usize,
        /// Instead, the full simulation against itself at a timestep scaled by 1 + NUDGE (e.g.
        /// 1e-9): the floor of final-position differences any change to a throw's arithmetic meets
        #[arg(long)]
        nudge: Option<f64>,
        #[arg(long)]
        json: bool,
    },
    /// Physics fidelity of the configured timestep against a finer reference.
    Fidelity {
        /// Timestep to check (s); defaults to the config's.
        #[arg(long)]
        timestep: Option<f64>,
        #[arg(long, default_value_t = 0.001)]
        reference: f64,
        #[arg(long, default_value_t = 200)]
        throws: usize,
        #[arg(long, default_value_t = 500)]
        seed: u64,
        #[arg(long)]
        json: bool,
    },
}

pub fn run(cfg: Config, what: What) -> Result<()> {
    match what {
        What::Drop { objects, episodes, seed, all, json } => drop(&cfg, &objects, episodes, seed, all, json),
        What::Arcs { obstacles, scenes, seed, object, workers, json } => {
            if scenes == 0 || obstacles == 0 {
                bail!("--scenes and --obstacles must be at least 1");
            }
            let workers = workers.unwrap_or_else(crate::pipeline::settings::default_workers);
            let r = crate::experiments::arcs::arc_study(&cfg, object.parse()?, obstacles, scenes, seed, workers)?;
            if json {
                return print_json(&r);
            }
            let f = r.contact_fraction_p10_p25_p50_p75_p90;
            say!(
                "{} scenes, {} obstacles ({}): the object hit an obstacle in {} throws (the arm alone in {}); first contact at {:.2}/{:.2}/{:.2}/{:.2}/{:.2} (p10/25/50/75/90) of the obstacle-free arc, {:.3} before {:.0} %; contact height p50 {:.2} m",
                r.scenes, r.obstacles, r.object, r.object_hits, r.arm_only_hits, f[0], f[1], f[2], f[3], f[4], r.share_before_early,
                crate::experiments::arcs::EARLY * 100.0, r.contact_height_p10_p50_p90[1]
            )?;
            say!(
                "arcs: release height p10/50/90 {:.2}/{:.2}/{:.2} m, horizontal length {:.2}/{:.2}/{:.2} m, descent at first touch {:.0}/{:.0}/{:.0}° below horizontal",
                r.release_height_p10_p50_p90[0], r.release_height_p10_p50_p90[1], r.release_height_p10_p50_p90[2],
                r.arc_length_p10_p50_p90[0], r.arc_length_p10_p50_p90[1], r.arc_length_p10_p50_p90[2],
                r.descent_deg_p10_p50_p90[0], r.descent_deg_p10_p50_p90[1], r.descent_deg_p10_p50_p90[2]
            )?;
            let (v, a) = (r.release_speed_p10_p50_p90, r.release_angle_deg_p10_p50_p90);
            let (w, f) = (r.peak_joint_speed_p50_p99_max, r.peak_torque_fraction_p50_p99_max);
            say!(
                "release: speed p10/50/90 {:.2}/{:.2}/{:.2} m/s, angle {:.0}/{:.0}/{:.0}° above horizontal; UR5e limits: fastest joint p50/p99/max {:.2}/{:.2}/{:.2} rad/s of π, actuator force {:.2}/{:.2}/{:.2} of its limit, saturated in {:.3} of throws",
                v[0], v[1], v[2], a[0], a[1], a[2], w[0], w[1], w[2], f[0], f[1], f[2], r.saturated_share
            )?;
            Ok(())
        }
        What::Env { workers, seconds, object, obstacles, workload, json } => {
            if workers == 0 || !(seconds > 0.0) {
                bail!("--workers must be at least 1 and --seconds positive");
            }
            let list = workload.as_deref().map(read_workload).transpose()?;
            let workload = match &list {
                Some(l) => Workload::Fixed(l),
                None => Workload::Random { seconds },
            };
            let r = bench_env(&cfg, workers, workload, object.parse()?, obstacles)?;
            if json {
                print_json(&r)
            } else {
                say!(
                    "{} workers: {:.1} throws/s ({:.1} per worker), {:.0} sim steps/s, {:.0} steps per throw at dt {} s",
                    r.workers, r.throws_per_s, r.throws_per_s / r.workers as f64, r.sim_steps_per_s, r.mean_steps_per_throw, r.timestep
                )?;
                say!(
                    "{} random throws ({}, {} obstacles): success {:.3}, collision {:.3}, hand contact after release {:.3}, invalid {}",
                    r.throws, r.object, r.obstacles, r.success_rate, r.collision_rate, r.hand_contact_rate, r.invalid
                )?;
                if r.fast_path {
                    say!(
                        "fast path: {:.0} steps per throw in the full model ({:.0} of them without contact detection), {:.3} of throws went on with the object alone, {:.3} came back",
                        r.mean_full_steps_per_throw, r.mean_skipped_detections_per_throw, r.handoff_rate, r.fallback_rate
                    )?;
                } else {
                    say!("full simulation (sim.fast_path false)")?;
                }
                Ok(())
            }
        }
        What::Learner(args) => {
            let (cfg, input, threads) = learner_setup(cfg, &args)?;
            let r = crate::experiments::bench_learner::bench_learner(&cfg, input, threads, args.seconds)?;
            if args.json {
                print_json(&r)
            } else {
                say!(
                    "{} {:?} batch {}: {:.1} updates/s ({:.2} ms/update; median window {:.2}, best {:.2}) on {} threads, {} products; actor {} and critic {} parameters",
                    r.algo, r.input, r.batch_size, r.updates_per_s, r.ms_per_update, r.median_window_ms, r.best_window_ms, r.threads, r.blas, r.parameters_actor, r.parameters_critic
                )
            }
        }
        What::Precision { algo, repr, grid, obstacles, updates, transitions, seed, threads, csv, json } => {
            if updates == 0 || transitions == 0 {
                bail!("--updates and --transitions must be at least 1");
            }
            let mut cfg = cfg;
            cfg.learner.algo = algo;
            cfg.pfr.grid = grid;
            cfg.validate()?;
            let threads = threads.unwrap_or_else(crate::pipeline::settings::default_workers).max(1);
            // SAFETY: set before any other thread of this process exists.
            unsafe { crate::learning::blas::set_learner_threads(threads) };
            let (rows, r) = crate::experiments::bench_precision::compare_precisions(&cfg, repr, obstacles, crate::task::objects::ObjectKind::Milk, updates, transitions, seed)?;
            if let Some(path) = &csv {
                crate::pipeline::atomic_file::write_csv_rows(path, &rows)?;
            }
            if json {
                return print_json(&r);
            }
            let cpu = if r.cpu_bf16_instructions.is_empty() { "no bf16 instructions, so MKL emulates them: same rounding, no speed".to_string() } else { r.cpu_bf16_instructions.join(", ") };
            say!("{} {:?} batch {}, {} updates on {} real throws ({cpu})", r.algo, r.input, r.batch_size, r.updates, r.transitions)?;
            for (label, diffs) in [("bf16, from f32's state each update", &r.same_weights), ("bf16, along its own weights", &r.own_weights), ("f32 from a start one ulp away", &r.f32_nudged)] {
                say!("  |x − f32| / |f32|, x = {label} (median / p95 / max):")?;
                for d in diffs {
                    say!("    {:<17} {:.2e} / {:.2e} / {:.2e}", d.quantity, d.median, d.p95, d.max)?;
                }
            }
            Ok(())
        }
        What::Floor(args) => {
            let (cfg, input, threads) = learner_setup(cfg, &args)?;
            let r = crate::experiments::bench_floor::bench_floor(&cfg, input, threads, args.seconds)?;
            if args.json {
                return print_json(&r);
            }
            say!(
                "{} {:?} batch {} ({} products, {} threads): {} products of {:.2} GFLOP per update take {:.2} ms at best; the update takes {:.2} ms on average, {:.2}× its floor, and {:.2} ms in its best window, {:.2}×",
                r.algo, r.input, r.batch_size, r.blas, r.threads, r.products_per_update, r.gflop_per_update, r.floor_ms, r.measured_ms, r.measured_over_floor, r.learner.best_window_ms, r.best_window_over_floor
            )?;
            match r.floor_bf16_ms {
                Some(f) => say!("  from bf16 operands (MKL's bf16 product, f32 accumulation) the products would take {f:.2} ms")?,
                None => say!("  no bf16 floor: MKL's bf16 product is not loaded")?,
            }
            for p in &r.products {
                let s = &p.shape;
                let pieces = if s.pieces > 1 { format!(" in {} pieces", s.pieces) } else { String::new() };
                let bf16 = p.best_bf16_ms.map_or(String::new(), |t| format!(", bf16 {t:.3} ms"));
                let (pieces, via) = match (s.direct, p.blas_ms) {
                    (Some(d), Some(t)) => (String::new(), format!(" (direct 3×3 kernel on {}×{}×{} images, {} shares; through {} in {} pieces: {t:.3} ms)", d.h, d.w, d.c, d.threads, r.blas, s.pieces)),
                    _ => (pieces, String::new()),
                };
                say!(
                    "  {:>6} × {:>5} · {:>5} × {:>5}{}{}{pieces}: {:>2} in two updates, {:.3} ms, {:.0} GFLOP/s{bf16}{via}",
                    s.m, s.k, s.k, s.n, if s.lhs_transposed { " (lhs T)" } else { "" }, if s.rhs_transposed { " (rhs T)" } else { "" }, p.count, p.best_ms, p.gflop_per_s
                )?;
            }
            Ok(())
        }
        What::FastPath { pairs, objects, obstacles, seed, workers, nudge, json } => {
            if pairs == 0 {
                bail!("--pairs must be at least 1");
            }
            let objects = objects.split(',').map(|o| o.trim().parse()).collect::<Result<Vec<ObjectKind>>>()?;
            let counts = obstacles
                .split(',')
                .map(|c| c.trim().parse::<usize>().map_err(|_| anyhow::anyhow!("--obstacles: '{c}' is not a count")))
                .collect::<Result<Vec<_>>>()?;
            use crate::experiments::fast_path_check::{compare, fast_against_full, full_against_nudged};
            let sides = match nudge {
                None => fast_against_full(&cfg),
                Some(n) if n > 0.0 && n <= 1e-3 => full_against_nudged(&cfg, n),
                Some(n) => bail!("--nudge {n} must be in (0, 1e-3]: a difference far below the physics"),
            };
            let cells = compare(&sides, &objects, &counts, pairs, seed, workers)?;
            if json {
                print_json(&cells)
            } else {
                say!("{}", crate::experiments::fast_path_check::markdown(&cells))
            }
        }
        What::Fidelity { timestep, reference, throws, seed, json } => {
            let mut cfg = cfg;
            if let Some(dt) = timestep {
                cfg.sim.timestep = dt;
            }
            cfg.validate()?;
            if throws == 0 || !(reference > 0.0 && reference <= 0.01) {
                bail!("--throws must be at least 1 and --reference in (0, 0.01] s");
            }
            let r = compare_timesteps(&cfg, reference, throws, seed)?;
            if json {
                print_json(&r)
            } else {
                say!(
                    "timestep {} s vs {} s over {} throws: landed verdict agrees on {:.3}, landing difference median {:.4} m, p90 {:.4} m",
                    r.timestep, r.reference_timestep, r.throws, r.verdict_agreement, r.median_landing_difference, r.p90_landing_difference
                )?;
                Ok(())
            }
        }
    }
}

/// One object's drops, summarised: the worst value of each statistic and the failed checks.
#[derive(serde::Serialize)]
struct DropSummary {
    object: crate::task::objects::ObjectKind,
    drops: usize,
    failed: usize,
    max_penetration_over_bound: f64,
    max_rest_penetration: f64,
    through: usize,
    basket_max_time_to_rest: f64,
    basket_bounced_out: usize,
    rebound_range_stated: [f64; 2],
    /// Centric impacts (lying flat, straight down, ≤ 6 m/s), held to the stated range; and the
    /// rest (on an end or a corner, angled, or at 7 m/s).
    rebound_min_p10_p50_p90_max: [f64; 5],
    rebound_eccentric_min_p50_max: [f64; 3],
    max_rolled: f64,
    failures: Vec<String>,
}

fn drop(cfg: &Config, objects: &str, episodes: usize, seed: u64, all: bool, json: bool) -> Result<()> {
    use crate::experiments::drop::{Surface, drop_grid, episode_summary, rebound_range};
    let objects = crate::task::objects::parse_list(objects)?;
    let (mut summaries, mut episodes_out, mut every) = (Vec::new(), Vec::new(), Vec::new());
    for &object in &objects {
        let drops = drop_grid(cfg, object)?;
        let fold = |f: &dyn Fn(&crate::experiments::drop::DropResult) -> f64| drops.iter().map(f).filter(|v| v.is_finite()).fold(f64::NEG_INFINITY, f64::max);
        let rebounds: Vec<f64> = drops.iter().filter(|d| d.centric && d.stats.first_touch_horizontal).map(|d| d.stats.rebound_ratio).collect();
        let eccentric: Vec<f64> = drops.iter().filter(|d| !d.centric && d.stats.first_touch_horizontal).map(|d| d.stats.rebound_ratio).collect();
        let basket = |d: &&crate::experiments::drop::DropResult| d.surface == Surface::BasketFloor;
        summaries.push(DropSummary {
            object,
            drops: drops.len(),
            failed: drops.iter().filter(|d| !d.checks.all()).count(),
            max_penetration_over_bound: fold(&|d| d.stats.peak_penetration_ratio),
            max_rest_penetration: fold(&|d| d.stats.rest_penetration),
            through: drops.iter().filter(|d| d.through).count(),
            basket_max_time_to_rest: drops.iter().filter(basket).filter(|d| d.ended_in_basket).map(|d| d.stats.time_to_rest).fold(0.0, |a, b| if b.is_nan() { f64::INFINITY } else { a.max(b) }),
            basket_bounced_out: drops.iter().filter(basket).filter(|d| !d.ended_in_basket).count(),
            rebound_range_stated: rebound_range(object),
            rebound_min_p10_p50_p90_max: crate::pipeline::stats::percentiles(&rebounds, [0.0, 0.1, 0.5, 0.9, 1.0]),
            rebound_eccentric_min_p50_max: crate::pipeline::stats::percentiles(&eccentric, [0.0, 0.5, 1.0]),
            max_rolled: fold(&|d| d.stats.rolled),
            failures: drops
                .iter()
                .filter(|d| !d.checks.all())
                .map(|d| format!("{:?} {} m/s {}° {}: {:?}", d.surface, d.speed, d.angle_deg, d.orientation, d.checks))
                .collect(),
        });
        if episodes > 0 {
            episodes_out.push(episode_summary(cfg, object, episodes, seed)?);
        }
        if all {
            every.extend(drops);
        }
    }
    if json {
        return print_json(&serde_json::json!({ "timestep": cfg.sim.timestep, "drops": summaries, "episodes": episodes_out, "every_drop": every }));
    }
    for s in &summaries {
        say!(
            "{}: {} drops, {} failed; penetration ≤ {:.2}× a step's travel, resting ≤ {:.1} mm, {} through; basket: rest within {:.2} s, {} bounced out; rebound centric min/p10/p50/p90/max {:.2}/{:.2}/{:.2}/{:.2}/{:.2} (stated {:.2}–{:.2}), others min/p50/max {:.2}/{:.2}/{:.2}; rolled ≤ {:.2} m",
            s.object, s.drops, s.failed, s.max_penetration_over_bound, s.max_rest_penetration * 1e3, s.through, s.basket_max_time_to_rest,
            s.basket_bounced_out, s.rebound_min_p10_p50_p90_max[0], s.rebound_min_p10_p50_p90_max[1], s.rebound_min_p10_p50_p90_max[2], s.rebound_min_p10_p50_p90_max[3], s.rebound_min_p10_p50_p90_max[4], s.rebound_range_stated[0], s.rebound_range_stated[1], s.rebound_eccentric_min_p50_max[0], s.rebound_eccentric_min_p50_max[1], s.rebound_eccentric_min_p50_max[2], s.max_rolled
        )?;
        for f in &s.failures {
            say!("  failed: {f}")?;
        }
    }
    for e in &episodes_out {
        say!(
            "{} throws ({}): landed {}, time cap {:.3}, peak penetration {:.1} mm ({} over a step's travel), resting ≤ {:.1} mm, {} through the basket floor, {} slow to settle, rebound p10/50/90 {:.2}/{:.2}/{:.2} ({} measured), basket rest p50/p90/max {:.2}/{:.2}/{:.2} s, rolled p50/p90/max {:.3}/{:.3}/{:.3} m",
            e.throws, e.object, e.landed, e.time_cap_share, e.max_peak_penetration * 1e3, e.penetration_over_bound, e.max_rest_penetration * 1e3,
            e.through_basket_floor, e.slow_to_settle, e.rebound_ratio_p10_p50_p90[0], e.rebound_ratio_p10_p50_p90[1], e.rebound_ratio_p10_p50_p90[2],
            e.rebounds_measured, e.time_to_rest_in_basket_p50_p90_max[0], e.time_to_rest_in_basket_p50_p90_max[1],
            e.time_to_rest_in_basket_p50_p90_max[2], e.rolled_in_basket_p50_p90_max[0], e.rolled_in_basket_p50_p90_max[1], e.rolled_in_basket_p50_p90_max[2]
        )?;
    }
    Ok(())
}
