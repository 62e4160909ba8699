//! The four environment-map layouts, as continuous maps between pixel positions and
//! world directions (x east, y north, z up, as Radiance), with the solid angle of each
//! pixel and the local pixel density that the resamplers size their footprints from.
//!
//! Pixel positions are continuous: `(u, v)` in pixel units from the picture's top-left
//! corner, `u` to the right and `v` down, so pixel `(i, j)` covers `[i, i+1] × [j, j+1]`
//! and its centre is `(i + 0.5, j + 0.5)`.
//!
//! * [`Layout::LatLong`] (equirectangular, W = 2H): azimuth φ = 2π u / W measured from
//!   north towards east, polar angle θ = π v / H from the zenith; direction
//!   (sin θ sin φ, sin θ cos φ, cos θ). The top row is the zenith, the left edge north,
//!   the middle column south.
//! * [`Layout::Angular`]: Debevec's light-probe angular map (Debevec 1998, "Rendering
//!   synthetic objects into real scenes"), exactly Radiance's
//!   `-vta -vh 360 -vv 360 -vd 0 1 0 -vu 0 0 1` picture: the centre looks north, the
//!   angle from north grows linearly with the distance from the centre, and radius 1 is
//!   straight behind (south). Pixels are traced with [`candela_image::view::Projection`].
//! * [`Layout::Cube`]: six square faces stacked vertically in the order +x, -x, +y, -y,
//!   +z, -z, each a Radiance `-vtv -vh 90 -vv 90` view with (view direction, view up) =
//!   (+x, +z), (-x, +z), (+y, +z), (-y, +z), (+z, -y), (-z, +y) (see [`CUBE_FACES`]).
//! * [`Layout::Octahedral`]: Clarberg's equal-area octahedral mapping (Clarberg 2008,
//!   "Fast equal-area mapping of the (hemi)sphere using SIMD", J. Graphics Tools 13(3))
//!   onto a square: +z at the centre, the upper hemisphere inside the inscribed diamond,
//!   the lower one folded out into the corners (all four corners are -z); +x (east) to
//!   the right and +y (north) at the top of the picture. Every pixel subtends 4π / N².

use std::f64::consts::{FRAC_PI_4, PI};
use std::fmt;
use std::str::FromStr;

use candela_image::view::{Projection, View, ViewType};
use candela_image::{Image, Position};
use serde::Serialize;

use crate::error::{ProbeError, Result};
use crate::vector::{add, dot, normalize, scale, Vec3};

/// An environment-map layout (see the module notes for each convention).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Layout {
    /// Latitude-longitude (equirectangular), W = 2H, top row the zenith, left edge north.
    LatLong,
    /// Debevec's angular map: Radiance `-vta -vh 360 -vv 360 -vd 0 1 0 -vu 0 0 1`.
    Angular,
    /// Six 90° faces stacked vertically: +x, -x, +y, -y, +z, -z.
    Cube,
    /// Clarberg's (2008) equal-area octahedral map, +z at the centre.
    Octahedral,
}

impl Layout {
    /// All layouts, in the order the documentation lists them.
    pub const ALL: [Layout; 4] = [
        Layout::LatLong,
        Layout::Angular,
        Layout::Cube,
        Layout::Octahedral,
    ];

    /// The name used on the command line (`latlong`, `angular`, `cube`, `octahedral`).
    pub fn name(self) -> &'static str {
        match self {
            Layout::LatLong => "latlong",
            Layout::Angular => "angular",
            Layout::Cube => "cube",
            Layout::Octahedral => "octahedral",
        }
    }

    /// Picture size for an output `width` (`--size`): latlong W × W/2, angular and
    /// octahedral W × W, cube W × 6W (W is the face size).
    pub fn size_for_width(self, width: u32) -> (u32, u32) {
        match self {
            Layout::LatLong => (width, width / 2),
            Layout::Angular | Layout::Octahedral => (width, width),
            Layout::Cube => (width, width.saturating_mul(6)),
        }
    }

    /// Output width that keeps the detail of a map whose finest azimuthal pitch equals
    /// that of a latlong map `latlong_width` wide (2π / W radians per pixel at its
    /// equator): the same for latlong, angular (radial pitch 2π / N) and octahedral
    /// (its least pixel density, at the equator, is then about that of the latlong map),
    /// and W / π for the cube faces (pitch 2 / N at a face's centre).
    pub fn width_for_detail(self, latlong_width: f64) -> u32 {
        let w = match self {
            Layout::LatLong => 2.0 * (latlong_width / 2.0).round(),
            Layout::Angular | Layout::Octahedral => latlong_width.round(),
            Layout::Cube => (latlong_width / PI).ceil(),
        };
        (w.max(4.0).min(candela_image::MAX_DIMENSION as f64 / 8.0)) as u32
    }

    fn need(self) -> &'static str {
        match self {
            Layout::LatLong => "twice as wide as high (W = 2H)",
            Layout::Angular => "square",
            Layout::Cube => "six square faces stacked vertically (H = 6W)",
            Layout::Octahedral => "square",
        }
    }
}

