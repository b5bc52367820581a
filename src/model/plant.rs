//! The quadrotor plant: 6-DOF rigid body with a centre-of-gravity offset, gravity, quadratic drag,
//! X-frame thrust allocation with per-motor loss of effectiveness, first-order motor lag and thrust
//! saturation. It knows nothing of controllers, scenarios or files.
//!
//! Frames and conventions (`docs/model.md` §1):
//! - inertial frame NED (x north, y east, z down); body frame FRD (x forward, y right, z down), with
//!   its origin at the geometric centre of the airframe; the centre of gravity sits at r_G from it;
//! - attitude is integrated as a unit quaternion q = (q0, q1, q2, q3), scalar first, rotating body
//!   vectors into NED; Euler angles (ZYX: yaw psi, pitch theta, roll phi) are read from it;
//! - motors: 1 front-right, 2 front-left, 3 rear-left, 4 rear-right (the order of eq. 7); 1 and 3
//!   spin counter-clockwise seen from above, 2 and 4 clockwise, so a positive yaw moment (nose right)
//!   comes from speeding up 1 and 3.
//!
//! The rigid-body equations are the origin-referenced Newton-Euler equations (Fossen's form, of which
//! the paper's eq. 9 is the expansion):
//!   M [v_dot; w_dot] = [F - m (w x v) - m w x (w x r_G);  M_O - w x (I_O w) - m r_G x (w x v)]
//! with the constant generalized mass matrix M = [[m I, -m S(r_G)], [m S(r_G), I_O]].

use nalgebra::{Matrix3, Matrix4, Matrix6, SVector, Vector3, Vector4, Vector6};

use crate::model::parameters::ParamError;
use crate::model::vehicle::{MOTORS, VehicleParams};
use crate::numerics::integrator::LaneState;
use crate::numerics::real::Real;
use crate::numerics::small::{self, add, component_mul, cross, mat_vec, put, rows, scale, sub};

/// Number of plant states: position (3), body velocity (3), quaternion (4), body rates (3), motor
/// thrusts (4).
pub const PLANT_STATES: usize = 17;

/// The plant state vector (of one sample, or of one per lane); see the index constants for its
/// layout.
pub type PlantState<T = f64> = SVector<T, PLANT_STATES>;

/// Index of the NED position (m) in [`PlantState`].
pub const POS: usize = 0;
/// Index of the body velocity [u, v, w] (m/s).
pub const VEL: usize = 3;
/// Index of the attitude quaternion [q0, q1, q2, q3] (body to NED, scalar first).
pub const QUAT: usize = 6;
/// Index of the body rates [p, q, r] (rad/s).
pub const RATE: usize = 10;
/// Index of the four motor thrusts T_1..T_4 (N), the motor-lag outputs before loss of effectiveness.
pub const THRUST: usize = 13;

/// Linear map from the four motor thrusts to [total thrust F (N, along -z_body), M_x, M_y, M_z (N m)]
/// for healthy motors (eq. 7 with gamma = 1).
pub fn allocation_matrix(params: &VehicleParams) -> Matrix4<f64> {
    let (dx, dy, ct) = (params.d_x(), params.d_y(), params.c_t());
    Matrix4::new(
        1.0, 1.0, 1.0, 1.0, //
        -dy, dy, dy, -dy, //
        dx, dx, -dx, -dx, //
        ct, -ct, ct, -ct,
    )
}

/// Positions of the rotor hubs in the body frame (m), in motor order; the rotors lie in the body
/// x-y plane through the origin.
pub fn rotor_positions(params: &VehicleParams) -> [Vector3<f64>; MOTORS] {
    let (dx, dy) = (params.d_x(), params.d_y());
    [
        Vector3::new(dx, dy, 0.0),
        Vector3::new(dx, -dy, 0.0),
        Vector3::new(-dx, -dy, 0.0),
        Vector3::new(-dx, dy, 0.0),
    ]
}

/// Skew-symmetric matrix S(a) with S(a) b = a x b.
#[inline]
pub fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

/// Rotation matrix body -> NED from a quaternion (normalised on the fly is not needed: the
/// integrator renormalises after every step).
#[inline(always)]
pub fn rotation<T: Real>(q: &Vector4<T>) -> Matrix3<T> {
    let (q0, q1, q2, q3) = (q[0], q[1], q[2], q[3]);
    let (one, two) = (T::splat(1.0), T::splat(2.0));
    Matrix3::new(
        one - two * (q2 * q2 + q3 * q3),
        two * (q1 * q2 - q0 * q3),
        two * (q1 * q3 + q0 * q2),
        two * (q1 * q2 + q0 * q3),
        one - two * (q1 * q1 + q3 * q3),
        two * (q2 * q3 - q0 * q1),
        two * (q1 * q3 - q0 * q2),
        two * (q2 * q3 + q0 * q1),
        one - two * (q1 * q1 + q2 * q2),
    )
}

