//! Per-run metrics, accumulated in O(1) memory while a simulation runs, and the run outcome.
//!
//! Tracking errors are e = y - y_c against the command (not the reference model), sampled at every
//! integration grid point t_k = k dt, k = 0..N, including the grid points of a step change.
//! z errors are in metres, angle errors in degrees.

use nalgebra::Vector4;
use serde::{Deserialize, Serialize};

use crate::numerics::real::Real;
use crate::numerics::small;

/// Why a run was stopped early.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DivergenceReason {
    /// A state, derivative or command became NaN or infinite.
    NonFinite,
    /// |phi| or |theta| exceeded the scenario's tilt limit.
    AttitudeLimit,
    /// |z - z_c| exceeded the scenario's altitude-error limit.
    AltitudeErrorLimit,
    /// |omega| exceeded the scenario's rate limit.
    RateLimit,
    /// |Theta_hat| exceeded the scenario's parameter limit.
    ParameterLimit,
    /// The simulation code panicked (a bug); the message is kept by the campaign runner.
    Panic,
}

impl DivergenceReason {
    pub const ALL: [DivergenceReason; 6] = [
        DivergenceReason::NonFinite,
        DivergenceReason::AttitudeLimit,
        DivergenceReason::AltitudeErrorLimit,
        DivergenceReason::RateLimit,
        DivergenceReason::ParameterLimit,
        DivergenceReason::Panic,
    ];

    /// Its value in the `divergence_reason` column.
    pub fn as_str(&self) -> &'static str {
        match self {
            DivergenceReason::NonFinite => "non_finite",
            DivergenceReason::AttitudeLimit => "attitude_limit",
            DivergenceReason::AltitudeErrorLimit => "altitude_error_limit",
            DivergenceReason::RateLimit => "rate_limit",
            DivergenceReason::ParameterLimit => "parameter_limit",
            DivergenceReason::Panic => "panic",
        }
    }

    pub fn from_name(name: &str) -> Option<DivergenceReason> {
        Self::ALL.into_iter().find(|r| r.as_str() == name)
    }
}

/// How a run ended: the one outcome type of a flight, of a row of `samples.parquet` read back,
/// of a search's points and of the report.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "outcome", rename_all = "snake_case")]
pub enum Outcome {
    /// Flown to the end of the scenario.
    Completed,
    /// Stopped at a divergence limit at `t_s`, or by a panic (`t_s` NaN: when is unknown).
    Diverged { reason: DivergenceReason, t_s: f64 },
    /// Not flown: the sampled parameters are not a physical vehicle.
    Invalid,
}

impl Outcome {
    pub fn is_completed(&self) -> bool {
        matches!(self, Outcome::Completed)
    }

    pub fn is_diverged(&self) -> bool {
        matches!(self, Outcome::Diverged { .. })
    }

    /// Whether the run was flown (completed or diverged).
    pub fn flown(&self) -> bool {
        !matches!(self, Outcome::Invalid)
    }

    /// Its value in the `outcome` column.
    pub fn as_str(&self) -> &'static str {
        match self {
            Outcome::Completed => "completed",
            Outcome::Diverged { .. } => "diverged",
            Outcome::Invalid => "invalid",
        }
    }

    /// The outcome a row of `samples.parquet` records in its `outcome`, `divergence_reason` and
    /// `divergence_time_s` columns.
    pub fn from_columns(outcome: Option<&str>, reason: Option<&str>, t_s: Option<f64>) -> Outcome {
        match outcome {
            Some("completed") => Outcome::Completed,
            Some("diverged") => Outcome::Diverged {
                reason: reason
                    .and_then(DivergenceReason::from_name)
                    .unwrap_or(DivergenceReason::Panic),
                t_s: t_s.unwrap_or(f64::NAN),
            },
            _ => Outcome::Invalid,
        }
    }

    pub fn reason(&self) -> Option<DivergenceReason> {
        match self {
            Outcome::Diverged { reason, .. } => Some(*reason),
            _ => None,
        }
    }

    pub fn divergence_time_s(&self) -> Option<f64> {
        match self {
            Outcome::Diverged { t_s, .. } => Some(*t_s),
            _ => None,
        }
    }
}