impl fmt::Display for Layout {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Layout {
    type Err = ProbeError;

    /// Parse a layout name (also `equirectangular`, `sphere`, `lightprobe`, `oct`).
    fn from_str(s: &str) -> Result<Layout> {
        Ok(match s.to_ascii_lowercase().as_str() {
            "latlong" | "latlon" | "equirectangular" | "longlat" => Layout::LatLong,
            "angular" | "lightprobe" | "probe" | "sphere" => Layout::Angular,
            "cube" | "cubemap" => Layout::Cube,
            "octahedral" | "oct" | "octahedron" => Layout::Octahedral,
            other => {
                return Err(ProbeError::BadOption(format!(
                    "unknown layout '{other}': expected latlong, angular, cube or octahedral"
                )))
            }
        })
    }
}

/// One face of the cube layout: a Radiance `-vtv -vh 90 -vv 90` view.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CubeFace {
    /// Face name (`+x`, ...).
    pub name: &'static str,
    /// View direction (`-vd`): the face's centre.
    pub direction: Vec3,
    /// Image right (Radiance's `hvec`, direction × up).
    pub right: Vec3,
    /// Image up (Radiance's `vvec`, right × direction); the view up `-vu` is along it.
    pub up: Vec3,
}

/// The cube faces in their order from the top of the picture: (view direction, view up)
/// = (+x, +z), (-x, +z), (+y, +z), (-y, +z), (+z, -y), (-z, +y).
pub const CUBE_FACES: [CubeFace; 6] = [
    CubeFace {
        name: "+x",
        direction: [1.0, 0.0, 0.0],
        right: [0.0, -1.0, 0.0],
        up: [0.0, 0.0, 1.0],
    },
    CubeFace {
        name: "-x",
        direction: [-1.0, 0.0, 0.0],
        right: [0.0, 1.0, 0.0],
        up: [0.0, 0.0, 1.0],
    },
    CubeFace {
        name: "+y",
        direction: [0.0, 1.0, 0.0],
        right: [1.0, 0.0, 0.0],
        up: [0.0, 0.0, 1.0],
    },
    CubeFace {
        name: "-y",
        direction: [0.0, -1.0, 0.0],
        right: [-1.0, 0.0, 0.0],
        up: [0.0, 0.0, 1.0],
    },
    CubeFace {
        name: "+z",
        direction: [0.0, 0.0, 1.0],
        right: [1.0, 0.0, 0.0],
        up: [0.0, -1.0, 0.0],
    },
    CubeFace {
        name: "-z",
        direction: [0.0, 0.0, -1.0],
        right: [1.0, 0.0, 0.0],
        up: [0.0, 1.0, 0.0],
    },
];

/// Radiance's view of the angular layout: `-vta -vp 0 0 0 -vd 0 1 0 -vu 0 0 1 -vh 360
/// -vv 360` (Debevec's light-probe angular map).
pub fn angular_view() -> View {
    View {
        kind: ViewType::Angular,
        horiz: 360.0,
        vert: 360.0,
        ..View::default()
    }
}

/// A position inside one chart of a layout (the cube's face, or the whole picture).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Location {
    /// Cube face index (0 for the other layouts).
    pub chart: u32,
    /// Continuous column inside the chart.
    pub u: f64,
    /// Continuous row inside the chart.
    pub v: f64,
}

/// A layout at a picture size: the direction of every pixel position and back.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Geometry {
    layout: Layout,
    width: u32,
    height: u32,
    /// The angular layout's projection (Radiance `setview` of [`angular_view`]).
    angular: Option<Projection>,
}

impl Geometry {
    /// The geometry of a `width` × `height` picture in `layout`, refused when the shape
    /// does not fit (latlong 2:1, cube 1:6, angular and octahedral square) or is under
    /// 2 pixels a side (a face side for the cube).
    pub fn new(layout: Layout, width: u32, height: u32) -> Result<Geometry> {
        if width < 2 || height < 2 {
            return Err(ProbeError::TooSmall {
                layout,
                need: match layout {
                    Layout::LatLong => "4 x 2 pixels",
                    Layout::Cube => "2 x 12 pixels",
                    _ => "2 x 2 pixels",
                },
                width,
                height,
            });
        }
        let fits = match layout {
            Layout::LatLong => width as u64 == 2 * height as u64,
            Layout::Angular | Layout::Octahedral => width == height,
            Layout::Cube => height as u64 == 6 * width as u64,
        };
        if !fits {
            return Err(ProbeError::BadShape {
                layout,
                need: layout.need(),
                width,
                height,
                ratio: width as f64 / height as f64,
            });
        }
        candela_image::image::check_dimensions(width as u64, height as u64, Position::None)?;
        let angular = match layout {
            Layout::Angular => Some(angular_view().projection()?),
            _ => None,
        };
        Ok(Geometry {
            layout,
            width,
            height,
            angular,
        })
    }