/// ZYX Euler angles [phi, theta, psi] (rad) of a body -> NED rotation matrix.
#[inline(always)]
pub fn euler_from_rotation<T: Real>(r: &Matrix3<T>) -> Vector3<T> {
    // libm's functions (a port of musl) rather than the platform's: the same bits on every machine.
    let phi = r[(2, 1)].atan2(r[(2, 2)]);
    let theta = -r[(2, 0)].clamp(T::splat(-1.0), T::splat(1.0)).asin();
    let psi = r[(1, 0)].atan2(r[(0, 0)]);
    Vector3::new(phi, theta, psi)
}

/// Unit quaternion (body -> NED) of ZYX Euler angles (rad).
pub fn quaternion_from_euler(phi: f64, theta: f64, psi: f64) -> Vector4<f64> {
    let (sf, cf) = (0.5 * phi).sin_cos();
    let (st, ct) = (0.5 * theta).sin_cos();
    let (sp, cp) = (0.5 * psi).sin_cos();
    Vector4::new(
        cf * ct * cp + sf * st * sp,
        sf * ct * cp - cf * st * sp,
        cf * st * cp + sf * ct * sp,
        cf * ct * sp - sf * st * cp,
    )
}

/// Rigid-body part of the plant derivative at one state, plus the quantities a controller measures.
#[derive(Debug, Clone, Copy)]
pub struct RigidBodyRates<T: Real = f64> {
    /// Rotation body -> NED at this state.
    pub rotation: Matrix3<T>,
    /// d/dt of the NED position (m/s).
    pub pos_dot: Vector3<T>,
    /// d/dt of the body velocity (m/s^2).
    pub vel_dot: Vector3<T>,
    /// d/dt of the quaternion (1/s).
    pub quat_dot: Vector4<T>,
    /// d/dt of the body rates (rad/s^2).
    pub rate_dot: Vector3<T>,
    /// Specific force at the body origin in body axes, a_O - g_b = v_dot + w x v - g_b (m/s^2):
    /// what an accelerometer at the origin reads, and the CoG entries of the regressor (eq. 16).
    pub specific_force: Vector3<T>,
}

/// A plant built for one vehicle: parameters plus the constant matrices derived from them.
#[derive(Debug, Clone)]
pub struct Plant {
    params: VehicleParams,
    mass_matrix: Matrix6<f64>,
    dynamics: Dynamics<f64>,
}

/// What the plant's equations read of a vehicle, for one sample (`T = f64`) or one per lane: the
/// constants of [`Plant`] in the number type the simulation runs in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dynamics<T: Real = f64> {
    mass: T,
    gravity: T,
    /// Quadratic drag coefficients [k_f_u, k_f_v, k_f_w] and [k_m_p, k_m_q, k_m_r].
    k_f: Vector3<T>,
    k_m: Vector3<T>,
    tau_motor: T,
    r_g: Vector3<T>,
    inertia: Matrix3<T>,
    /// Inverse of the generalized mass matrix, formed once per vehicle from its Cholesky factor.
    mass_matrix_inv: Matrix6<T>,
    /// Healthy allocation matrix [F; M] = A_alloc T.
    allocation: Matrix4<T>,
    max_thrust: T,
}

