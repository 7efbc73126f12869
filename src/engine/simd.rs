//! The CPU engine's SIMD lanes: several trajectories in the lanes of one
//! core, bitwise the scalar finder's results.
//!
//! The GPU work queue's design on a CPU core: each worker thread holds one
//! vector of lanes, one trajectory per lane, and runs the MD steps of their
//! relaxations together. The moment a lane's relaxation ends (`K_tol`, the
//! step limit or a non-finite number) that lane alone steps out: its
//! [`Finder`] does the scalar bookkeeping (bisection, contact-free steps,
//! the next relaxation's forces and kick, saddle retries), and when its
//! trajectory is over the lane takes the next start of the batch. The other
//! lanes are not disturbed, so one long saddle trajectory holds one lane,
//! not the core.
//!
//! Bitwise: every lane performs the scalar finder's operations in its order
//! ([`crate::model::finder`]'s `relax` and [`crate::model::contact::forces_n`]),
//! with masks where the scalar code branches: a force term is added only
//! where the scalar code adds it, so no `+0` ever stands in for a skipped
//! addition. The kernels are specialised on `N` (const generics, `2..=15`);
//! from [`NEIGHBOUR_LIST_MIN_N`] disks on the scalar finder's neighbour list
//! is faster than any full loop, and those runs take the scalar finder with
//! the list's pairs in lanes instead ([`crate::engine::cpu::pairs_in_lanes`]).

use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use super::lanes::{F64s, LaneKind, Portable};
use super::{Batch, Control};
use crate::model::RunResult;
use crate::model::contact::{COINCIDENT, NEIGHBOUR_LIST_MIN_N};
use crate::model::finder::Finder;
use crate::model::relax::{FinderOptions, RelaxConstants};
use crate::model::saddle::{Next, Resolution};

/// Largest N the lanes run (the `dispatch!` list below names each N).
const MAX_N: usize = 15;

/// Largest lane count of any [`LaneKind`].
const MAX_WIDTH: usize = 4;

/// MD steps between cancellation checks of a worker.
const CANCEL_CHECK_STEPS: u64 = 1 << 16;

/// The same for a trajectory handed to the scalar finder.
const SCALAR_CANCEL_CHECK_STEPS: u64 = 1 << 22;

/// Whether the SIMD lanes run systems of `n` disks (else the scalar path).
pub fn runs_n(n: usize, options: FinderOptions) -> bool {
    (2..=MAX_N).contains(&n) && !(options.neighbour_list && n >= NEIGHBOUR_LIST_MIN_N)
}

/// Run `batch` on every thread of the current rayon pool, each thread one
/// vector of `kind` lanes. `None` marks a trajectory left by a cancel.
pub fn run_batch(
    kind: LaneKind,
    options: FinderOptions,
    batch: &Batch,
    control: &Control,
) -> Vec<Option<RunResult>> {
    let n = batch.system.n();
    assert!(runs_n(n, options), "the SIMD lanes do not run N = {n}");
    let queue = Queue {
        batch,
        options,
        control,
        next: AtomicUsize::new(0),
        working: AtomicUsize::new(0),
        results: Mutex::new(vec![None; batch.len()]),
    };
    let workers = rayon::current_num_threads().min(batch.len().div_ceil(kind.width()).max(1));
    queue.working.store(workers, Ordering::Relaxed);
    let shared = &queue;
    rayon::scope(|scope| {
        for _ in 0..workers {
            scope.spawn(move |scope| dispatch_n(kind, n, shared, scope));
        }
    });
    queue.results.into_inner().unwrap()
}

/// The batch, shared by the workers.
struct Queue<'a> {
    batch: &'a Batch<'a>,
    options: FinderOptions,
    control: &'a Control<'a>,
    next: AtomicUsize,
    /// Workers still running their lanes.
    working: AtomicUsize,
    results: Mutex<Vec<Option<RunResult>>>,
}