    /// The geometry for an output width (`--size`, see [`Layout::size_for_width`]).
    pub fn with_width(layout: Layout, width: u32) -> Result<Geometry> {
        let (w, h) = layout.size_for_width(width);
        Geometry::new(layout, w, h)
    }

    /// The geometry of a picture in `layout`.
    pub fn of_image(layout: Layout, image: &Image) -> Result<Geometry> {
        Geometry::new(layout, image.width(), image.height())
    }

    /// The layout.
    pub fn layout(&self) -> Layout {
        self.layout
    }

    /// Picture width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Picture height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// Width of the equivalent latlong map: one whose equatorial pitch 2π / W matches
    /// this map's finest-resolved pitch (the inverse of [`Layout::width_for_detail`]).
    pub fn detail_width(&self) -> f64 {
        match self.layout {
            Layout::LatLong | Layout::Angular | Layout::Octahedral => self.width as f64,
            Layout::Cube => self.width as f64 * PI,
        }
    }

    /// Side of one chart: the cube's face size, or the whole picture.
    fn chart_size(&self) -> (u32, u32) {
        match self.layout {
            Layout::Cube => (self.width, self.width),
            _ => (self.width, self.height),
        }
    }

    /// The unit direction at continuous pixel position `(u, v)`, or `None` outside the
    /// picture, outside the angular map's circle, or for non-finite input.
    pub fn pixel_to_direction(&self, u: f64, v: f64) -> Option<Vec3> {
        if !(u.is_finite() && v.is_finite()) {
            return None;
        }
        let (w, h) = (self.width as f64, self.height as f64);
        if !(0.0..=w).contains(&u) || !(0.0..=h).contains(&v) {
            return None;
        }
        match self.layout {
            Layout::LatLong => {
                let phi = 2.0 * PI * u / w;
                let theta = PI * v / h;
                let (st, ct) = theta.sin_cos();
                let (sp, cp) = phi.sin_cos();
                Some([st * sp, st * cp, ct])
            }
            Layout::Angular => {
                let proj = self.angular.as_ref()?;
                proj.ray(u / w, 1.0 - v / h).map(|(_, d)| d)
            }
            Layout::Cube => {
                let n = self.width as f64;
                let f = ((v / n).floor() as usize).min(5);
                let vl = v - f as f64 * n;
                Some(self.face_direction(f, 2.0 * u / n - 1.0, 1.0 - 2.0 * vl / n))
            }
            Layout::Octahedral => Some(octahedral_to_direction(
                2.0 * u / w - 1.0,
                1.0 - 2.0 * v / h,
            )),
        }
    }

    /// The direction through face `f` at face coordinates `(s, t)` (`[-1, 1]` inside
    /// the face; beyond it the face's plane extends).
    fn face_direction(&self, f: usize, s: f64, t: f64) -> Vec3 {
        let face = &CUBE_FACES[f];
        let d = add(face.direction, add(scale(face.right, s), scale(face.up, t)));
        normalize(d).unwrap_or(face.direction)
    }

    /// The continuous pixel position of direction `d` (any length), or `None` for a zero
    /// or non-finite vector.
    pub fn direction_to_pixel(&self, d: Vec3) -> Option<[f64; 2]> {
        let loc = self.locate(d)?;
        Some(match self.layout {
            Layout::Cube => [loc.u, loc.v + loc.chart as f64 * self.width as f64],
            _ => [loc.u, loc.v],
        })
    }