impl Plant {
    /// Builds the plant, validating the parameters and factorising the mass matrix.
    pub fn new(params: VehicleParams) -> Result<Self, ParamError> {
        params.validate()?;
        let m = params.mass;
        let r_g = params.r_g();
        let inertia = params.inertia();
        let s = skew(&r_g);
        let mut mass_matrix = Matrix6::zeros();
        mass_matrix
            .fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&(Matrix3::identity() * m));
        mass_matrix.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-m * s));
        mass_matrix.fixed_view_mut::<3, 3>(3, 0).copy_from(&(m * s));
        mass_matrix.fixed_view_mut::<3, 3>(3, 3).copy_from(&inertia);
        let chol = mass_matrix.cholesky().ok_or_else(|| ParamError {
            field: "ixx/iyy/izz".into(),
            value: params.ixx,
            allowed: "the generalized mass matrix must be positive definite".into(),
        })?;
        let dynamics = Dynamics {
            mass: m,
            gravity: params.gravity,
            k_f: Vector3::new(params.k_f_u, params.k_f_v, params.k_f_w),
            k_m: Vector3::new(params.k_m_p, params.k_m_q, params.k_m_r),
            tau_motor: params.tau_motor,
            r_g,
            inertia,
            mass_matrix_inv: chol.inverse(),
            allocation: allocation_matrix(&params),
            max_thrust: params.max_thrust(),
        };
        Ok(Self {
            params,
            mass_matrix,
            dynamics,
        })
    }

    pub fn params(&self) -> &VehicleParams {
        &self.params
    }

    /// The plant's equations for this vehicle.
    pub fn dynamics(&self) -> &Dynamics {
        &self.dynamics
    }

    /// The 6x6 generalized mass matrix [[m I, -m S(r_G)], [m S(r_G), I_O]].
    pub fn mass_matrix(&self) -> &Matrix6<f64> {
        &self.mass_matrix
    }

    /// Per-motor thrust limit (N).
    pub fn max_thrust(&self) -> f64 {
        self.dynamics.max_thrust
    }

    /// Initial plant state: at the NED origin, the given attitude (rad), body rates (rad/s) and body
    /// velocity (m/s), each motor producing `thrust` (N).
    pub fn initial_state(
        euler: Vector3<f64>,
        rates: Vector3<f64>,
        velocity: Vector3<f64>,
        thrust: Vector4<f64>,
    ) -> PlantState {
        let mut x = PlantState::zeros();
        x.fixed_rows_mut::<3>(VEL).copy_from(&velocity);
        x.fixed_rows_mut::<4>(QUAT)
            .copy_from(&quaternion_from_euler(euler.x, euler.y, euler.z));
        x.fixed_rows_mut::<3>(RATE).copy_from(&rates);
        x.fixed_rows_mut::<4>(THRUST).copy_from(&thrust);
        x
    }

    /// See [`Dynamics::saturate`].
    #[inline]
    pub fn saturate(&self, thrust_cmd: &Vector4<f64>) -> (Vector4<f64>, bool) {
        self.dynamics.saturate(thrust_cmd)
    }

    /// PWM pulse width (us, 1000-2000) of a thrust command, for plots: the ESC is taken to set rotor
    /// speed linearly in pulse width, w = w_max (pwm - 1000) / 1000, and T = k_t w^2.
    pub fn pwm(&self, thrust: f64) -> f64 {
        let w = (thrust.max(0.0) / self.params.k_t).sqrt();
        1000.0 + 1000.0 * (w / self.params.max_rotor_speed).min(1.0)
    }

    /// See [`Dynamics::motor_rates`].
    #[inline]
    pub fn motor_rates(&self, x: &PlantState, thrust_cmd_clipped: &Vector4<f64>) -> Vector4<f64> {
        self.dynamics.motor_rates(x, thrust_cmd_clipped)
    }

    /// See [`Dynamics::thrust_wrench`].
    #[inline]
    pub fn thrust_wrench(&self, thrust: &Vector4<f64>, gamma: &Vector4<f64>) -> (Vector3<f64>, Vector3<f64>) {
        self.dynamics.thrust_wrench(thrust, gamma)
    }

    /// See [`Dynamics::gravity_wrench`].
    #[inline]
    pub fn gravity_wrench(&self, rotation: &Matrix3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        self.dynamics.gravity_wrench(rotation)
    }

    /// See [`Dynamics::rigid_body_rates`].
    #[inline]
    pub fn rigid_body_rates(&self, x: &PlantState, gamma: &Vector4<f64>) -> RigidBodyRates {
        self.dynamics.rigid_body_rates(x, gamma, None)
    }

    /// See [`Dynamics::rigid_body_rates`]: in a wind `wind` (NED, m/s).
    pub fn rigid_body_rates_in(&self, x: &PlantState, gamma: &Vector4<f64>, wind: &Vector3<f64>) -> RigidBodyRates {
        let air = Air {
            wind: *wind,
            moves: true,
        };
        self.dynamics.rigid_body_rates(x, gamma, Some(&air))
    }

    /// Full plant derivative for given motor effectiveness and clipped thrust commands.
    pub fn derivative(&self, x: &PlantState, gamma: &Vector4<f64>, thrust_cmd_clipped: &Vector4<f64>) -> PlantState {
        let rb = self.rigid_body_rates(x, gamma);
        let mut dx = PlantState::zeros();
        assemble_derivative(&rb, &self.motor_rates(x, thrust_cmd_clipped), &mut dx);
        dx
    }
}

