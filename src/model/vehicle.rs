//! Physical parameters of one quadrotor: the numbers the plant is built from and the controllers are
//! designed on. Pure data; knows nothing of dynamics, controllers or files. Each scalar field has an
//! entry in the parameter registry ([`super::parameters`]), which validates the values and reads
//! and writes them as the campaign file's `[design]` and `[plant]` tables.
//!
//! All values are SI. The units of Table 1 of the paper are wrong in several rows (see
//! `docs/model.md`, erratum E1); the units documented here are the correct ones.

/// Number of motors (X configuration).
pub const MOTORS: usize = 4;

/// Physical parameters of a quadrotor, as the TOML tables `[design]` and `[plant]` hold them.
///
/// Inertia is about the body-frame origin (the geometric centre of the airframe, where the arms
/// cross), not about the centre of gravity: this is the form of the paper's eq. 9. The products of
/// inertia are tensor elements (`ixy = -∫ x y dm`); the paper assumes them zero.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VehicleParams {
    /// Mass m (kg).
    pub mass: f64,
    /// Moment of inertia about the body x axis through the origin, I_xx (kg m^2).
    pub ixx: f64,
    /// Moment of inertia I_yy (kg m^2).
    pub iyy: f64,
    /// Moment of inertia I_zz (kg m^2).
    pub izz: f64,
    /// Inertia tensor element I_xy = -∫ x y dm (kg m^2).
    pub ixy: f64,
    /// Inertia tensor element I_xz = -∫ x z dm (kg m^2).
    pub ixz: f64,
    /// Inertia tensor element I_yz = -∫ y z dm (kg m^2).
    pub iyz: f64,
    /// Centre of gravity in the body frame, x_G (m, forward).
    pub x_g: f64,
    /// Centre of gravity y_G (m, right).
    pub y_g: f64,
    /// Centre of gravity z_G (m, down).
    pub z_g: f64,
    /// Quadratic drag coefficient on body velocity u, K_F,u (N s^2 / m^2).
    pub k_f_u: f64,
    /// Quadratic drag coefficient on v, K_F,v (N s^2 / m^2).
    pub k_f_v: f64,
    /// Quadratic drag coefficient on w, K_F,w (N s^2 / m^2).
    pub k_f_w: f64,
    /// Quadratic aerodynamic moment coefficient on p, K_M,p (N m s^2 / rad^2).
    pub k_m_p: f64,
    /// Quadratic aerodynamic moment coefficient on q, K_M,q (N m s^2 / rad^2).
    pub k_m_q: f64,
    /// Quadratic aerodynamic moment coefficient on r, K_M,r (N m s^2 / rad^2).
    pub k_m_r: f64,
    /// Arm length l from the origin to each rotor axis (m).
    pub arm_length: f64,
    /// Rotor thrust coefficient k_t, T = k_t w^2 (N s^2 / rad^2).
    pub k_t: f64,
    /// Rotor drag-torque coefficient k_q, Q = k_q w^2 (N m s^2 / rad^2).
    pub k_q: f64,
    /// First-order motor time constant tau (s).
    pub tau_motor: f64,
    /// Maximum rotor speed (rad/s); sets the per-motor thrust limit T_max = k_t w_max^2.
    pub max_rotor_speed: f64,
    /// Gravitational acceleration g (m/s^2).
    pub gravity: f64,
    /// Motor effectiveness gamma_1..gamma_4 at t = 0 (1 = healthy, 0 = failed). Faults change them
    /// during a run (see the scenario).
    pub gamma: [f64; MOTORS],
}

impl Default for VehicleParams {
    fn default() -> Self {
        Self::paper_nominal()
    }
}

impl VehicleParams {
    /// Table 1 "initial values": the nominal model the controllers are designed on.
    pub fn paper_nominal() -> Self {
        Self {
            mass: 1.5,
            ixx: 0.025,
            iyy: 0.025,
            izz: 0.04,
            ixy: 0.0,
            ixz: 0.0,
            iyz: 0.0,
            x_g: 0.0,
            y_g: 0.0,
            z_g: 0.0,
            k_f_u: 0.0,
            k_f_v: 0.0,
            k_f_w: 0.0,
            k_m_p: 0.0,
            k_m_q: 0.0,
            k_m_r: 0.0,
            arm_length: 0.25,
            k_t: 1.3e-6,
            k_q: 4.5e-8,
            tau_motor: 0.03,
            max_rotor_speed: 2800.0,
            gravity: 9.81,
            gamma: [1.0; MOTORS],
        }
    }

    /// Table 1 "true values": the vehicle with payload that flies in the paper's scenarios.
    /// The drag force coefficients are not in Table 1; the values here are this project's choice for
    /// a thick flat-plate payload (`docs/model.md`, erratum E3). The motor effectiveness of Table 1
    /// (gamma_1 = 0.75, gamma_2 = 0.80) is a fault injected at t = 10 s in scenario 2, so the motors
    /// start healthy here.
    pub fn paper_true() -> Self {
        Self {
            mass: 1.95,
            ixx: 0.0325,
            iyy: 0.0325,
            izz: 0.052,
            x_g: 0.025,
            y_g: -0.025,
            z_g: 0.025,
            k_f_u: 0.03,
            k_f_v: 0.03,
            k_f_w: 0.08,
            k_m_p: 0.25,
            k_m_q: 0.25,
            k_m_r: 0.25,
            ..Self::paper_nominal()
        }
    }

    /// Arm projection on the body x axis for the X frame, d_x = l / sqrt(2) (m).
    pub fn d_x(&self) -> f64 {
        self.arm_length / std::f64::consts::SQRT_2
    }

