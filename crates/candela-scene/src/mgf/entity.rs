//! The entity names of the parser library's dispatch table (`mg_ename`), plus `fh`.

/// One MGF entity keyword.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Entity {
    Comment,
    Color,
    Cct,
    Cone,
    Cmix,
    Cspec,
    Cxy,
    Cyl,
    Ed,
    Face,
    Include,
    Ies,
    Ir,
    Material,
    Normal,
    Object,
    Point,
    Prism,
    Rd,
    Ring,
    Rs,
    Sides,
    Sph,
    Td,
    Torus,
    Ts,
    Vertex,
    Xf,
    /// `fh`, face with holes (MGF 2.0 extension).
    FaceHoles,
}

/// Every entity, in `mg_ename` order with `fh` last.
pub const ALL: [Entity; 29] = [
    Entity::Comment,
    Entity::Color,
    Entity::Cct,
    Entity::Cone,
    Entity::Cmix,
    Entity::Cspec,
    Entity::Cxy,
    Entity::Cyl,
    Entity::Ed,
    Entity::Face,
    Entity::Include,
    Entity::Ies,
    Entity::Ir,
    Entity::Material,
    Entity::Normal,
    Entity::Object,
    Entity::Point,
    Entity::Prism,
    Entity::Rd,
    Entity::Ring,
    Entity::Rs,
    Entity::Sides,
    Entity::Sph,
    Entity::Td,
    Entity::Torus,
    Entity::Ts,
    Entity::Vertex,
    Entity::Xf,
    Entity::FaceHoles,
];

/// Number of entities (array size for per-entity tables).
pub const COUNT: usize = ALL.len();

impl Entity {
    /// The keyword.
    pub fn name(self) -> &'static str {
        match self {
            Entity::Comment => "#",
            Entity::Color => "c",
            Entity::Cct => "cct",
            Entity::Cone => "cone",
            Entity::Cmix => "cmix",
            Entity::Cspec => "cspec",
            Entity::Cxy => "cxy",
            Entity::Cyl => "cyl",
            Entity::Ed => "ed",
            Entity::Face => "f",
            Entity::Include => "i",
            Entity::Ies => "ies",
            Entity::Ir => "ir",
            Entity::Material => "m",
            Entity::Normal => "n",
            Entity::Object => "o",
            Entity::Point => "p",
            Entity::Prism => "prism",
            Entity::Rd => "rd",
            Entity::Ring => "ring",
            Entity::Rs => "rs",
            Entity::Sides => "sides",
            Entity::Sph => "sph",
            Entity::Td => "td",
            Entity::Torus => "torus",
            Entity::Ts => "ts",
            Entity::Vertex => "v",
            Entity::Xf => "xf",
            Entity::FaceHoles => "fh",
        }
    }

    /// The entity for a keyword.
    pub fn from_name(s: &str) -> Option<Entity> {
        Some(match s.as_bytes() {
            b"#" => Entity::Comment,
            b"c" => Entity::Color,
            b"cct" => Entity::Cct,
            b"cone" => Entity::Cone,
            b"cmix" => Entity::Cmix,
            b"cspec" => Entity::Cspec,
            b"cxy" => Entity::Cxy,
            b"cyl" => Entity::Cyl,
            b"ed" => Entity::Ed,
            b"f" => Entity::Face,
            b"i" => Entity::Include,
            b"ies" => Entity::Ies,
            b"ir" => Entity::Ir,
            b"m" => Entity::Material,
            b"n" => Entity::Normal,
            b"o" => Entity::Object,
            b"p" => Entity::Point,
            b"prism" => Entity::Prism,
            b"rd" => Entity::Rd,
            b"ring" => Entity::Ring,
            b"rs" => Entity::Rs,
            b"sides" => Entity::Sides,
            b"sph" => Entity::Sph,
            b"td" => Entity::Td,
            b"torus" => Entity::Torus,
            b"ts" => Entity::Ts,
            b"v" => Entity::Vertex,
            b"xf" => Entity::Xf,
            b"fh" => Entity::FaceHoles,
            _ => return None,
        })
    }

    /// Index into per-entity tables.
    pub fn index(self) -> usize {
        self as usize
    }

    /// Geometric entities (affected by transforms).
    pub fn is_geometry(self) -> bool {
        matches!(
            self,
            Entity::Face
                | Entity::FaceHoles
                | Entity::Sph
                | Entity::Cyl
                | Entity::Cone
                | Entity::Ring
                | Entity::Torus
                | Entity::Prism
                | Entity::Ies
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for e in ALL {
            assert_eq!(Entity::from_name(e.name()), Some(e));
        }
        assert_eq!(Entity::from_name("fx"), None);
    }
}
