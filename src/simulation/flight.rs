//! One closed-loop simulation: plant, controller and mixer composed by a single RK4 loop over the
//! whole state (plant, motors, controller integrators, reference model, adaptive parameters).
//!
//! Per grid point t_k = k dt: apply the events due at k, evaluate the closed-loop derivative at x_k
//! (this is RK4's k1, and it also yields the measurement, command and motor commands that the
//! metrics and the recorder see), check the divergence limits, take the RK4 step with the command
//! and motor effectiveness held, renormalise the quaternion. Nothing here allocates.

use nalgebra::{Vector3, Vector4};

use crate::control::BuiltController;
use crate::control::controller::{ControlOutput, Controller, Mixer};
use crate::model::plant::{self, Air, Dynamics, Measurement, Plant, PlantState};
use crate::model::scenario::Scenario;
use crate::model::surroundings::{SensingLanes, Surroundings};
use crate::numerics::integrator::{LaneState, OdeState, Rk4, VectorField};
use crate::numerics::real::{MAX_LANES, Mask, Real};
use crate::numerics::small;
use crate::simulation::metrics::{
    DivergenceReason, GridObservation, MetricsAccumulator, Outcome, RunMetrics, running_max,
};

/// State of the closed loop: plant and controller together (of one sample, or one per lane).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClosedLoopState<S: OdeState> {
    pub plant: PlantState<S::Real>,
    pub ctrl: S,
}

impl<S: OdeState> OdeState for ClosedLoopState<S> {
    type Real = S::Real;

    #[inline(always)]
    fn set_axpy(&mut self, x: &Self, h: S::Real, k: &Self) {
        self.plant.set_axpy(&x.plant, h, &k.plant);
        self.ctrl.set_axpy(&x.ctrl, h, &k.ctrl);
    }

    #[inline(always)]
    fn add_rk4(&mut self, h: S::Real, k1: &Self, k2: &Self, k3: &Self, k4: &Self) {
        self.plant.add_rk4(h, &k1.plant, &k2.plant, &k3.plant, &k4.plant);
        self.ctrl.add_rk4(h, &k1.ctrl, &k2.ctrl, &k3.ctrl, &k4.ctrl);
    }

    #[inline(always)]
    fn is_finite(&self) -> <S::Real as Real>::Mask {
        self.plant.is_finite() & self.ctrl.is_finite()
    }
}

/// Everything known at one grid point; what recorders receive.
#[derive(Debug, Clone, Copy)]
pub struct GridPoint<'a> {
    pub k: usize,
    pub t_s: f64,
    pub plant: &'a PlantState,
    /// The true outputs and rates.
    pub meas: Measurement,
    /// What the controller measured (the true values without sensing).
    pub seen: Measurement,
    /// The wind (NED, m/s; zero in still air).
    pub wind: Vector3<f64>,
    /// Command [z (m), phi, theta, psi (rad)].
    pub y_c: Vector4<f64>,
    /// Reference model outputs, when the controller has one.
    pub y_ref: Option<Vector4<f64>>,
    pub control: ControlOutput,
    /// Motor thrust commands after the mixer, before and after clipping (N).
    pub thrust_cmd_raw: Vector4<f64>,
    pub thrust_cmd: Vector4<f64>,
    pub gamma: Vector4<f64>,
    pub theta_hat_norm: f64,
}

/// The closed-loop derivative at `x` (plant, motors and controller state) with command `y_c` and
/// motor effectiveness `gamma`, written into `dx`: what the integrator evaluates four times a step.
#[inline]
pub fn closed_loop_derivative<C: Controller>(
    plant: &Plant,
    mixer: &Mixer,
    ctrl: &C,
    x: &ClosedLoopState<C::State<f64>>,
    y_c: &Vector4<f64>,
    gamma: &Vector4<f64>,
    dx: &mut ClosedLoopState<C::State<f64>>,
) {
    evaluate(plant.dynamics(), mixer, ctrl, x, y_c, gamma, None, &mut Truth, dx);
}