/// In words: `completed`, `diverged at 3.214 s (attitude_limit)`, `panicked` or `invalid`.
impl std::fmt::Display for Outcome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Outcome::Diverged {
                reason: DivergenceReason::Panic,
                ..
            } => f.write_str("panicked"),
            Outcome::Diverged { reason, t_s } => write!(f, "diverged at {t_s:.3} s ({})", reason.as_str()),
            other => f.write_str(other.as_str()),
        }
    }
}

/// How a diverged run counts in a metric when diverged runs count as worse than any completed one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WhenDiverged {
    /// +inf: more is worse (every error, effort and adaptation metric).
    Infinite,
    /// The value it reached: the time flown, where less is worse (0 when a panic left none).
    AsFlown,
}

/// One metric: its column (snake_case with the unit as suffix), unit, label and how a diverged
/// run counts in it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MetricDef {
    pub metric: Metric,
    /// Its column in `samples.parquet`, `summary.parquet`, checks and requirements.
    pub column: &'static str,
    /// "m", "deg", "N", "N/s", "s", "1" (a fraction or a norm without unit).
    pub unit: &'static str,
    /// For axes and tables: "RMSE z".
    pub label: &'static str,
    pub when_diverged: WhenDiverged,
    /// Whether it exists only after a motor fault (a sample without one has no value).
    pub after_fault: bool,
}