impl Queue<'_> {
    /// Whether a thread of the pool has run out of lanes to run.
    fn idle_threads(&self) -> bool {
        self.working.load(Ordering::Relaxed) < rayon::current_num_threads()
    }

    /// Whether every start has been taken.
    fn drained(&self) -> bool {
        self.next.load(Ordering::Relaxed) >= self.batch.len()
    }

    /// The next start nobody has taken, with its trajectory.
    fn take(&self) -> Option<Trajectory> {
        if self.control.cancelled() {
            return None;
        }
        let index = self.next.fetch_add(1, Ordering::Relaxed);
        (index < self.batch.len()).then(|| {
            let initial = self.batch.initial_of(index);
            Trajectory {
                index,
                resolution: Resolution::new(initial),
                finder: Box::new(Finder::with_options(
                    self.batch.system,
                    self.batch.protocol,
                    initial,
                    self.options,
                )),
                entered: 0,
                cap: 0,
            }
        })
    }

    /// Run `t` to its end on the scalar finder (the same operations, so
    /// the same bits as in a lane).
    fn run_to_end(&self, mut t: Trajectory) {
        loop {
            while t.finder.status() == crate::model::Status::Running {
                if self.control.cancelled() {
                    return;
                }
                t.finder.advance(SCALAR_CANCEL_CHECK_STEPS);
            }
            let result = t.finder.result();
            match t
                .resolution
                .next(self.batch.system, self.batch.protocol, self.options, result)
            {
                Next::Done(result) => return self.finish(t.index, result),
                Next::Retry(finder) => t.finder = finder,
            }
        }
    }

    fn finish(&self, index: usize, result: RunResult) {
        self.results.lock().unwrap()[index] = Some(result);
        (self.control.progress)(1);
    }
}

/// One lane's trajectory.
struct Trajectory {
    index: usize,
    resolution: Resolution,
    finder: Box<Finder>,
    /// The worker's step clock when this relaxation entered the lane.
    entered: u64,
    /// The clock at which the relaxation runs out of steps.
    cap: u64,
}

macro_rules! dispatch {
    ($kind:expr, $n:expr, $queue:expr, $scope:expr, $($k:literal)*) => {
        match $n {
            $($k => dispatch_kind::<$k>($kind, $queue, $scope),)*
            _ => unreachable!("runs_n admits 2..=15"),
        }
    };
}

fn dispatch_n<'s>(kind: LaneKind, n: usize, queue: &'s Queue<'s>, scope: &rayon::Scope<'s>) {
    dispatch!(kind, n, queue, scope, 2 3 4 5 6 7 8 9 10 11 12 13 14 15)
}

fn dispatch_kind<'s, const N: usize>(
    kind: LaneKind,
    queue: &'s Queue<'s>,
    scope: &rayon::Scope<'s>,
) {
    match kind {
        #[cfg(target_arch = "x86_64")]
        LaneKind::Avx => {
            assert!(kind.is_available(), "this CPU has no AVX");
            // SAFETY: the CPU reported AVX just above.
            unsafe { worker_avx::<N>(queue, scope) }
        }
        #[cfg(target_arch = "x86_64")]
        LaneKind::Sse2 => worker::<super::lanes::Sse2, N>(queue, scope),
        #[cfg(not(target_arch = "x86_64"))]
        LaneKind::Avx | LaneKind::Sse2 => panic!("{} needs x86-64", kind.name()),
        #[cfg(all(target_arch = "wasm32", target_feature = "simd128"))]
        LaneKind::Simd128 => worker::<super::lanes::Simd128, N>(queue, scope),
        #[cfg(not(all(target_arch = "wasm32", target_feature = "simd128")))]
        LaneKind::Simd128 => panic!("{} needs wasm32 with simd128", kind.name()),
        LaneKind::Portable => worker::<Portable<4>, N>(queue, scope),
    }
}

/// The AVX worker: the same code compiled with AVX enabled, so that the
/// intrinsics inline.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn worker_avx<'s, const N: usize>(queue: &'s Queue<'s>, scope: &rayon::Scope<'s>) {
    worker::<super::lanes::Avx, N>(queue, scope)
}