/// Receives the grid points of a run (and decides itself what to keep).
pub trait Recorder {
    /// Whether [`Recorder::record`] wants grid point `k` (the batched kernel gathers a lane's
    /// point only then).
    fn wants(&self, _k: usize) -> bool {
        true
    }
    fn record(&mut self, point: &GridPoint<'_>);
}

/// Keeps nothing.
pub struct NoRecorder;

impl Recorder for NoRecorder {
    #[inline]
    fn wants(&self, _k: usize) -> bool {
        false
    }
    #[inline]
    fn record(&mut self, _point: &GridPoint<'_>) {}
}

/// Result of one run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunResult {
    pub outcome: Outcome,
    pub metrics: RunMetrics,
}

/// One evaluation of the closed loop and what the metrics see of it.
#[derive(Debug, Clone, Copy)]
struct Evaluation<T: Real = f64> {
    meas: Measurement<T>,
    seen: Measurement<T>,
    control: ControlOutput<T>,
    thrust_cmd_raw: Vector4<T>,
    thrust_cmd: Vector4<T>,
    saturated: T::Mask,
}

/// An evaluation of several lanes with each quantity's lanes read out once, from which each
/// lane's evaluation is gathered.
struct LaneReadout<T: Real> {
    seen: Measurement<T>,
    z: T::Array,
    z_dot: T::Array,
    euler: [T::Array; 3],
    velocity: [T::Array; 3],
    rates: [T::Array; 3],
    specific_force: [T::Array; 3],
    u: [T::Array; 4],
    u_bl: [T::Array; 4],
    thrust_cmd_raw: [T::Array; 4],
    thrust_cmd: [T::Array; 4],
    saturated: T::Mask,
}

impl<T: Real> LaneReadout<T> {
    #[inline(always)]
    fn new(e: &Evaluation<T>) -> Self {
        let v3 = |v: &Vector3<T>| [v.x.to_lanes(), v.y.to_lanes(), v.z.to_lanes()];
        let v4 = |v: &Vector4<T>| [v[0].to_lanes(), v[1].to_lanes(), v[2].to_lanes(), v[3].to_lanes()];
        let m = &e.meas;
        Self {
            seen: e.seen,
            z: m.z.to_lanes(),
            z_dot: m.z_dot.to_lanes(),
            euler: v3(&m.euler),
            velocity: v3(&m.velocity),
            rates: v3(&m.rates),
            specific_force: v3(&m.specific_force),
            u: v4(&e.control.u),
            u_bl: v4(&e.control.u_bl),
            thrust_cmd_raw: v4(&e.thrust_cmd_raw),
            thrust_cmd: v4(&e.thrust_cmd),
            saturated: e.saturated,
        }
    }

    /// Lane `i`'s evaluation.
    #[inline(always)]
    fn get(&self, i: usize) -> Evaluation {
        let v3 = |v: &[T::Array; 3]| Vector3::new(v[0].as_ref()[i], v[1].as_ref()[i], v[2].as_ref()[i]);
        let v4 =
            |v: &[T::Array; 4]| Vector4::new(v[0].as_ref()[i], v[1].as_ref()[i], v[2].as_ref()[i], v[3].as_ref()[i]);
        Evaluation {
            meas: Measurement {
                z: self.z.as_ref()[i],
                euler: v3(&self.euler),
                z_dot: self.z_dot.as_ref()[i],
                velocity: v3(&self.velocity),
                rates: v3(&self.rates),
                specific_force: v3(&self.specific_force),
            },
            seen: self.seen.lane(i),
            control: ControlOutput {
                u: v4(&self.u),
                u_bl: v4(&self.u_bl),
            },
            thrust_cmd_raw: v4(&self.thrust_cmd_raw),
            thrust_cmd: v4(&self.thrust_cmd),
            saturated: self.saturated.lane(i),
        }
    }
}

/// What a controller measures of the true measurement. A trait rather than a closure, so that
/// it is inlined into the kernel and generated for its instruction set (a closure was compiled
/// apart, without AVX).
trait Sense<T: Real> {
    fn sense(&mut self, truth: &Measurement<T>) -> Measurement<T>;
}

/// The true measurement.
struct Truth;

impl<T: Real> Sense<T> for Truth {
    #[inline(always)]
    fn sense(&mut self, truth: &Measurement<T>) -> Measurement<T> {
        *truth
    }
}

/// A measurement held over an RK4 step in the lanes of the mask (elsewhere, the truth).
struct Held<'a, T: Real>(Option<(&'a Measurement<T>, T::Mask)>);

impl<T: Real> Sense<T> for Held<'_, T> {
    #[inline(always)]
    fn sense(&mut self, truth: &Measurement<T>) -> Measurement<T> {
        match self.0 {
            Some((h, mask)) => Measurement::select(mask, h, truth),
            None => *truth,
        }
    }
}

/// The scalar kernel's run: its sensors.
impl<R: Recorder> Sense<f64> for Run<'_, R> {
    #[inline(always)]
    fn sense(&mut self, truth: &Measurement) -> Measurement {
        self.measure(truth)
    }
}

/// Each lane's sensors.
impl<T: Real> Sense<T> for SensingLanes<T> {
    #[inline(always)]
    fn sense(&mut self, truth: &Measurement<T>) -> Measurement<T> {
        self.measure(truth)
    }
}