/// The metric registry: one entry per metric, from which [`Metric`], [`Metric::ALL`],
/// [`METRICS`] and every column list derive. A metric's value is computed where it accumulates
/// (`MetricsAccumulator::finish`): adding a metric is an entry here and its accumulation.
macro_rules! metrics {
    ($($(#[$doc:meta])* $variant:ident: $column:literal, $unit:literal, $label:literal, $diverged:ident, $after_fault:literal;)*) => {
        /// A per-run metric with a value: the typed key statistics, checks and reports use.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub enum Metric {
            $($(#[$doc])* $variant,)*
        }

        impl Metric {
            /// Every metric, in column order.
            pub const ALL: [Metric; METRICS.len()] = [$(Metric::$variant,)*];
        }

        /// Every metric's definition, in column order.
        pub const METRICS: [MetricDef; [$($column,)*].len()] = [$(MetricDef {
            metric: Metric::$variant,
            column: $column,
            unit: $unit,
            label: $label,
            when_diverged: WhenDiverged::$diverged,
            after_fault: $after_fault,
        },)*];
    };
}

metrics! {
    /// RMSE of z against the command over the run (m).
    RmseZ: "rmse_z_m", "m", "RMSE z", Infinite, false;
    /// RMSE of phi (deg).
    RmsePhi: "rmse_phi_deg", "deg", "RMSE φ", Infinite, false;
    /// RMSE of theta (deg).
    RmseTheta: "rmse_theta_deg", "deg", "RMSE θ", Infinite, false;
    /// RMSE of psi (deg).
    RmsePsi: "rmse_psi_deg", "deg", "RMSE ψ", Infinite, false;
    /// Largest |error| of z (m).
    MaxAbsErrZ: "max_abs_err_z_m", "m", "max |error| z", Infinite, false;
    MaxAbsErrPhi: "max_abs_err_phi_deg", "deg", "max |error| φ", Infinite, false;
    MaxAbsErrTheta: "max_abs_err_theta_deg", "deg", "max |error| θ", Infinite, false;
    MaxAbsErrPsi: "max_abs_err_psi_deg", "deg", "max |error| ψ", Infinite, false;
    /// RMSE of z from the first fault to the end (m); none without a fault or when the run ended
    /// before it.
    RmsePostFaultZ: "rmse_post_fault_z_m", "m", "RMSE z after the fault", Infinite, true;
    RmsePostFaultPhi: "rmse_post_fault_phi_deg", "deg", "RMSE φ after the fault", Infinite, true;
    RmsePostFaultTheta: "rmse_post_fault_theta_deg", "deg", "RMSE θ after the fault", Infinite, true;
    RmsePostFaultPsi: "rmse_post_fault_psi_deg", "deg", "RMSE ψ after the fault", Infinite, true;
    /// RMS over time and motors of the motor thrust command minus the nominal trim (N).
    ThrustCmdRmsDev: "thrust_cmd_rms_dev_n", "N", "thrust command RMS deviation", Infinite, false;
    /// Mean over time of sum_i |d T_cmd,i / dt| (N/s): how busy the motor commands are (Fig. 6).
    ThrustCmdVariation: "thrust_cmd_variation_n_per_s", "N/s", "thrust command variation", Infinite, false;
    /// Fraction of grid points at which any motor command was clipped.
    SaturationFraction: "saturation_fraction", "1", "saturated fraction", Infinite, false;
    /// Peak Frobenius norm of Theta_hat (0 for LQR).
    ThetaHatNormMax: "theta_hat_norm_max", "1", "max ‖Θ̂‖", Infinite, false;
    /// Largest |[e_z (m), e_phi, e_theta, e_psi (rad)]| over the final window (none if not reached).
    FinalWindowErrorMax: "final_window_error_max", "1", "final-window error", Infinite, false;
    /// Simulated time (s): the duration, or the divergence time.
    FlownS: "flown_s", "s", "time flown", AsFlown, false;
}

/// Metrics of one run: every [`Metric`]'s value (NaN where it has none), the `bounded` flag and
/// the use of each divergence limit. Over the part actually flown when the run diverged.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunMetrics {
    /// Indexed by [`Metric`] (`metrics[Metric::RmseZ]`).
    pub values: [f64; METRICS.len()],
    /// Completed and `final_window_error_max <= bound`.
    pub bounded: bool,
    /// The largest share of each divergence limit ([`Limit`] order) any point of the run used
    /// (1 on the limit; see `simulation::margin`). Recorded as columns beside the margin, not
    /// summarised metrics.
    pub limit_use: [f64; 4],
    /// The largest of `limit_use`.
    pub limit_use_max: f64,
}

impl RunMetrics {
    /// Every value unknown: a run with nothing flown (a panic, an invalid vehicle).
    pub const UNKNOWN: RunMetrics = RunMetrics {
        values: [f64::NAN; METRICS.len()],
        bounded: false,
        limit_use: [f64::NAN; 4],
        limit_use_max: f64::NAN,
    };
}

impl std::ops::Index<Metric> for RunMetrics {
    type Output = f64;
    fn index(&self, m: Metric) -> &f64 {
        &self.values[m as usize]
    }
}

impl std::ops::IndexMut<Metric> for RunMetrics {
    fn index_mut(&mut self, m: Metric) -> &mut f64 {
        &mut self.values[m as usize]
    }
}

/// The divergence limits of `[scenario.limits]`, in the order of [`RunMetrics::limit_use`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Limit {
    Tilt,
    AltitudeError,
    Rate,
    ThetaHat,
}

impl Limit {
    pub const ALL: [Limit; 4] = [Limit::Tilt, Limit::AltitudeError, Limit::Rate, Limit::ThetaHat];

    /// Its name in `[scenario.requirement].limits`.
    pub fn name(self) -> &'static str {
        match self {
            Limit::Tilt => "tilt",
            Limit::AltitudeError => "altitude_error",
            Limit::Rate => "rate",
            Limit::ThetaHat => "theta_hat",
        }
    }

    /// Its column of the largest share used (`tilt_use_max`, ...).
    pub fn column(self) -> &'static str {
        match self {
            Limit::Tilt => "tilt_use_max",
            Limit::AltitudeError => "altitude_error_use_max",
            Limit::Rate => "rate_use_max",
            Limit::ThetaHat => "theta_hat_use_max",
        }
    }

    pub fn from_name(name: &str) -> Option<Limit> {
        Limit::ALL.into_iter().find(|l| l.name() == name)
    }
}

