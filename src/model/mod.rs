//! The physical model: a quadrotor's parameters ([`vehicle`]), the 6-DOF plant ([`plant`]), the
//! scenario it flies ([`scenario`]) and the world around it ([`environment`]: the [`wind`] and
//! the [`sensing`] of the controllers' measurements, flown per run as [`surroundings`]). Knows nothing of controllers, campaigns or files.

pub mod environment;
pub mod parameters;
pub mod plant;
pub mod scenario;
pub mod sensing;
pub mod surroundings;
pub mod vehicle;
pub mod wind;
