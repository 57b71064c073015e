//! A small fork-join pool, one per process, for [`crate::batch`] and
//! batched decisions (`SharedController::decide_many`): the calling thread
//! works too, and workers spin briefly between calls before they park.
//!
//! Why not rayon: on a 2-core VM a rayon pool's caller blocks while its
//! workers sleep between calls, and waking a sleeping virtual CPU costs tens
//! of microseconds; a batch call of 64 envs lasts ~300 us, so the 2-thread
//! batch ran no faster than one thread (docs/ecosystem.md, "Speed").
//! Here the caller is participant 0, one worker per extra thread is
//! participant 1.., and a worker that finds a new call within [`SPIN`]
//! starts it without a wake-up.

use std::panic::{self, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::{self, JoinHandle, Thread};
use std::time::{Duration, Instant};

/// How long an idle worker spins for the next call before it parks: longer
/// than the gap between two batch steps of a tight Python loop, short enough
/// that an idle pool gives its core back at once.
pub const SPIN: Duration = Duration::from_micros(200);

/// A job as the workers see it: the caller's closure with its lifetime
/// erased. Sound because [`Pool::run`] returns (or unwinds) only after every
/// worker has finished with it.
type Job = *const (dyn Fn(usize) + Sync);

#[derive(Clone, Copy)]
struct SendJob(Job);
// SAFETY: the pointee is `Sync`, and it outlives every use (see `Job`).
unsafe impl Send for SendJob {}

struct Shared {
    /// Bumped once per call; a worker runs the job when it sees a new value.
    generation: AtomicU64,
    /// Workers finished with the current call.
    done: AtomicUsize,
    job: Mutex<Option<SendJob>>,
    /// A worker's job panicked during the current call.
    panicked: AtomicBool,
    stop: AtomicBool,
    /// Workers that are parked or about to park (the caller unparks them).
    parked: AtomicUsize,
}

/// `threads` participants: the caller plus `threads - 1` worker threads.
pub struct Pool {
    shared: Arc<Shared>,
    workers: Vec<(JoinHandle<()>, Thread)>,
}

impl Pool {
    /// Starts `threads - 1` workers (none for 0 or 1).
    pub fn new(threads: usize) -> std::io::Result<Pool> {
        let shared = Arc::new(Shared {
            generation: AtomicU64::new(0),
            done: AtomicUsize::new(0),
            job: Mutex::new(None),
            panicked: AtomicBool::new(false),
            stop: AtomicBool::new(false),
            parked: AtomicUsize::new(0),
        });
        let mut pool = Pool {
            shared,
            workers: Vec::new(),
        };
        for w in 1..threads.max(1) {
            let sh = Arc::clone(&pool.shared);
            let handle = thread::Builder::new()
                .name(format!("sasc-batch-{w}"))
                .spawn(move || worker(&sh, w))?;
            let t = handle.thread().clone();
            pool.workers.push((handle, t));
        }
        Ok(pool)
    }

    /// Participants per call, the caller included.
    pub fn threads(&self) -> usize {
        self.workers.len() + 1
    }

    /// Calls `f(i)` once for every participant `i` in `0..threads()`, `f(0)`
    /// on the calling thread, and returns when all have returned. A panic in
    /// any of them is re-raised here, after every worker is done.
    pub fn run(&self, f: &(dyn Fn(usize) + Sync)) {
        let sh = &*self.shared;
        // SAFETY: lifetime erasure only; `Wait` below blocks until every
        // worker has stopped using `f`, also if `f(0)` unwinds.
        let job: Job = unsafe {
            std::mem::transmute::<&(dyn Fn(usize) + Sync), &'static (dyn Fn(usize) + Sync)>(f)
        };
        *sh.job.lock().unwrap_or_else(|e| e.into_inner()) = Some(SendJob(job));
        sh.done.store(0, Ordering::SeqCst);
        sh.panicked.store(false, Ordering::SeqCst);
        sh.generation.fetch_add(1, Ordering::SeqCst);
        if sh.parked.load(Ordering::SeqCst) > 0 {
            for (_, t) in &self.workers {
                t.unpark();
            }
        }
        let wait = Wait(self);
        f(0);
        drop(wait);
        if sh.panicked.load(Ordering::SeqCst) {
            panic!("a batch worker thread panicked");
        }
    }
}

/// Waits for the workers of the current call when dropped, so the caller's
/// closure outlives them even when `f(0)` unwinds.
struct Wait<'a>(&'a Pool);

impl Drop for Wait<'_> {
    fn drop(&mut self) {
        let sh = &*self.0.shared;
        let n = self.0.workers.len();
        let t0 = Instant::now();
        while sh.done.load(Ordering::Acquire) < n {
            // A worker the OS has descheduled should not cost a spinning core.
            if t0.elapsed() > SPIN {
                thread::yield_now();
            } else {
                std::hint::spin_loop();
            }
        }
    }
}