/// The closed-loop derivative at `x` in the wind `air`, written into `dx`, and what the metrics
/// see of it; `sense` gives what the controller measures of the true measurement.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn evaluate<T: Real, C: Controller>(
    plant: &Dynamics<T>,
    mixer: &Mixer,
    ctrl: &C,
    x: &ClosedLoopState<C::State<T>>,
    y_c: &Vector4<T>,
    gamma: &Vector4<T>,
    air: Option<&Air<T>>,
    sense: &mut impl Sense<T>,
    dx: &mut ClosedLoopState<C::State<T>>,
) -> Evaluation<T> {
    // The rigid-body accelerations depend on the motor-lag state only, so the specific force the
    // regressor needs is known before the controller runs: no algebraic loop.
    let rb = plant.rigid_body_rates(&x.plant, gamma, air);
    let meas = Measurement::new(&x.plant, &rb);
    let seen = sense.sense(&meas);
    let control = ctrl.evaluate(&seen, y_c, &x.ctrl, &mut dx.ctrl);
    let thrust_cmd_raw = mixer.thrusts(&control.u);
    let (thrust_cmd, saturated) = plant.saturate(&thrust_cmd_raw);
    if saturated.any() {
        ctrl.hedge(&mixer.deficit(&thrust_cmd_raw, &thrust_cmd), saturated, &mut dx.ctrl);
    }
    plant::assemble_derivative(&rb, &plant.motor_rates(&x.plant, &thrust_cmd), &mut dx.plant);
    Evaluation {
        meas,
        seen,
        control,
        thrust_cmd_raw,
        thrust_cmd,
        saturated,
    }
}

/// The closed loop with the command, motor effectiveness, wind and measurement held over a
/// step: what RK4 integrates.
struct ClosedLoop<'a, T: Real, C> {
    plant: &'a Dynamics<T>,
    mixer: &'a Mixer,
    ctrl: &'a C,
    y_c: &'a Vector4<T>,
    gamma: &'a Vector4<T>,
    air: Option<&'a Air<T>>,
    /// The measurement of the step's start and the lanes whose controller sees it (a sampled
    /// controller holds its measurement over the step); elsewhere each stage's true state.
    held: Option<(&'a Measurement<T>, T::Mask)>,
}

impl<T: Real, C: Controller> VectorField<ClosedLoopState<C::State<T>>> for ClosedLoop<'_, T, C> {
    #[inline(always)]
    fn derivative(&mut self, x: &ClosedLoopState<C::State<T>>, dx: &mut ClosedLoopState<C::State<T>>) {
        let mut held = Held(self.held);
        evaluate(
            self.plant, self.mixer, self.ctrl, x, self.y_c, self.gamma, self.air, &mut held, dx,
        );
    }
}

/// The divergence limits of a run, or of one run per lane.
#[derive(Debug, Clone, Copy)]
struct LimitLanes<T: Real = f64> {
    max_tilt: T,
    max_altitude_error: T,
    max_rate: T,
    max_theta_hat_norm: T,
}

impl LimitLanes {
    fn of(scenario: &Scenario) -> Self {
        let lim = &scenario.limits;
        Self {
            max_tilt: lim.max_tilt_rad,
            max_altitude_error: lim.max_altitude_error_m,
            max_rate: lim.max_rate_rad_s,
            max_theta_hat_norm: lim.max_theta_hat_norm,
        }
    }
}

impl<T: Real> LimitLanes<T> {
    fn splat(one: &LimitLanes) -> Self {
        Self {
            max_tilt: T::splat(one.max_tilt),
            max_altitude_error: T::splat(one.max_altitude_error),
            max_rate: T::splat(one.max_rate),
            max_theta_hat_norm: T::splat(one.max_theta_hat_norm),
        }
    }

    fn load(&mut self, i: usize, one: &LimitLanes) {
        self.max_tilt.set_lane(i, one.max_tilt);
        self.max_altitude_error.set_lane(i, one.max_altitude_error);
        self.max_rate.set_lane(i, one.max_rate);
        self.max_theta_hat_norm.set_lane(i, one.max_theta_hat_norm);
    }
}

/// How much of each divergence limit a point uses (1 on the limit), in the order of
/// [`crate::simulation::metrics::Limit`]: max(|phi|, |theta|) over the tilt limit, |z - z_c| over
/// the altitude-error limit, |omega| over the rate limit and |Theta_hat| over its limit. The
/// margin's `limits` term is 1 minus the largest maximum over the run of the limits it grades.
#[inline(always)]
fn limit_use<T: Real>(lim: &LimitLanes<T>, eval: &Evaluation<T>, y_c: &Vector4<T>, theta_norm: T) -> [T; 4] {
    let m = &eval.meas;
    [
        running_max(m.euler.x.abs(), m.euler.y.abs()) / lim.max_tilt,
        (m.z - y_c[0]).abs() / lim.max_altitude_error,
        small::norm(&m.rates) / lim.max_rate,
        theta_norm / lim.max_theta_hat_norm,
    ]
}

/// Why a run stops at a point, in order of precedence: which of [`STOP_REASONS`] hold.
#[inline(always)]
fn broken_limits<T: Real>(
    lim: &LimitLanes<T>,
    eval: &Evaluation<T>,
    y_c: &Vector4<T>,
    theta_norm: T,
    finite: T::Mask,
) -> [T::Mask; 5] {
    let m = &eval.meas;
    let c = &eval.thrust_cmd_raw;
    let all_finite =
        finite & c[0].is_finite() & c[1].is_finite() & c[2].is_finite() & c[3].is_finite() & theta_norm.is_finite();
    [
        !all_finite,
        m.euler.x.abs().gt(lim.max_tilt) | m.euler.y.abs().gt(lim.max_tilt),
        (m.z - y_c[0]).abs().gt(lim.max_altitude_error),
        (T::zero() + small::dot(&m.rates, &m.rates)).gt(lim.max_rate * lim.max_rate),
        theta_norm.gt(lim.max_theta_hat_norm),
    ]
}