impl Metric {
    /// The tracking RMSE of [z, phi, theta, psi], with the channel's label and unit.
    pub const RMSE: [(Metric, &'static str, &'static str); 4] = [
        (Metric::RmseZ, "z", "m"),
        (Metric::RmsePhi, "φ", "deg"),
        (Metric::RmseTheta, "θ", "deg"),
        (Metric::RmsePsi, "ψ", "deg"),
    ];

    /// Its entry in the registry.
    pub fn def(self) -> &'static MetricDef {
        &METRICS[self as usize]
    }

    /// Its column in `samples.parquet` and everywhere else (`rmse_z_m`).
    pub fn column(self) -> &'static str {
        self.def().column
    }

    pub fn from_column(column: &str) -> Option<Metric> {
        METRICS.iter().find(|d| d.column == column).map(|d| d.metric)
    }

    /// Its value in a run's metrics.
    pub fn of(self, m: &RunMetrics) -> f64 {
        m[self]
    }

    /// Whether the metric exists only after a fault (so a sample without one has no value).
    pub fn needs_fault(self) -> bool {
        self.def().after_fault
    }

    /// The value a diverged run counts with when diverged runs count as worse than any completed
    /// run ([`WhenDiverged`]).
    pub fn worst_if_diverged(self, value: f64) -> f64 {
        match self.def().when_diverged {
            WhenDiverged::AsFlown if value.is_nan() => 0.0,
            WhenDiverged::AsFlown => value,
            WhenDiverged::Infinite => f64::INFINITY,
        }
    }
}

impl std::fmt::Display for Metric {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.column())
    }
}

/// What the accumulator sees at one grid point (of one run, or of one run per lane).
#[derive(Debug, Clone, Copy)]
pub struct GridObservation<T: Real = f64> {
    /// Grid index (a real so that it can live in a lane; exact far beyond any run's length).
    pub k: T,
    /// y - y_c in m and rad.
    pub error: Vector4<T>,
    /// Clipped motor thrust commands (N).
    pub thrust_cmd: Vector4<T>,
    pub saturated: T::Mask,
    pub theta_hat_norm: T,
    /// Share of each divergence limit used at this point ([`Limit`] order; 1 on the limit).
    pub limit_use: [T; 4],
}

/// Streaming accumulator of [`RunMetrics`], of one run or of one run per lane: the same code
/// over `f64` and over the batched kernel's lanes. Counts are reals (exact below 2^53), and
/// "the first fault was reached" or "inside the final window" are comparisons of the grid index
/// rather than branches, so every lane performs the scalar operations in the scalar order.
#[derive(Debug, Clone, Copy)]
pub struct MetricsAccumulator<T: Real = f64> {
    dt: T,
    trim: Vector4<T>,
    /// Grid index of the first fault (+inf without one).
    fault_k: T,
    window_k: T,
    bound: T,
    count: T,
    sum_sq: Vector4<T>,
    max_abs: Vector4<T>,
    count_pf: T,
    sum_sq_pf: Vector4<T>,
    effort_sq: T,
    variation: T,
    last_cmd: Vector4<T>,
    saturated: T,
    theta_max: T,
    limit_use: [T; 4],
    window_max: T,
    window_count: T,
    last_k: T,
}

/// `f64::max(m, v)` for a running maximum `m` that is never NaN (nor -0: every quantity
/// maximised here is an absolute value, a norm or a ratio of them): `v` when it is larger.
#[inline(always)]
pub fn running_max<T: Real>(m: T, v: T) -> T {
    T::select(v.gt(m), v, m)
}