    /// Where direction `d` falls: its chart and position inside it.
    pub(crate) fn locate(&self, d: Vec3) -> Option<Location> {
        let d = normalize(d)?;
        let (w, h) = (self.width as f64, self.height as f64);
        let at = |u: f64, v: f64| Location { chart: 0, u, v };
        match self.layout {
            Layout::LatLong => {
                let mut phi = d[0].atan2(d[1]);
                if phi < 0.0 {
                    phi += 2.0 * PI;
                }
                let theta = d[0].hypot(d[1]).atan2(d[2]);
                Some(at(
                    (phi * w / (2.0 * PI)).clamp(0.0, w),
                    (theta * h / PI).clamp(0.0, h),
                ))
            }
            Layout::Angular => {
                let proj = self.angular.as_ref()?;
                let c = dot(d, proj.view.direction);
                let a = dot(d, proj.hvec);
                let b = dot(d, proj.vvec);
                let s = a.hypot(b);
                let r = s.atan2(c) / PI;
                let (x, y) = if s > 0.0 {
                    (r * a / s, r * b / s)
                } else if c >= 0.0 {
                    (0.0, 0.0)
                } else {
                    (0.0, -1.0)
                };
                Some(at(
                    ((x * 0.5 + 0.5) * w).clamp(0.0, w),
                    ((0.5 - y * 0.5) * h).clamp(0.0, h),
                ))
            }
            Layout::Cube => {
                let (ax, ay, az) = (d[0].abs(), d[1].abs(), d[2].abs());
                let f = if ax >= ay && ax >= az {
                    if d[0] >= 0.0 {
                        0
                    } else {
                        1
                    }
                } else if ay >= az {
                    if d[1] >= 0.0 {
                        2
                    } else {
                        3
                    }
                } else if d[2] >= 0.0 {
                    4
                } else {
                    5
                };
                let face = &CUBE_FACES[f];
                let m = dot(d, face.direction);
                let s = dot(d, face.right) / m;
                let t = dot(d, face.up) / m;
                Some(Location {
                    chart: f as u32,
                    u: ((s + 1.0) * 0.5 * w).clamp(0.0, w),
                    v: ((1.0 - t) * 0.5 * w).clamp(0.0, w),
                })
            }
            Layout::Octahedral => {
                let (p, q) = direction_to_octahedral(d);
                Some(at(
                    ((p + 1.0) * 0.5 * w).clamp(0.0, w),
                    ((1.0 - q) * 0.5 * h).clamp(0.0, h),
                ))
            }
        }
    }

    /// Whether pixel `(i, j)` holds a direction: every pixel does, except the angular
    /// map's pixels whose centre lies outside its circle (Radiance leaves them black).
    pub fn is_valid(&self, i: u32, j: u32) -> bool {
        if i >= self.width || j >= self.height {
            return false;
        }
        match self.layout {
            Layout::Angular => {
                let x = 2.0 * (i as f64 + 0.5) / self.width as f64 - 1.0;
                let y = 1.0 - 2.0 * (j as f64 + 0.5) / self.height as f64;
                x * x + y * y <= 1.0
            }
            _ => true,
        }
    }

    /// The row-major index of the pixel holding the direction of integer position
    /// `(i, j)` of chart `chart`, where the position may lie one or more pixels outside
    /// the chart: latlong wraps in azimuth and continues over the poles, cube faces
    /// continue into their neighbours, the octahedral square folds at its edges. The
    /// angular map answers `None` outside its circle (no continuation there).
    pub(crate) fn texel(&self, chart: u32, i: i64, j: i64) -> Option<usize> {
        let (cw, ch) = self.chart_size();
        let (cw, ch) = (cw as i64, ch as i64);
        let w = self.width as i64;
        let inside = (0..cw).contains(&i) && (0..ch).contains(&j);
        match self.layout {
            Layout::LatLong => {
                let (mut i, mut j) = (i, j);
                if !(0..ch).contains(&j) {
                    // Over a pole: the row mirrors and the azimuth turns half-way round.
                    j = if j < 0 { -1 - j } else { 2 * ch - 1 - j };
                    i += cw / 2;
                    j = j.clamp(0, ch - 1);
                }
                let i = i.rem_euclid(cw);
                Some((j * w + i) as usize)
            }
            Layout::Angular => {
                (inside && self.is_valid(i as u32, j as u32)).then(|| (j * w + i) as usize)
            }
            Layout::Octahedral => {
                let n = cw;
                let (mut i, mut j) = (i.clamp(-n, 2 * n - 1), j.clamp(-n, 2 * n - 1));
                // Folding at an edge mirrors the position across it and the other
                // coordinate about the centre line: (1 + e, q) is (1 - e, -q).
                for _ in 0..2 {
                    if i < 0 || i >= n {
                        i = if i < 0 { -1 - i } else { 2 * n - 1 - i };
                        j = n - 1 - j;
                    }
                    if j < 0 || j >= n {
                        j = if j < 0 { -1 - j } else { 2 * n - 1 - j };
                        i = n - 1 - i;
                    }
                }
                let (i, j) = (i.clamp(0, n - 1), j.clamp(0, n - 1));
                Some((j * w + i) as usize)
            }
            Layout::Cube => {
                let n = cw;
                if inside {
                    return Some(((chart as i64 * n + j) * w + i) as usize);
                }
                let f = (chart as usize).min(5);
                let nf = n as f64;
                let s = 2.0 * (i as f64 + 0.5) / nf - 1.0;
                let t = 1.0 - 2.0 * (j as f64 + 0.5) / nf;
                let loc = self.locate(self.face_direction(f, s, t))?;
                let li = (loc.u.floor() as i64).clamp(0, n - 1);
                let lj = (loc.v.floor() as i64).clamp(0, n - 1);
                Some(((loc.chart as i64 * n + lj) * w + li) as usize)
            }
        }
    }

