//! The physical model: a quadrotor's parameters ([`vehicle`]), the 6-DOF plant ([`plant`]) and the
//! scenario it flies ([`scenario`]). Knows nothing of controllers, campaigns or files.

pub mod parameters;
pub mod plant;
pub mod scenario;
pub mod vehicle;