/// One worker: a vector of lanes fed from the queue until it is empty.
///
/// Then the lanes empty one by one. A vector with one busy lane is slower
/// than the scalar finder, and one with half its lanes busy is slower than
/// those trajectories on threads that have run out of work: then the
/// trajectories left go to the scalar finder as rayon tasks (same
/// operations, same bits).
#[inline(always)]
fn worker<'s, V: F64s, const N: usize>(queue: &'s Queue<'s>, scope: &rayon::Scope<'s>) {
    let mut lanes = Lanes::<V, N>::parked();
    let mut trajectories: [Option<Trajectory>; MAX_WIDTH] = Default::default();
    let mut clock: u64 = 0;
    for (l, slot) in trajectories.iter_mut().enumerate().take(V::WIDTH) {
        *slot = lanes.fill(l, None, queue, clock);
    }
    loop {
        let busy = trajectories.iter().flatten().count();
        if busy == 0 || queue.control.cancelled() {
            break;
        }
        if queue.drained() && (busy == 1 || (busy <= V::WIDTH / 2 && queue.idle_threads())) {
            for (l, slot) in trajectories.iter_mut().enumerate() {
                if let Some(mut t) = slot.take() {
                    lanes.scatter(l, &mut t.finder);
                    // Mid-relaxation: the finder goes on from this step.
                    t.finder.count_relax_steps(clock - t.entered);
                    scope.spawn(move |_| queue.run_to_end(t));
                }
            }
            break;
        }
        let cap = trajectories
            .iter()
            .flatten()
            .map(|t| t.cap - clock)
            .min()
            .unwrap_or(0);
        let (steps, exits, k_per_n) = lanes.relax(cap.min(CANCEL_CHECK_STEPS));
        clock += steps;
        for (l, slot) in trajectories.iter_mut().enumerate().take(V::WIDTH) {
            let Some(t) = slot else { continue };
            if exits >> l & 1 == 0 && clock < t.cap {
                continue;
            }
            let mut trajectory = slot.take().unwrap();
            lanes.scatter(l, &mut trajectory.finder);
            trajectory
                .finder
                .relaxed(clock - trajectory.entered, k_per_n.lane(l));
            *slot = lanes.fill(l, Some(trajectory), queue, clock);
        }
    }
    queue.working.fetch_sub(1, Ordering::Relaxed);
}

/// The SoA state of a vector of lanes: lane `l` of each vector is
/// trajectory `l`'s.
struct Lanes<V: F64s, const N: usize> {
    x: [V; N],
    y: [V; N],
    vx: [V; N],
    vy: [V; N],
    fx: [V; N],
    fy: [V; N],
    /// Per disk: `sigma_i / 2` and `sigma_i^2`.
    half_sigma: [V; N],
    sigma2: [V; N],
    /// Per pair `i < j`: `sigma_ij`, `sigma_ij^2` and the coincidence
    /// distance `COINCIDENT sigma_ij`.
    sij: [[V; N]; N],
    sij2: [[V; N]; N],
    coincident: [[V; N]; N],
    hdt: V,
    dt: V,
    b: V,
    inv: V,
    k_tol: V,
}

/// The pairs `i < j` of `n` disks in row order, and their count.
const fn pair_table(n: usize) -> ([(u8, u8); MAX_PAIRS], usize) {
    let mut table = [(0, 0); MAX_PAIRS];
    let mut count = 0;
    let mut i = 0;
    while i < n {
        let mut j = i + 1;
        while j < n {
            table[count] = (i as u8, j as u8);
            count += 1;
            j += 1;
        }
        i += 1;
    }
    (table, count)
}

/// Pairs of the largest N the lanes run.
const MAX_PAIRS: usize = MAX_N * (MAX_N - 1) / 2;
// `forces` unrolls over this many pairs by a literal.
const _: () = assert!(MAX_PAIRS == 105);

