//! Quasi-Newton L-BFGS on the CVT energy through argmin (More–Thuente line search).
//!
//! **One RVD per point.** argmin asks for the cost and the gradient separately, and for the
//! gradient again after each line search; [`EnergyProblem`] answers both from one RVD
//! evaluation and keeps the last [`CACHE_ENTRIES`] points, matched bit for bit, so no point
//! is ever evaluated twice (the counter in [`LbfgsOutcome::rvd_evaluations`] proves it).
//!
//! **Scaling.** The cost handed to argmin is `F / (2 m̄)`, `m̄ = A / N` the mean cell mass:
//! its gradient `(m_i / m̄)(p_i − c_i)` makes the first, unit step of L-BFGS (whose initial
//! inverse Hessian is the identity) about a Lloyd step, where the raw gradient would step
//! `2 m̄` times too short. A constant factor changes neither the minimiser nor the later
//! iterations' curvature estimates; reports show the unscaled `F`.
//!
//! **Drift.** Seeds are free points of `R^D` during L-BFGS: they drift off the surface (in
//! 3-D a CVT's centroids lie slightly inside a convex surface), as geogram lets them; the
//! diagram stays well defined for any seeds. [`crate::optimise`] starts L-BFGS from the last
//! Lloyd step's centroids (already off the surface, where the seeds are going) and projects
//! the result back onto the surface at the end.

use std::cell::RefCell;
use std::collections::VecDeque;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use argmin::core::observers::{Observe, ObserverMode};
use argmin::core::{CostFunction, Error as ArgminError, Executor, Gradient, IterState, KV, State};
use argmin::solver::linesearch::MoreThuenteLineSearch;
use argmin::solver::quasinewton::LBFGS;
use meniscus_rvd::Point;

use crate::report::{IterationRecord, Phase};
use crate::{CvtDomain, CvtError, StopRules};

/// Points whose energy and gradient [`EnergyProblem`] remembers. The line search asks for
/// cost then gradient at each trial point; L-BFGS then asks for the gradient at the accepted
/// point, which is one of the last trials.
pub const CACHE_ENTRIES: usize = 3;

/// What an L-BFGS run does.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LbfgsSettings {
    /// Iterations (each one line search).
    pub iterations: usize,
    /// Correction pairs remembered (`m`, at least 1).
    pub memory: usize,
    /// Early stops, relative to the starting point.
    pub stop: StopRules,
}

/// The outcome of [`CvtDomain::lbfgs`].
#[derive(Clone, Debug, PartialEq)]
pub struct LbfgsOutcome<const D: usize> {
    /// The best seeds found (lowest energy), not projected onto the surface.
    pub seeds: Vec<Point<D>>,
    /// Their energy.
    pub energy: f64,
    /// Iterate 0 (the start) and every iteration: energy, gradient norm, evaluations and
    /// seconds counted from the start of this run.
    pub records: Vec<IterationRecord>,
    /// Iterations done.
    pub iterations: usize,
    /// RVD evaluations.
    pub rvd_evaluations: usize,
    /// Seconds in the RVD.
    pub rvd_seconds: f64,
    /// Why argmin stopped.
    pub termination: String,
}

/// Counters shared between the problem and the observer.
#[derive(Default)]
struct Counters {
    evaluations: AtomicUsize,
    rvd_nanos: AtomicU64,
}

struct CacheEntry {
    param: Vec<f64>,
    cost: f64,
    gradient: Vec<f64>,
}

/// The CVT energy as an argmin problem over the flattened seed coordinates (seed-major),
/// scaled by `1 / (2 m̄)`, evaluating each distinct point once.
pub struct EnergyProblem<'a, const D: usize> {
    domain: &'a CvtDomain<D>,
    scale: f64,
    cache: RefCell<VecDeque<CacheEntry>>,
    counters: Arc<Counters>,
    failure: RefCell<Option<CvtError>>,
}

impl<'a, const D: usize> EnergyProblem<'a, D> {
    /// The problem of `seeds` seeds on `domain`.
    pub fn new(domain: &'a CvtDomain<D>, seeds: usize) -> Self {
        let mean_mass = domain.area() / seeds.max(1) as f64;
        Self {
            domain,
            scale: 1.0 / (2.0 * mean_mass),
            cache: RefCell::new(VecDeque::with_capacity(CACHE_ENTRIES)),
            counters: Arc::new(Counters::default()),
            failure: RefCell::new(None),
        }
    }

