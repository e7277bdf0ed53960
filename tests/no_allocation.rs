//! Steady-state throwing allocates nothing on the Rust side: scenes reuse their storage, obstacle
//! slots are preallocated in the model, and MuJoCo steps in its own arena.
mod common;
use safethrow::task::objects::ObjectKind;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn reset_and_step_allocate_nothing_after_warm_up() {
    let mut env = common::env();
    let mut rng = common::rng(2);
    env.reset(0, ObjectKind::Milk, 5).unwrap();
    env.step(&[0.0; 4], false).unwrap();
    let actions: Vec<[f64; 4]> = (0..50).map(|_| common::random_action(&mut rng)).collect();
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    for (i, a) in actions.iter().enumerate() {
        env.reset(i as u64, ObjectKind::Milk, i % 6).unwrap();
        env.step(a, false).unwrap();
    }
    let allocated = ALLOCATIONS.load(Ordering::Relaxed) - before;
    assert_eq!(allocated, 0, "{allocated} allocations in 50 resets and throws");
}