impl MetricsAccumulator<f64> {
    /// `fault_k`: grid index of the first fault; `window_k`: first grid index of the boundedness window.
    pub fn new(dt: f64, trim: Vector4<f64>, fault_k: Option<usize>, window_k: usize, bound: f64) -> Self {
        Self {
            dt,
            trim,
            fault_k: fault_k.map_or(f64::INFINITY, |k| k as f64),
            window_k: window_k as f64,
            bound,
            count: 0.0,
            sum_sq: Vector4::zeros(),
            max_abs: Vector4::zeros(),
            count_pf: 0.0,
            sum_sq_pf: Vector4::zeros(),
            effort_sq: 0.0,
            variation: 0.0,
            last_cmd: Vector4::zeros(),
            saturated: 0.0,
            theta_max: 0.0,
            limit_use: [0.0; 4],
            window_max: 0.0,
            window_count: 0.0,
            last_k: 0.0,
        }
    }

    pub fn finish(&self, outcome: &Outcome) -> RunMetrics {
        use Metric::*;
        let n = self.count.max(1.0);
        let to_units = |v: Vector4<f64>| [v[0], v[1].to_degrees(), v[2].to_degrees(), v[3].to_degrees()];
        let rmse = to_units((self.sum_sq / n).map(f64::sqrt));
        let rmse_post_fault = if self.count_pf > 0.0 {
            to_units((self.sum_sq_pf / self.count_pf).map(f64::sqrt))
        } else {
            [f64::NAN; 4]
        };
        let flown_s = self.last_k * self.dt;
        let final_window_error_max = if self.window_count > 0.0 {
            self.window_max
        } else {
            f64::NAN
        };
        let mut m = RunMetrics::UNKNOWN;
        for (channels, values) in [
            ([RmseZ, RmsePhi, RmseTheta, RmsePsi], rmse),
            (
                [MaxAbsErrZ, MaxAbsErrPhi, MaxAbsErrTheta, MaxAbsErrPsi],
                to_units(self.max_abs),
            ),
            (
                [RmsePostFaultZ, RmsePostFaultPhi, RmsePostFaultTheta, RmsePostFaultPsi],
                rmse_post_fault,
            ),
        ] {
            for (metric, v) in channels.into_iter().zip(values) {
                m[metric] = v;
            }
        }
        m[ThrustCmdRmsDev] = (self.effort_sq / (4.0 * n)).sqrt();
        m[ThrustCmdVariation] = if flown_s > 0.0 { self.variation / flown_s } else { 0.0 };
        m[SaturationFraction] = self.saturated / n;
        m[ThetaHatNormMax] = self.theta_max;
        m[FinalWindowErrorMax] = final_window_error_max;
        m[FlownS] = flown_s;
        m.bounded = outcome.is_completed() && final_window_error_max <= self.bound;
        m.limit_use = self.limit_use;
        m.limit_use_max = self.limit_use.into_iter().fold(0.0, f64::max);
        m
    }
}

/// Reals in a [`MetricsAccumulator`]: 13 numbers, 5 four-vectors and the 4 limit shares.
const ACCUMULATOR_FIELDS: usize = 13 + 5 * 4 + 4;

impl<T: Real> MetricsAccumulator<T> {
    /// `one` in every lane.
    pub fn splat(one: &MetricsAccumulator<f64>) -> Self {
        let v4 = |v: &Vector4<f64>| v.map(T::splat);
        let o = one;
        Self {
            dt: T::splat(o.dt),
            trim: v4(&o.trim),
            fault_k: T::splat(o.fault_k),
            window_k: T::splat(o.window_k),
            bound: T::splat(o.bound),
            count: T::splat(o.count),
            sum_sq: v4(&o.sum_sq),
            max_abs: v4(&o.max_abs),
            count_pf: T::splat(o.count_pf),
            sum_sq_pf: v4(&o.sum_sq_pf),
            effort_sq: T::splat(o.effort_sq),
            variation: T::splat(o.variation),
            last_cmd: v4(&o.last_cmd),
            saturated: T::splat(o.saturated),
            theta_max: T::splat(o.theta_max),
            limit_use: o.limit_use.map(T::splat),
            window_max: T::splat(o.window_max),
            window_count: T::splat(o.window_count),
            last_k: T::splat(o.last_k),
        }
    }

