//! Scene statistics (`candela mgf stats`): faces after reduction, bounding box, materials
//! with their area, and the luminous flux the `ed` emitters put out.

use super::context::State;
use super::entity::Entity;
use super::error::MgfError;
use super::parser::Handler;
use std::collections::BTreeMap;

/// Per-material totals.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MaterialStats {
    /// Faces.
    pub faces: u64,
    /// Area, square metres (MGF units are metres).
    pub area: f64,
    /// Diffuse emittance `ed`, lm/m^2 (the last value used).
    pub ed: f64,
    /// Emitted flux, lm.
    pub flux: f64,
}

/// Collects statistics from faces (every curved entity is reduced to faces).
#[derive(Debug, Clone, Default)]
pub struct Stats {
    /// Faces after reduction.
    pub faces: u64,
    /// Face vertices after reduction.
    pub face_vertices: u64,
    /// Bounding box of all face vertices, transformed.
    pub bbox: Option<([f64; 3], [f64; 3])>,
    /// Totals per material name (`(unnamed)` for the unnamed material).
    pub materials: BTreeMap<String, MaterialStats>,
    /// Check materials (`BadMaterial` for reflectance plus transmittance above 1).
    pub check_materials: bool,
}

impl Stats {
    /// Total emitted luminous flux, lm.
    pub fn total_flux(&self) -> f64 {
        self.materials.values().map(|m| m.flux).sum()
    }
    /// Total area, m^2.
    pub fn total_area(&self) -> f64 {
        self.materials.values().map(|m| m.area).sum()
    }
}

/// Area of a planar polygon (Newell's method; exact for planar input).
pub fn polygon_area(pts: &[[f64; 3]]) -> f64 {
    let mut n = [0.0; 3];
    for i in 0..pts.len() {
        let a = pts[i];
        let b = pts[(i + 1) % pts.len()];
        n[0] += (a[1] - b[1]) * (a[2] + b[2]);
        n[1] += (a[2] - b[2]) * (a[0] + b[0]);
        n[2] += (a[0] - b[0]) * (a[1] + b[1]);
    }
    0.5 * (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt()
}

impl Handler for Stats {
    fn supports(&self, e: Entity) -> bool {
        e == Entity::Face
    }

    fn entity(&mut self, st: &State, _e: Entity, _args: &[&str]) -> Result<(), MgfError> {
        let x = st.transform();
        let mut pts: smallvec::SmallVec<[[f64; 3]; 8]> = smallvec::SmallVec::new();
        // the parser has looked the face's vertices up already
        pts.extend(st.face_vertices().iter().map(|v| x.point(v.p)));
        let m = st.material();
        if self.check_materials {
            m.check()?;
        }
        let area = polygon_area(&pts);
        for p in &pts {
            let b = self.bbox.get_or_insert((*p, *p));
            for k in 0..3 {
                b.0[k] = b.0[k].min(p[k]);
                b.1[k] = b.1[k].max(p[k]);
            }
        }
        self.faces += 1;
        self.face_vertices += pts.len() as u64;
        let name = st.materials.current_name().unwrap_or("(unnamed)");
        let ms = match self.materials.get_mut(name) {
            Some(ms) => ms,
            None => self.materials.entry(name.to_string()).or_default(),
        };
        ms.faces += 1;
        ms.area += area;
        ms.ed = m.ed;
        ms.flux += m.ed * area;
        Ok(())
    }
}