    /// Arm projection on the body y axis, d_y = l / sqrt(2) (m).
    pub fn d_y(&self) -> f64 {
        self.arm_length / std::f64::consts::SQRT_2
    }

    /// Yaw moment per newton of thrust, c_T = k_q / k_t (m).
    pub fn c_t(&self) -> f64 {
        self.k_q / self.k_t
    }

    /// Per-motor thrust limit T_max = k_t w_max^2 (N).
    pub fn max_thrust(&self) -> f64 {
        self.k_t * self.max_rotor_speed * self.max_rotor_speed
    }

    /// Per-motor thrust that holds a level hover with all motors equal, m g / 4 (N).
    pub fn hover_thrust_per_motor(&self) -> f64 {
        self.mass * self.gravity / MOTORS as f64
    }

    /// Inertia tensor about the body origin (kg m^2).
    pub fn inertia(&self) -> nalgebra::Matrix3<f64> {
        nalgebra::Matrix3::new(
            self.ixx, self.ixy, self.ixz, self.ixy, self.iyy, self.iyz, self.ixz, self.iyz, self.izz,
        )
    }

    /// Centre of gravity r_G in the body frame (m).
    pub fn r_g(&self) -> nalgebra::Vector3<f64> {
        nalgebra::Vector3::new(self.x_g, self.y_g, self.z_g)
    }

    /// Inertia tensor about the centre of gravity, by the parallel-axis theorem (kg m^2):
    /// I_G = I_O - m (|r_G|^2 I - r_G r_G^T).
    pub fn inertia_about_cog(&self) -> nalgebra::Matrix3<f64> {
        let r = self.r_g();
        self.inertia() - self.mass * (r.norm_squared() * nalgebra::Matrix3::identity() - r * r.transpose())
    }

    /// The vehicle carrying a payload of mass `m_p` (kg) centred at `r_p` (m, body frame), a
    /// uniform box of dimensions `size` (m): mass adds, the CoG is the mass-weighted mean, and the
    /// inertia about the origin adds the box's own inertia and its parallel-axis term
    /// m_p (|r_p|^2 I - r_p r_p^T) (products of inertia included).
    pub fn with_payload(&self, m_p: f64, r_p: [f64; 3], size: [f64; 3]) -> VehicleParams {
        use nalgebra::{Matrix3, Vector3};
        let r = Vector3::from(r_p);
        let [a, b, c] = size;
        let own = Matrix3::from_diagonal(&Vector3::new(b * b + c * c, a * a + c * c, a * a + b * b)) * (m_p / 12.0);
        let i_o = self.inertia() + own + m_p * (r.norm_squared() * Matrix3::identity() - r * r.transpose());
        let m = self.mass + m_p;
        let r_g = (self.r_g() * self.mass + r * m_p) / m;
        VehicleParams {
            mass: m,
            ixx: i_o[(0, 0)],
            iyy: i_o[(1, 1)],
            izz: i_o[(2, 2)],
            ixy: i_o[(0, 1)],
            ixz: i_o[(0, 2)],
            iyz: i_o[(1, 2)],
            x_g: r_g.x,
            y_g: r_g.y,
            z_g: r_g.z,
            ..*self
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_parameter_sets_are_valid() {
        VehicleParams::paper_nominal().validate().unwrap();
        VehicleParams::paper_true().validate().unwrap();
    }

    #[test]
    fn derived_geometry_follows_the_x_frame() {
        let p = VehicleParams::paper_nominal();
        assert!((p.d_x() - 0.25 / 2f64.sqrt()).abs() < 1e-15);
        assert!((p.c_t() - 4.5e-8 / 1.3e-6).abs() < 1e-15);
        assert!((p.max_thrust() - 1.3e-6 * 2800.0 * 2800.0).abs() < 1e-12);
    }

    #[test]
    fn payload_model_follows_the_parallel_axis_theorem() {
        let base = VehicleParams::paper_nominal();
        let v = base.with_payload(0.5, [0.05, -0.02, 0.1], [0.0, 0.0, 0.0]);
        assert!((v.mass - 2.0).abs() < 1e-15);
        assert!((v.x_g - 0.5 * 0.05 / 2.0).abs() < 1e-15 && (v.z_g - 0.5 * 0.1 / 2.0).abs() < 1e-15);
        // I_xx gains m (y^2 + z^2), I_xy (tensor element) gains -m x y.
        assert!((v.ixx - (0.025 + 0.5 * (0.02f64.powi(2) + 0.1f64.powi(2)))).abs() < 1e-15);
        assert!((v.ixy - (-0.5 * 0.05 * -0.02)).abs() < 1e-15);
        v.validate().unwrap();
        // A box adds its own inertia.
        let w = base.with_payload(0.5, [0.0; 3], [0.3, 0.3, 0.05]);
        assert!((w.izz - (0.04 + 0.5 / 12.0 * (0.09 + 0.09))).abs() < 1e-15);
    }

    #[test]
    fn validation_rejects_unphysical_values_naming_the_field() {
        let mut p = VehicleParams::paper_nominal();
        p.mass = -1.0;
        assert_eq!(p.validate().unwrap_err().field, "mass");
        let mut p = VehicleParams::paper_nominal();
        p.gamma[2] = 1.2;
        assert_eq!(p.validate().unwrap_err().field, "gamma[2]");
        let mut p = VehicleParams::paper_nominal();
        p.ixx = 0.001;
        p.y_g = 0.2;
        p.z_g = 0.2;
        assert_eq!(p.validate().unwrap_err().field, "ixx/iyy/izz");
    }
}
