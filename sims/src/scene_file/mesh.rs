//! Mesh files for convex-hull bodies: the vertices of an OBJ or STL (ASCII or binary) file. Only
//! the points matter, since the body is their convex hull.

use glam::Vec3;
use std::path::Path;

/// Why a mesh file gives no points.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum MeshError {
    /// The file cannot be read.
    #[error("cannot read: {0}")]
    Io(String),
    /// The extension is not `.obj` or `.stl`.
    #[error("not an .obj or .stl file")]
    Format,
    /// A line or record does not parse.
    #[error("malformed {0}")]
    Malformed(&'static str),
    /// Fewer than four vertices, or non-finite ones.
    #[error("{0} finite vertices; a hull needs at least 4")]
    TooFew(usize),
}

/// The vertices of the OBJ or STL file at `path`.
pub fn read_points(path: &Path) -> Result<Vec<Vec3>, MeshError> {
    let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    let bytes = std::fs::read(path).map_err(|e| MeshError::Io(e.to_string()))?;
    let points = match ext.as_deref() {
        Some("obj") => obj(&String::from_utf8_lossy(&bytes))?,
        Some("stl") => stl(&bytes)?,
        _ => return Err(MeshError::Format),
    };
    check_points(points)
}

/// `points` if a hull can be made of them (at least four, all finite): what [`read_points`]
/// requires of a file, and what a run's recorded copy of one must satisfy too.
pub fn check_points(points: Vec<Vec3>) -> Result<Vec<Vec3>, MeshError> {
    if points.len() < 4 || points.iter().any(|p| !p.is_finite()) {
        return Err(MeshError::TooFew(points.iter().filter(|p| p.is_finite()).count()));
    }
    Ok(points)
}

/// A 64-bit FNV-1a hash of `points`' coordinates (their `f32` bits, little-endian, in order): how
/// a run's record of a mesh's vertices is checked for edits. Not a security measure: it tells an
/// accidental or careless edit, not a deliberate forgery.
pub fn points_hash(points: &[Vec3]) -> u64 {
    const OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
    const PRIME: u64 = 0x0000_0100_0000_01b3;
    let mut h = OFFSET;
    for byte in points.iter().flat_map(|p| p.to_array()).flat_map(|c| c.to_bits().to_le_bytes()) {
        h = (h ^ u64::from(byte)).wrapping_mul(PRIME);
    }
    h
}

fn triple<'a>(mut words: impl Iterator<Item = &'a str>, what: &'static str) -> Result<Vec3, MeshError> {
    let mut c = [0.0f32; 3];
    for v in &mut c {
        *v = words.next().and_then(|w| w.parse().ok()).ok_or(MeshError::Malformed(what))?;
    }
    Ok(Vec3::from_array(c))
}

/// `v x y z` lines of a Wavefront OBJ file.
pub fn obj(text: &str) -> Result<Vec<Vec3>, MeshError> {
    text.lines().filter_map(|l| l.trim().strip_prefix("v ")).map(|rest| triple(rest.split_whitespace(), "OBJ vertex line")).collect()
}

/// The triangle corners of an ASCII or binary STL file.
pub fn stl(bytes: &[u8]) -> Result<Vec<Vec3>, MeshError> {
    let ascii = bytes.starts_with(b"solid") && std::str::from_utf8(bytes).is_ok_and(|t| t.contains("vertex"));
    if ascii {
        let text = std::str::from_utf8(bytes).map_err(|_| MeshError::Malformed("ASCII STL"))?;
        return text
            .lines()
            .filter_map(|l| l.trim().strip_prefix("vertex"))
            .map(|rest| triple(rest.split_whitespace(), "STL vertex line"))
            .collect();
    }
    let count = bytes.get(80..84).ok_or(MeshError::Malformed("binary STL header"))?;
    let n = u32::from_le_bytes([count[0], count[1], count[2], count[3]]) as usize;
    let body = &bytes[84..];
    if body.len() / 50 < n {
        return Err(MeshError::Malformed("binary STL (fewer triangles than its header says)"));
    }
    let f = |b: &[u8]| f32::from_le_bytes([b[0], b[1], b[2], b[3]]);
    let mut points = Vec::with_capacity(3 * n);
    for tri in body.chunks_exact(50).take(n) {
        for corner in 0..3 {
            let o = 12 + 12 * corner;
            points.push(Vec3::new(f(&tri[o..]), f(&tri[o + 4..]), f(&tri[o + 8..])));
        }
    }
    Ok(points)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_points_hash_changes_with_any_coordinate_and_their_order() {
        let pts = [Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z];
        // FNV-1a of no bytes is its offset basis.
        assert_eq!(points_hash(&[]), 0xcbf2_9ce4_8422_2325);
        let h = points_hash(&pts);
        assert_eq!(h, points_hash(&pts.clone()));
        let mut moved = pts;
        moved[3].z = f32::from_bits(1.0f32.to_bits() + 1);
        assert_ne!(h, points_hash(&moved), "one ulp is a different mesh");
        assert_ne!(h, points_hash(&[Vec3::X, Vec3::ZERO, Vec3::Y, Vec3::Z]));
        assert_eq!(check_points(pts[..3].to_vec()), Err(MeshError::TooFew(3)));
        assert_eq!(check_points(vec![Vec3::NAN; 5]), Err(MeshError::TooFew(0)));
    }

    #[test]
    fn obj_and_both_stl_flavours_give_their_vertices() {
        let o = obj("# a tetrahedron\nv 0 0 0\nv 1 0 0\nvn 0 0 1\nv 0 1 0\nv 0 0 1\nf 1 2 3\n").unwrap();
        assert_eq!(o.len(), 4);
        assert_eq!(o[1], Vec3::X);
        assert_eq!(obj("v 1 2\n"), Err(MeshError::Malformed("OBJ vertex line")));
        let a = stl(b"solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid t\n")
            .unwrap();
        assert_eq!(a, vec![Vec3::ZERO, Vec3::X, Vec3::Y]);
        let mut bin = vec![0u8; 80];
        bin.extend(1u32.to_le_bytes());
        bin.extend([0u8; 12]);
        for p in [Vec3::X, Vec3::Y, Vec3::Z] {
            for c in p.to_array() {
                bin.extend(c.to_le_bytes());
            }
        }
        bin.extend([0u8; 2]);
        assert_eq!(stl(&bin).unwrap(), vec![Vec3::X, Vec3::Y, Vec3::Z]);
        bin[80] = 2;
        assert!(matches!(stl(&bin), Err(MeshError::Malformed(_))));
        assert!(matches!(stl(b"short"), Err(MeshError::Malformed(_))));
    }
}