    /// Every field of lane `i`, as `f` visits them: the one list [`Self::load`] and
    /// [`Self::lane`] share.
    #[inline(always)]
    fn fields(&mut self, mut f: impl FnMut(&mut T)) {
        for v in [
            &mut self.dt,
            &mut self.fault_k,
            &mut self.window_k,
            &mut self.bound,
            &mut self.count,
            &mut self.count_pf,
            &mut self.effort_sq,
            &mut self.variation,
            &mut self.saturated,
            &mut self.theta_max,
            &mut self.window_max,
            &mut self.window_count,
            &mut self.last_k,
        ] {
            f(v);
        }
        for v in [
            &mut self.trim,
            &mut self.sum_sq,
            &mut self.max_abs,
            &mut self.sum_sq_pf,
            &mut self.last_cmd,
        ] {
            v.iter_mut().for_each(&mut f);
        }
        self.limit_use.iter_mut().for_each(f);
    }

    /// Puts `one` into lane `i`.
    pub fn load(&mut self, i: usize, one: &MetricsAccumulator<f64>) {
        let values = (*one).values(|v| *v);
        let mut n = 0;
        self.fields(|v| {
            v.set_lane(i, values[n]);
            n += 1;
        });
    }

    /// The accumulator of lane `i`.
    pub fn lane(&self, i: usize) -> MetricsAccumulator<f64> {
        let values = (*self).values(|v| v.lane(i));
        let mut one = MetricsAccumulator::<f64>::new(0.0, Vector4::zeros(), None, 0, 0.0);
        let mut n = 0;
        one.fields(|v| {
            *v = values[n];
            n += 1;
        });
        one
    }

    /// `f` of every field, in the order of [`Self::fields`].
    fn values(mut self, f: impl Fn(&T) -> f64) -> [f64; ACCUMULATOR_FIELDS] {
        let mut values = [0.0; ACCUMULATOR_FIELDS];
        let mut n = 0;
        self.fields(|v| {
            values[n] = f(v);
            n += 1;
        });
        values
    }

