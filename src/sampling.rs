//! From a validated campaign and a sample index to one sampled case: the plant that flies and its
//! scenario. Every sample draws from its own random stream, seeded from (master seed, sample index)
//! alone, and the designs (plain random, Latin hypercube, scrambled Sobol') are functions of the
//! index, so a sample's draws do not depend on thread count, shard split or order.
//!
//! Each uncertain parameter gets one dimension of a uniform vector u in (0, 1)^d, in the order of
//! [`crate::model::parameters::PARAMETERS`] (then the choice of failing motors), and its value is the distribution's quantile at u_d.

use rand::RngExt;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::Open01;

use crate::campaign::Campaign;
use crate::campaign::distribution::{Distribution, U_HIGHEST, U_LOWEST, choice_index};
use crate::campaign::spec::SamplingMethod;
use crate::campaign::spec::{CampaignSpec, FaultSpec};
use crate::campaign::uncertainty::UncertainParam;
use crate::model::parameters::Target;
use crate::model::scenario::{FaultEvent, Scenario};
use crate::model::vehicle::{MOTORS, VehicleParams};

pub use crate::numerics::splitmix64;

/// The seed of sample `index`'s stream: a mix of the master seed and the index. The stream is
/// ChaCha8 seeded with it (`rand_chacha`, portable and stable across platforms).
pub fn sample_seed(master_seed: u64, index: u64) -> u64 {
    splitmix64(master_seed ^ splitmix64(index))
}

/// A keyed pseudo-random permutation of 0..n (a balanced Feistel network with cycle walking): the
/// Latin-hypercube stratum of a sample, computed in O(1) memory.
pub fn permute(index: u64, n: u64, key: u64) -> u64 {
    debug_assert!(index < n);
    if n <= 1 {
        return 0;
    }
    let bits = (64 - (n - 1).leading_zeros()).max(2);
    let half = bits.div_ceil(2);
    let mask = (1u64 << half) - 1;
    let mut x = index;
    loop {
        let (mut l, mut r) = (x >> half, x & mask);
        for round in 0..4u64 {
            let f = splitmix64(key ^ (round << 56) ^ r) & mask;
            (l, r) = (r, l ^ f);
        }
        x = (l << half) | r;
        if x < n {
            return x;
        }
    }
}

/// The fault a sample flies with, when the campaign samples one.
#[derive(Debug, Clone, PartialEq)]
pub struct SampledFault {
    pub t_s: f64,
    /// Failing motors, 1-based.
    pub motors: Vec<usize>,
    /// Effectiveness of each motor after the fault (the plant's initial value for motors that do
    /// not fail).
    pub gamma: [f64; MOTORS],
}

/// One sample: what flies and through which scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct SampledCase {
    pub index: u64,
    pub seed: u64,
    pub plant: VehicleParams,
    pub scenario: Scenario,
    pub fault: Option<SampledFault>,
    /// The payload, when the payload model is used.
    pub payload: Option<Payload>,
}

/// A payload the payload model mounted on a sample's vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Payload {
    pub mass_kg: f64,
    /// Its centre in the body frame (m).
    pub position_m: [f64; 3],
}

/// Draws sample `index` of a campaign.
pub fn draw_case(campaign: &Campaign, index: u64) -> SampledCase {
    let seed = sample_seed(campaign.seed(), index);
    let u = uniforms(campaign, seed, index);
    let mut case = case_at(campaign, &u);
    (case.index, case.seed, case.scenario.seed) = (index, seed, seed);
    case
}

/// The unit-cube coordinate of a standard-normal one, u = Phi(z), kept inside
/// [`U_LOWEST`, `U_HIGHEST`] where validation evaluated every quantile function (a search or a
/// rare-event estimate moves in standard-normal space).
pub fn unit_coordinate(z: f64) -> f64 {
    crate::stats::normal_cdf(z).clamp(U_LOWEST, U_HIGHEST)
}

/// Independent uniforms from stream `seed`: a plain random design's point.
pub fn random_uniforms(campaign: &Campaign, seed: u64) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..campaign.uncertainty().dimensions())
        .map(|_| rng.sample(Open01))
        .collect()
}

/// Sample `index`'s point u in (0, 1)^d of the campaign's design, from its stream `seed`.
pub fn uniforms(campaign: &Campaign, seed: u64, index: u64) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..campaign.uncertainty().dimensions())
        .map(|d| {
            let v: f64 = rng.sample(Open01);
            match campaign.sampling() {
                SamplingMethod::Random => v,
                SamplingMethod::LatinHypercube => {
                    let key = splitmix64(campaign.seed() ^ 0x4c48_535f_0000_0000 ^ d as u64);
                    (permute(index, campaign.design_samples(), key) as f64 + v) / campaign.design_samples() as f64
                }
                SamplingMethod::Sobol => {
                    let s =
                        sobol_burley::sample(index as u32, d as u32, (splitmix64(campaign.seed()) >> 32) as u32) as f64;
                    // Points are f32 grid values k / 2^23 and can be 0: the offset keeps them inside
                    // (0, 1) without leaving their cell.
                    s + 0.5 / (1u64 << 24) as f64
                }
            }
        })
        .collect()
}