impl<V: F64s, const N: usize> Lanes<V, N> {
    const PAIRS: ([(u8, u8); MAX_PAIRS], usize) = pair_table(N);

    /// Every lane parked: no contacts, no motion, never ending.
    #[inline(always)]
    fn parked() -> Self {
        let zero = [V::splat(0.0); N];
        let mut lanes = Lanes {
            x: zero,
            y: zero,
            vx: zero,
            vy: zero,
            fx: zero,
            fy: zero,
            half_sigma: zero,
            sigma2: zero,
            sij: [zero; N],
            sij2: [zero; N],
            coincident: [zero; N],
            hdt: V::splat(0.0),
            dt: V::splat(0.0),
            b: V::splat(0.0),
            inv: V::splat(1.0),
            k_tol: V::splat(0.0),
        };
        for l in 0..V::WIDTH {
            lanes.park(l);
        }
        lanes
    }

    /// Lane `l` holds nothing: disks of zero size at the centre, at rest,
    /// and a `K_tol` of -inf so that it never reports an end.
    #[inline(always)]
    fn park(&mut self, l: usize) {
        let constants = RelaxConstants {
            hdt: 0.0,
            dt: 0.0,
            b: 0.0,
            inv: 1.0,
            k_tol: f64::NEG_INFINITY,
        };
        let (centre, zero) = ([0.5; 2 * MAX_N], [0.0; 2 * MAX_N]);
        self.gather(l, constants, &zero[..N], &centre, &zero, &zero);
    }

    /// Lane `l` takes a relaxation's state.
    #[inline(always)]
    fn gather(
        &mut self,
        l: usize,
        c: RelaxConstants,
        sigma: &[f64],
        x: &[f64],
        v: &[f64],
        f: &[f64],
    ) {
        for i in 0..N {
            self.x[i].set_lane(l, x[2 * i]);
            self.y[i].set_lane(l, x[2 * i + 1]);
            self.vx[i].set_lane(l, v[2 * i]);
            self.vy[i].set_lane(l, v[2 * i + 1]);
            self.fx[i].set_lane(l, f[2 * i]);
            self.fy[i].set_lane(l, f[2 * i + 1]);
            // The scalar forces' expressions, evaluated once per relaxation.
            self.half_sigma[i].set_lane(l, 0.5 * sigma[i]);
            self.sigma2[i].set_lane(l, sigma[i] * sigma[i]);
            for j in i + 1..N {
                let sij = 0.5 * (sigma[i] + sigma[j]);
                self.sij[i][j].set_lane(l, sij);
                self.sij2[i][j].set_lane(l, sij * sij);
                self.coincident[i][j].set_lane(l, COINCIDENT * sij);
            }
        }
        self.hdt.set_lane(l, c.hdt);
        self.dt.set_lane(l, c.dt);
        self.b.set_lane(l, c.b);
        self.inv.set_lane(l, c.inv);
        self.k_tol.set_lane(l, c.k_tol);
    }

    /// Lane `l`'s positions, velocities and forces back into its finder.
    #[inline(always)]
    fn scatter(&self, l: usize, finder: &mut Finder) {
        let r = finder.relaxation();
        for i in 0..N {
            r.x[2 * i] = self.x[i].lane(l);
            r.x[2 * i + 1] = self.y[i].lane(l);
            r.v[2 * i] = self.vx[i].lane(l);
            r.v[2 * i + 1] = self.vy[i].lane(l);
            r.f[2 * i] = self.fx[i].lane(l);
            r.f[2 * i + 1] = self.fy[i].lane(l);
        }
    }