const STOP_REASONS: [DivergenceReason; 5] = [
    DivergenceReason::NonFinite,
    DivergenceReason::AttitudeLimit,
    DivergenceReason::AltitudeErrorLimit,
    DivergenceReason::RateLimit,
    DivergenceReason::ParameterLimit,
];

/// The metrics take in the evaluation at grid index `k` (of the lanes where it is finite: a
/// non-finite point ends the run, and metrics cover the flown, finite part); returns the limits it
/// breaks.
#[inline(always)]
fn observe<T: Real>(
    acc: &mut MetricsAccumulator<T>,
    lim: &LimitLanes<T>,
    k: T,
    eval: &Evaluation<T>,
    y_c: &Vector4<T>,
    theta_norm: T,
    finite: T::Mask,
) -> [T::Mask; 5] {
    let observation = GridObservation {
        k,
        error: small::sub(&eval.meas.outputs(), y_c),
        thrust_cmd: eval.thrust_cmd,
        saturated: eval.saturated,
        theta_hat_norm: theta_norm,
        limit_use: limit_use(lim, eval, y_c, theta_norm),
    };
    acc.observe(&observation, finite);
    broken_limits(lim, eval, y_c, theta_norm, finite)
}

/// The bookkeeping of one sample's run, whichever kernel advances its state: the grid index,
/// the events (commands, motor faults) due so far and the recorder.
struct Run<'a, R> {
    scenario: &'a Scenario,
    n_steps: usize,
    k: usize,
    next_cmd: usize,
    next_fault: usize,
    /// Grid index of the next command or fault.
    next_event_k: usize,
    y_c: Vector4<f64>,
    gamma: Vector4<f64>,
    /// The run's wind and sensors, when its campaign has any.
    surroundings: Option<Surroundings>,
    /// The wind at the current grid point.
    wind: Vector3<f64>,
    recorder: R,
}

/// Where a run starts: its vehicle, closed-loop state at t = 0, step, limits and empty metrics.
struct Start<C: Controller> {
    dynamics: Dynamics,
    x: ClosedLoopState<C::State<f64>>,
    dt: f64,
    limits: LimitLanes,
    acc: MetricsAccumulator,
}

impl<C: Controller> Clone for Start<C> {
    fn clone(&self) -> Self {
        Self {
            dynamics: self.dynamics,
            x: self.x,
            dt: self.dt,
            limits: self.limits,
            acc: self.acc,
        }
    }
}

impl<'a, R: Recorder> Run<'a, R> {
    /// The run of `plant` under `ctrl` through `scenario`, and where it starts.
    fn start<C: Controller>(
        plant: &Plant,
        mixer: &Mixer,
        ctrl: &C,
        scenario: &'a Scenario,
        recorder: R,
    ) -> (Self, Start<C>) {
        let trim = mixer.trim_thrust();
        let (thrust0, _) = plant.saturate(&trim);
        let init = &scenario.initial;
        let plant0 = Plant::initial_state(init.euler, init.rates, init.velocity, thrust0);
        let gamma = Vector4::from(plant.params().gamma);
        let rb0 = plant.rigid_body_rates(&plant0, &gamma);
        let x = ClosedLoopState {
            plant: plant0,
            ctrl: ctrl.initial_state(&Measurement::new(&plant0, &rb0)),
        };
        let fault_k = scenario.first_fault_s().map(|t| scenario.step_of(t));
        let window_k = scenario.step_of((scenario.duration_s - scenario.boundedness.window_s).max(0.0));
        let run = Run {
            scenario,
            n_steps: scenario.steps(),
            k: 0,
            next_cmd: 0,
            next_fault: 0,
            next_event_k: 0,
            y_c: Vector4::zeros(),
            gamma,
            surroundings: scenario.parts.any().then(|| {
                Surroundings::new(&scenario.environment, scenario.seed, scenario.dt_s)
                    .unwrap_or_else(|e| panic!("the validated environment cannot be simulated: {e}"))
            }),
            wind: Vector3::zeros(),
            recorder,
        };
        let start = Start {
            dynamics: *plant.dynamics(),
            x,
            dt: scenario.dt_s,
            limits: LimitLanes::of(scenario),
            acc: MetricsAccumulator::new(scenario.dt_s, trim, fault_k, window_k, scenario.boundedness.bound),
        };
        (run, start)
    }

    /// Applies the commands and motor faults due at the current grid index; true when any was.
    #[inline(always)]
    fn apply_events(&mut self) -> bool {
        if self.k < self.next_event_k {
            return false;
        }
        self.apply_due_events()
    }