impl<T: Real> Dynamics<T> {
    /// Every lane set to the dynamics of `one`.
    pub fn splat(one: &Dynamics) -> Self {
        let v = |m: &Vector3<f64>| m.map(T::splat);
        Self {
            mass: T::splat(one.mass),
            gravity: T::splat(one.gravity),
            k_f: v(&one.k_f),
            k_m: v(&one.k_m),
            tau_motor: T::splat(one.tau_motor),
            r_g: v(&one.r_g),
            inertia: one.inertia.map(T::splat),
            mass_matrix_inv: one.mass_matrix_inv.map(T::splat),
            allocation: one.allocation.map(T::splat),
            max_thrust: T::splat(one.max_thrust),
        }
    }

    /// Puts the dynamics of `one` into lane `i`.
    pub fn load(&mut self, i: usize, one: &Dynamics) {
        self.mass.set_lane(i, one.mass);
        self.gravity.set_lane(i, one.gravity);
        self.k_f.load(i, &one.k_f);
        self.k_m.load(i, &one.k_m);
        self.tau_motor.set_lane(i, one.tau_motor);
        self.r_g.load(i, &one.r_g);
        self.inertia.load(i, &one.inertia);
        self.mass_matrix_inv.load(i, &one.mass_matrix_inv);
        self.allocation.load(i, &one.allocation);
        self.max_thrust.set_lane(i, one.max_thrust);
    }

    /// Clips each motor thrust command to [0, T_max]; returns the clipped commands and whether any
    /// motor was at a limit.
    #[inline(always)]
    pub fn saturate(&self, thrust_cmd: &Vector4<T>) -> (Vector4<T>, T::Mask) {
        let mut clipped = *thrust_cmd;
        for c in clipped.as_mut_slice() {
            *c = c.clamp(T::zero(), self.max_thrust);
        }
        // NaN commands propagate (clamp keeps NaN) and count as clipped; the simulation reports
        // them as non-finite.
        let mut differs = clipped[0].ne(thrust_cmd[0]);
        for i in 1..4 {
            differs = differs | clipped[i].ne(thrust_cmd[i]);
        }
        (clipped, differs)
    }

    /// Motor-lag derivative: T_i_dot = (T_cmd,i - T_i) / tau, unit DC gain (erratum E4 on eq. 8).
    #[inline(always)]
    pub fn motor_rates(&self, x: &PlantState<T>, thrust_cmd_clipped: &Vector4<T>) -> Vector4<T> {
        small::div(
            &sub(thrust_cmd_clipped, &rows::<4, _>(x.as_slice(), THRUST)),
            self.tau_motor,
        )
    }

    /// Body-frame force (N) and moment about the origin (N m) of the rotors, eq. 7 with gamma:
    /// each rotor pushes -gamma_i T_i along z_body at its hub (so M = r_i x F_i) and reacts a yaw
    /// torque +/- c_T gamma_i T_i; together, [F; M] = A_alloc (gamma .* T).
    #[inline(always)]
    pub fn thrust_wrench(&self, thrust: &Vector4<T>, gamma: &Vector4<T>) -> (Vector3<T>, Vector3<T>) {
        let w = mat_vec(&self.allocation, &component_mul(thrust, gamma));
        (
            Vector3::new(T::zero(), T::zero(), -w[0]),
            Vector3::new(w[1], w[2], w[3]),
        )
    }

    /// Gravity force in body axes, m g [-sin(theta), sin(phi) cos(theta), cos(phi) cos(theta)] (N),
    /// and its moment about the origin, r_G x F_g (N m): eq. 5 with the sign of the x component
    /// corrected (erratum E5).
    #[inline(always)]
    pub fn gravity_wrench(&self, rotation: &Matrix3<T>) -> (Vector3<T>, Vector3<T>) {
        // g_b = R^T [0, 0, g]: the third row of the body -> NED rotation.
        let g_b = scale(
            &Vector3::new(rotation[(2, 0)], rotation[(2, 1)], rotation[(2, 2)]),
            self.gravity,
        );
        let f = scale(&g_b, self.mass);
        (f, cross(&self.r_g, &f))
    }