    /// The pixel next to `(i, j)` one step along `(di, dj)`, continuing across the
    /// layout's seams as [`Geometry::texel`] does; `None` where there is none (outside
    /// the angular circle) or when `(i, j)` is not a pixel.
    pub fn neighbour(&self, i: u32, j: u32, di: i32, dj: i32) -> Option<(u32, u32)> {
        if i >= self.width || j >= self.height {
            return None;
        }
        let (chart, lj) = match self.layout {
            Layout::Cube => (j / self.width, j % self.width),
            _ => (0, j),
        };
        let idx = self.texel(chart, i as i64 + di as i64, lj as i64 + dj as i64)?;
        let w = self.width as usize;
        Some(((idx % w) as u32, (idx / w) as u32))
    }

    /// Solid angle of pixel `(i, j)` in steradians (0 outside the picture): exact for
    /// latlong (a band of the sphere), cube (the solid angle of a rectangle on a face:
    /// F(s, t) = atan(st / √(s² + t² + 1)) at its corners) and octahedral (4π / N²,
    /// Clarberg's map is equal-area); for the angular map the integral of its Jacobian
    /// π sin(πr) / r over the part of the pixel inside the circle (8 × 8 midpoints).
    /// The pixels of each layout add up to 4π.
    pub fn pixel_solid_angle(&self, i: u32, j: u32) -> f64 {
        if i >= self.width || j >= self.height {
            return 0.0;
        }
        match self.layout {
            Layout::LatLong => {
                let h = self.height as f64;
                let t0 = PI * j as f64 / h;
                let t1 = PI * (j as f64 + 1.0) / h;
                2.0 * PI / self.width as f64 * (t0.cos() - t1.cos())
            }
            Layout::Octahedral => 4.0 * PI / (self.width as f64 * self.height as f64),
            Layout::Cube => {
                let n = self.width as f64;
                let lj = (j % self.width) as f64;
                let s0 = 2.0 * i as f64 / n - 1.0;
                let s1 = 2.0 * (i as f64 + 1.0) / n - 1.0;
                let t0 = 1.0 - 2.0 * (lj + 1.0) / n;
                let t1 = 1.0 - 2.0 * lj / n;
                let f = |s: f64, t: f64| (s * t).atan2((s * s + t * t + 1.0).sqrt());
                f(s1, t1) - f(s0, t1) - f(s1, t0) + f(s0, t0)
            }
            Layout::Angular => {
                const K: usize = 8;
                let n = self.width as f64;
                let mut sum = 0.0;
                for a in 0..K {
                    for b in 0..K {
                        let x = 2.0 * (i as f64 + (a as f64 + 0.5) / K as f64) / n - 1.0;
                        let y = 1.0 - 2.0 * (j as f64 + (b as f64 + 0.5) / K as f64) / n;
                        let r = x.hypot(y);
                        if r < 1.0 {
                            sum += if r < 1e-9 {
                                PI * PI
                            } else {
                                PI * (PI * r).sin() / r
                            };
                        }
                    }
                }
                sum * (2.0 / n) * (2.0 / n) / (K * K) as f64
            }
        }
    }

    /// The least and the greatest number of pixels per radian around direction `d`
    /// (the singular values of the Jacobian of direction → pixel): how finely the map
    /// resolves directions there, along its worst and its best axis. Latlong: H/π and
    /// H / (π sin θ); angular: N / 2π radially and (N/2) r / sin(πr) around; cube:
    /// (N/2) sec α and (N/2) sec² α at angle α from the face centre; octahedral: from the
    /// analytic Jacobian of Clarberg's map (its product is N² / 4π, the map being
    /// equal-area). Infinite densities (poles, the angular rim) are capped at 10⁹.
    pub fn density(&self, d: Vec3) -> (f64, f64) {
        const CAP: f64 = 1e9;
        let Some(d) = normalize(d) else {
            return (1.0, 1.0);
        };
        let n = self.width as f64;
        let (lo, hi) = match self.layout {
            Layout::LatLong => {
                let h = self.height as f64;
                let st = d[0].hypot(d[1]);
                (h / PI, h / (PI * st.max(1e-12)))
            }
            Layout::Angular => {
                let Some(proj) = self.angular.as_ref() else {
                    return (1.0, 1.0);
                };
                let c = dot(d, proj.view.direction);
                let s = (dot(d, proj.hvec)).hypot(dot(d, proj.vvec));
                let alpha = s.atan2(c);
                let radial = n / (2.0 * PI);
                let around = if alpha < 1e-6 {
                    radial
                } else {
                    0.5 * n * (alpha / PI) / s.max(1e-12)
                };
                (radial.min(around), radial.max(around))
            }
            Layout::Cube => {
                let m = d[0].abs().max(d[1].abs()).max(d[2].abs()).max(1e-12);
                let sec = 1.0 / m;
                (0.5 * n * sec, 0.5 * n * sec * sec)
            }
            Layout::Octahedral => {
                let az = d[2].abs().min(1.0);
                let half_cos = ((1.0 + az) * 0.5).sqrt().max(1e-12);
                let t = d[1].abs().atan2(d[0].abs()) / FRAC_PI_4 - 1.0;
                let k1 = std::f64::consts::SQRT_2 / 4.0 * half_cos;
                let k2 = std::f64::consts::SQRT_2 / (PI * half_cos);
                let c1 = [k1 * (1.0 - t), k1 * (1.0 + t)];
                let c2 = [-k2, k2];
                let (lo, hi) = singular_values(c1, c2);
                (0.5 * n * lo, 0.5 * n * hi)
            }
        };
        (lo.min(CAP), hi.min(CAP))
    }
}