    #[inline(never)]
    fn apply_due_events(&mut self) -> bool {
        let (s, k) = (self.scenario, self.k);
        let mut applied = false;
        while self.next_cmd < s.commands.len() && s.step_of(s.commands[self.next_cmd].t_s) <= k {
            self.y_c = s.commands[self.next_cmd].y_c;
            self.next_cmd += 1;
            applied = true;
        }
        while self.next_fault < s.faults.len() && s.step_of(s.faults[self.next_fault].t_s) <= k {
            let f = &s.faults[self.next_fault];
            self.gamma[f.motor] = f.gamma;
            self.next_fault += 1;
            applied = true;
        }
        self.next_event_k = self.next_event_step();
        applied
    }

    /// The grid index of the next command or fault (`usize::MAX` after the last).
    fn next_event_step(&self) -> usize {
        let s = self.scenario;
        let cmd = s.commands.get(self.next_cmd).map_or(usize::MAX, |c| s.step_of(c.t_s));
        let fault = s.faults.get(self.next_fault).map_or(usize::MAX, |f| s.step_of(f.t_s));
        cmd.min(fault)
    }

    /// Hands the (finite) point at the current grid index to the recorder, when it wants it;
    /// `point` gives the evaluation, |Theta_hat|, the plant state and the reference outputs.
    #[inline]
    fn record(&mut self, point: impl FnOnce() -> (Evaluation, f64, PlantState, Option<Vector4<f64>>)) {
        if !self.recorder.wants(self.k) {
            return;
        }
        let (eval, theta_hat_norm, plant, y_ref) = point();
        self.recorder.record(&GridPoint {
            k: self.k,
            t_s: self.k as f64 * self.scenario.dt_s,
            plant: &plant,
            meas: eval.meas,
            seen: eval.seen,
            wind: self.wind,
            y_c: self.y_c,
            y_ref,
            control: eval.control,
            thrust_cmd_raw: eval.thrust_cmd_raw,
            thrust_cmd: eval.thrust_cmd,
            gamma: self.gamma,
            theta_hat_norm,
        });
    }

    /// How the run ends at the current grid index, if it does: at the first limit broken (in
    /// the order of [`STOP_REASONS`]), or at the last grid point.
    #[inline]
    fn outcome(&self, broken: impl Fn(usize) -> bool) -> Option<Outcome> {
        match (0..STOP_REASONS.len()).find(|&r| broken(r)) {
            Some(r) => Some(Outcome::Diverged {
                reason: STOP_REASONS[r],
                t_s: self.k as f64 * self.scenario.dt_s,
            }),
            None => (self.k == self.n_steps).then_some(Outcome::Completed),
        }
    }

    /// Whether the wind can move in this run.
    fn moves(&self) -> bool {
        self.surroundings.as_ref().is_some_and(Surroundings::moves)
    }

    /// Whether this run's controller sees measured signals.
    fn senses(&self) -> bool {
        self.surroundings.as_ref().is_some_and(Surroundings::senses)
    }

    /// Advances the wind to the current grid point (when it moves).
    #[inline]
    fn step_wind(&mut self) {
        if let Some(s) = &mut self.surroundings
            && s.moves()
        {
            self.wind = s.wind();
        }
    }

    /// What the controller measures at the current grid point of `truth`.
    #[inline]
    fn measure(&mut self, truth: &Measurement) -> Measurement {
        match &mut self.surroundings {
            Some(s) if s.senses() => s.measure(truth),
            _ => *truth,
        }
    }

    fn finish(self, outcome: Outcome, acc: &MetricsAccumulator) -> (RunResult, R) {
        let result = RunResult {
            outcome,
            metrics: acc.finish(&outcome),
        };
        (result, self.recorder)
    }
}

/// Flies `plant` under `ctrl` through `scenario`: the scalar kernel.
///
/// Per grid point t_k = k dt: apply the events due at k, evaluate the closed-loop derivative at
/// x_k (RK4's k1, which also yields what the metrics and the recorder see), check the divergence
/// limits, take the RK4 step with the command and motor effectiveness held, renormalise the
/// quaternion.
pub fn simulate<C: Controller>(
    plant: &Plant,
    mixer: &Mixer,
    ctrl: &C,
    scenario: &Scenario,
    recorder: &mut dyn Recorder,
) -> RunResult {
    let dynamics = plant.dynamics();
    let (mut run, start) = Run::start(plant, mixer, ctrl, scenario, recorder);
    let Start {
        mut x,
        dt,
        limits,
        mut acc,
        ..
    } = start;
    let mut k1 = x;
    let mut rk4 = Rk4::new(&x);
    let (moves, senses) = (run.moves(), run.senses());
    loop {
        run.apply_events();
        let (y_c, gamma) = (run.y_c, run.gamma);
        run.step_wind();
        let air = moves.then_some(Air {
            wind: run.wind,
            moves: true,
        });
        let eval = if senses {
            evaluate(dynamics, mixer, ctrl, &x, &y_c, &gamma, air.as_ref(), &mut run, &mut k1)
        } else {
            evaluate(
                dynamics,
                mixer,
                ctrl,
                &x,
                &y_c,
                &gamma,
                air.as_ref(),
                &mut Truth,
                &mut k1,
            )
        };
        let theta_hat_norm = ctrl.theta_hat_norm(&x.ctrl);
        let finite = x.is_finite() && k1.is_finite();
        let broken = observe(&mut acc, &limits, run.k as f64, &eval, &y_c, theta_hat_norm, finite);
        if finite {
            run.record(|| (eval, theta_hat_norm, x.plant, ctrl.reference_outputs(&x.ctrl)));
        }
        if let Some(outcome) = run.outcome(|r| broken[r]) {
            return run.finish(outcome, &acc).0;
        }
        let field = ClosedLoop {
            plant: dynamics,
            mixer,
            ctrl,
            y_c: &y_c,
            gamma: &gamma,
            air: air.as_ref(),
            held: senses.then_some((&eval.seen, true)),
        };
        rk4.step(&mut x, &k1, dt, field);
        plant::normalize_attitude(&mut x.plant);
        ctrl.after_step(&mut x.ctrl);
        run.k += 1;
    }
}

