//! `scene.basket_scale`: the paper's 1.5x wider basket is wider in MuJoCo, in the landing verdict
//! and in obstacle placement alike.
use safethrow::config::Config;
use safethrow::task::env::ThrowEnv;
use safethrow::task::objects::ObjectKind;

fn env(scale: f64) -> ThrowEnv {
    let mut cfg = Config::default();
    cfg.scene.basket_scale = scale;
    ThrowEnv::new(&cfg).unwrap()
}

/// Drops the milk box upright 0.30 m off the basket's centre (outside the model's 0.245 m outer
/// half-width, inside a 1.5x basket's 0.3375 m inner half-width) and says whether it ends on the
/// floor outside the basket.
fn ends_on_the_floor(env: &mut ThrowEnv) -> bool {
    let basket = [1.6, 0.4, 0.0];
    let sim = env.sim(ObjectKind::Milk).unwrap();
    sim.reset();
    sim.park_all_obstacles();
    sim.set_basket(basket);
    sim.set_object_free([basket[0] + 0.30, basket[1], 0.6], [1.0, 0.0, 0.0, 0.0], [0.0; 3]);
    let mut on_floor = false;
    for _ in 0..1000 {
        sim.step();
        on_floor |= sim.contact_flags().object_on_floor;
    }
    on_floor
}

#[test]
fn a_wider_basket_catches_what_the_model_basket_misses() {
    assert!(ends_on_the_floor(&mut env(1.0)), "0.30 m off centre is outside the model's basket");
    assert!(!ends_on_the_floor(&mut env(1.5)), "0.30 m off centre is inside a 1.5x basket");
}

#[test]
fn scenes_know_their_basket_and_keep_obstacles_clear_of_it() {
    let mut wide = env(1.5);
    for seed in 0..200 {
        wide.reset(seed, ObjectKind::Milk, 5).unwrap();
        let s = wide.scene().unwrap();
        assert_eq!(s.basket_scale, 1.5);
        assert!(s.inside_basket([s.basket[0] + 0.33, s.basket[1], 0.1]));
        let outer = s.basket_outer_half();
        for o in &s.obstacles {
            let clear = (o.centre[0] - s.basket[0]).abs() >= outer + o.half_size[0] || (o.centre[1] - s.basket[1]).abs() >= outer + o.half_size[1];
            assert!(clear, "seed {seed}: an obstacle overlaps the 1.5x basket");
        }
    }
    let mut model = env(1.0);
    model.reset(0, ObjectKind::Milk, 0).unwrap();
    assert!(!model.scene().unwrap().inside_basket([model.scene().unwrap().basket[0] + 0.33, model.scene().unwrap().basket[1], 0.1]));
}

#[test]
fn an_absurd_basket_is_refused() {
    let mut cfg = Config::default();
    cfg.scene.basket_scale = 5.0;
    assert!(cfg.validate().unwrap_err().to_string().contains("basket_scale"));
}
