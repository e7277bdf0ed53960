//! The sweep's spec, status, plan and collect on small sweeps.
use crate::config::Config;
use crate::pipeline::settings::Repr;
use crate::task::objects::ObjectKind;
use anyhow::Result;
use std::path::Path;
use super::*;

fn spec(json: &str) -> Result<SweepSpec> {
    let s: SweepSpec = serde_json::from_str(json).map_err(|e| anyhow::anyhow!("{e}"))?;
    s.validate()?;
    Ok(s)
}

const SMALL: &str = r#"{"name": "t", "out": "OUT", "algorithms": ["sac", "td3"], "objects": ["milk"],
    "epr": {"train_obstacles": ["0", "3"], "steps": 200, "seeds": [0, 1]},
    "pfr": {"grids": [10], "train_obstacles": ["mixed"], "steps": 300, "seeds": [0, 1], "seeds_by_algorithm": {"td3": [0]}},
    "evaluation": {"objects": ["milk", "banana"], "obstacles": [0, 3], "episodes": 20},
    "validation_seed": 900000000, "test_seed": 800000000}"#;

#[test]
fn cells_expand_with_stable_ids() {
    let s = spec(SMALL).unwrap();
    let cells = s.cells();
    let ids: Vec<&str> = cells.iter().map(|c| c.id.as_str()).collect();
    // SAC: 2 EPR counts × 2 seeds + 2 PFR seeds; TD3: 4 EPR + 1 PFR (its own seeds).
    assert_eq!(cells.len(), 11, "{ids:?}");
    assert!(ids.contains(&"sac-pfr10-kmixed-milk-s1") && ids.contains(&"td3-epr-k3-milk-s0") && !ids.contains(&"td3-pfr10-kmixed-milk-s1"));
    // An EPR policy is evaluated at its own count only; PFR at every count.
    let epr3 = cells.iter().find(|c| c.id == "sac-epr-k3-milk-s0").unwrap();
    assert_eq!(epr3.evaluation, vec![(ObjectKind::Milk, 3), (ObjectKind::Banana, 3)]);
    assert_eq!(cells.iter().find(|c| c.id == "sac-pfr10-kmixed-milk-s0").unwrap().evaluation.len(), 4);
    // Adding a seed adds cells and changes no other cell's id or hash.
    let more = spec(&SMALL.replace(r#""seeds": [0, 1]},"#, r#""seeds": [0, 1, 2]},"#)).unwrap();
    for c in &cells {
        let again = more.cells().into_iter().find(|d| d.id == c.id).expect("still there");
        assert_eq!(s.cell_hash(c).unwrap(), more.cell_hash(&again).unwrap(), "{}", c.id);
    }
    assert_eq!(more.cells().len(), 15, "a third EPR seed adds 2 counts × 2 algorithms");
}

#[test]
fn a_grid_can_have_its_own_budget() {
    let two_grids = SMALL.replace(r#""grids": [10]"#, r#""grids": [10, 30], "steps_by_grid": {"30": 120}"#);
    let s = spec(&two_grids).unwrap();
    let steps = |id: &str| s.cells().into_iter().find(|c| c.id == id).unwrap().steps;
    assert_eq!((steps("sac-pfr10-kmixed-milk-s0"), steps("sac-pfr30-kmixed-milk-s0")), (300, 120));
    let err = spec(&SMALL.replace(r#""grids": [10]"#, r#""grids": [10], "steps_by_grid": {"20": 120}"#)).unwrap_err().to_string();
    assert!(err.contains("pfr.steps_by_grid names grid 20"), "{err}");
}

#[test]
fn a_changed_setting_changes_the_hash() {
    let s = spec(SMALL).unwrap();
    let c = &s.cells()[0];
    let other = spec(&SMALL.replace(r#""episodes": 20"#, r#""episodes": 30"#)).unwrap();
    assert_ne!(s.cell_hash(c).unwrap(), other.cell_hash(&other.cells()[0]).unwrap());
    let longer = spec(&SMALL.replace(r#""steps": 200"#, r#""steps": 400"#)).unwrap();
    assert_ne!(s.cell_hash(c).unwrap(), longer.cell_hash(&longer.cells()[0]).unwrap());
}

#[test]
fn a_changed_demonstration_under_the_same_name_changes_the_hash() {
    let dir = std::env::temp_dir().join(format!("safethrow-hash-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let demo = dir.join("demo.csv");
    let base = dir.join("base.json");
    std::fs::write(&base, format!(r#"{{"demo_file": "{}"}}"#, demo.display())).unwrap();
    let s = spec(&SMALL.replace(r#""name": "t","#, &format!(r#""name": "t", "base_config": "{}","#, base.display()))).unwrap();
    let c = &s.cells()[0];
    std::fs::copy(Config::locate(Path::new("configs/demos/throw_demo.csv")), &demo).unwrap();
    let before = s.cell_hash(c).unwrap();
    std::fs::copy(Config::locate(Path::new("configs/demos/overhand_high_release.csv")), &demo).unwrap();
    let after = s.cell_hash(c).unwrap();
    std::fs::remove_dir_all(&dir).ok();
    assert_ne!(before, after);
}

/// What rides beside the PFR grid decides PFR cells only: old PFR cells become stale, EPR
/// cells (made before the key existed) keep their hashes.
#[test]
fn the_pfr_state_changes_pfr_hashes_only() {
    let dir = std::env::temp_dir().join(format!("safethrow-hash-pfr-state-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let base = dir.join("base.json");
    std::fs::write(&base, r#"{"pfr": {"state": "kernel_object"}}"#).unwrap();
    let s = spec(SMALL).unwrap();
    let old = spec(&SMALL.replace(r#""name": "t","#, &format!(r#""name": "t", "base_config": "{}","#, base.display()))).unwrap();
    for (now, before) in s.cells().iter().zip(old.cells()) {
        let (a, b) = (s.cell_hash(now).unwrap(), old.cell_hash(&before).unwrap());
        match now.repr {
            Repr::Epr => assert_eq!(a, b, "{}", now.id),
            Repr::Pfr => assert_ne!(a, b, "{}", now.id),
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// Threads decide speed, not results: a base config with another thread plan gives the same
/// hashes (so `sweep run --learner-threads` leaves finished cells done).
#[test]
fn the_thread_plan_is_not_part_of_the_hash() {
    let dir = std::env::temp_dir().join(format!("safethrow-hash-threads-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let base = dir.join("base.json");
    std::fs::write(&base, r#"{"train": {"workers": 1, "learner_threads": 2, "oversubscribe": true}}"#).unwrap();
    let s = spec(SMALL).unwrap();
    let threaded = spec(&SMALL.replace(r#""name": "t","#, &format!(r#""name": "t", "base_config": "{}","#, base.display()))).unwrap();
    for (a, b) in s.cells().iter().zip(threaded.cells().iter()) {
        assert_eq!(s.cell_hash(a).unwrap(), threaded.cell_hash(b).unwrap(), "{}", a.id);
    }
}

#[test]
fn bad_sweeps_are_refused_naming_the_key() {
    let err = |json: String| format!("{:#}", spec(&json).unwrap_err());
    assert!(err(SMALL.replace(r#""episodes": 20"#, r#""episodes": 20, "epsiodes": 3"#)).contains("epsiodes"));
    assert!(err(SMALL.replace(r#""algorithms": ["sac", "td3"]"#, r#""algorithms": []"#)).contains("algorithms is empty"));
    assert!(err(SMALL.replace(r#""algorithms": ["sac", "td3"]"#, r#""algorithms": ["sac", "sac"]"#)).contains("twice"));
    assert!(err(SMALL.replace(r#""train_obstacles": ["0", "3"]"#, r#""train_obstacles": ["mixed"]"#)).contains("fixed obstacle count"));
    assert!(err(SMALL.replace(r#""grids": [10]"#, r#""grids": [4]"#)).contains("too small"));
    assert!(err(SMALL.replace(r#""test_seed": 800000000"#, r#""test_seed": 900000100"#)).contains("must not overlap"));
    assert!(err(SMALL.replace(r#"{"td3": [0]}"#, r#"{"ppo": [0]}"#)).contains("'ppo'"));
}

#[test]
fn the_plan_reads_each_cells_folder() {
    let dir = std::env::temp_dir().join(format!("safethrow-sweep-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let s = spec(&SMALL.replace("OUT", dir.to_str().unwrap())).unwrap();
    let cells = s.cells();
    let write_record = |c: &Cell, hash: &str| {
        let d = dir.join(&c.id);
        std::fs::create_dir_all(&d).unwrap();
        let r = CellRecord { id: c.id.clone(), hash: hash.to_string(), commit: "test".into() };
        std::fs::write(d.join(CELL_FILE), serde_json::to_string(&r).unwrap()).unwrap();
        d
    };
    let d0 = write_record(&cells[0], &s.cell_hash(&cells[0]).unwrap());
    std::fs::write(d0.join(EVALUATION_FILE), "x\n").unwrap();
    let d1 = write_record(&cells[1], &s.cell_hash(&cells[1]).unwrap());
    std::fs::write(d1.join(crate::pipeline::trainer::CHECKPOINT), "").unwrap();
    std::fs::write(d1.join(crate::pipeline::run_log::PROGRESS), "step,wall_s,episodes,invalid,updates,success_rate,collision_rate,mean_reward,critic_loss,actor_loss,ent_coef,throws_per_s,updates_per_s\n1500,15,1500,0,1400,0,0,0,0,0,0,100,90\n").unwrap();
    write_record(&cells[2], "0000000000000000");
    let d3 = write_record(&cells[3], "x");
    std::fs::write(d3.join(CELL_FILE), r#"{"id": "someone-else", "hash": "x", "commit": "y"}"#).unwrap();
    let e = format!("{:#}", plan(&s, Rates::default()).unwrap_err());
    assert!(e.contains("a foreign folder"), "{e}");
    std::fs::remove_dir_all(&d3).unwrap();
    let p = plan(&s, Rates::default()).unwrap();
    assert_eq!(p.cells[0].status, CellStatus::Done);
    assert_eq!(p.cells[1].status, CellStatus::Training { step: 1500 });
    assert!(matches!(p.cells[2].status, CellStatus::Stale { .. }));
    assert_eq!(p.cells[3].status, CellStatus::Pending);
    assert_eq!(p.cells[0].estimated_s, 0.0);
    // Its 200 steps are done (1500 logged, beyond the budget), so only evaluation is left:
    // 2 × 20 throws at 260/s ...
    assert!((p.cells[1].estimated_s - 40.0 / 260.0).abs() < 1e-9, "{}", p.cells[1].estimated_s);
    // ... and a pending cell of the same kind takes the 100 steps/s that log measured.
    assert!((p.cells[3].estimated_s - (200.0 / 100.0 + 40.0 / 260.0)).abs() < 1e-9, "{}", p.cells[3].estimated_s);
    let _ = std::fs::remove_dir_all(&dir);
}

/// A build records the commit it was built from (build.rs stamps it in): the last commit that
/// changed the sources of the checkout this test was built in, `+changes` after it when they
/// differed from it.
#[test]
fn a_build_names_the_commit_it_was_built_from() {
    let head = std::process::Command::new("git")
        .args(["-C", env!("CARGO_MANIFEST_DIR"), "log", "-1", "--format=%h", "--", "src", "build.rs", "Cargo.toml", "Cargo.lock"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .filter(|h| !h.is_empty());
    let stamp = source_commit();
    match head {
        Some(head) => assert!(stamp == head || stamp == format!("{head}+changes"), "stamp {stamp}, head {head}"),
        None => assert_eq!(stamp, "unknown"),
    }
}