/// What one coordinate of the unit cube decides (in dimension order).
#[derive(Debug, Clone, PartialEq)]
pub enum Coordinate {
    /// A parameter with a continuous distribution: its key.
    Continuous(&'static str),
    /// A choice among categories (a `choice` distribution, or which motors fail): a name, each
    /// category's label and the cumulative probabilities that map u to a category.
    Categorical {
        name: String,
        labels: Vec<String>,
        cumulative: Vec<f64>,
    },
}

impl Coordinate {
    pub fn name(&self) -> &str {
        match self {
            Coordinate::Continuous(key) => key,
            Coordinate::Categorical { name, .. } => name,
        }
    }

    /// The name in column names (`z_<column>`, `u_<column>`): the key with `_` for `.`, so that
    /// SQL can name it unquoted (`z_payload_mass`).
    pub fn column(&self) -> String {
        self.name().replace('.', "_")
    }
}

/// The coordinates of the campaign's unit cube, one per dimension.
pub fn coordinates(campaign: &Campaign) -> Vec<Coordinate> {
    let unc = campaign.uncertainty();
    let mut out: Vec<Coordinate> = unc
        .parameters
        .iter()
        .filter(|p| p.distribution.is_random())
        .map(|p| match &p.distribution {
            Distribution::Choice { values, cumulative } => Coordinate::Categorical {
                name: p.def.key.to_string(),
                labels: values.iter().map(|v| format!("{}={v}", p.def.key)).collect(),
                cumulative: cumulative.clone(),
            },
            _ => Coordinate::Continuous(p.def.key),
        })
        .collect();
    if let Some((sets, cumulative)) = &unc.fault_motors
        && sets.len() > 1
    {
        out.push(Coordinate::Categorical {
            name: "fault_motors".into(),
            labels: sets
                .iter()
                .map(|s| {
                    if s.is_empty() {
                        "no motor fails".to_string()
                    } else {
                        let m: Vec<String> = s.iter().map(|m| m.to_string()).collect();
                        format!("motors {} fail", m.join(","))
                    }
                })
                .collect(),
            cumulative: cumulative.clone(),
        });
    }
    out
}

/// Each uncertain parameter's value at `u` (a parameter that is not random at its median), and
/// the index of the set of failing motors when the campaign chooses one.
fn values_at<'a>(campaign: &'a Campaign, u: &[f64]) -> (Vec<(&'a UncertainParam, f64)>, Option<usize>) {
    let unc = campaign.uncertainty();
    assert_eq!(u.len(), unc.dimensions(), "one coordinate per dimension");
    let mut coordinates = u.iter().copied();
    let values = unc
        .parameters
        .iter()
        .map(|p| {
            let value = if p.distribution.is_random() {
                p.distribution.quantile(coordinates.next().expect("a coordinate"))
            } else {
                p.distribution.quantile(0.5)
            };
            (p, value)
        })
        .collect();
    let set = unc.fault_motors.as_ref().map(|(sets, cumulative)| {
        let v = if sets.len() > 1 {
            coordinates.next().expect("a coordinate")
        } else {
            0.5
        };
        choice_index(cumulative, v)
    });
    (values, set)
}

/// Each random parameter's key and value at `u`, in dimension order.
pub fn random_values_at(campaign: &Campaign, u: &[f64]) -> Vec<(String, f64)> {
    values_at(campaign, u)
        .0
        .into_iter()
        .filter(|(p, _)| p.distribution.is_random())
        .map(|(p, v)| (p.def.key.to_string(), v))
        .collect()
}

/// The case at point `u` of the unit cube (one coordinate per random uncertainty, in registry
/// order, then the choice of failing motors): each value is its distribution's quantile at its
/// coordinate. Index and seed are 0: [`draw_case`] sets them for a campaign sample.
pub fn case_at(campaign: &Campaign, u: &[f64]) -> SampledCase {
    let unc = campaign.uncertainty();
    let (values, set) = values_at(campaign, u);
    let mut plant = *campaign.plant();
    let mut fault_gamma = [None; MOTORS];
    let mut fault_time = None;
    let mut initial = campaign.scenario().initial;
    let mut payload_mass = 0.0;
    let mut payload_pos = [0.0; 3];
    let mut environment = campaign.scenario().environment;
    for (p, value) in values {
        match p.def.target {
            Target::Vehicle { set, .. } => set(&mut plant, value),
            Target::FaultGamma(i) => fault_gamma[i] = Some(value),
            Target::FaultTime => fault_time = Some(value),
            Target::InitialAngle(i) => initial.euler[i] = value.to_radians(),
            Target::InitialRate(i) => initial.rates[i] = value.to_radians(),
            Target::PayloadMass => payload_mass = value,
            Target::PayloadPosition(i) => payload_pos[i] = value,
            Target::Environment { set, .. } => set(&mut environment, value),
        }
    }
    let mut payload = None;
    if let Some(size) = unc.payload_size {
        plant = plant.with_payload(payload_mass, payload_pos, size);
        payload = Some(Payload {
            mass_kg: payload_mass,
            position_m: payload_pos,
        });
    }
    let mut scenario = campaign.scenario().clone();
    scenario.initial = initial;
    scenario.environment = environment;
    let mut fault = None;
    if unc.samples_fault() {
        let motors: Vec<usize> = match (&unc.fault_motors, set) {
            (Some((sets, _)), Some(k)) => sets[k].clone(),
            _ => (1..=MOTORS).filter(|m| fault_gamma[m - 1].is_some()).collect(),
        };
        let t_s = fault_time.unwrap_or_else(|| campaign.scenario().first_fault_s().unwrap_or(0.0));
        let f = SampledFault::new(&plant, motors, fault_gamma, t_s);
        scenario.faults = f.events();
        fault = Some(f);
    }
    SampledCase {
        index: 0,
        seed: 0,
        plant,
        scenario,
        fault,
        payload,
    }
}

/// The campaign file of the one vehicle at point `u`: the campaign with that vehicle as its
/// `[plant]` (payload included), its initial state and faults in `[scenario]`, no uncertainty
/// and no checks, named `name`. `quadmc simulate` flies it exactly as the campaign flies `u`
/// (the same plant, scenario and controllers, bit for bit).
pub fn fixed_spec(campaign: &Campaign, u: &[f64], name: &str) -> CampaignSpec {
    let case = case_at(campaign, u);
    let (values, _) = values_at(campaign, u);
    let mut spec = campaign.spec().clone();
    spec.campaign.name = name.to_string();
    spec.campaign.samples = 1;
    spec.campaign.design_samples = None;
    spec.campaign.trace_samples = Vec::new();
    spec.plant = case.plant;
    // Degrees as sampled: converting the radians back would not give the same bits.
    let init = &mut spec.scenario.initial;
    for (p, value) in values {
        match p.def.target {
            Target::InitialAngle(0) => init.phi_deg = value,
            Target::InitialAngle(1) => init.theta_deg = value,
            Target::InitialAngle(_) => init.psi_deg = value,
            Target::InitialRate(0) => init.p_deg_s = value,
            Target::InitialRate(1) => init.q_deg_s = value,
            Target::InitialRate(_) => init.r_deg_s = value,
            _ => {}
        }
    }
    if campaign.uncertainty().samples_fault() {
        spec.scenario.faults = case
            .scenario
            .faults
            .iter()
            .map(|f| FaultSpec {
                t_s: f.t_s,
                motor: f.motor + 1,
                gamma: f.gamma,
            })
            .collect();
    }
    spec.scenario.set_environment(&case.scenario.environment);
    spec.uncertainty = Default::default();
    spec.checks = Vec::new();
    spec
}

impl SampledFault {
    /// The fault of `motors` (1-based) at `t_s`, each dropping to its sampled effectiveness.
    fn new(plant: &VehicleParams, motors: Vec<usize>, fault_gamma: [Option<f64>; MOTORS], t_s: f64) -> Self {
        let mut gamma = plant.gamma;
        for &m in &motors {
            gamma[m - 1] = fault_gamma[m - 1].expect("validated: every motor that can fail has a gamma");
        }
        Self { t_s, motors, gamma }
    }

    /// The scenario's fault events.
    fn events(&self) -> Vec<FaultEvent> {
        self.motors
            .iter()
            .map(|&m| FaultEvent {
                t_s: self.t_s,
                motor: m - 1,
                gamma: self.gamma[m - 1],
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn permutation_is_a_bijection_for_awkward_sizes() {
        for n in [1u64, 2, 3, 7, 100, 1000, 1025] {
            let mut seen = vec![false; n as usize];
            for i in 0..n {
                let p = permute(i, n, 12345);
                assert!(!seen[p as usize], "n = {n}: {p} twice");
                seen[p as usize] = true;
            }
        }
        // Different keys give different permutations.
        let a: Vec<u64> = (0..50).map(|i| permute(i, 50, 1)).collect();
        let b: Vec<u64> = (0..50).map(|i| permute(i, 50, 2)).collect();
        assert_ne!(a, b);
    }

    #[test]
    fn seeds_differ_by_index_and_master() {
        assert_ne!(sample_seed(1, 0), sample_seed(1, 1));
        assert_ne!(sample_seed(1, 0), sample_seed(2, 0));
        assert_eq!(sample_seed(7, 42), sample_seed(7, 42));
    }
}