impl<R: Recorder + ?Sized> Recorder for &mut R {
    #[inline]
    fn wants(&self, k: usize) -> bool {
        (**self).wants(k)
    }
    #[inline]
    fn record(&mut self, point: &GridPoint<'_>) {
        (**self).record(point)
    }
}

/// One run for the batched kernel: a vehicle, its scenario and its recorder.
pub struct Job<'a, R> {
    pub plant: &'a Plant,
    pub scenario: &'a Scenario,
    pub recorder: R,
}

/// The lanes' state: each lane's vehicle, closed-loop state, step, grid index, limits and
/// metrics.
struct Lanes<T: Real, C: Controller> {
    dynamics: Dynamics<T>,
    x: ClosedLoopState<C::State<T>>,
    dt: T,
    k: T,
    limits: LimitLanes<T>,
    acc: MetricsAccumulator<T>,
}

impl<T: Real, C: Controller> Lanes<T, C> {
    fn splat(start: &Start<C>) -> Self {
        Self {
            dynamics: Dynamics::splat(&start.dynamics),
            x: ClosedLoopState {
                plant: start.x.plant.map(T::splat),
                ctrl: C::splat_state(&start.x.ctrl),
            },
            dt: T::splat(start.dt),
            k: T::zero(),
            limits: LimitLanes::splat(&start.limits),
            acc: MetricsAccumulator::splat(&start.acc),
        }
    }

    /// Puts a run's start into lane `i`.
    #[inline(always)]
    fn load(&mut self, i: usize, start: &Start<C>) {
        self.dynamics.load(i, &start.dynamics);
        self.x.plant.load(i, &start.x.plant);
        C::load_lane(&mut self.x.ctrl, i, &start.x.ctrl);
        self.dt.set_lane(i, start.dt);
        self.k.set_lane(i, 0.0);
        self.limits.load(i, &start.limits);
        self.acc.load(i, &start.acc);
    }
}