    /// Rigid-body derivative of a state with motor effectiveness `gamma`, in still air or in
    /// `air`.
    #[inline(always)]
    pub fn rigid_body_rates(&self, x: &PlantState<T>, gamma: &Vector4<T>, air: Option<&Air<T>>) -> RigidBodyRates<T> {
        let xs = x.as_slice();
        let v = rows::<3, _>(xs, VEL);
        let q = rows::<4, _>(xs, QUAT);
        let w = rows::<3, _>(xs, RATE);
        let thrust = rows::<4, _>(xs, THRUST);
        let rot = rotation(&q);

        let (f_g, m_g) = self.gravity_wrench(&rot);
        let (f_t, m_t) = self.thrust_wrench(&thrust, gamma);
        let (k_f, k_m) = (&self.k_f, &self.k_m);
        // The drag sees the velocity relative to the air, v - R^T w (docs/model.md §3.5); in
        // still air v itself, so that a calm run keeps its bits.
        let v_a = match air {
            Some(a) => {
                let r = &rot;
                let (n, e, d) = (a.wind.x, a.wind.y, a.wind.z);
                let w_b = Vector3::new(
                    r[(0, 0)] * n + r[(1, 0)] * e + r[(2, 0)] * d,
                    r[(0, 1)] * n + r[(1, 1)] * e + r[(2, 1)] * d,
                    r[(0, 2)] * n + r[(1, 2)] * e + r[(2, 2)] * d,
                );
                Vector3::new(
                    T::select(a.moves, v.x - w_b.x, v.x),
                    T::select(a.moves, v.y - w_b.y, v.y),
                    T::select(a.moves, v.z - w_b.z, v.z),
                )
            }
            None => v,
        };
        let f_a = Vector3::new(
            -k_f.x * v_a.x.abs() * v_a.x,
            -k_f.y * v_a.y.abs() * v_a.y,
            -k_f.z * v_a.z.abs() * v_a.z,
        );
        let m_a = Vector3::new(
            -k_m.x * w.x.abs() * w.x,
            -k_m.y * w.y.abs() * w.y,
            -k_m.z * w.z.abs() * w.z,
        );

        let m = self.mass;
        let w_x_v = cross(&w, &v);
        let force = sub(
            &sub(&add(&add(&f_g, &f_t), &f_a), &scale(&w_x_v, m)),
            &scale(&cross(&w, &cross(&w, &self.r_g)), m),
        );
        let moment = sub(
            &sub(&add(&add(&m_g, &m_t), &m_a), &cross(&w, &mat_vec(&self.inertia, &w))),
            &scale(&cross(&self.r_g, &w_x_v), m),
        );
        let rhs = Vector6::new(force.x, force.y, force.z, moment.x, moment.y, moment.z);
        let acc = mat_vec(&self.mass_matrix_inv, &rhs);
        let vel_dot = rows::<3, _>(acc.as_slice(), 0);
        let rate_dot = rows::<3, _>(acc.as_slice(), 3);

        let quat_dot = scale(
            &Vector4::new(
                -q[1] * w.x - q[2] * w.y - q[3] * w.z,
                q[0] * w.x + q[2] * w.z - q[3] * w.y,
                q[0] * w.y - q[1] * w.z + q[3] * w.x,
                q[0] * w.z + q[1] * w.y - q[2] * w.x,
            ),
            T::splat(0.5),
        );
        let g_b = small::div(&f_g, m);
        RigidBodyRates {
            rotation: rot,
            pos_dot: mat_vec(&rot, &v),
            vel_dot,
            quat_dot,
            rate_dot,
            specific_force: sub(&add(&vel_dot, &w_x_v), &g_b),
        }
    }
}

/// The wind as the plant sees it, of one run or one per lane: the air's NED velocity (m/s) and
/// the lanes where it moves (elsewhere the drag sees the body velocity itself, bit for bit).
#[derive(Debug, Clone, Copy)]
pub struct Air<T: Real = f64> {
    pub wind: Vector3<T>,
    pub moves: T::Mask,
}

/// Stacks the rigid-body and motor derivatives into a plant-state derivative.
#[inline(always)]
pub fn assemble_derivative<T: Real>(rb: &RigidBodyRates<T>, motor_rates: &Vector4<T>, dx: &mut PlantState<T>) {
    let d = dx.as_mut_slice();
    put(d, POS, &rb.pos_dot);
    put(d, VEL, &rb.vel_dot);
    put(d, QUAT, &rb.quat_dot);
    put(d, RATE, &rb.rate_dot);
    put(d, THRUST, motor_rates);
}