    /// Takes in a grid point of the lanes where `keep` holds (the others stay as they were).
    #[inline(always)]
    pub fn observe(&mut self, o: &GridObservation<T>, keep: T::Mask) {
        let one = T::splat(1.0);
        let keep_if = |new: T, old: T| T::select(keep, new, old);
        let e = &o.error;
        let e2 = Vector4::new(e[0] * e[0], e[1] * e[1], e[2] * e[2], e[3] * e[3]);
        let has_last = self.count.gt(T::zero());
        self.count = keep_if(self.count + one, self.count);
        let post_fault = keep & self.fault_k.le(o.k);
        self.count_pf = T::select(post_fault, self.count_pf + one, self.count_pf);
        for c in 0..4 {
            self.sum_sq[c] = keep_if(self.sum_sq[c] + e2[c], self.sum_sq[c]);
            self.max_abs[c] = keep_if(running_max(self.max_abs[c], e[c].abs()), self.max_abs[c]);
            self.sum_sq_pf[c] = T::select(post_fault, self.sum_sq_pf[c] + e2[c], self.sum_sq_pf[c]);
        }
        // |T_cmd - trim|^2 and sum_i |T_cmd,i - T_last,i| in nalgebra's order (0 + the dot
        // product, a fold from 0).
        let dev = small::sub(&o.thrust_cmd, &self.trim);
        self.effort_sq = keep_if(self.effort_sq + (T::zero() + small::dot(&dev, &dev)), self.effort_sq);
        let mut change = T::zero();
        for c in 0..4 {
            change += (o.thrust_cmd[c] - self.last_cmd[c]).abs();
        }
        self.variation = T::select(keep & has_last, self.variation + change, self.variation);
        for c in 0..4 {
            self.last_cmd[c] = keep_if(o.thrust_cmd[c], self.last_cmd[c]);
        }
        self.saturated = T::select(keep & o.saturated, self.saturated + one, self.saturated);
        self.theta_max = keep_if(running_max(self.theta_max, o.theta_hat_norm), self.theta_max);
        for (m, u) in self.limit_use.iter_mut().zip(o.limit_use) {
            *m = keep_if(running_max(*m, u), *m);
        }
        let in_window = keep & self.window_k.le(o.k);
        let norm = small::norm(e);
        self.window_count = T::select(in_window, self.window_count + one, self.window_count);
        self.window_max = T::select(in_window, running_max(self.window_max, norm), self.window_max);
        self.last_k = keep_if(o.k, self.last_k);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metric_keys_name_the_columns_in_order() {
        for (i, m) in Metric::ALL.iter().enumerate() {
            assert_eq!(*m as usize, i);
            assert_eq!(METRICS[i].metric, *m);
            assert_eq!(Metric::from_column(m.column()), Some(*m));
            // The column carries its unit as a suffix (none for fractions and norms).
            let suffix = match m.def().unit {
                "m" => "_m",
                "deg" => "_deg",
                "N" => "_n",
                "N/s" => "_n_per_s",
                "s" => "_s",
                "1" => "",
                other => panic!("{m}: unit {other} has no column suffix"),
            };
            assert!(m.column().ends_with(suffix), "{m}");
        }
        assert_eq!(Metric::FinalWindowErrorMax.column(), "final_window_error_max");
        assert_eq!(Metric::FlownS.worst_if_diverged(f64::NAN), 0.0);
        assert_eq!(Metric::RmseZ.worst_if_diverged(0.1), f64::INFINITY);
    }

    #[test]
    fn rmse_and_window_of_a_known_error_sequence() {
        let trim = Vector4::repeat(1.0);
        let mut acc = MetricsAccumulator::new(0.5, trim, Some(2), 3, 0.25);
        let errors = [0.0, 0.3, 0.4, 0.2, 0.1];
        for (k, &e) in errors.iter().enumerate() {
            acc.observe(
                &GridObservation {
                    k: k as f64,
                    error: Vector4::new(e, 0.0, e.to_radians(), 0.0),
                    thrust_cmd: trim + Vector4::new(e, 0.0, 0.0, 0.0),
                    saturated: k == 1,
                    theta_hat_norm: k as f64,
                    limit_use: [0.1 * k as f64, 0.0, 0.05, 0.0],
                },
                true,
            );
        }
        let m = acc.finish(&Outcome::Completed);
        let rms = ((0.09 + 0.16 + 0.04 + 0.01) / 5.0f64).sqrt();
        assert!((m[Metric::RmseZ] - rms).abs() < 1e-15);
        assert!(
            (m[Metric::RmseTheta] - rms).abs() < 1e-12,
            "angles are reported in degrees"
        );
        assert_eq!(m[Metric::MaxAbsErrZ], 0.4);
        assert!((m[Metric::RmsePostFaultZ] - ((0.16 + 0.04 + 0.01) / 3.0f64).sqrt()).abs() < 1e-15);
        assert!((m[Metric::SaturationFraction] - 0.2).abs() < 1e-15);
        assert_eq!(m[Metric::ThetaHatNormMax], 4.0);
        let window = (0.2f64.powi(2) + 0.2f64.to_radians().powi(2)).sqrt();
        assert!((m[Metric::FinalWindowErrorMax] - window).abs() < 1e-15);
        assert!(m.bounded);
        assert_eq!(m[Metric::FlownS], 2.0);
        // variation: |0.3| + |0.1| + |0.2| + |0.1| over 2 s
        assert!((m[Metric::ThrustCmdVariation] - 0.7 / 2.0).abs() < 1e-15);
        assert!(
            !acc.finish(&Outcome::Diverged {
                reason: DivergenceReason::RateLimit,
                t_s: 2.0
            })
            .bounded
        );
    }
}