/// Flies every job under `ctrl`, `T::LANES` at a time, one sample per lane: the batched kernel.
/// Each lane performs the scalar kernel's operations in the same order ([`simulate`] is the same
/// code over `f64`), so every sample's result equals [`simulate`]'s bit for bit whatever lane it
/// lands in. A lane whose run ends takes the next job at the next step. `done(index, result,
/// recorder)` receives each job's result, in the order runs end.
#[inline(always)]
pub fn simulate_lanes<'a, T: Real, C: Controller, R: Recorder>(
    mixer: &Mixer,
    ctrl: &C,
    jobs: impl IntoIterator<Item = Job<'a, R>>,
    mut done: impl FnMut(usize, RunResult, R),
) {
    let mut jobs = jobs.into_iter().enumerate().peekable();
    let Some((_, first)) = jobs.peek() else {
        return;
    };
    let parts = first.scenario.parts;
    let (any_wind, any_sensing) = (parts.any_wind(), parts.any_sensing());
    let (_, mut idle) = Run::start(first.plant, mixer, ctrl, first.scenario, NoRecorder);
    let mut s = Lanes::<T, C>::splat(&idle);
    // The wind of each lane and the lanes where it moves, or whose controller measures (1.0).
    let mut air = Air {
        wind: Vector3::<T>::zeros(),
        moves: T::zero().gt(T::zero()),
    };
    let (mut moves, mut senses) = (T::zero(), T::zero());
    let mut sensing = SensingLanes::<T>::new(&parts);
    let (mut y_c, mut gamma) = (Vector4::<T>::zeros(), Vector4::<T>::repeat(T::splat(1.0)));
    let mut k1 = s.x;
    let mut rk4 = Rk4::new(&s.x);
    let mut lanes: Vec<Option<(usize, Run<'a, R>)>> = (0..T::LANES).map(|_| None).collect();
    // Lanes whose command and motor effectiveness must be loaded (refilled, or an event applied).
    let mut fresh = vec![false; T::LANES];
    loop {
        // Empty lanes take the next jobs; a lane with none left keeps a sane (finished) state.
        for (i, lane) in lanes.iter_mut().enumerate() {
            if lane.is_none()
                && let Some((index, job)) = jobs.next()
            {
                let (run, start) = Run::start(job.plant, mixer, ctrl, job.scenario, job.recorder);
                idle = start;
                s.load(i, &idle);
                fresh[i] = true;
                if any_sensing {
                    let sc = job.scenario;
                    sensing
                        .load(i, &sc.environment, sc.seed, sc.dt_s)
                        .unwrap_or_else(|e| panic!("the validated environment cannot be simulated: {e}"));
                }
                moves.set_lane(i, if run.moves() { 1.0 } else { 0.0 });
                senses.set_lane(i, if run.senses() { 1.0 } else { 0.0 });
                air.wind.load(i, &Vector3::zeros());
                *lane = Some((index, run));
            }
        }
        if lanes.iter().all(Option::is_none) {
            return;
        }
        for (i, lane) in lanes.iter_mut().enumerate() {
            if let Some((_, run)) = lane
                && (run.apply_events() | std::mem::take(&mut fresh[i]))
            {
                y_c.load(i, &run.y_c);
                gamma.load(i, &run.gamma);
            }
        }
        if any_wind {
            // Each component's lanes read out and loaded back once (a lane whose air is still
            // keeps its zero wind).
            let mut w = [[0.0; MAX_LANES]; 3];
            for (o, v) in w.iter_mut().zip([air.wind.x, air.wind.y, air.wind.z]) {
                o[..T::LANES].copy_from_slice(v.to_lanes().as_ref());
            }
            for (i, lane) in lanes.iter_mut().enumerate() {
                if let Some((_, run)) = lane
                    && run.moves()
                {
                    run.step_wind();
                    for (o, v) in w.iter_mut().zip(run.wind.iter()) {
                        o[i] = *v;
                    }
                }
            }
            air.wind = Vector3::new(
                T::from_lanes(&w[0][..T::LANES]),
                T::from_lanes(&w[1][..T::LANES]),
                T::from_lanes(&w[2][..T::LANES]),
            );
            air.moves = moves.gt(T::zero());
        }
        let wind = any_wind.then_some(&air);
        let sensed = senses.gt(T::zero());
        let eval = if any_sensing {
            // Lanes that do not sense measure the true signals, bit for bit.
            evaluate(
                &s.dynamics,
                mixer,
                ctrl,
                &s.x,
                &y_c,
                &gamma,
                wind,
                &mut sensing,
                &mut k1,
            )
        } else {
            evaluate(&s.dynamics, mixer, ctrl, &s.x, &y_c, &gamma, wind, &mut Truth, &mut k1)
        };
        let theta_hat_norm = ctrl.theta_hat_norm(&s.x.ctrl);
        let finite = s.x.is_finite() & k1.is_finite();
        let broken = observe(&mut s.acc, &s.limits, s.k, &eval, &y_c, theta_hat_norm, finite);
        let mut stops = broken[0];
        for b in &broken[1..] {
            stops = stops | *b;
        }
        let any_stops = stops.any();
        // Each quantity's lanes read out once, and only when some lane's point is wanted.
        let mut readout = None;
        for (i, lane) in lanes.iter_mut().enumerate() {
            let Some((index, run)) = lane else { continue };
            if finite.lane(i) {
                run.record(|| {
                    let evals = readout.get_or_insert_with(|| LaneReadout::new(&eval));
                    (
                        evals.get(i),
                        theta_hat_norm.lane(i),
                        s.x.plant.map(|v| v.lane(i)),
                        ctrl.reference_outputs(&C::lane_state(&s.x.ctrl, i)),
                    )
                });
            }
            if (!any_stops || !stops.lane(i)) && run.k < run.n_steps {
                continue;
            }
            if let Some(outcome) = run.outcome(|r| broken[r].lane(i)) {
                let index = *index;
                let acc = s.acc.lane(i);
                let (result, recorder) = lane.take().expect("an active lane").1.finish(outcome, &acc);
                done(index, result, recorder);
                // Until a job refills it, the lane flies a copy of the last started run (its
                // results are dropped).
                s.load(i, &idle);
            }
        }
        let field = ClosedLoop {
            plant: &s.dynamics,
            mixer,
            ctrl,
            y_c: &y_c,
            gamma: &gamma,
            air: wind,
            held: any_sensing.then_some((&eval.seen, sensed)),
        };
        rk4.step(&mut s.x, &k1, s.dt, field);
        plant::normalize_attitude(&mut s.x.plant);
        ctrl.after_step(&mut s.x.ctrl);
        s.k += T::splat(1.0);
        for (_, run) in lanes.iter_mut().flatten() {
            run.k += 1;
        }
    }
}

/// Flies `plant` under a built controller of either kind. The recorder is dynamic: the kernel is
/// generated once per controller, not once per recorder type (it asks the recorder once per grid
/// point whether it wants the point, an indirect call beside microseconds of arithmetic).
pub fn simulate_built(
    plant: &Plant,
    mixer: &Mixer,
    ctrl: &BuiltController,
    scenario: &Scenario,
    recorder: &mut dyn Recorder,
) -> RunResult {
    match ctrl {
        BuiltController::Lqr(c) => simulate(plant, mixer, c.as_ref(), scenario, recorder),
        BuiltController::MracBlock(c) => simulate(plant, mixer, c.as_ref(), scenario, recorder),
        BuiltController::MracDense(c) => simulate(plant, mixer, c.as_ref(), scenario, recorder),
    }
}

/// One recorded row of a time series.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TraceRow {
    pub t_s: f64,
    /// NED position (m).
    pub pos_ned: Vector3<f64>,
    /// Body velocity (m/s).
    pub vel_body: Vector3<f64>,
    /// Altitude (m, up) and climb rate (m/s).
    pub z: f64,
    pub z_dot: f64,
    /// [phi, theta, psi] (rad).
    pub euler: Vector3<f64>,
    /// [p, q, r] (rad/s).
    pub rates: Vector3<f64>,
    /// Command [z, phi, theta, psi] (m, rad).
    pub y_c: Vector4<f64>,
    /// Reference model outputs (NaN without a reference model).
    pub y_ref: Vector4<f64>,
    /// Virtual input and its baseline part.
    pub u: Vector4<f64>,
    pub u_bl: Vector4<f64>,
    /// Clipped motor thrust commands (N) and the motor-lag thrusts (N).
    pub thrust_cmd: Vector4<f64>,
    pub thrust: Vector4<f64>,
    /// PWM of the clipped commands (us).
    pub pwm: Vector4<f64>,
    pub gamma: Vector4<f64>,
    pub theta_hat_norm: f64,
    /// The wind and what the controller measured, when the campaign has an environment.
    pub environment: Option<TraceEnvironment>,
}