fn worker(sh: &Shared, me: usize) {
    let mut seen = 0u64;
    loop {
        let t0 = Instant::now();
        let mut polls = 0u32;
        loop {
            if sh.stop.load(Ordering::Acquire) {
                return;
            }
            let g = sh.generation.load(Ordering::Acquire);
            if g != seen {
                seen = g;
                break;
            }
            polls = polls.wrapping_add(1);
            if polls.is_multiple_of(64) && t0.elapsed() > SPIN {
                sh.parked.fetch_add(1, Ordering::SeqCst);
                // Re-checked after announcing: a call started in between
                // either is seen here or unparks this thread.
                if sh.generation.load(Ordering::SeqCst) == seen && !sh.stop.load(Ordering::SeqCst) {
                    thread::park();
                }
                sh.parked.fetch_sub(1, Ordering::SeqCst);
            } else {
                std::hint::spin_loop();
            }
        }
        let job = *sh.job.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(SendJob(f)) = job {
            // SAFETY: the caller is waiting in `Wait` until `done` counts us.
            let r = panic::catch_unwind(AssertUnwindSafe(|| unsafe { (*f)(me) }));
            if r.is_err() {
                sh.panicked.store(true, Ordering::SeqCst);
            }
        }
        sh.done.fetch_add(1, Ordering::Release);
    }
}

impl Drop for Pool {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::SeqCst);
        for (handle, t) in self.workers.drain(..) {
            t.unpark();
            let _ = handle.join();
        }
    }
}

/// The process's pool, shared by every batch and batched decision, so that
/// two pools' idle workers never spin against each other on the same cores.
static SHARED: Mutex<Option<Pool>> = Mutex::new(None);

/// Runs `f` with the process's pool of at least `threads` participants
/// (started, or grown, on demand: callers asking for fewer threads share it
/// rather than restart it), or with None when `threads` is 1, the pool
/// cannot start, or another thread is using it (the caller then works alone:
/// results never depend on the thread count).
pub fn with_shared<R>(threads: usize, f: impl FnOnce(Option<&Pool>) -> R) -> R {
    if threads <= 1 {
        return f(None);
    }
    let Ok(mut guard) = SHARED.try_lock() else {
        return f(None);
    };
    if guard.as_ref().is_none_or(|p| p.threads() < threads) {
        *guard = None; // joins the old workers first
        *guard = Pool::new(threads).ok();
    }
    f(guard.as_ref())
}

/// Calls `work(p, i)` for every `i` in `0..n`, spread over the process's
/// pool of up to `threads` participants `p` in contiguous shares (each
/// participant takes what is left of another's share once its own is done;
/// `p` is 0 when the caller works alone). The result must not depend on `p`.
pub fn for_each_index(n: usize, threads: usize, work: &(dyn Fn(usize, usize) + Sync)) {
    with_shared(threads.min(n).max(1), |pool| match pool {
        None => (0..n).for_each(|i| work(0, i)),
        Some(pool) => {
            // The pool may be larger than asked for: the extra workers idle.
            let t = threads.min(n).min(pool.threads());
            let per = n.div_ceil(t);
            let cursors: Vec<AtomicUsize> = (0..t).map(|k| AtomicUsize::new(k * per)).collect();
            pool.run(&|me| {
                if me >= t {
                    return;
                }
                for owner in (0..t).map(|k| (me + k) % t) {
                    let end = ((owner + 1) * per).min(n);
                    loop {
                        let i = cursors[owner].fetch_add(1, Ordering::Relaxed);
                        if i >= end {
                            break;
                        }
                        work(me, i);
                    }
                }
            });
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_participant_runs_once_per_call() {
        for threads in [1, 2, 3] {
            let pool = Pool::new(threads).unwrap();
            let hits: Vec<AtomicUsize> = (0..threads).map(|_| AtomicUsize::new(0)).collect();
            for _ in 0..500 {
                pool.run(&|i| {
                    hits[i].fetch_add(1, Ordering::Relaxed);
                });
            }
            // Also after the workers have parked.
            thread::sleep(SPIN * 5);
            pool.run(&|i| {
                hits[i].fetch_add(1, Ordering::Relaxed);
            });
            assert!(hits.iter().all(|h| h.load(Ordering::Relaxed) == 501));
        }
    }

    #[test]
    fn for_each_index_visits_every_index_once() {
        for (n, threads) in [(0, 2), (1, 2), (7, 2), (100, 2), (100, 1), (33, 3)] {
            let hits: Vec<AtomicUsize> = (0..n).map(|_| AtomicUsize::new(0)).collect();
            for_each_index(n, threads, &|p, i| {
                assert!(p < threads.max(1));
                hits[i].fetch_add(1, Ordering::Relaxed);
            });
            assert!(hits.iter().all(|h| h.load(Ordering::Relaxed) == 1), "n {n}");
        }
    }

    #[test]
    fn a_worker_panic_reaches_the_caller_and_the_pool_still_works() {
        let pool = Pool::new(2).unwrap();
        let r = panic::catch_unwind(AssertUnwindSafe(|| {
            pool.run(&|i| assert_ne!(i, 1, "worker fails"));
        }));
        assert!(r.is_err());
        let hits = AtomicUsize::new(0);
        pool.run(&|_| {
            hits.fetch_add(1, Ordering::Relaxed);
        });
        assert_eq!(hits.load(Ordering::Relaxed), 2);
    }
}