    /// The factor between argmin's cost and `F`.
    pub fn scale(&self) -> f64 {
        self.scale
    }

    /// RVD evaluations so far.
    pub fn evaluations(&self) -> usize {
        self.counters.evaluations.load(Ordering::Relaxed)
    }

    /// Scaled cost and gradient at `param`, from the cache or from one new RVD.
    pub fn evaluate(&self, param: &[f64]) -> Result<(f64, Vec<f64>), CvtError> {
        let same = |a: &[f64]| {
            a.len() == param.len() && a.iter().zip(param).all(|(x, y)| x.to_bits() == y.to_bits())
        };
        if let Some(e) = self.cache.borrow().iter().find(|e| same(&e.param)) {
            return Ok((e.cost, e.gradient.clone()));
        }
        let seeds: Vec<Point<D>> = param
            .chunks_exact(D)
            .map(|c| {
                let mut p = [0.0; D];
                p.copy_from_slice(c);
                p
            })
            .collect();
        let t0 = Instant::now();
        let moments = self.domain.evaluate(&seeds)?;
        self.counters
            .rvd_nanos
            .fetch_add(t0.elapsed().as_nanos() as u64, Ordering::Relaxed);
        self.counters.evaluations.fetch_add(1, Ordering::Relaxed);
        let cost = moments.energy * self.scale;
        let gradient: Vec<f64> = moments
            .gradient
            .iter()
            .flat_map(|g| g.iter().map(|x| x * self.scale))
            .collect();
        let mut cache = self.cache.borrow_mut();
        if cache.len() == CACHE_ENTRIES {
            cache.pop_front();
        }
        cache.push_back(CacheEntry {
            param: param.to_vec(),
            cost,
            gradient: gradient.clone(),
        });
        Ok((cost, gradient))
    }

    fn evaluate_for_argmin(&self, param: &[f64]) -> Result<(f64, Vec<f64>), ArgminError> {
        self.evaluate(param).map_err(|e| {
            let message = e.to_string();
            self.failure.borrow_mut().get_or_insert(e);
            ArgminError::msg(message)
        })
    }
}

impl<const D: usize> CostFunction for EnergyProblem<'_, D> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, param: &Vec<f64>) -> Result<f64, ArgminError> {
        Ok(self.evaluate_for_argmin(param)?.0)
    }
}

impl<const D: usize> Gradient for EnergyProblem<'_, D> {
    type Param = Vec<f64>;
    type Gradient = Vec<f64>;

    fn gradient(&self, param: &Vec<f64>) -> Result<Vec<f64>, ArgminError> {
        Ok(self.evaluate_for_argmin(param)?.1)
    }
}

type LbfgsState = IterState<Vec<f64>, Vec<f64>, (), (), (), f64>;

/// Records every iterate (argmin observers must be `'static`: the log is shared).
struct Recorder {
    log: Arc<Mutex<Vec<IterationRecord>>>,
    counters: Arc<Counters>,
    start: Instant,
    /// `1 / scale`: back to `F`.
    unscale: f64,
    /// `N / A²`.
    normaliser: f64,
}

impl Recorder {
    fn record(&self, state: &LbfgsState) -> Result<(), ArgminError> {
        let energy = state.get_cost() * self.unscale;
        let gradient = state.get_gradient().map_or(f64::NAN, |g| {
            g.iter().map(|x| x * x).sum::<f64>().sqrt() * self.unscale
        });
        let mut log = self
            .log
            .lock()
            .map_err(|_| ArgminError::msg("L-BFGS log poisoned"))?;
        let iteration = log.len();
        log.push(IterationRecord {
            phase: Phase::Lbfgs,
            iteration,
            energy,
            gradient_norm: gradient,
            normalised_energy: energy * self.normaliser,
            rvd_evaluations: self.counters.evaluations.load(Ordering::Relaxed),
            seconds: self.start.elapsed().as_secs_f64(),
        });
        Ok(())
    }
}

impl Observe<LbfgsState> for Recorder {
    fn observe_init(
        &mut self,
        _name: &str,
        state: &LbfgsState,
        _kv: &KV,
    ) -> Result<(), ArgminError> {
        self.record(state)
    }