/// The environment at a recorded grid point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TraceEnvironment {
    /// Wind (NED, m/s).
    pub wind_ned: Vector3<f64>,
    /// The true specific force (m/s^2), beside its measurement.
    pub specific_force: Vector3<f64>,
    /// What the controller measured.
    pub seen: Measurement,
}

/// Records every `every`-th grid point into memory (for `simulate` and `rerun`).
pub struct TraceRecorder<'p> {
    plant: &'p Plant,
    every: usize,
    environment: bool,
    pub rows: Vec<TraceRow>,
}

impl<'p> TraceRecorder<'p> {
    /// Preallocates for the whole scenario so recording does not reallocate.
    pub fn new(plant: &'p Plant, scenario: &Scenario, every: usize) -> Self {
        let every = every.max(1);
        Self {
            plant,
            every,
            environment: scenario.parts.any(),
            rows: Vec::with_capacity(scenario.steps() / every + 2),
        }
    }
}

impl Recorder for TraceRecorder<'_> {
    fn record(&mut self, g: &GridPoint<'_>) {
        if !g.k.is_multiple_of(self.every) {
            return;
        }
        self.rows.push(TraceRow {
            t_s: g.t_s,
            pos_ned: g.plant.fixed_rows::<3>(plant::POS).into_owned(),
            vel_body: g.meas.velocity,
            z: g.meas.z,
            z_dot: g.meas.z_dot,
            euler: g.meas.euler,
            rates: g.meas.rates,
            y_c: g.y_c,
            y_ref: g.y_ref.unwrap_or(Vector4::repeat(f64::NAN)),
            u: g.control.u,
            u_bl: g.control.u_bl,
            thrust_cmd: g.thrust_cmd,
            thrust: g.plant.fixed_rows::<4>(plant::THRUST).into_owned(),
            pwm: g.thrust_cmd.map(|t| self.plant.pwm(t)),
            gamma: g.gamma,
            theta_hat_norm: g.theta_hat_norm,
            environment: self.environment.then_some(TraceEnvironment {
                wind_ned: g.wind,
                specific_force: g.meas.specific_force,
                seen: g.seen,
            }),
        });
    }
}

/// Like [`simulate_built`], but a panic inside the simulation becomes a diverged run with reason
/// `panic` (metrics NaN) and its message, so one bad sample never aborts a campaign.
pub fn simulate_catching(
    plant: &Plant,
    mixer: &Mixer,
    ctrl: &BuiltController,
    scenario: &Scenario,
    recorder: &mut dyn Recorder,
) -> (RunResult, Option<String>) {
    catch_simulation(|| simulate_built(plant, mixer, ctrl, scenario, recorder))
}

/// Runs `f`, turning a panic into [`RunResult::panicked`] and the panic message.
pub fn catch_simulation(f: impl FnOnce() -> RunResult) -> (RunResult, Option<String>) {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        Ok(r) => (r, None),
        Err(payload) => {
            let message = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".to_string());
            (RunResult::panicked(), Some(message))
        }
    }
}

impl RunResult {
    /// The result recorded for a vehicle that could not be flown.
    pub fn invalid() -> Self {
        RunResult {
            outcome: Outcome::Invalid,
            metrics: RunMetrics::UNKNOWN,
        }
    }

    /// The result recorded for a run that panicked.
    pub fn panicked() -> Self {
        RunResult {
            outcome: Outcome::Diverged {
                reason: DivergenceReason::Panic,
                t_s: f64::NAN,
            },
            metrics: RunMetrics::UNKNOWN,
        }
    }
}