/// Renormalises the quaternion of a state (done after every integration step; the drift per 1 ms
/// RK4 step is of order 1e-13).
#[inline(always)]
pub fn normalize_attitude<T: Real>(x: &mut PlantState<T>) {
    // |q| as nalgebra's norm() forms it: sqrt(0 + q . q), the dot product in its pairing.
    let q = rows::<4, _>(x.as_slice(), QUAT);
    let n = small::norm(&q);
    let renormalise = n.gt(T::zero()) & n.is_finite();
    for i in QUAT..QUAT + 4 {
        x[i] = T::select(renormalise, x[i] / n, x[i]);
    }
}

/// What a controller sees of the plant: the outputs and rates of the design model (altitude
/// positive up, see `docs/model.md` §1 and §3.4) and the specific force at the body origin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement<T: Real = f64> {
    /// Altitude above the start point, positive up, z = -z_NED (m).
    pub z: T,
    /// Euler angles [phi, theta, psi] (rad).
    pub euler: Vector3<T>,
    /// Climb rate, d/dt of `z` (m/s).
    pub z_dot: T,
    /// Body velocity [u, v, w] (m/s).
    pub velocity: Vector3<T>,
    /// Body rates [p, q, r] (rad/s).
    pub rates: Vector3<T>,
    /// Specific force at the body origin (m/s^2).
    pub specific_force: Vector3<T>,
}

impl<T: Real> Measurement<T> {
    /// Reads the measurement from a state and its rigid-body rates.
    #[inline(always)]
    pub fn new(x: &PlantState<T>, rb: &RigidBodyRates<T>) -> Self {
        Self {
            z: -x[POS + 2],
            euler: euler_from_rotation(&rb.rotation),
            z_dot: -rb.pos_dot.z,
            velocity: rows::<3, _>(x.as_slice(), VEL),
            rates: rows::<3, _>(x.as_slice(), RATE),
            specific_force: rb.specific_force,
        }
    }

    /// The tracked outputs y = [z, phi, theta, psi] (m, rad).
    #[inline(always)]
    pub fn outputs(&self) -> Vector4<T> {
        Vector4::new(self.z, self.euler.x, self.euler.y, self.euler.z)
    }

    /// Lane `i`'s measurement.
    #[inline(always)]
    pub fn lane(&self, i: usize) -> Measurement {
        let v3 = |v: &Vector3<T>| Vector3::new(v.x.lane(i), v.y.lane(i), v.z.lane(i));
        Measurement {
            z: self.z.lane(i),
            euler: v3(&self.euler),
            z_dot: self.z_dot.lane(i),
            velocity: v3(&self.velocity),
            rates: v3(&self.rates),
            specific_force: v3(&self.specific_force),
        }
    }

    /// The components in a fixed order: z, φ, θ, ψ, ż, u, v, w, p, q, r, f_x, f_y, f_z.
    #[inline(always)]
    pub fn components(&self) -> [T; 14] {
        let (e, v, r, f) = (&self.euler, &self.velocity, &self.rates, &self.specific_force);
        [
            self.z, e.x, e.y, e.z, self.z_dot, v.x, v.y, v.z, r.x, r.y, r.z, f.x, f.y, f.z,
        ]
    }

    /// The measurement of [`Measurement::components`].
    #[inline(always)]
    pub fn from_components(c: &[T; 14]) -> Self {
        Self {
            z: c[0],
            euler: Vector3::new(c[1], c[2], c[3]),
            z_dot: c[4],
            velocity: Vector3::new(c[5], c[6], c[7]),
            rates: Vector3::new(c[8], c[9], c[10]),
            specific_force: Vector3::new(c[11], c[12], c[13]),
        }
    }