    fn observe_iter(&mut self, state: &LbfgsState, _kv: &KV) -> Result<(), ArgminError> {
        self.record(state)
    }
}

impl<const D: usize> CvtDomain<D> {
    /// Runs L-BFGS (argmin, More–Thuente line search) on the energy from `seeds`. The seeds
    /// are free to leave the surface (see the module documentation); project the result with
    /// [`CvtDomain::place_all`]. Fails if `seeds` is empty, on an RVD error (for instance a
    /// non-finite seed) or on a bad setting.
    pub fn lbfgs(
        &self,
        seeds: Vec<Point<D>>,
        settings: &LbfgsSettings,
    ) -> Result<LbfgsOutcome<D>, CvtError> {
        if seeds.is_empty() {
            return Err(CvtError::NoSeeds);
        }
        if settings.memory == 0 {
            return Err(CvtError::BadConfig {
                field: "lbfgs_memory",
            });
        }
        let start = Instant::now();
        let n = seeds.len();
        let problem = EnergyProblem::new(self, n);
        let x0: Vec<f64> = seeds.iter().flat_map(|p| p.iter().copied()).collect();
        let (cost0, grad0) = problem.evaluate(&x0)?;
        let g0 = grad0.iter().map(|x| x * x).sum::<f64>().sqrt();
        let unscale = 1.0 / problem.scale;
        let counters = problem.counters.clone();
        let finish =
            |seeds: Vec<Point<D>>, cost: f64, records, iterations, termination| LbfgsOutcome {
                seeds,
                energy: cost * unscale,
                records,
                iterations,
                rvd_evaluations: counters.evaluations.load(Ordering::Relaxed),
                rvd_seconds: counters.rvd_nanos.load(Ordering::Relaxed) as f64 * 1e-9,
                termination,
            };
        let recorder = Recorder {
            log: Arc::new(Mutex::new(Vec::new())),
            counters: problem.counters.clone(),
            start,
            unscale,
            normaliser: n as f64 / (self.area() * self.area()),
        };
        let log = recorder.log.clone();
        if settings.iterations == 0 {
            let record = IterationRecord {
                phase: Phase::Lbfgs,
                iteration: 0,
                energy: cost0 * unscale,
                gradient_norm: g0 * unscale,
                normalised_energy: self.normalised_energy(cost0 * unscale, n),
                rvd_evaluations: 1,
                seconds: start.elapsed().as_secs_f64(),
            };
            return Ok(finish(
                seeds,
                cost0,
                vec![record],
                0,
                "no iteration asked".into(),
            ));
        }
        let bad = |_| CvtError::BadConfig { field: "stop" };
        let solver = LBFGS::new(MoreThuenteLineSearch::new(), settings.memory)
            .with_tolerance_grad(settings.stop.relative_gradient * g0)
            .map_err(bad)?
            .with_tolerance_cost(settings.stop.relative_energy_change * cost0.abs())
            .map_err(bad)?;
        let result = Executor::new(problem, solver)
            .configure(|state| {
                // Cost and gradient are not handed over: the solver's init asks for them (a
                // cache hit), and a preset cost would make its first energy-change test see
                // a zero change.
                state.param(x0).max_iters(settings.iterations as u64)
            })
            .add_observer(recorder, ObserverMode::Always)
            .timer(false)
            .run();
        let result = match result {
            Ok(r) => r,
            Err(e) => {
                return Err(CvtError::Optimiser {
                    message: e.to_string(),
                });
            }
        };
        let argmin::core::OptimizationResult {
            mut problem,
            mut state,
            ..
        } = result;
        if let Some(failure) = problem.take_problem().and_then(|p| p.failure.into_inner()) {
            return Err(failure);
        }
        let termination = state.get_termination_status().to_string();
        let iterations = state.get_iter() as usize;
        let best_cost = state.get_best_cost();
        let best = state.take_best_param().ok_or(CvtError::Optimiser {
            message: "argmin returned no parameter".into(),
        })?;
        let seeds = best
            .chunks_exact(D)
            .map(|c| {
                let mut p = [0.0; D];
                p.copy_from_slice(c);
                p
            })
            .collect();
        let records = match log.lock() {
            Ok(g) => g.clone(),
            Err(poisoned) => poisoned.into_inner().clone(),
        };
        Ok(finish(seeds, best_cost, records, iterations, termination))
    }
}
