//! Fixed-step classical Runge-Kutta (RK4) over any state that can be scaled and added. States are
//! fixed-size nalgebra types or plain structs of them, so a step allocates nothing.

use nalgebra::SMatrix;

use super::real::Real;

/// A state an explicit Runge-Kutta method can integrate: copyable, with the in-place linear
/// combinations RK4 needs, over `f64` (one sample) or one `f64` per lane (several).
pub trait OdeState: Copy {
    type Real: Real;
    /// self = x + h k.
    fn set_axpy(&mut self, x: &Self, h: Self::Real, k: &Self);
    /// self += h/6 (k1 + 2 k2 + 2 k3 + k4).
    fn add_rk4(&mut self, h: Self::Real, k1: &Self, k2: &Self, k3: &Self, k4: &Self);
    /// True (per lane) when every component is finite.
    fn is_finite(&self) -> <Self::Real as Real>::Mask;

    /// x + h k, by value (for tests and setup code).
    fn scaled_add(&self, h: Self::Real, k: &Self) -> Self {
        let mut out = *self;
        out.set_axpy(self, h, k);
        out
    }
}

/// A state of several samples, one per lane, that a sample's own state can be loaded into.
pub trait LaneState: OdeState {
    /// The state of one sample.
    type One: OdeState<Real = f64>;
    /// Puts `one` into lane `i`.
    fn load(&mut self, i: usize, one: &Self::One);
}

impl<T: Real, const R: usize, const C: usize> OdeState for SMatrix<T, R, C> {
    type Real = T;

    #[inline(always)]
    fn set_axpy(&mut self, x: &Self, h: T, k: &Self) {
        for ((o, x), k) in self.as_mut_slice().iter_mut().zip(x.as_slice()).zip(k.as_slice()) {
            *o = *x + h * *k;
        }
    }

    #[inline(always)]
    fn add_rk4(&mut self, h: T, k1: &Self, k2: &Self, k3: &Self, k4: &Self) {
        let h6 = h / T::splat(6.0);
        let two = T::splat(2.0);
        let (k1, k2, k3, k4) = (k1.as_slice(), k2.as_slice(), k3.as_slice(), k4.as_slice());
        for (i, o) in self.as_mut_slice().iter_mut().enumerate() {
            *o += h6 * (k1[i] + two * k2[i] + two * k3[i] + k4[i]);
        }
    }

    #[inline(always)]
    fn is_finite(&self) -> T::Mask {
        // A NaN or infinite entry makes the sum non-finite (finite entries near f64::MAX could
        // overflow it, far outside anything a simulation holds).
        let mut sum = T::zero();
        for v in self.as_slice() {
            sum += *v;
        }
        sum.is_finite()
    }
}

impl<T: Real, const R: usize, const C: usize> LaneState for SMatrix<T, R, C> {
    type One = SMatrix<f64, R, C>;

    #[inline(always)]
    fn load(&mut self, i: usize, one: &Self::One) {
        for (o, v) in self.as_mut_slice().iter_mut().zip(one.as_slice()) {
            o.set_lane(i, *v);
        }
    }
}

/// The right-hand side x_dot = f(x) that RK4 integrates: `derivative(x, dx)` writes f(x) into `dx`.
/// A closure is one; the simulation implements it on a struct so that its evaluation inlines
/// into the (per-instruction-set) kernel that calls the step.
pub trait VectorField<S> {
    fn derivative(&mut self, x: &S, dx: &mut S);
}

impl<S, F: FnMut(&S, &mut S)> VectorField<S> for F {
    #[inline(always)]
    fn derivative(&mut self, x: &S, dx: &mut S) {
        self(x, dx)
    }
}

/// Scratch space of the classical RK4 method, allocated once per simulation on the stack.
pub struct Rk4<S> {
    tmp: S,
    k2: S,
    k3: S,
    k4: S,
}

impl<S: OdeState> Rk4<S> {
    /// Scratch states shaped like `x`.
    pub fn new(x: &S) -> Self {
        Self {
            tmp: *x,
            k2: *x,
            k3: *x,
            k4: *x,
        }
    }

    /// One step of x_dot = f(x) from `x` (updated in place) with step `h`; `k1` is f(x), already
    /// evaluated by the caller (the simulation reads its diagnostics from that evaluation).
    /// `f(state, derivative)` writes the derivative.
    #[inline(always)]
    pub fn step(&mut self, x: &mut S, k1: &S, h: S::Real, mut f: impl VectorField<S>) {
        let half = <S::Real as Real>::splat(0.5) * h;
        self.tmp.set_axpy(x, half, k1);
        f.derivative(&self.tmp, &mut self.k2);
        self.tmp.set_axpy(x, half, &self.k2);
        f.derivative(&self.tmp, &mut self.k3);
        self.tmp.set_axpy(x, h, &self.k3);
        f.derivative(&self.tmp, &mut self.k4);
        x.add_rk4(h, k1, &self.k2, &self.k3, &self.k4);
    }
}

/// One RK4 step of x_dot = f(x), by value (tests, benchmarks, setup code).
pub fn rk4_step<S: OdeState>(x: &S, h: S::Real, mut f: impl FnMut(&S) -> S) -> S {
    let k1 = f(x);
    let mut out = *x;
    Rk4::new(x).step(&mut out, &k1, h, |s: &S, d: &mut S| *d = f(s));
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix2, Vector2};

    /// Global error at t = 2 of the damped oscillator x'' + 0.4 x' + 4 x = 0 against its closed form.
    fn global_error(h: f64) -> f64 {
        let a = Matrix2::new(0.0, 1.0, -4.0, -0.4);
        let steps = (2.0 / h).round() as usize;
        let mut x = Vector2::new(1.0, 0.0);
        for _ in 0..steps {
            x = rk4_step(&x, h, |s| a * s);
        }
        // x(t) = e^{-0.2 t} (cos(wd t) + 0.2/wd sin(wd t)), wd = sqrt(4 - 0.04)
        let wd = (4.0f64 - 0.04).sqrt();
        let t = 2.0f64;
        let exact = (-0.2 * t).exp() * ((wd * t).cos() + 0.2 / wd * (wd * t).sin());
        (x[0] - exact).abs()
    }

    #[test]
    fn rk4_global_error_falls_as_h_to_the_fourth() {
        let e1 = global_error(0.02);
        let e2 = global_error(0.01);
        let e3 = global_error(0.005);
        let order12 = (e1 / e2).log2();
        let order23 = (e2 / e3).log2();
        assert!((order12 - 4.0).abs() < 0.1, "observed order {order12}");
        assert!((order23 - 4.0).abs() < 0.1, "observed order {order23}");
        assert!(e3 < 1e-9);
    }

    #[test]
    fn rk4_is_exact_for_cubic_polynomials_in_time() {
        // x' = 3 t^2 written autonomously as [x, t]' = [3 t^2, 1]: RK4 integrates cubics exactly.
        let mut s = Vector2::new(0.0, 0.0);
        for _ in 0..10 {
            s = rk4_step(&s, 0.1, |v| Vector2::new(3.0 * v[1] * v[1], 1.0));
        }
        assert!((s[0] - 1.0).abs() < 1e-14);
    }
}