/// Singular values (least, greatest) of the 2 × 2 matrix with columns `a` and `b`.
fn singular_values(a: [f64; 2], b: [f64; 2]) -> (f64, f64) {
    let f = a[0] * a[0] + a[1] * a[1] + b[0] * b[0] + b[1] * b[1];
    let det = (a[0] * b[1] - a[1] * b[0]).abs();
    let disc = (f * f - 4.0 * det * det).max(0.0).sqrt();
    (
        ((f - disc) * 0.5).max(0.0).sqrt(),
        ((f + disc) * 0.5).sqrt(),
    )
}

/// Clarberg's (2008) equal-area map from the square `[-1, 1]²` to the unit sphere: the
/// L1 radius r = 1 - |1 - |p| - |q|| sets z = ±(1 - r²), and the position along the
/// diamond's edge sets the azimuth linearly, φ = π/4 ((|q| - |p|) / r + 1), in the
/// quadrant of the signs of p and q.
fn octahedral_to_direction(p: f64, q: f64) -> Vec3 {
    let (ap, aq) = (p.abs(), q.abs());
    let sd = 1.0 - (ap + aq);
    let r = (1.0 - sd.abs()).clamp(0.0, 1.0);
    let phi = if r <= 0.0 {
        0.0
    } else {
        FRAC_PI_4 * ((aq - ap) / r + 1.0)
    };
    let z = (1.0 - r * r).copysign(sd);
    let s = r * (2.0 - r * r).max(0.0).sqrt();
    let (sp, cp) = phi.sin_cos();
    [
        (s * cp).copysign(p),
        (s * sp).copysign(q),
        if sd == 0.0 { 0.0 } else { z },
    ]
}

/// The inverse of [`octahedral_to_direction`] for a unit vector: r = √(1 - |z|)
/// (computed as √((x² + y²) / (1 + |z|)) to keep precision near the poles).
fn direction_to_octahedral(d: Vec3) -> (f64, f64) {
    let (ax, ay, az) = (d[0].abs(), d[1].abs(), d[2].abs());
    let r = ((ax * ax + ay * ay) / (1.0 + az)).sqrt().min(1.0);
    let t = ay.atan2(ax) / FRAC_PI_4 - 1.0;
    let (ap, aq) = if d[2] >= 0.0 {
        (r * (1.0 - t) * 0.5, r * (1.0 + t) * 0.5)
    } else {
        ((2.0 - r - t * r) * 0.5, (2.0 - r + t * r) * 0.5)
    };
    (ap.copysign(d[0]), aq.copysign(d[1]))
}