    /// Give lane `l` its next relaxation: `trajectory`'s (whose last one
    /// just ended), or, once that is over, the next start's. Parks the lane
    /// when the queue is empty.
    #[inline(always)]
    fn fill(
        &mut self,
        l: usize,
        mut trajectory: Option<Trajectory>,
        queue: &Queue,
        clock: u64,
    ) -> Option<Trajectory> {
        let batch = queue.batch;
        loop {
            let Some(mut t) = trajectory.take().or_else(|| queue.take()) else {
                self.park(l);
                return None;
            };
            t.finder.advance_to_relaxation();
            if t.finder.is_relaxing() {
                let r = t.finder.relaxation();
                self.gather(l, r.constants, r.sigma, r.x, r.v, r.f);
                t.entered = clock;
                t.cap = clock.saturating_add(r.steps_left);
                return Some(t);
            }
            let result = t.finder.result();
            match t
                .resolution
                .next(batch.system, batch.protocol, queue.options, result)
            {
                Next::Done(result) => queue.finish(t.index, result),
                Next::Retry(finder) => {
                    t.finder = finder;
                    trajectory = Some(t);
                }
            }
        }
    }

    /// MD steps of every lane together until a lane's relaxation ends or
    /// `max_steps` are done: the steps run, the lanes that ended, and the
    /// `K/N` of the last step.
    ///
    /// Inlined natively, where the AVX worker's `target_feature` must reach
    /// it; a function of its own in a browser, whose JIT moves a function
    /// to optimised code only between calls: inlined, a chunk's whole run
    /// stayed in the baseline compiler's code.
    #[cfg_attr(not(target_arch = "wasm32"), inline(always))]
    #[cfg_attr(target_arch = "wasm32", inline(never))]
    fn relax(&mut self, max_steps: u64) -> (u64, u32, V) {
        let (hdt, dt, b, inv) = (self.hdt, self.dt, self.b, self.inv);
        let half = V::splat(0.5);
        let per_disk = V::splat(N as f64);
        // The state in locals for the loop, so that it can live in registers.
        let (mut x, mut y, mut vx, mut vy) = (self.x, self.y, self.vx, self.vy);
        let (mut fx, mut fy) = (self.fx, self.fy);
        let mut steps = 0;
        let mut k_per_n = V::splat(0.0);
        let mut ended = 0;
        while steps < max_steps {
            for i in 0..N {
                let vh = vx[i].add(hdt.mul(fx[i].sub(b.mul(vx[i]))));
                vx[i] = vh;
                x[i] = x[i].add(dt.mul(vh));
                let vh = vy[i].add(hdt.mul(fy[i].sub(b.mul(vy[i]))));
                vy[i] = vh;
                y[i] = y[i].add(dt.mul(vh));
            }
            (fx, fy) = self.forces(&x, &y);
            let mut sum_v2 = V::splat(0.0);
            for i in 0..N {
                let vk = vx[i].add(hdt.mul(fx[i])).mul(inv);
                vx[i] = vk;
                sum_v2 = sum_v2.add(vk.mul(vk));
                let vk = vy[i].add(hdt.mul(fy[i])).mul(inv);
                vy[i] = vk;
                sum_v2 = sum_v2.add(vk.mul(vk));
            }
            steps += 1;
            k_per_n = half.mul(sum_v2).div(per_disk);
            // The scalar loop's `k.is_nan() || k < k_tol`.
            ended = V::bits(k_per_n.not_ge(self.k_tol));
            if ended != 0 {
                break;
            }
        }
        (self.x, self.y, self.vx, self.vy) = (x, y, vx, vy);
        (self.fx, self.fy) = (fx, fy);
        (steps, ended, k_per_n)
    }

