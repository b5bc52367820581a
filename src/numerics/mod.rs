//! Numerical building blocks with no knowledge of quadrotors: dense linear algebra for the
//! controller designs ([`linalg`]), fixed-size copies ([`small`]) and the fixed-step RK4
//! integrator ([`integrator`]).

pub mod integrator;
pub mod linalg;
pub mod small;
