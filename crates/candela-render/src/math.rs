//! Small 3-vector algebra in `f32` for geometry and radiance, with the few `f64`
//! conversions the scene builder needs.

use std::ops::{Add, AddAssign, Div, Index, Mul, MulAssign, Neg, Sub};

/// A 3-vector (point, direction or RGB triple).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct V3 {
    pub x: f32,
    pub y: f32,
    pub z: f32,
}

/// Shorthand constructor.
#[inline]
pub const fn v3(x: f32, y: f32, z: f32) -> V3 {
    V3 { x, y, z }
}

impl V3 {
    pub const ZERO: V3 = v3(0.0, 0.0, 0.0);
    pub const ONE: V3 = v3(1.0, 1.0, 1.0);

    /// Same value in all three components.
    #[inline]
    pub const fn splat(a: f32) -> V3 {
        v3(a, a, a)
    }
    /// From an `f64` triple.
    #[inline]
    pub fn from_f64(a: [f64; 3]) -> V3 {
        v3(a[0] as f32, a[1] as f32, a[2] as f32)
    }
    /// To an `f64` triple.
    #[inline]
    pub fn to_f64(self) -> [f64; 3] {
        [self.x as f64, self.y as f64, self.z as f64]
    }
    #[inline]
    pub fn dot(self, b: V3) -> f32 {
        self.x * b.x + self.y * b.y + self.z * b.z
    }
    #[inline]
    pub fn cross(self, b: V3) -> V3 {
        v3(
            self.y * b.z - self.z * b.y,
            self.z * b.x - self.x * b.z,
            self.x * b.y - self.y * b.x,
        )
    }
    #[inline]
    pub fn length(self) -> f32 {
        self.dot(self).sqrt()
    }
    #[inline]
    pub fn length2(self) -> f32 {
        self.dot(self)
    }
    /// Unit vector (zero stays zero).
    #[inline]
    pub fn normalized(self) -> V3 {
        let l = self.length();
        if l > 0.0 {
            self * (1.0 / l)
        } else {
            self
        }
    }
    /// Component-wise maximum with a scalar.
    #[inline]
    pub fn new_max(a: V3, m: f32) -> V3 {
        v3(a.x.max(m), a.y.max(m), a.z.max(m))
    }
    /// Component-wise quotient.
    #[inline]
    pub fn from_div(a: V3, b: V3) -> V3 {
        v3(a.x / b.x, a.y / b.y, a.z / b.z)
    }
    /// Component-wise product.
    #[inline]
    pub fn times(self, b: V3) -> V3 {
        v3(self.x * b.x, self.y * b.y, self.z * b.z)
    }
    #[inline]
    pub fn min(self, b: V3) -> V3 {
        v3(self.x.min(b.x), self.y.min(b.y), self.z.min(b.z))
    }
    #[inline]
    pub fn max(self, b: V3) -> V3 {
        v3(self.x.max(b.x), self.y.max(b.y), self.z.max(b.z))
    }
    #[inline]
    pub fn max_component(self) -> f32 {
        self.x.max(self.y).max(self.z)
    }
    /// Mean of the components.
    #[inline]
    pub fn average(self) -> f32 {
        (self.x + self.y + self.z) * (1.0 / 3.0)
    }
    #[inline]
    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.z.is_finite()
    }
    #[inline]
    pub fn is_black(self) -> bool {
        self.x <= 0.0 && self.y <= 0.0 && self.z <= 0.0
    }
    /// Component by axis index 0..3.
    #[inline]
    pub fn axis(self, i: usize) -> f32 {
        match i {
            0 => self.x,
            1 => self.y,
            _ => self.z,
        }
    }
    /// Two unit vectors completing an orthonormal frame with unit `self`
    /// (Duff et al. 2017, "Building an orthonormal basis, revisited").
    #[inline]
    pub fn frame(self) -> (V3, V3) {
        let s = 1.0f32.copysign(self.z);
        let a = -1.0 / (s + self.z);
        let b = self.x * self.y * a;
        (
            v3(1.0 + s * self.x * self.x * a, s * b, -s * self.x),
            v3(b, s + self.y * self.y * a, -self.y),
        )
    }
}

impl Index<usize> for V3 {
    type Output = f32;
    #[inline]
    fn index(&self, i: usize) -> &f32 {
        match i {
            0 => &self.x,
            1 => &self.y,
            _ => &self.z,
        }
    }
}

impl Add for V3 {
    type Output = V3;
    #[inline]
    fn add(self, b: V3) -> V3 {
        v3(self.x + b.x, self.y + b.y, self.z + b.z)
    }
}
impl AddAssign for V3 {
    #[inline]
    fn add_assign(&mut self, b: V3) {
        *self = *self + b;
    }
}
impl Sub for V3 {
    type Output = V3;
    #[inline]
    fn sub(self, b: V3) -> V3 {
        v3(self.x - b.x, self.y - b.y, self.z - b.z)
    }
}
impl Mul<f32> for V3 {
    type Output = V3;
    #[inline]
    fn mul(self, s: f32) -> V3 {
        v3(self.x * s, self.y * s, self.z * s)
    }
}
impl MulAssign<f32> for V3 {
    #[inline]
    fn mul_assign(&mut self, s: f32) {
        *self = *self * s;
    }
}
impl Div<f32> for V3 {
    type Output = V3;
    #[inline]
    fn div(self, s: f32) -> V3 {
        self * (1.0 / s)
    }
}
impl Neg for V3 {
    type Output = V3;
    #[inline]
    fn neg(self) -> V3 {
        v3(-self.x, -self.y, -self.z)
    }
}

/// A ray with precomputed reciprocal direction.
#[derive(Debug, Clone, Copy)]
pub struct Ray {
    pub o: V3,
    pub d: V3,
    pub inv_d: V3,
}

impl Ray {
    /// A ray from `o` along unit `d`.
    #[inline]
    pub fn new(o: V3, d: V3) -> Ray {
        Ray {
            o,
            d,
            inv_d: v3(1.0 / d.x, 1.0 / d.y, 1.0 / d.z),
        }
    }
    /// Point at distance `t`.
    #[inline]
    pub fn at(&self, t: f32) -> V3 {
        self.o + self.d * t
    }
}

/// Offsets a ray origin off a surface along its geometric normal, scaled to the
/// coordinates' magnitude so that the new ray does not hit the surface it leaves.
#[inline]
pub fn offset_origin(p: V3, n: V3, towards: V3) -> V3 {
    let scale = 5e-5 * (1.0 + p.x.abs().max(p.y.abs()).max(p.z.abs()));
    let side = if n.dot(towards) >= 0.0 { 1.0 } else { -1.0 };
    p + n * (scale * side)
}