    /// `a` in the lanes where `mask` holds, else `b`.
    #[inline(always)]
    pub fn select(mask: T::Mask, a: &Self, b: &Self) -> Self {
        let v3 = |a: &Vector3<T>, b: &Vector3<T>| {
            Vector3::new(
                T::select(mask, a.x, b.x),
                T::select(mask, a.y, b.y),
                T::select(mask, a.z, b.z),
            )
        };
        Self {
            z: T::select(mask, a.z, b.z),
            euler: v3(&a.euler, &b.euler),
            z_dot: T::select(mask, a.z_dot, b.z_dot),
            velocity: v3(&a.velocity, &b.velocity),
            rates: v3(&a.rates, &b.rates),
            specific_force: v3(&a.specific_force, &b.specific_force),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hover_state(thrust: f64) -> PlantState {
        Plant::initial_state(
            Vector3::zeros(),
            Vector3::zeros(),
            Vector3::zeros(),
            Vector4::repeat(thrust),
        )
    }

    #[test]
    fn thrust_wrench_is_eq7_and_the_sum_of_rotor_forces_at_their_hubs() {
        let p = VehicleParams::paper_true();
        let plant = Plant::new(p).unwrap();
        let thrust = Vector4::new(3.1, 4.2, 2.7, 5.3);
        let gamma = Vector4::new(0.75, 0.8, 1.0, 0.9);
        let (f, m) = plant.thrust_wrench(&thrust, &gamma);
        // eq. 7 written out
        let eff = thrust.component_mul(&gamma);
        let (dx, dy, ct) = (p.d_x(), p.d_y(), p.c_t());
        let (t1, t2, t3, t4) = (eff[0], eff[1], eff[2], eff[3]);
        assert!((f - Vector3::new(0.0, 0.0, -(t1 + t2 + t3 + t4))).norm() < 1e-14);
        assert!((m.x - dy * (-t1 + t2 + t3 - t4)).abs() < 1e-14);
        assert!((m.y - dx * (t1 + t2 - t3 - t4)).abs() < 1e-14);
        assert!((m.z - ct * (t1 - t2 + t3 - t4)).abs() < 1e-14);
        // the same from the geometry: r_i x F_i plus the rotor reaction torques
        let mut m_geo = Vector3::zeros();
        for (i, r) in rotor_positions(&p).iter().enumerate() {
            m_geo += r.cross(&Vector3::new(0.0, 0.0, -eff[i]));
            m_geo.z += if i % 2 == 0 { ct * eff[i] } else { -ct * eff[i] };
        }
        assert!((m - m_geo).norm() < 1e-14);
    }

    #[test]
    fn quaternion_and_euler_round_trip() {
        for &(phi, theta, psi) in &[(0.3, -0.4, 2.5), (-1.2, 1.1, -3.0), (0.0, 0.0, 0.0), (0.01, 1.5, 0.2)] {
            let q = quaternion_from_euler(phi, theta, psi);
            assert!((q.norm() - 1.0).abs() < 1e-15);
            let e = euler_from_rotation(&rotation(&q));
            assert!((e - Vector3::new(phi, theta, psi)).norm() < 1e-12, "{e:?}");
        }
    }

    #[test]
    fn rotation_matches_the_transpose_of_eq1() {
        let (phi, theta, psi) = (0.2f64, -0.3f64, 0.7f64);
        let (sf, cf) = phi.sin_cos();
        let (st, ct) = theta.sin_cos();
        let (sp, cp) = psi.sin_cos();
        // eq. 1: R_I^B, inertial -> body.
        let r_ib = Matrix3::new(
            ct * cp,
            ct * sp,
            -st,
            -cf * sp + sf * st * cp,
            cf * cp + sf * st * sp,
            sf * ct,
            sf * sp + cf * st * cp,
            -sf * cp + cf * st * sp,
            cf * ct,
        );
        let r = rotation(&quaternion_from_euler(phi, theta, psi));
        assert!((r.transpose() - r_ib).norm() < 1e-15);
    }

    #[test]
    fn mass_matrix_is_symmetric_positive_definite() {
        let plant = Plant::new(VehicleParams::paper_true()).unwrap();
        let m = plant.mass_matrix();
        assert!((m - m.transpose()).norm() == 0.0);
        let ev = m.symmetric_eigenvalues();
        assert!(ev.min() > 0.0, "{ev:?}");
        // Schur complement of the m I block is the inertia about the CoG.
        let s =
            m.fixed_view::<3, 3>(3, 3) - m.fixed_view::<3, 3>(3, 0) * m.fixed_view::<3, 3>(0, 3) / plant.params().mass;
        assert!((s - plant.params().inertia_about_cog()).norm() < 1e-15);
    }

    #[test]
    fn gravity_moment_is_eq5_with_corrected_signs() {
        let plant = Plant::new(VehicleParams::paper_true()).unwrap();
        let p = plant.params();
        let (phi, theta) = (0.3f64, -0.2f64);
        let rot = rotation(&quaternion_from_euler(phi, theta, 0.4));
        let (f, m) = plant.gravity_wrench(&rot);
        let mg = p.mass * p.gravity;
        let (sf, cf) = phi.sin_cos();
        let (st, ct) = theta.sin_cos();
        assert!((f - mg * Vector3::new(-st, sf * ct, cf * ct)).norm() < 1e-13);
        let expected = Vector3::new(
            -p.z_g * mg * ct * sf + p.y_g * mg * ct * cf,
            -p.z_g * mg * st - p.x_g * mg * ct * cf,
            p.y_g * mg * st + p.x_g * mg * ct * sf,
        );
        assert!((m - expected).norm() < 1e-13, "{m} vs {expected}");
    }

    #[test]
    fn free_fall_translates_without_rotating_even_with_cog_offset() {
        let mut p = VehicleParams::paper_true();
        (p.k_f_u, p.k_f_v, p.k_f_w, p.k_m_p, p.k_m_q, p.k_m_r) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        let plant = Plant::new(p).unwrap();
        let x = Plant::initial_state(
            Vector3::new(0.3, -0.2, 0.5),
            Vector3::zeros(),
            Vector3::zeros(),
            Vector4::zeros(),
        );
        let rb = plant.rigid_body_rates(&x, &Vector4::repeat(1.0));
        let g_ned = rb.rotation * rb.vel_dot;
        assert!((g_ned - Vector3::new(0.0, 0.0, p.gravity)).norm() < 1e-13, "{g_ned}");
        assert!(rb.rate_dot.norm() < 1e-13);
        assert!(
            rb.specific_force.norm() < 1e-13,
            "an accelerometer in free fall reads zero"
        );
    }

    #[test]
    fn thrust_moment_gives_inverse_inertia_about_cog_times_moment_about_cog() {
        // In (near) zero gravity and at rest, the rigid body obeys a_G = F / m and
        // w_dot = I_G^-1 (M_O - r_G x F): a check of the origin-referenced mass matrix.
        let mut p = VehicleParams::paper_true();
        p.gravity = 1e-300;
        p.ixy = 0.001;
        p.ixz = -0.0005;
        let plant = Plant::new(p).unwrap();
        let (t, dt) = (2.0, 0.5);
        let thrust = Vector4::new(t - dt, t + dt, t + dt, t - dt); // roll moment: left motors harder
        let x = hover_state(0.0);
        let mut xs = x;
        xs.fixed_rows_mut::<4>(THRUST).copy_from(&thrust);
        let rb = plant.rigid_body_rates(&xs, &Vector4::repeat(1.0));
        let (f, m_o) = plant.thrust_wrench(&thrust, &Vector4::repeat(1.0));
        let m_cog = m_o - p.r_g().cross(&f);
        let expected_rate_dot = p.inertia_about_cog().try_inverse().unwrap() * m_cog;
        assert!(
            (rb.rate_dot - expected_rate_dot).norm() < 1e-12,
            "{} vs {}",
            rb.rate_dot,
            expected_rate_dot
        );
        let a_cog = rb.vel_dot + rb.rate_dot.cross(&p.r_g());
        assert!((a_cog - f / p.mass).norm() < 1e-12);
        // No CoG offset, diagonal inertia: w_dot = M / I elementwise, M_x = 2 * 2 dt * d_y.
        let mut p0 = VehicleParams::paper_nominal();
        p0.gravity = 1e-300;
        let plant0 = Plant::new(p0).unwrap();
        let rb0 = plant0.rigid_body_rates(&xs, &Vector4::repeat(1.0));
        let (_, m0) = plant0.thrust_wrench(&thrust, &Vector4::repeat(1.0));
        assert!((m0.x - 4.0 * dt * p0.d_y()).abs() < 1e-12 && m0.y.abs() < 1e-15);
        assert!((rb0.rate_dot.x - m0.x / p0.ixx).abs() < 1e-12);
        assert!(rb0.rate_dot.y.abs() < 1e-12 && rb0.rate_dot.z.abs() < 1e-12);
    }

    #[test]
    fn saturation_and_pwm() {
        let plant = Plant::new(VehicleParams::paper_nominal()).unwrap();
        let tmax = plant.max_thrust();
        let (c, sat) = plant.saturate(&Vector4::new(-1.0, 1.0, tmax + 1.0, 2.0));
        assert!(sat);
        assert_eq!(c, Vector4::new(0.0, 1.0, tmax, 2.0));
        assert!(!plant.saturate(&Vector4::repeat(1.0)).1);
        assert_eq!(plant.pwm(0.0), 1000.0);
        assert!((plant.pwm(tmax) - 2000.0).abs() < 1e-9);
        assert!((plant.pwm(tmax / 4.0) - 1500.0).abs() < 1e-9);
    }
}
