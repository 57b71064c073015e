//! Heap bytes per env and allocations per env-step of `BatchEnv` (one
//! thread), by layout: `cargo run --release -p sasc-core --example alloc_probe`.

use std::alloc::{GlobalAlloc, Layout as AllocLayout, System};
use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};

use sasc_core::batch::{BatchEnv, BatchStep};
use sasc_core::env::EnvConfig;
use sasc_core::layout::Layout;
use sasc_core::rng::Rng;

struct Counting;
static LIVE: AtomicUsize = AtomicUsize::new(0);
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards to the system allocator, only counting.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: AllocLayout) -> *mut u8 {
        ALLOCS.fetch_add(1, Relaxed);
        LIVE.fetch_add(l.size(), Relaxed);
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: AllocLayout) {
        LIVE.fetch_sub(l.size(), Relaxed);
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: AllocLayout, new: usize) -> *mut u8 {
        ALLOCS.fetch_add(1, Relaxed);
        LIVE.fetch_add(new, Relaxed);
        LIVE.fetch_sub(l.size(), Relaxed);
        unsafe { System.realloc(p, l, new) }
    }
}

#[global_allocator]
static A: Counting = Counting;

fn main() {
    let n = 256;
    for name in ["moving", "open", "passage"] {
        let layout = Layout::preset(name).unwrap();
        let before = LIVE.load(Relaxed);
        let mut b = BatchEnv::new(layout, EnvConfig::default(), n, 0, 3000).unwrap();
        b.set_threads(1);
        let live = LIVE.load(Relaxed) - before;
        let mut out = BatchStep::new(n);
        let mut rng = Rng::new(0);
        let a: Vec<f64> = (0..2 * n).map(|_| rng.uniform(-1.0, 1.0)).collect();
        b.step(&a, &mut out).unwrap();
        let calls = 400;
        let (a0, mut ends) = (ALLOCS.load(Relaxed), 0);
        for _ in 0..calls {
            b.step(&a, &mut out).unwrap();
            ends += out.outcomes.iter().filter(|o| **o != 0).count();
            ends += out.truncated.iter().filter(|t| **t).count();
        }
        let allocs = ALLOCS.load(Relaxed) - a0;
        let steps = (calls * n) as f64;
        println!(
            "{name:8} heap {:7.1} KiB/env; {:6.2} allocs/env-step ({:5.1} per reset, {ends} resets)",
            live as f64 / n as f64 / 1024.0,
            allocs as f64 / steps,
            allocs as f64 / ends.max(1) as f64,
        );
    }
}