/// The layout a picture's shape implies, with the reason in words: 2:1 is latlong, 1:6
/// cube, and a square picture angular when it is black outside its inscribed circle
/// (as Radiance writes `-vta` pictures) and octahedral when most of the pixels there
/// hold light.
pub fn infer_layout(image: &Image) -> Result<(Layout, &'static str)> {
    let (w, h) = (image.width(), image.height());
    if w as u64 == 2 * h as u64 {
        return Ok((Layout::LatLong, "a 2:1 picture"));
    }
    if h as u64 == 6 * w as u64 {
        return Ok((Layout::Cube, "a 1:6 picture (six faces stacked)"));
    }
    if w == h {
        let c = image.channels().count();
        let data = image.data();
        let (mut outside, mut lit) = (0usize, 0usize);
        for j in 0..h {
            for i in 0..w {
                let x = 2.0 * (i as f64 + 0.5) / w as f64 - 1.0;
                let y = 1.0 - 2.0 * (j as f64 + 0.5) / h as f64;
                if x * x + y * y > 1.0 {
                    outside += 1;
                    let k = (j as usize * w as usize + i as usize) * c;
                    if data[k..k + c.min(3)].iter().any(|v| *v != 0.0) {
                        lit += 1;
                    }
                }
            }
        }
        if outside > 0 && lit * 2 > outside {
            return Ok((
                Layout::Octahedral,
                "a square picture with light outside its inscribed circle",
            ));
        }
        return Ok((
            Layout::Angular,
            "a square picture, black outside its inscribed circle",
        ));
    }
    Err(ProbeError::UnknownLayout {
        width: w,
        height: h,
        ratio: w as f64 / h.max(1) as f64,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vector::norm;

    fn geometries() -> Vec<Geometry> {
        vec![
            Geometry::with_width(Layout::LatLong, 64).unwrap(),
            Geometry::with_width(Layout::Angular, 48).unwrap(),
            Geometry::with_width(Layout::Angular, 47).unwrap(),
            Geometry::with_width(Layout::Cube, 16).unwrap(),
            Geometry::with_width(Layout::Octahedral, 40).unwrap(),
            Geometry::with_width(Layout::Octahedral, 33).unwrap(),
        ]
    }

    #[test]
    fn pixel_direction_pixel_round_trips() {
        for g in geometries() {
            let mut worst: f64 = 0.0;
            for j in 0..g.height() {
                for i in 0..g.width() {
                    for (fu, fv) in [(0.5, 0.5), (0.13, 0.91), (0.77, 0.29)] {
                        let (u, v) = (i as f64 + fu, j as f64 + fv);
                        let Some(d) = g.pixel_to_direction(u, v) else {
                            assert_eq!(g.layout(), Layout::Angular);
                            continue;
                        };
                        assert!((norm(d) - 1.0).abs() < 1e-12);
                        let [u2, v2] = g.direction_to_pixel(d).unwrap();
                        worst = worst.max((u2 - u).abs()).max((v2 - v).abs());
                    }
                }
            }
            assert!(worst < 1e-6, "{:?} {}: {worst}", g.layout(), g.width());
        }
    }

    #[test]
    fn direction_pixel_direction_round_trips() {
        let mut s = 12345u64;
        let mut rnd = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1);
            (s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for g in geometries() {
            for _ in 0..2000 {
                let Some(d) = normalize([rnd(), rnd(), rnd()]) else {
                    continue;
                };
                let [u, v] = g.direction_to_pixel(d).unwrap();
                let e = g.pixel_to_direction(u, v).unwrap();
                assert!(
                    crate::vector::angle_between(d, e) < 1e-9,
                    "{:?} {d:?} -> ({u}, {v}) -> {e:?}",
                    g.layout()
                );
            }
        }
    }

    #[test]
    fn solid_angles_add_up_to_the_sphere() {
        for g in geometries() {
            let mut sum = 0.0;
            for j in 0..g.height() {
                for i in 0..g.width() {
                    sum += g.pixel_solid_angle(i, j);
                }
            }
            let tol = if g.layout() == Layout::Angular {
                2e-4
            } else {
                1e-12
            };
            assert!(
                (sum / (4.0 * PI) - 1.0).abs() < tol,
                "{:?}: {sum}",
                g.layout()
            );
        }
    }

    #[test]
    fn conventions_of_the_brief() {
        let ll = Geometry::with_width(Layout::LatLong, 360).unwrap();
        let near = |a: Vec3, b: Vec3| crate::vector::angle_between(a, b) < 1e-2;
        // Top row is the zenith, left edge north, the middle south.
        assert!(near(
            ll.pixel_to_direction(10.0, 0.0).unwrap(),
            [0.0, 0.0, 1.0]
        ));
        assert!(near(
            ll.pixel_to_direction(0.0, 90.0).unwrap(),
            [0.0, 1.0, 0.0]
        ));
        assert!(near(
            ll.pixel_to_direction(180.0, 90.0).unwrap(),
            [0.0, -1.0, 0.0]
        ));
        assert!(near(
            ll.pixel_to_direction(90.0, 90.0).unwrap(),
            [1.0, 0.0, 0.0]
        ));
        // Angular: centre north, right east, top up, the rim south.
        let an = Geometry::with_width(Layout::Angular, 200).unwrap();
        assert!(near(
            an.pixel_to_direction(100.0, 100.0).unwrap(),
            [0.0, 1.0, 0.0]
        ));
        assert!(near(
            an.pixel_to_direction(150.0, 100.0).unwrap(),
            [1.0, 0.0, 0.0]
        ));
        assert!(near(
            an.pixel_to_direction(100.0, 50.0).unwrap(),
            [0.0, 0.0, 1.0]
        ));
        assert!(near(
            an.pixel_to_direction(199.99, 100.0).unwrap(),
            [0.0, -1.0, 0.0]
        ));
        assert!(an.pixel_to_direction(1.0, 1.0).is_none());
        // Octahedral: +z centre, east right, north up, corners -z.
        let oc = Geometry::with_width(Layout::Octahedral, 100).unwrap();
        assert!(near(
            oc.pixel_to_direction(50.0, 50.0).unwrap(),
            [0.0, 0.0, 1.0]
        ));
        assert!(near(
            oc.pixel_to_direction(100.0, 50.0).unwrap(),
            [1.0, 0.0, 0.0]
        ));
        assert!(near(
            oc.pixel_to_direction(50.0, 0.0).unwrap(),
            [0.0, 1.0, 0.0]
        ));
        assert!(near(
            oc.pixel_to_direction(0.0, 100.0).unwrap(),
            [0.0, 0.0, -1.0]
        ));
    }

    #[test]
    fn cube_faces_are_radiance_views() {
        // Each face is exactly rpict's -vtv -vh 90 -vv 90 with the brief's -vd, -vu.
        let ups: [Vec3; 6] = [
            [0.0, 0.0, 1.0],
            [0.0, 0.0, 1.0],
            [0.0, 0.0, 1.0],
            [0.0, 0.0, 1.0],
            [0.0, -1.0, 0.0],
            [0.0, 1.0, 0.0],
        ];
        let g = Geometry::with_width(Layout::Cube, 10).unwrap();
        for (f, face) in CUBE_FACES.iter().enumerate() {
            let view = View {
                direction: face.direction,
                up: ups[f],
                horiz: 90.0,
                vert: 90.0,
                ..View::default()
            };
            let proj = view.projection().unwrap();
            for (x, y) in [(0.5, 0.5), (0.1, 0.8), (0.95, 0.05)] {
                let (_, want) = proj.ray(x, y).unwrap();
                let got = g
                    .pixel_to_direction(x * 10.0, f as f64 * 10.0 + (1.0 - y) * 10.0)
                    .unwrap();
                assert!(
                    crate::vector::angle_between(want, got) < 1e-12,
                    "{}",
                    face.name
                );
            }
        }
    }

    #[test]
    fn angular_inverse_matches_radiance_projection() {
        let g = Geometry::with_width(Layout::Angular, 64).unwrap();
        let proj = angular_view().projection().unwrap();
        for (x, y) in [(0.5, 0.5), (0.2, 0.7), (0.9, 0.45), (0.51, 0.02)] {
            let (_, d) = proj.ray(x, y).unwrap();
            let [u, v] = g.direction_to_pixel(d).unwrap();
            assert!((u / 64.0 - x).abs() < 1e-9 && (1.0 - v / 64.0 - y).abs() < 1e-9);
        }
    }

    #[test]
    fn seams_continue_into_the_right_pixel() {
        // Stepping off a pixel lands on the pixel whose direction is nearest the
        // step's direction, on every layout.
        for g in geometries() {
            let step = 2.0 * PI / g.detail_width();
            for j in 0..g.height() {
                for i in 0..g.width() {
                    if !g.is_valid(i, j) {
                        continue;
                    }
                    let d = g
                        .pixel_to_direction(i as f64 + 0.5, j as f64 + 0.5)
                        .unwrap();
                    for (di, dj) in [(1, 0), (-1, 0), (0, 1), (0, -1)] {
                        let Some((a, b)) = g.neighbour(i, j, di, dj) else {
                            continue;
                        };
                        let e = g
                            .pixel_to_direction(a as f64 + 0.5, b as f64 + 0.5)
                            .unwrap();
                        let gap = crate::vector::angle_between(d, e);
                        assert!(
                            gap < 4.0 * step,
                            "{:?} ({i},{j}) + ({di},{dj}) -> ({a},{b}): {gap}",
                            g.layout()
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn shapes_are_checked() {
        assert!(matches!(
            Geometry::new(Layout::LatLong, 300, 200),
            Err(ProbeError::BadShape { .. })
        ));
        assert!(matches!(
            Geometry::new(Layout::Angular, 1, 1),
            Err(ProbeError::TooSmall { .. })
        ));
        assert!(Geometry::new(Layout::Cube, 8, 48).is_ok());
        assert!(Geometry::new(Layout::Cube, 8, 40).is_err());
        let msg = Geometry::new(Layout::LatLong, 300, 200)
            .unwrap_err()
            .to_string();
        assert!(msg.contains("1.500:1"), "{msg}");
        assert_eq!("oct".parse::<Layout>().unwrap(), Layout::Octahedral);
        assert!("hexagonal".parse::<Layout>().is_err());
    }

    #[test]
    fn layout_is_inferred_from_the_shape() {
        let img = |w, h, v: f32| {
            Image::from_data(
                w,
                h,
                candela_image::Channels::Rgb,
                vec![v; (w * h * 3) as usize],
            )
            .unwrap()
        };
        assert_eq!(infer_layout(&img(8, 4, 1.0)).unwrap().0, Layout::LatLong);
        assert_eq!(infer_layout(&img(4, 24, 1.0)).unwrap().0, Layout::Cube);
        assert_eq!(infer_layout(&img(8, 8, 1.0)).unwrap().0, Layout::Octahedral);
        assert_eq!(infer_layout(&img(8, 8, 0.0)).unwrap().0, Layout::Angular);
        assert!(matches!(
            infer_layout(&img(8, 5, 1.0)),
            Err(ProbeError::UnknownLayout { .. })
        ));
    }
}