    /// [`crate::model::contact::forces_n`] in every lane: pairs `i < j` in
    /// row order, then each disk's four walls. The scalar code takes disk
    /// `i`'s walls right after row `i`'s pairs; no later pair touches disk
    /// `i`, so each force receives the same terms in the same order. Pairs
    /// come from one flat table so that the loop unrolls.
    #[inline(always)]
    fn forces(&self, x: &[V; N], y: &[V; N]) -> ([V; N], [V; N]) {
        let zero = V::splat(0.0);
        let one = V::splat(1.0);
        let minus_one = V::splat(-1.0);
        let mut fx = [zero; N];
        let mut fy = [zero; N];
        let (table, count) = Self::PAIRS;
        // Fully unrolled: `count` and the table are constants, so each
        // pair's indices are too and the forces can stay in registers.
        seq_macro::seq!(P in 0..105 {
            if P < count {
                let (i, j) = table[P];
                self.add_pair_force(i as usize, j as usize, x, y, &mut fx, &mut fy);
            }
        });
        for i in 0..N {
            let (half_sigma, sigma2) = (self.half_sigma[i], self.sigma2[i]);
            // Left, right, bottom, top, as `Wall::ALL`. A disk narrower
            // than the box touches at most one wall of each pair, so one
            // division per axis gives the scalar sum: `sign delta` of the
            // wall it touches over `sigma^2`, added once.
            let (left, right) = (half_sigma.sub(x[i]), half_sigma.sub(one.sub(x[i])));
            let (bottom, top) = (half_sigma.sub(y[i]), half_sigma.sub(one.sub(y[i])));
            let (on_left, on_right) = (left.gt(zero), right.gt(zero));
            let (on_bottom, on_top) = (bottom.gt(zero), top.gt(zero));
            if V::bits(V::and(on_left, on_right)) | V::bits(V::and(on_bottom, on_top)) != 0 {
                // A disk wider than the box: every wall in order.
                let walls = [
                    (true, on_left, left, one),
                    (true, on_right, right, minus_one),
                    (false, on_bottom, bottom, one),
                    (false, on_top, top, minus_one),
                ];
                for (along_x, touching, delta, sign) in walls {
                    let push = V::keep(touching, sign.mul(delta).div(sigma2));
                    if along_x {
                        fx[i] = fx[i].add(push);
                    } else {
                        fy[i] = fy[i].add(push);
                    }
                }
                continue;
            }
            let push_x = V::select(on_left, left, V::keep(on_right, minus_one.mul(right)));
            let push_y = V::select(on_bottom, bottom, V::keep(on_top, minus_one.mul(top)));
            fx[i] = fx[i].add(V::keep(V::or(on_left, on_right), push_x.div(sigma2)));
            fy[i] = fy[i].add(V::keep(V::or(on_bottom, on_top), push_y.div(sigma2)));
        }
        (fx, fy)
    }

    /// One pair's force in every lane, added where the scalar code adds it.
    #[inline(always)]
    fn add_pair_force(
        &self,
        i: usize,
        j: usize,
        x: &[V; N],
        y: &[V; N],
        fx: &mut [V; N],
        fy: &mut [V; N],
    ) {
        let zero = V::splat(0.0);
        let one = V::splat(1.0);
        let dx = x[i].sub(x[j]);
        let dy = y[i].sub(y[j]);
        let sij2 = self.sij2[i][j];
        let r2 = dx.mul(dx).add(dy.mul(dy));
        // No branch on the masks: at N >= 4 which pairs touch changes
        // from lane to lane and step to step, and a mispredicted branch
        // costs more than the square root and divisions it would skip.
        let near = r2.not_ge(sij2);
        let r = r2.sqrt();
        let delta = self.sij[i][j].sub(r);
        let touching = V::and(near, delta.not_le(zero));
        let coincident = r.lt(self.coincident[i][j]);
        let nx = V::select(coincident, one, dx.div(r));
        let ny = V::keep_not(coincident, dy.div(r));
        let mag = delta.div(sij2);
        // Zero where the scalar code adds nothing. Adding a zero is
        // exact unless the sum is -0, and a force is never -0: it
        // starts at +0 and IEEE sums and differences of non-(-0)
        // values are never -0 under round-to-nearest.
        let px = V::keep(touching, mag.mul(nx));
        let py = V::keep(touching, mag.mul(ny));
        fx[i] = fx[i].add(px);
        fy[i] = fy[i].add(py);
        fx[j] = fx[j].sub(px);
        fy[j] = fy[j].sub(py);
    }
}
