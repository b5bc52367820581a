//! The model and the statistics against known solutions and independent references (SciPy, SALib): the design, the physics, the closed loop, the adaptive laws, the confidence sequences, the Sobol' indices.

pub(crate) mod closed_loop;
mod design;
mod environment;
mod physics;
mod robust_laws;
mod sequential;
mod sobol;
